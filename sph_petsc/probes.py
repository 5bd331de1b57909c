"""Probes: free-surface elevation at the two end walls of the tank."""

from __future__ import annotations

import numpy as np
from mpi4py import MPI

from .operators import FLUID


class WallElevation:
    """Elevation above still water at x = 0 and x = L.

    The surface at a wall is the top of the highest fluid particle (centre + dx/2) within
    a strip 2 dx wide along that wall; at rest this is exactly the fill depth, so the
    elevation is 0.  Reduced over ranks with MPI MAX.
    """

    def __init__(self, case):
        self.dx = case.particles.spacing
        self.length = case.tank.size[0]
        self.depth = case.fill.depth
        self.strip = 2.0 * self.dx

    def local_tops(self, parts):
        n = parts.n_owned
        fluid = parts.kind[:n] == FLUID
        x0, z = parts.x[:n, 0], parts.x[:n, -1]
        tops = []
        for mask in (x0 < self.strip, x0 > self.length - self.strip):
            sel = fluid & mask
            tops.append(z[sel].max() if sel.any() else -np.inf)
        return np.array(tops)

    def measure(self, comm, parts):
        tops = self.local_tops(parts)
        comm.Allreduce(MPI.IN_PLACE, tops, op=MPI.MAX)
        return tops + 0.5 * self.dx - self.depth
