"""Stopping a run cleanly on SIGTERM or SIGINT (used by the command line)."""

from __future__ import annotations

import logging
import signal

log = logging.getLogger("sph_petsc")


class StopSignals:
    """SIGTERM and SIGINT (a batch system's stop, Ctrl-C) ask the run to stop, not kill it.

    The handler only records the signal.  The time loop checks it collectively once per
    step (one more entry of an Allgather that runs anyway), so every rank finishes the
    same step; with a reused preconditioner the run first steps on to the step before
    its next rebuild (``Simulation._stop_here``, for an exact resume); then a checkpoint and ``summary.json`` (``status: interrupted``) are written
    and the command exits with 128 + the signal number (143, 130), the shell's convention.
    A signal that reaches one rank only stops all of them.  A repeat within a second is
    ignored (a Ctrl-C reaches every rank directly and again through ``run_mpi.sh``); a
    later one makes the run checkpoint at the end of its step without waiting; ``kill -9``
    still ends a run at once, and the last checkpoint survives it (checkpoint.py).
    """

    SIGNALS = (signal.SIGTERM, signal.SIGINT)

    # a signal this long after the first is a second one (one Ctrl-C reaches the ranks twice,
    # directly and through run_mpi.sh, within milliseconds)
    AGAIN_AFTER = 1.0

    def __init__(self):
        self.signum = 0
        self.again = False   # a second signal: checkpoint now, off the preconditioner's schedule
        self._first = None
        self._saved = {}

    def install(self):
        for s in self.SIGNALS:
            self._saved[s] = signal.signal(s, self._handler)
        return self

    def _handler(self, signum, frame):
        import time

        now = time.monotonic()
        if not self.signum:
            self.signum, self._first = signum, now
            log.warning("%s: stopping at a step boundary (checkpoint and summary first)",
                        signal.Signals(signum).name)
        elif not self.again and now - self._first >= self.AGAIN_AFTER:
            self.again = True
            log.warning("%s again: checkpoint at the end of this step", signal.Signals(signum).name)

    def restore(self):
        for s, h in self._saved.items():
            signal.signal(s, h)
        self._saved.clear()
