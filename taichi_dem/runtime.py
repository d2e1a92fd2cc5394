"""The one place where the Taichi runtime is started (``ti.init``).

Entry points and the test fixture call :func:`init`; nothing in the package touches Taichi at
import time.  A second call with the same arguments is a no-op, so a process compiles its kernels
once; a call with different arguments is refused, because ``ti.init`` would silently drop every
field already allocated.
"""
from __future__ import annotations

import os
import time

_ARCHS = ("cpu", "cuda", "vulkan", "metal", "opengl", "gpu")
_PRECISIONS = ("f64", "f32")
_current: tuple[str, str] | None = None
_pinned: tuple[tuple[int, int], ...] = ()


def init(arch: str = "cpu", precision: str = "f64", *, debug: bool = False,
         cpu_max_num_threads: int | None = None, kernel_profiler: bool = False,
         pin_threads: bool | None = None) -> None:
    """Start Taichi once per process on ``arch`` with floating point ``precision``.

    Uses Taichi's offline cache (``TI_OFFLINE_CACHE_FILE_PATH`` or Taichi's default folder), so a
    second process, such as the next test run, loads compiled kernels instead of recompiling.

    ``pin_threads`` (CPU arch, Linux): bind each of Taichi's worker threads to its own core when
    there is one worker per core this process may use (``os.sched_getaffinity``); None reads
    ``TAICHI_DEM_PIN_THREADS`` (default on, ``0`` turns it off).  See :func:`thread_pinning`.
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
    if pin_threads is None:
        pin_threads = os.environ.get("TAICHI_DEM_PIN_THREADS", "1").strip() != "0"
    if arch == "cpu" and pin_threads:
        _pin_cpu_workers()


def current() -> tuple[str, str] | None:
    """(arch, precision) of the running runtime, or None before :func:`init`."""
    return _current


def real_dtype():
    """The Taichi float type matching the configured precision."""
    import taichi as ti

    if _current is None:
        raise RuntimeError("call taichi_dem.init(...) before building a Simulation")
    return ti.f64 if _current[1] == "f64" else ti.f32


def thread_pinning() -> tuple[tuple[int, int], ...]:
    """((thread id, core), ...) of the CPU workers :func:`init` bound to cores; empty if none.

    Why: Taichi's CPU thread pool wakes its sleeping workers for every parallel loop, and Linux
    tends to place a woken worker on the core of the thread that woke it, so for a loop of a few
    milliseconds both workers often share one core until the load balancer moves one.  Measured
    on the 2-core VM (BENCHMARKS.md): a 66k-disc substep launched alone took a median 4.5 ms
    unbound and 3.25 ms bound, CPU per wall time 1.42 and 1.85.  Binding threads to cores is the
    usual HPC practice (OpenMP's OMP_PROC_BIND, MPI's --bind-to core)."""
    return _pinned


def _thread_switches() -> dict[int, int]:
    """Voluntary context switches of every thread of this process (Linux /proc)."""
    out = {}
    for t in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{t}/status") as f:
                for line in f:
                    if line.startswith("voluntary_ctxt_switches:"):
                        out[int(t)] = int(line.split()[1])
        except (OSError, ValueError):
            pass                                   # a thread that just ended
    return out


def _pin_cpu_workers() -> None:
    """Find the thread pool's workers (the threads that sleep and wake once per parallel launch)
    and bind worker k to the k-th allowed core, if there is exactly one worker per allowed core
    (fewer workers, as in a sweep's single-threaded runs, are left to the scheduler)."""
    global _pinned
    if not hasattr(os, "sched_setaffinity") or not os.path.isdir("/proc/self/task"):
        return
    import threading

    import taichi as ti

    from . import kernels as K

    try:
        cpus = sorted(os.sched_getaffinity(0))
        if len(cpus) < 2:
            return
        a = ti.ndarray(ti.i32, (4096,))
        K.touch(a)                                 # compile (or load) and start the pool
        ti.sync()
        main = threading.get_native_id()
        before = _thread_switches()
        launches = 30
        for _ in range(launches):
            K.touch(a)
            ti.sync()
            time.sleep(1e-3)                       # let the workers go back to sleep, so each
        after = _thread_switches()                 # launch wakes them (a busy machine's spin)
        workers = sorted(t for t, n in after.items()
                         if t != main and n - before.get(t, n) >= launches // 2)
        if len(workers) != len(cpus):
            return
        for t, c in zip(workers, cpus):
            os.sched_setaffinity(t, {c})
        _pinned = tuple(zip(workers, cpus))
    except OSError:                                # not allowed here: run unbound
        _pinned = ()
