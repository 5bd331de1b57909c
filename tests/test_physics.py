"""Validation against theory: hydrostatic tank (2D and 3D) and the first sloshing mode."""

import csv
import os

import numpy as np
import pytest

from conftest import CASES
from sph_petsc.config.case import load_case
from sph_petsc.physics.geometry import linear_period
from sph_petsc.io.output import read_snapshot
from sph_petsc.run.simulation import Simulation
from sph_petsc.post.analysis import first_period, hydrostatic_error, snapshots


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
    rho, g, h, dx = 1000.0, 9.81, case.fill.depth, case.particles.spacing
    rms, speed, bottom = hydrostatic_error(d, h, dx, rho, g)
    assert rms <= 0.02, rms
    assert speed < 0.01 * np.sqrt(g * h)
    assert s["n_fluid_final"] == s["n_fluid"] == 2400
    assert abs(bottom - rho * g * (h - 0.5 * dx)) < 0.02 * rho * g * h  # 2943 Pa at z = 0


@pytest.mark.slow
def test_hydrostatic_3d(comm, shared_tmp):
    """The 3D box at rest after 0.2 s: the pressure is rho g (h - dx/2 - z), the still-water
    column whose surface is at the centres of the top particles (p = 0 there), to 1e-6 of
    rho g h; against rho g (h - z) that is the known O(dx) offset dx / 2h."""
    case, s = run(comm, shared_tmp, "hydrostatic_3d", [])
    assert s["status"] == "ok" and s["dim"] == 3
    assert s["n_fluid_final"] == s["n_fluid"] == 10 * 6 * 6
    assert s["max_speed"] < 0.01 * np.sqrt(9.81 * case.fill.depth)
    if comm.Get_rank() == 0:
        d = snapshots(shared_tmp)[-1]
        assert abs(d["time"] - case.time.t_end) < 1e-9 and d["position"].shape[1] == 3
        rho, g, h, dx = case.fluid.density, case.fluid.gravity, case.fill.depth, case.particles.spacing
        assert hydrostatic_error(d, h - dx / 2, dx, rho, g)[0] < 1e-6
        assert hydrostatic_error(d, h, dx, rho, g)[0] == pytest.approx(dx / (2 * h), rel=1e-3)


@pytest.mark.slow
def test_standing_wave_first_period(comm, shared_tmp):
    """First-mode period within 2 % of linear theory, T1 = 1.1133 s (L = 0.8 m, h = 0.3 m).

    Measured over the first period only (t <= 1.25 s), to keep the test short, on the
    antisymmetric part of the end-wall elevations, (eta_L - eta_R) / 2: the first mode is
    antisymmetric, while the second-order bound harmonic of a standing wave (~cos 2kx cos
    2wt) and the even modes are symmetric, and they shift the crossings of the two walls in
    opposite directions; the symmetric part must stay under 25 % of the antisymmetric one.
    ``python -m sph_petsc.tools.validate`` prints the numbers (docs/validation.md); the
    free-decay fit over 4 periods is ``sph_petsc.tools.natural_period``.
    """
    case, s = run(comm, shared_tmp, "standing_wave", ["time.t_end=1.25", "output.snapshots=false"])
    t1 = linear_period(case)
    assert abs(t1 - 1.1133) < 1e-3
    with open(os.path.join(shared_tmp, "wall_elevation.csv")) as fh:
        rows = np.array([[float(v) for v in r] for r in list(csv.reader(fh))[1:]])
    t, left, right = rows.T
    half, full, sym = first_period(t, left, right)
    assert abs(half / t1 - 1) < 0.02, half
    assert abs(full / t1 - 1) < 0.02, full
    assert sym < 0.25
    assert 0.7 * case.initial.amplitude < left.max() < 1.3 * case.initial.amplitude
