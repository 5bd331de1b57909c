"""The guards of a violent flow and their counters: the fluid-fluid collision, the wall
contact (both on u_{n+1}, in the compiled pass ``sph.fused.guards_and_shift`` with the terms
of ``sph.terms``), the solid-face constraint (``sph.boundary.keep_out_of_solids``) and the
share of the collision's impulse per step.  Their formulas and references are in those
terms' docstrings; ``docs/violent-flows.md`` has what each one does to a case."""

from __future__ import annotations

import math

from mpi4py import MPI

from ..core.state import per_rank
from ..sph import boundary
from ..sph.terms import Guards


class ContactGuards:
    """The guards' parameters for a step, and how often each acted, in particle-steps
    (summary.json): the solid-face constraint, the wall contact, the fluid-fluid collision,
    and the collisions weighted by the share of the impulse applied (equal to the collisions
    unless the collision acts as a rate, :meth:`collision_share`)."""

    def __init__(self, case, h, comm):
        self.case, self.h, self.comm = case, h, comm
        self.phys = case.physics
        self.dx = case.particles.spacing
        self.counts = {"solid_contacts": 0, "wall_contacts": 0, "fluid_collisions": 0, "collision_impulses": 0.0}

    def collision_share(self, dt):
        """The share of the fluid-fluid collision's impulse applied in a step of dt.

        Per step (``physics.fluid_contact_time`` = 0, the MPS form of Lee et al. 2011): 1,
        so a pair that stays within the contact radius gets the whole impulse every step,
        and halving dt doubles the impulse per second.  As a rate: min(1, dt / tau), so that
        a pair's approach speed is removed at the rate 1 / tau whatever the step, with
        tau = k h / sqrt(2 g depth), the time a particle at the free-fall speed of the water
        column takes to cross k h (k = 0.25 is the advective step limit's C h / |u| at the
        default CFL and that speed).  A case constant: every rank and step size agrees."""
        k = self.phys.fluid_contact_time
        if k <= 0:
            return 1.0
        g, depth = self.case.fluid.gravity, self.case.fill.depth
        tau = k * self.h / math.sqrt(2.0 * g * depth) if g > 0 else math.inf
        return min(1.0, dt / tau)

    def parameters(self, share):
        """The pass's :class:`~sph_petsc.sph.terms.Guards` for a step whose collision share is
        ``share``: the collision's c = (1 + e) / 2 scaled by the share, e' = share (1 + e) - 1."""
        phys, dx = self.phys, self.dx
        e = phys.restitution if share == 1.0 else share * (1.0 + phys.restitution) - 1.0
        return Guards(phys.fluid_contact * dx, e, phys.wall_contact * dx, self.h, phys.shifting)

    def counted(self, collisions, contacts, share):
        """Add a step's fluid-fluid collisions and wall contacts."""
        c = self.counts
        c["fluid_collisions"] += collisions
        c["collision_impulses"] = c.get("collision_impulses", 0.0) + share * collisions
        c["wall_contacts"] += contacts

    def keep_out_of_solids(self, parts, fluid):
        """The solid-face constraint on the moved fluid (``physics.solid_gap`` > 0)."""
        gap = self.phys.solid_gap
        if gap > 0:
            self.counts["solid_contacts"] += boundary.keep_out_of_solids(self.case, parts.x, parts.u, fluid,
                                                                         gap * self.dx)

    # -- the state interface (sph_petsc.core.state) ------------------------------------
    def state(self):
        """Every rank's counts (collective)."""
        return {"guard_counts": self.comm.allgather(dict(self.counts))}

    def restore(self, state, same_ranks):
        self.counts = per_rank(state["guard_counts"], self.comm.Get_rank(), same_ranks)

    def summary(self):
        """The counts summed over the ranks (collective)."""
        return {k: self.comm.allreduce(v, op=MPI.SUM) for k, v in self.counts.items()}
