"""The one place where the Taichi runtime is started (``ti.init``).

Entry points and the test fixture call :func:`init`; nothing in the package touches Taichi at
import time.  A second call with the same arguments is a no-op, so a process compiles its kernels
once; a call with different arguments is refused, because ``ti.init`` would silently drop every
field already allocated.
"""
from __future__ import annotations

import os

_ARCHS = ("cpu", "cuda", "vulkan", "metal", "opengl", "gpu")
_PRECISIONS = ("f64", "f32")
_current: tuple[str, str] | None = None


def init(arch: str = "cpu", precision: str = "f64", *, debug: bool = False,
         cpu_max_num_threads: int | None = None, kernel_profiler: bool = False) -> None:
    """Start Taichi once per process on ``arch`` with floating point ``precision``.

    Uses Taichi's offline cache (``TI_OFFLINE_CACHE_FILE_PATH`` or Taichi's default folder), so a
    second process, such as the next test run, loads compiled kernels instead of recompiling.
    """
    global _current
    if arch not in _ARCHS:
        raise ValueError(f"unknown arch {arch!r}; allowed: {', '.join(_ARCHS)}")
    if precision not in _PRECISIONS:
        raise ValueError(f"unknown precision {precision!r}; allowed: {', '.join(_PRECISIONS)}")
    if _current is not None:
        if _current == (arch, precision):
            return
        raise RuntimeError(
            f"taichi_dem.init already called with arch={_current[0]!r}, precision={_current[1]!r}; "
            f"a process runs one Taichi runtime (asked for arch={arch!r}, precision={precision!r})")
    import taichi as ti

    ti_arch = {"cpu": ti.cpu, "cuda": ti.cuda, "vulkan": ti.vulkan, "metal": ti.metal,
               "opengl": ti.opengl, "gpu": ti.gpu}[arch]
    kwargs = dict(arch=ti_arch, default_fp=ti.f64 if precision == "f64" else ti.f32,
                  default_ip=ti.i32, offline_cache=True, debug=debug, log_level=ti.WARN)
    if kernel_profiler:
        kwargs["kernel_profiler"] = True
    if cpu_max_num_threads is not None:
        kwargs["cpu_max_num_threads"] = int(cpu_max_num_threads)
    cache = os.environ.get("TI_OFFLINE_CACHE_FILE_PATH")
    if cache:
        kwargs["offline_cache_file_path"] = cache
    ti.init(**kwargs)
    if arch != "cpu" and ti.lang.impl.current_cfg().arch != ti_arch:
        raise RuntimeError(f"Taichi arch {arch!r} is not available on this machine")
    _current = (arch, precision)


def current() -> tuple[str, str] | None:
    """(arch, precision) of the running runtime, or None before :func:`init`."""
    return _current


def real_dtype():
    """The Taichi float type matching the configured precision."""
    import taichi as ti

    if _current is None:
        raise RuntimeError("call taichi_dem.init(...) before building a Simulation")
    return ti.f64 if _current[1] == "f64" else ti.f32
