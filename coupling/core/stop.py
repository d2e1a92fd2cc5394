"""Stopping on SIGINT / SIGTERM (Ctrl-C, kill, a batch system's stop), for every command.

``with StopOnSignal() as stop:`` installs the handlers (main thread only) and puts the previous
ones back on exit, so ``main`` may be called from a test process.  A signal unwinds as
KeyboardInterrupt, except the first one while ``stop.at_row_end`` is set: the coupled run's row
loop sets it and stops by itself at the end of the row, where it writes a checkpoint.  A study
(scaling, sweep) never sets it, so its running child is ended with it at once.  ``exit_code`` is
then 128 + the signal (130 SIGINT, 143 SIGTERM), the shell's convention.
"""
from __future__ import annotations

import signal
import threading

EXIT_SIGNAL = 128        # + the signal number: 130 SIGINT, 143 SIGTERM


class StopOnSignal:
    """A stop request by SIGINT or SIGTERM: ``signum`` once one came (None before)."""

    def __init__(self):
        self.signum: int | None = None
        self.at_row_end = False
        self._prev: dict = {}

    def __enter__(self) -> "StopOnSignal":
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._prev[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> bool:
        for sig, prev in self._prev.items():
            signal.signal(sig, prev)
        self._prev.clear()
        return False

    def _handle(self, signum, frame):
        first = self.signum is None
        self.signum = signum
        if first and self.at_row_end:
            return                     # the row loop sees signum and stops at the row's end
        raise KeyboardInterrupt(signal.Signals(signum).name)

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name if self.signum else "KeyboardInterrupt"

    @property
    def exit_code(self) -> int:
        return EXIT_SIGNAL + int(self.signum or signal.SIGINT)
