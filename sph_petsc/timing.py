"""Phase timers that are also PETSc log stages, so ``-log_view`` shows the SPH phases."""

from __future__ import annotations

import time
from contextlib import contextmanager

PHASES = ("neighbours", "halo", "operators", "ppe_assembly", "ppe_solve", "output")

_STAGE_NAMES = {"neighbours": "SPH neighbours", "halo": "SPH halo exchange", "operators": "SPH operators",
                "ppe_assembly": "PPE assembly", "ppe_solve": "PPE solve", "output": "Output"}


class Phases:
    """Accumulates wall time per phase; each phase is pushed as a PETSc stage."""

    def __init__(self):
        from petsc4py import PETSc

        self._stages = {k: PETSc.Log.Stage(_STAGE_NAMES[k]) for k in PHASES}
        self.seconds = dict.fromkeys(PHASES, 0.0)

    @contextmanager
    def __call__(self, name):
        stage = self._stages[name]
        stage.push()
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] += time.perf_counter() - t0
            stage.pop()

    def reset(self):
        self.seconds = dict.fromkeys(PHASES, 0.0)
