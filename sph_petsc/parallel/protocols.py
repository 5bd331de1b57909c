"""The interfaces the scheme steps through: the halo (a slab decomposition) and the PPE
solver.  :class:`~sph_petsc.parallel.decomposition.SlabDecomposition` and
:class:`~sph_petsc.parallel.ppe.PPESolver` implement them for a run; the scheme's warm-up
implements them with stand-ins (no halo, a zero solution), which ``tests/test_architecture.py``
checks against these declarations."""

from __future__ import annotations

from typing import Protocol, runtime_checkable


@runtime_checkable
class Halo(Protocol):
    """Owned particles, their moves between ranks and their ghosts."""
    comm: object
    n_migrations: int
    n_rebalance: int

    def migrate(self, parts): ...

    def maybe_rebalance(self, parts, tol, force=False): ...

    def exchange_halo(self, parts) -> None: ...

    def update_ghosts(self, *fields) -> None: ...


@runtime_checkable
class PressureSolver(Protocol):
    """The PPE's matrix and its solve."""

    def assemble_blocks(self, diag, offdiag): ...

    def solve(self, rhs, guess=None): ...

    def rebuild_due(self) -> bool: ...

    def rebuild_next(self) -> None: ...
