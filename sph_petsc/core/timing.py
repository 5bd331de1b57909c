"""Phase timers that are also PETSc log stages, so ``-log_view`` shows the SPH phases."""

from __future__ import annotations

import time

PHASES = ("neighbours", "halo", "operators", "ppe_assembly", "ppe_solve", "output")

_STAGE_NAMES = {"neighbours": "SPH neighbours", "halo": "SPH halo exchange", "operators": "SPH operators",
                "ppe_assembly": "PPE assembly", "ppe_solve": "PPE solve", "output": "Output"}


class Phases:
    """Accumulates wall time per phase; each phase is pushed as a PETSc stage.

    ``with phases("halo"): ...`` times the block.  A step enters some forty phases, so the
    context manager is a small object reused per phase rather than a generator."""

    def __init__(self):
        from petsc4py import PETSc

        self.seconds = dict.fromkeys(PHASES, 0.0)
        self._timers = {k: _Timer(self, k, PETSc.Log.Stage(_STAGE_NAMES[k])) for k in PHASES}

    def __call__(self, name):
        return self._timers[name]

    def reset(self):
        self.seconds = dict.fromkeys(PHASES, 0.0)


class _Timer:
    """One phase's timer; a phase entered inside itself counts once (the outer block)."""
    __slots__ = ("owner", "name", "stage", "t0", "depth")

    def __init__(self, owner, name, stage):
        self.owner, self.name, self.stage = owner, name, stage
        self.depth = 0

    def __enter__(self):
        self.stage.push()
        if self.depth == 0:
            self.t0 = time.perf_counter()
        self.depth += 1

    def __exit__(self, *exc):
        self.depth -= 1
        if self.depth == 0:
            self.owner.seconds[self.name] += time.perf_counter() - self.t0
        self.stage.pop()
        return False
