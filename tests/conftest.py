"""Shared fixtures. The Taichi runtime is started once per test process, on the CPU in f64."""
import pytest


@pytest.fixture(scope="session")
def taichi_runtime():
    import taichi_dem as td

    td.init(arch="cpu", precision="f64")
    return td


@pytest.fixture
def run_killed_after(monkeypatch):
    """``run_killed_after(t_s, argv)``: ``coupling.run.main(argv)`` with a Ctrl-C (KeyboardInterrupt)
    raised at the first coupled advance after simulated time ``t_s`` [s]; returns its exit status
    (130 when the kill landed) with the loop restored for the resume."""
    from coupling.core.loop import CoupledLoop
    from coupling.run import main

    real_advance = CoupledLoop.advance

    def run(t_s: float, argv: list[str]) -> int:
        def dying_advance(self, n):
            if self.c.t_s > t_s:
                raise KeyboardInterrupt
            real_advance(self, n)

        monkeypatch.setattr(CoupledLoop, "advance", dying_advance)
        try:
            return main(argv)
        finally:
            monkeypatch.setattr(CoupledLoop, "advance", real_advance)

    return run
