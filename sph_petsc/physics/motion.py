"""Tank motion in six degrees of freedom, and the body force it gives in the tank's frame.

The flow is computed in the frame of the tank, where the walls are at rest.  The tank's
reference point O (``motion.centre``, default the tank's bottom centre, in tank
coordinates) moves in the lab by the translation d(t) = (surge, sway, heave), and the
tank turns about O by the rotation R(t) that maps tank-frame vectors to lab-frame ones:

    x_lab = O + d(t) + R(t) (x - O),     R = R_z(yaw) R_y(pitch) R_x(roll)

(the z-y-x order of ship motions; each R_a a right-handed rotation about the axis a, so a
positive pitch lowers the tank's +x end and a positive roll raises its +y side).  In 2D the plane is x-z: surge, heave and pitch, the rotation
about the out-of-plane y axis.

In that frame a fluid particle at r = x - O with velocity u feels, per unit mass
(Landau & Lifshitz, Mechanics, section 39; Greenwood, Principles of Dynamics, 7-3)

    f = R^T g - R^T d'' - alpha x r - 2 Omega x u - Omega x (Omega x r)

gravity turned into the tank frame, the translation, the Euler, Coriolis and centrifugal
terms; Omega and alpha = dOmega/dt are the tank's angular velocity and acceleration in
tank-frame components, Omega^ = R^T R' (the skew matrix).  A motion without rotation
has only the first two terms, the same at every particle, which is the uniform body
force f = (A w^2 sin(wt), -g) of a harmonic surge: that case computes it as before.

Each degree of freedom is a signal q(t) with its first two derivatives: a harmonic
q = mean + rate t + A sin(2 pi t / T + phase), or a natural cubic spline through the columns of a motion
file (C2, so its accelerations are continuous; scipy.interpolate.CubicSpline), times an
optional ramp r(t) up to t_r (``motion.ramp``, :func:`ramp`), whose derivatives enter by
the product rule.  The Euler-angle rates give Omega (the standard
kinematic relation of z-y-x angles); alpha is its central difference over 1e-6 s (a
relative error of order (1e-6 w)^2, far below the solver's tolerance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..config.case import DOFS, DOFS_2D, ROTATIONS, TRANSLATIONS, ConfigError
from ..io.motion_file import read_motion_file


class Harmonic:
    """q = mean + rate t + A sin(w t + phase) and its derivatives."""

    def __init__(self, amplitude, period, phase, mean=0.0, rate=0.0):
        self.a, self.w, self.phase, self.mean, self.rate = amplitude, 2 * math.pi / period, phase, mean, rate

    def __call__(self, t):
        s = self.w * t + self.phase
        a, w = self.a, self.w
        return self.mean + self.rate * t + a * math.sin(s), self.rate + a * w * math.cos(s), -a * w * w * math.sin(s)


class Spline:
    """A natural cubic spline through (t_k, q_k) and its derivatives; held at the last value
    past the record (the file must cover t_end, :func:`motion_record`)."""

    def __init__(self, t, q):
        from scipy.interpolate import CubicSpline

        self.s = CubicSpline(t, q, bc_type="natural")
        self.d1, self.d2 = self.s.derivative(1), self.s.derivative(2)
        self.t0, self.t1 = t[0], t[-1]

    def __call__(self, t):
        t = min(max(t, self.t0), self.t1)
        return float(self.s(t)), float(self.d1(t)), float(self.d2(t))


def ramp(t, t_r):
    """r, r', r'' of the quintic smooth step r = 10 s^3 - 15 s^4 + 6 s^5, s = t / t_r, for
    t < t_r, else 1 (t_r = 0: 1).  r' and r'' vanish at both ends, so the ramped motion's
    acceleration, hence the body force, is continuous (a (1 - cos) ramp's r'' jumps at t_r)."""
    if t_r <= 0 or t >= t_r:
        return 1.0, 0.0, 0.0
    s = t / t_r
    return s ** 3 * (10 - 15 * s + 6 * s * s), 30 * s * s * (1 - s) ** 2 / t_r, 60 * s * (1 - s) * (1 - 2 * s) / t_r ** 2


def rotation(roll, pitch, yaw):
    """R = R_z(yaw) R_y(pitch) R_x(roll)."""
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), \
        math.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def body_rates(angles, rates):
    """Omega in tank-frame components from the z-y-x angles and their rates:
    Omega = (roll' - yaw' sin p, pitch' cos r + yaw' cos p sin r, -pitch' sin r + yaw' cos p cos r)."""
    r, p, _ = angles
    dr, dp, dy = rates
    return np.array([dr - dy * math.sin(p),
                     dp * math.cos(r) + dy * math.cos(p) * math.sin(r),
                     -dp * math.sin(r) + dy * math.cos(p) * math.cos(r)])


@dataclass
class State:
    """The tank's pose at one time: translation d, d', d'' (lab), angles (rad), R, and Omega,
    alpha (tank frame)."""
    d: np.ndarray
    v: np.ndarray
    a: np.ndarray
    angles: np.ndarray
    R: np.ndarray
    omega: np.ndarray
    alpha: np.ndarray


def motion_record(case):
    """(t, {dof: values}) of the motion file of ``case.motion`` (``motion.type: file``), or a
    one-line :class:`ConfigError` naming ``motion.file``: the file unreadable or malformed
    (:func:`sph_petsc.io.motion_file.read_motion_file`), a column of 3D motion nonzero in
    2D, or a record that does not span 0 to ``time.t_end`` (the spline is held at its last
    value past the record, so a short one would silently stop the tank)."""
    m = case.motion
    try:
        t, cols = read_motion_file(m.file)
    except ValueError as e:
        raise ConfigError("motion.file", str(e)) from None
    if case.dim == 2:
        bad = [n for n, q in cols.items() if n not in DOFS_2D and np.any(q != 0)]
        if bad:
            raise ConfigError("motion.file", f"column {bad[0]} needs dim 3 (2D takes x, z, pitch)")
    if t[0] > 0 or t[-1] < case.time.t_end:
        raise ConfigError("motion.file", f"the record spans {t[0]:g}-{t[-1]:g} s, too short for "
                          f"0-{case.time.t_end:g} s (time.t_end)")
    return t, cols


class TankMotion:
    """The tank motion of ``case.motion`` (config.Motion): its pose at t, and the body force.
    A motion file is read and checked here (:func:`motion_record`, a ConfigError)."""

    def __init__(self, case):
        m = case.motion
        self.dim = case.dim
        self.g = case.fluid.gravity
        self.ramp_time = m.ramp
        size = self.box_size = case.tank.size
        self.centre = np.array(m.centre if m.centre else [0.5 * s for s in size[:-1]] + [0.0], dtype=float)
        unit = math.pi / 180 if m.angle_unit == "deg" else 1.0
        self.unit, self.unit_name = unit, m.angle_unit
        self.signals = {}
        if m.type == "harmonic":
            if m.amplitude > 0:   # the single-axis shorthand: x_T = A sin(2 pi t / T) along motion.axis
                self.signals["surge" if m.axis == "x" else "sway"] = Harmonic(m.amplitude, m.period, 0.0)
            for name in DOFS:
                h = getattr(m, name)
                if h is not None and (h.amplitude > 0 or h.mean != 0 or h.rate != 0):
                    scale = unit if name in ROTATIONS else 1.0
                    self.signals[name] = Harmonic(h.amplitude * scale, h.period, h.phase * unit, h.mean * scale,
                                                  h.rate * scale)
        elif m.type == "file":
            t, cols = motion_record(case)
            for name, q in cols.items():
                if np.any(q != 0):
                    self.signals[name] = Spline(t, q * (unit if name in ROTATIONS else 1.0))
        self.rotates = any(n in self.signals for n in ROTATIONS)
        self._states = {}

    @property
    def moves(self):
        return bool(self.signals)

    def _dof(self, name, t):
        s = self.signals.get(name)
        if s is None:
            return 0.0, 0.0, 0.0
        q, dq, ddq = s(t)
        r, dr, ddr = ramp(t, self.ramp_time)
        return r * q, dr * q + r * dq, ddr * q + 2 * dr * dq + r * ddq

    def _angles(self, t):
        vals = [self._dof(n, t) for n in ROTATIONS]
        return np.array([v[0] for v in vals]), np.array([v[1] for v in vals])

    def state(self, t):
        """The pose at t (:class:`State`); the last few are kept, since a step asks for the
        same times several times (predictor, PPE, sensors, step limit)."""
        hit = self._states.get(t)
        if hit is None:
            hit = self._states[t] = self._state(t)
            if len(self._states) > 8:
                self._states.pop(next(iter(self._states)))
        return hit

    def _state(self, t):
        tr = [self._dof(n, t) for n in TRANSLATIONS]
        d = np.array([v[0] for v in tr])
        v = np.array([v[1] for v in tr])
        a = np.array([v[2] for v in tr])
        ang, rates = self._angles(t)
        omega = body_rates(ang, rates)
        if self.rotates:
            eps = 1e-6
            alpha = (body_rates(*self._angles(t + eps)) - body_rates(*self._angles(t - eps))) / (2 * eps)
        else:
            alpha = np.zeros(3)
        return State(d, v, a, ang, rotation(*ang), omega, alpha)

    def uniform_force(self, t):
        """f = R^T (g - d'') for a tank that does not rotate (the same at every particle):
        (dim,) array.  With no motion, (0, -g)."""
        s = self.state(t)
        f3 = s.R.T @ (np.array([0.0, 0.0, -self.g]) - s.a)
        return f3[[0, 2]] if self.dim == 2 else f3

    def force(self, t, x, u):
        """The body force per unit mass at tank-frame positions x and velocities u (n, dim):
        the module docstring's f, as an (n, dim) array (:func:`_rotating_force`)."""
        n = len(x)
        if not self.rotates:
            return np.ascontiguousarray(np.broadcast_to(self.uniform_force(t), (n, self.dim)))
        s = self.state(t)
        base = s.R.T @ (np.array([0.0, 0.0, -self.g]) - s.a)
        return _rotating_force(np.ascontiguousarray(x, dtype=np.float64), np.ascontiguousarray(u, dtype=np.float64),
                               self.centre, base, s.omega, s.alpha)

    def peaks(self, t_end):
        """The largest tank acceleration and speed each degree of freedom gives over 0..t_end:
        {name: (acceleration [m/s^2], speed [m/s], t at the acceleration's peak)}.

        A translation q gives |q''| and |q'|; a rotation, at the tank's point farthest from
        the centre (distance r), the Euler and centripetal terms |q''| r + q'^2 r and the
        speed |q'| r: upper bounds of the body force's inertial terms (module docstring)
        apart from Coriolis, which scales with the flow's own speed.  The ramped signal
        (:meth:`_dof`, on arrays) is sampled densely: 2048 points over the ramp, and a
        harmonic at 64 points a period over the ramp and two periods after it (it repeats
        from there); a record at its knots and midpoints and where its second derivative
        (linear between knots) changes sign, the extremes of its speed.  A value that
        overflows is infinite.
        """
        size = np.array(self.box_size)
        corners = np.array(np.meshgrid(*[[0.0, s_] for s_ in size])).reshape(len(size), -1).T
        r = float(np.max(np.linalg.norm(corners - self.centre, axis=1)))
        t_ramp = min(self.ramp_time, t_end)
        out = {}
        for name, sig in self.signals.items():
            with np.errstate(all="ignore"):
                if isinstance(sig, Harmonic):
                    t1 = min(t_end, self.ramp_time + 4 * math.pi / sig.w) if sig.w > 0 else t_end
                    n = 64 * t1 * sig.w / (2 * math.pi)
                    n = int(min(n, 1e6)) + 2 if math.isfinite(n) else 1_000_002
                    times = np.linspace(0.0, t1, n)
                else:
                    k = sig.s.x[(sig.s.x >= 0) & (sig.s.x <= t_end)]
                    d2 = sig.d2(k)
                    cross = (d2[:-1] * d2[1:]) < 0
                    roots = k[:-1][cross] - d2[:-1][cross] * np.diff(k)[cross] / np.diff(d2)[cross]
                    times = np.concatenate([k, 0.5 * (k[1:] + k[:-1]), roots, [0.0, min(t_end, sig.t1)]])
                if t_ramp > 0:
                    times = np.concatenate([times, np.linspace(0.0, t_ramp, 2048)])
                times = np.unique(times)
                q, dq, ddq = self._dof_arrays(name, times)
                if name in ROTATIONS:
                    acc, speed = np.abs(ddq) * r + dq ** 2 * r, np.abs(dq) * r
                else:
                    acc, speed = np.abs(ddq), np.abs(dq)
            acc, speed = np.nan_to_num(acc, nan=np.inf), np.nan_to_num(speed, nan=np.inf)
            j = int(np.argmax(acc))
            out[name] = (float(acc[j]), float(speed.max()), float(times[j]))
        return out

    def _dof_arrays(self, name, t):
        """:meth:`_dof` on an array of times (q, q', q'' arrays): the bound check's sampling."""
        sig = self.signals[name]
        if isinstance(sig, Harmonic):
            s = sig.w * t + sig.phase
            q = sig.mean + sig.rate * t + sig.a * np.sin(s)
            dq = sig.rate + sig.a * sig.w * np.cos(s)
            ddq = -sig.a * sig.w * sig.w * np.sin(s)
        else:
            tc = np.clip(t, sig.t0, sig.t1)
            q, dq, ddq = sig.s(tc), sig.d1(tc), sig.d2(tc)
        if self.ramp_time <= 0:
            return q, dq, ddq
        u = np.minimum(t / self.ramp_time, 1.0)
        inside = t < self.ramp_time
        rr = np.where(inside, u ** 3 * (10 - 15 * u + 6 * u * u), 1.0)
        dr = np.where(inside, 30 * u * u * (1 - u) ** 2 / self.ramp_time, 0.0)
        ddr = np.where(inside, 60 * u * (1 - u) * (1 - 2 * u) / self.ramp_time / self.ramp_time, 0.0)
        return rr * q, dr * q + rr * dq, ddr * q + 2 * dr * dq + rr * ddq

    @property
    def columns(self):
        """The columns of ``motion.csv`` (:meth:`pose`): the translation of the rotation
        centre [m] and the angles [``motion.angle_unit``]."""
        unit = self.unit_name
        cols = ["x", "z", f"pitch_{unit}"] if self.dim == 2 else ["x", "y", "z"] + [f"{a}_{unit}" for a in ROTATIONS]
        return cols

    def pose(self, t):
        """The values of :attr:`columns` at t."""
        s = self.state(t)
        ang = s.angles / self.unit
        return [s.d[0], s.d[2], ang[1]] if self.dim == 2 else list(s.d) + list(ang)

    def lab_positions(self, t, x):
        """x_lab = O + d + R (x - O) for tank-frame positions x (n, dim)."""
        s = self.state(t)
        cols = [0, 2] if self.dim == 2 else [0, 1, 2]
        c3 = np.zeros(3)
        c3[cols] = self.centre
        r = np.zeros((len(x), 3))
        r[:, cols] = x
        lab = c3 + s.d + (r - c3) @ s.R.T
        return lab[:, cols]


@njit(cache=True, fastmath=True, error_model="numpy")
def _rotating_force(x, u, centre, base, omega, alpha):
    """f_i = base - alpha x r_i - 2 Omega x u_i - Omega x (Omega x r_i), r_i = x_i - centre,
    for 2D (x-z plane: the y components of r and u are 0) or 3D rows; ``base`` = R^T (g - d'')."""
    n, dim = x.shape
    out = np.empty((n, dim))
    ox, oy, oz = omega[0], omega[1], omega[2]
    ax, ay, az = alpha[0], alpha[1], alpha[2]
    for i in range(n):
        rx = x[i, 0] - centre[0]
        ux = u[i, 0]
        if dim == 3:
            ry, rz = x[i, 1] - centre[1], x[i, 2] - centre[2]
            uy, uz = u[i, 1], u[i, 2]
        else:
            ry, rz = 0.0, x[i, 1] - centre[1]
            uy, uz = 0.0, u[i, 1]
        # Omega x r, then Omega x (Omega x r)
        wx, wy, wz = oy * rz - oz * ry, oz * rx - ox * rz, ox * ry - oy * rx
        cx, cy, cz = oy * wz - oz * wy, oz * wx - ox * wz, ox * wy - oy * wx
        fx = base[0] - (ay * rz - az * ry) - 2.0 * (oy * uz - oz * uy) - cx
        fy = base[1] - (az * rx - ax * rz) - 2.0 * (oz * ux - ox * uz) - cy
        fz = base[2] - (ax * ry - ay * rx) - 2.0 * (ox * uy - oy * ux) - cz
        out[i, 0] = fx
        if dim == 3:
            out[i, 1] = fy
            out[i, 2] = fz
        else:
            out[i, 1] = fz
    return out
