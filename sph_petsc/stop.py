"""Stopping a run cleanly on SIGTERM or SIGINT (used by the command line)."""

from __future__ import annotations

import logging
import signal

log = logging.getLogger("sph_petsc")


class StopSignals:
    """SIGTERM and SIGINT (a batch system's stop, Ctrl-C) ask the run to stop, not kill it.

    The handler only records the signal.  The time loop checks it collectively once per
    step (one more entry of an Allreduce that runs anyway), so every rank finishes the
    same step; then a checkpoint and ``summary.json`` (``status: interrupted``) are written
    and the command exits with 128 + the signal number (143, 130), the shell's convention.
    A signal that reaches one rank only stops all of them.  Repeated signals are ignored
    (a Ctrl-C reaches every rank directly and again through ``run_mpi.sh``); ``kill -9``
    still ends a run at once, and the last checkpoint survives it (checkpoint.py).
    """

    SIGNALS = (signal.SIGTERM, signal.SIGINT)

    def __init__(self):
        self.signum = 0
        self._saved = {}

    def install(self):
        for s in self.SIGNALS:
            self._saved[s] = signal.signal(s, self._handler)
        return self

    def _handler(self, signum, frame):
        if not self.signum:
            self.signum = signum
            log.warning("%s: stopping at a step boundary (checkpoint and summary first)",
                        signal.Signals(signum).name)

    def restore(self):
        for s, h in self._saved.items():
            signal.signal(s, h)
        self._saved.clear()
