"""A lean launch path for the kernels launched every substep.

A Taichi kernel call spends ~100 us in Python before the kernel starts on the 2-core VM (BENCHMARKS.md):
looking the compiled instance up from the arguments' features, then converting each argument.  A
coupled run launches the substep kernel alone every substep (the exchange needs it), so that is
~3 % of a 66k-disc substep and more for smaller beds.  :class:`Launcher` looks the compiled kernel
up once per set of template arguments and then only fills a fresh launch context with the array
handles and scalars: ~40-60 us.  It uses Taichi's own launch objects (``Kernel.compiled_kernels``,
``make_launch_context``, ``Program.launch_kernel``, as ``Kernel.launch_kernel`` does in Taichi 1.7);
if they are missing (another Taichi) or ``TAICHI_DEM_FAST_LAUNCH=0``, it calls the kernel normally.
"""
from __future__ import annotations

import os

import numpy as np


class Launcher:
    """``Launcher(kernel)(*args)`` == ``kernel(*args)`` (same arguments, same return value).

    The compiled instance is keyed by the template arguments only, so each array argument must keep
    its dtype and number of dimensions from call to call (as the engine's arrays do).  Positional
    arguments only; integer return values only."""

    def __init__(self, kernel, fast: bool | None = None):
        """``fast``: take the lean path (None: unless ``TAICHI_DEM_FAST_LAUNCH=0``); False always
        calls the kernel normally."""
        self._kernel = kernel
        self._compiled: dict = {}           # template values -> (kernel, compiled data, program)
        self._plan = None                   # per argument: "t" template, "a" array, "i"/"f" scalar
        if fast is None:
            fast = os.environ.get("TAICHI_DEM_FAST_LAUNCH", "1").strip() != "0"
        self._fast = bool(fast)
        if self._fast:
            try:
                from taichi.lang import impl
                from taichi.types import primitive_types
                from taichi.lang.kernel_impl import template

                prim = kernel._primal
                plan = []
                for a in prim.arguments:
                    ann = a.annotation
                    if isinstance(ann, template):
                        plan.append("t")
                    elif type(ann).__name__ == "NdarrayType":
                        plan.append("a")
                    elif ann in primitive_types.integer_types:
                        plan.append("i")
                    elif ann in primitive_types.real_types:
                        plan.append("f")
                    else:
                        raise TypeError(f"argument {a.name}: {ann}")
                ret = prim.return_type
                if ret is not None and not all(r in primitive_types.integer_types for r in ret):
                    raise TypeError("only integer return values")
                self._prim, self._impl, self._plan = prim, impl, tuple(plan)
                self._has_ret = ret is not None
            except Exception:              # another Taichi: the normal call is always right
                self._fast = False

    @property
    def fast(self) -> bool:
        return self._fast

    def __call__(self, *args):
        if not self._fast:
            return self._kernel(*args)
        plan = self._plan
        tkey = tuple(v for v, p in zip(args, plan) if p == "t")
        entry = self._compiled.get(tkey)
        try:
            if entry is None:
                prim = self._prim
                key = prim.ensure_compiled(*args)         # compiles (or loads from the cache) once
                t_kernel = prim.compiled_kernels[key]
                prog = self._impl.get_runtime().prog
                entry = (t_kernel, prog.compile_kernel(prog.config(), prog.get_device_caps(), t_kernel),
                         prog)
                self._compiled[tkey] = entry
            t_kernel, data, prog = entry
            ctx = t_kernel.make_launch_context()
            k = 0
            for v, p in zip(args, plan):
                if p == "t":
                    continue
                if p == "a":
                    if isinstance(v, np.ndarray):          # a host array
                        if not v.flags.c_contiguous:
                            return self._kernel(*args)
                        ctx.set_arg_external_array_with_shape((k,), int(v.ctypes.data), v.nbytes,
                                                              v.shape, 0)
                    else:
                        ctx.set_arg_ndarray((k,), v.arr)
                elif p == "i":
                    ctx.set_arg_int((k,), int(v))
                else:
                    ctx.set_arg_float((k,), float(v))
                k += 1
        except (AttributeError, TypeError, KeyError):
            # Taichi's launch objects are not what this was written against: nothing has run yet,
            # so the normal call is taken from here on
            self._fast = False
            return self._kernel(*args)
        prog.launch_kernel(data, ctx)
        if self._has_ret:
            self._impl.get_runtime().sync()
            return ctx.get_struct_ret_int((0,))
        return None
