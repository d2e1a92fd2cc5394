"""The runtime binds Taichi's CPU workers to cores when it has one worker per core, and not
otherwise (a sweep's single-threaded runs, TAICHI_DEM_PIN_THREADS=0)."""
import json
import os
import subprocess
import sys
import textwrap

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
    for _ in range(20):
        K.touch(a)
    ti.sync()
    after = _thread_switches()
    assert all(after[tid] - before[tid] >= 10 for tid, _ in pins)


@linux_multicore
def test_no_binding_with_fewer_workers_than_cores_or_when_turned_off():
    assert _child_pinning(cpu_max_num_threads=1) == []
    assert _child_pinning(env_extra={"TAICHI_DEM_PIN_THREADS": "0"}) == []
    assert _child_pinning(pin_threads=False) == []
    assert len(_child_pinning(env_extra={"TAICHI_DEM_PIN_THREADS": "1"})) == len(os.sched_getaffinity(0))
