"""Shared fixtures. The Taichi runtime is started once per test process, on the CPU in f64."""
import pytest


@pytest.fixture(scope="session")
def taichi_runtime():
    import taichi_dem as td

    td.init(arch="cpu", precision="f64")
    return td
