"""The runtime binds Taichi's CPU workers to cores when it has one worker per core, and not
otherwise (a sweep's single-threaded runs, TAICHI_DEM_PIN_THREADS=0); the lean launch path steps as
the normal kernel call does."""
import json
import os
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

linux_multicore = pytest.mark.skipif(
    not hasattr(os, "sched_getaffinity") or len(os.sched_getaffinity(0)) < 2
    or not os.path.isdir("/proc/self/task"), reason="needs Linux and at least 2 usable cores")

CHILD = textwrap.dedent("""
    import json, os, sys
    import taichi_dem as td
    kw = json.loads(sys.argv[1])
    td.init("cpu", "f64", **kw)
    print("PINNING", json.dumps([list(p) for p in td.thread_pinning()]))
""")


def _child_pinning(env_extra=None, **init_kw):
    env = dict(os.environ, **(env_extra or {}))
    out = subprocess.run([sys.executable, "-c", CHILD, json.dumps(init_kw)], capture_output=True,
                         text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    line = [x for x in out.stdout.splitlines() if x.startswith("PINNING ")][0]
    return json.loads(line[len("PINNING "):])


@linux_multicore
def test_each_worker_is_bound_to_its_own_core_and_is_the_one_that_wakes(taichi_runtime):
    td = taichi_runtime
    if os.environ.get("TAICHI_DEM_PIN_THREADS", "1").strip() == "0":
        pytest.skip("pinning turned off in this environment")
    from taichi_dem import kernels as K
    from taichi_dem.runtime import _thread_switches
    import taichi as ti

    pins = td.thread_pinning()
    cpus = sorted(os.sched_getaffinity(0))
    assert sorted(c for _, c in pins) == cpus                       # one worker per core
    for tid, cpu in pins:
        assert os.sched_getaffinity(tid) == {cpu}
    # the bound threads are the pool's workers: they sleep and wake once per parallel launch
    a = ti.ndarray(ti.i32, (4096,))
    before = _thread_switches()
    for _ in range(40):
        K.touch(a)
        ti.sync()
        time.sleep(2e-3)       # the workers go back to sleep between launches, even on a busy host
    after = _thread_switches()
    assert all(after[tid] - before[tid] >= 10 for tid, _ in pins), (before, after, pins)


@linux_multicore
def test_no_binding_with_fewer_workers_than_cores_or_when_turned_off():
    assert _child_pinning(cpu_max_num_threads=1) == []
    assert _child_pinning(env_extra={"TAICHI_DEM_PIN_THREADS": "0"}) == []
    assert _child_pinning(pin_threads=False) == []
    assert len(_child_pinning(env_extra={"TAICHI_DEM_PIN_THREADS": "1"})) == len(os.sched_getaffinity(0))


STEP_CHILD = textwrap.dedent("""
    import sys
    import numpy as np
    import taichi_dem as td
    td.init("cpu", "f64")
    law = td.LinearSpringDashpot(k_n=1e5, restitution=0.5, friction=0.5, rolling_friction=0.05)
    x, r = td.fill_region(0.0, 0.0, 0.5, 0.4, 0.01, radius_max=0.014, method="random", seed=2)
    sim = td.Simulation(law=law, gravity=(0.0, -9.81), domain=((-0.05, -0.05), (0.55, 0.6)))
    sim.add_segment((0.0, 0.0), (0.5, 0.0))
    box = sim.add_body(vertices=[[-0.05, -0.05], [0.05, -0.05], [0.05, 0.05], [-0.05, 0.05]],
                       segments=[[0, 1], [1, 2], [2, 3], [3, 0]])
    sim.add_discs(x=x, radius=r, density=2000.0)
    for k in range(40):
        box.set_pose(0.25, 0.45 - 0.0003 * k, 0.002 * k, 0.0, -0.4, 3.0)
        sim.step(3)
    np.savez(sys.argv[1], x=sim.positions(), w=sim.spins(), f=box.force(), fw=sim.walls[0].force())
""")


def test_the_lean_launch_path_steps_exactly_as_the_normal_call(tmp_path):
    """taichi_dem.launch.Launcher skips Taichi's per-call argument processing; the substeps it
    launches must be the ones the normal call (TAICHI_DEM_FAST_LAUNCH=0) runs, bit for bit, the
    body's and the wall's wrench included (their sums have a fixed order)."""
    out = {}
    for fast in ("1", "0"):
        env = dict(os.environ, TAICHI_DEM_FAST_LAUNCH=fast)
        path = tmp_path / f"fast{fast}.npz"
        res = subprocess.run([sys.executable, "-c", STEP_CHILD, str(path)], capture_output=True,
                             text=True, env=env, timeout=600)
        assert res.returncode == 0, res.stderr
        with np.load(path) as z:
            out[fast] = {k: z[k] for k in z.files}
    assert np.abs(out["1"]["f"]).max() > 0.1                  # the box is in the bed, N
    for k in ("x", "w", "f", "fw"):
        assert np.array_equal(out["1"][k], out["0"][k]), k


def test_the_lean_launch_calls_the_kernel_as_the_normal_call_does(taichi_runtime):
    """Launcher(kernel) and Launcher(kernel, fast=False) give the kernel's result."""
    from taichi_dem import kernels as K
    from taichi_dem.launch import Launcher

    import taichi as ti

    a = ti.ndarray(ti.i32, (7,))
    a.fill(3)
    lean, plain = Launcher(K.touch), Launcher(K.touch, fast=False)
    assert lean.fast and not plain.fast
    lean(a)
    plain(a)
    lean(a)
    assert a.to_numpy().tolist() == [6] * 7


def test_the_lean_launch_falls_back_when_taichi_differs(taichi_runtime):
    """If Taichi's launch objects are not the expected ones, the launcher takes the normal call
    (same result) instead of failing."""
    from taichi_dem import kernels as K
    from taichi_dem.launch import Launcher

    import taichi as ti

    class OtherTaichiKernel:
        """A kernel whose compiled-instance objects lack what Launcher uses (another Taichi):
        the argument description is there, ensure_compiled etc. are not."""

        def __init__(self, kernel):
            self.kernel = kernel
            self._primal = type("Primal", (), dict(arguments=kernel._primal.arguments,
                                                   return_type=kernel._primal.return_type))()

        def __call__(self, *args):
            return self.kernel(*args)

    a = ti.ndarray(ti.i32, (5,))
    a.fill(0)
    lch = Launcher(OtherTaichiKernel(K.touch))
    assert lch.fast
    lch(a)
    assert not lch.fast
    lch(a)
    assert a.to_numpy().tolist() == [2] * 5
