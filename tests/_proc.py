"""Test helper shared by the scaling and sweep tests: wait for a child process to be gone."""
import time

import psutil


def assert_process_ends(pid: int, timeout_s: float, what: str, poll_s: float = 0.05) -> None:
    """Fail unless process ``pid`` has exited (or is a zombie) within ``timeout_s`` seconds."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            if psutil.Process(pid).status() == psutil.STATUS_ZOMBIE:
                return
        except psutil.NoSuchProcess:
            return
        assert time.monotonic() < deadline, f"{what} {pid} outlived {timeout_s} s"
        time.sleep(poll_s)
