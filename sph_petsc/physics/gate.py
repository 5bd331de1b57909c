"""The gate (``gate.speed`` V > 0): its lifting law and its move.

The gate is a wall block against the water column's front face
(:func:`sph_petsc.physics.geometry.gate_block`), translated upward by s(t)
(:meth:`LiftingGate.lift`) at every move, so that the water flows out under its rising lower
edge, as in a dam-break experiment whose door is pulled up (Lauber & Hager 1998 give the
opening time below which a release counts as instantaneous, t < sqrt(2 H / g); the
experiments' doors are slower).  The gate moves in the plane of its face, so the
no-penetration condition on it is that of a wall at rest, and its particles carry zero
velocity in the sums: its shear on the water is a boundary layer sqrt(nu t) (0.1 mm over
10 ms for water) far below any spacing.
"""

from __future__ import annotations

from .geometry import gate_ids


class LiftingGate:
    """The gate of ``case.gate`` (config.Gate): how far it has risen, and its particles' move."""

    def __init__(self, case):
        self.speed, self.acceleration = case.gate.speed, case.gate.acceleration
        self.top = case.tank.size[-1]
        self.ids = gate_ids(case)   # [lo, hi) of its particle ids; empty without a gate

    def lift(self, t):
        """How far the gate has risen at time t [m]: s = a t^2 / 2 up to the speed V (at
        t = V / a), then V t - V^2 / (2 a); with a = 0, s = V t."""
        v, a = self.speed, self.acceleration
        if a <= 0 or t >= v / a:
            return v * t - (0.5 * v * v / a if a > 0 else 0.0)
        return 0.5 * a * t * t

    def move(self, parts, t, dt):
        """Lift the gate's particles from s(t) to s(t + dt) (module docstring); it stops once
        its lower edge has cleared the tank's height."""
        lo, hi = self.ids
        if hi == lo:
            return
        top = self.top
        rise = min(self.lift(t + dt), top) - min(self.lift(t), top)
        if rise > 0:
            mine = (parts.pid >= lo) & (parts.pid < hi)
            parts.x[mine, -1] += rise
