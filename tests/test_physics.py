"""Validation against theory: hydrostatic tank (2D and 3D) and the first sloshing mode."""

import csv
import os

import numpy as np
import pytest

from conftest import CASES
from sph_petsc.config import load_case
from sph_petsc.geometry import linear_period
from sph_petsc.output import read_snapshot
from sph_petsc.simulation import Simulation


def run(comm, out, name, overrides):
    case = load_case(os.path.join(CASES, f"{name}.yaml"), overrides)
    summary = Simulation(case, comm, out, quiet=True).run()
    comm.Barrier()
    return case, summary


@pytest.mark.slow
def test_hydrostatic_2d(comm, shared_tmp):
    """After 1 s, p = rho g (h - z) within 2 % RMS of rho g h (surface layer excluded) and
    the water stays still (max speed < 1 % of sqrt(g h))."""
    case, s = run(comm, shared_tmp, "hydrostatic", ["time.output_interval=1.0"])
    d = read_snapshot(os.path.join(shared_tmp, "snapshots", "snap_00001.h5"))
    assert abs(d["time"] - 1.0) < 1e-9
    fluid = d["kind"] == 0
    z, p, u = d["position"][fluid, 1], d["pressure"][fluid], d["velocity"][fluid]
    rho, g, h, dx = 1000.0, 9.81, case.fill.depth, case.particles.spacing
    inner = z < h - 1.5 * dx
    rms = np.sqrt(np.mean((p[inner] - rho * g * (h - z[inner])) ** 2)) / (rho * g * h)
    assert rms <= 0.02, rms
    assert np.hypot(*u.T).max() < 0.01 * np.sqrt(g * h)
    assert s["n_fluid_final"] == s["n_fluid"] == 2400
    bottom = p[z < dx]
    assert abs(bottom.mean() - rho * g * (h - 0.5 * dx)) < 0.02 * rho * g * h  # 2943 Pa at z = 0


@pytest.mark.slow
def test_hydrostatic_3d(comm, shared_tmp):
    case, s = run(comm, shared_tmp, "hydrostatic_3d", [])
    assert s["status"] == "ok" and s["dim"] == 3
    assert s["n_fluid_final"] == s["n_fluid"] == 10 * 6 * 6
    assert s["max_speed"] < 0.01 * np.sqrt(9.81 * case.fill.depth)


def crossings(t, s, up=True):
    sel = (s[:-1] < 0) & (s[1:] >= 0) if up else (s[:-1] > 0) & (s[1:] <= 0)
    k = np.nonzero(sel)[0]
    return t[k] - s[k] * (t[k + 1] - t[k]) / (s[k + 1] - s[k])


@pytest.mark.slow
def test_standing_wave_first_period(comm, shared_tmp):
    """First-mode period within 2 % of linear theory, T1 = 1.1133 s (L = 0.8 m, h = 0.3 m).

    Measured over the first period only (t <= 1.25 s), to keep the test short, on the
    antisymmetric part of the end-wall elevations, (eta_L - eta_R) / 2: the first mode is
    antisymmetric, while the second-order bound harmonic of a standing wave (~cos 2kx cos
    2wt) and the even modes are symmetric, and they shift the crossings of the two walls in
    opposite directions.  Measured at A = 2 (this version's shifting): per-wall up-crossings
    1.1438 and 1.0940 s (+2.7 % / -1.7 %), antisymmetric part 1.1194 s (+0.5 %), and the
    symmetric part is 15 % of the first mode's amplitude (checked below to stay under 25 %).
    The free-decay fit over 4 periods is ``sph_petsc.tools.natural_period`` (README).
    """
    case, s = run(comm, shared_tmp, "standing_wave", ["time.t_end=1.25", "output.snapshots=false"])
    t1 = linear_period(case)
    assert abs(t1 - 1.1133) < 1e-3
    with open(os.path.join(shared_tmp, "wall_elevation.csv")) as fh:
        rows = np.array([[float(v) for v in r] for r in list(csv.reader(fh))[1:]])
    t, left, right = rows.T
    # first mode: eta(0) = a sin(wt), eta(L) = -a sin(wt): down-crossing at T/2, up-crossing at T
    odd, even = (left - right) / 2, (left + right) / 2
    half = crossings(t, odd, up=False)
    full = crossings(t[t > 0.1], odd[t > 0.1], up=True)
    assert len(half) >= 1 and len(full) >= 1
    assert abs(2 * half[0] / t1 - 1) < 0.02, 2 * half[0]
    assert abs(full[0] / t1 - 1) < 0.02, full[0]
    assert np.abs(even).max() < 0.25 * np.abs(odd).max()
    assert 0.7 * case.initial.amplitude < left.max() < 1.3 * case.initial.amplitude
