"""Violent flows: the particle noise does not grow as dt shrinks, a dam break survives its
wall impact at its CFL step, and no fluid ends up inside a solid."""

import glob
import json
import os

import numpy as np
import pytest

from conftest import CASES, run_cli, run_cli_together
from sph_petsc.post.analysis import hydrostatic_rms, velocity_noise
from sph_petsc.sph.boundary import keep_out_of_solids
from sph_petsc.config.case import load_case
from sph_petsc.io.output import read_snapshot
from sph_petsc.core.particles import FLUID
from sph_petsc.sph.probes import surge_front
from sph_petsc.sph import operators as op
from sph_petsc.sph.neighbors import neighbour_lists



def box_noise(out):
    """Velocity noise and pressure RMS of the interior fluid in the last snapshot
    (bench/particle_quality.py's definitions)."""
    from sph_petsc.sph.kernels import normalisation

    snap = sorted(glob.glob(os.path.join(out, "snapshots", "snap_*.h5")))[-1]
    d = read_snapshot(snap)
    fl = d["kind"] == FLUID
    x, u, p = d["position"][fl], d["velocity"][fl], d["pressure"][fl]
    dx, h = 0.01, 0.012
    inner = (x[:, 1] > 0.03) & (x[:, 1] < 0.20)
    noise = velocity_noise(x, u, inner, h, normalisation(2, h), dx * dx)
    prms = hydrostatic_rms(x[inner, 1], p[inner], 0.3, 1000.0, 9.81)
    return noise, prms, float(d["time"])


_RUNS = {}


def box_pair(tmp_path_factory, projection="consistent"):
    """The box-baffle sloshing case to 2 s at dt = 1e-3 and 5e-4 s, the two runs side by side
    on one rank each (run once per session): {dt: (velocity noise, pressure RMS, time)}."""
    if projection not in _RUNS:
        res, outs, args = {}, {}, []
        for dt in (1e-3, 5e-4):
            outs[dt] = out = tmp_path_factory.mktemp(f"box_{projection}_{dt}")
            args.append([os.path.join(CASES, "slosh_box_baffle.yaml"), "--out", str(out), "--quiet",
                         "--set", f"time.dt={dt}", "--set", "time.t_end=2.0", "--set", "time.output_interval=2.0",
                         "--set", f"physics.projection={projection}"])
        for dt, proc in zip(outs, run_cli_together(args)):
            assert proc.returncode == 0, proc.stderr[-2000:]
            s = json.loads((outs[dt] / "summary.json").read_text())
            assert s["config"]["physics"]["projection"] == projection and s["dt"] == dt
            res[dt] = box_noise(str(outs[dt]))
            assert abs(res[dt][2] - 2.0) < 1e-9
        _RUNS[projection] = res
    return _RUNS[projection]


@pytest.mark.serial_only
@pytest.mark.parametrize("what, k", [("velocity noise", 0), ("pressure RMS", 1)])
def test_noise_does_not_grow_as_dt_shrinks(tmp_path_factory, what, k):
    """The velocity noise and the pressure RMS at 5e-4 s are each at most 1.5x their value at
    1e-3 s (box case, 2 s).

    Velocity noise: with the seed's increment form it was 0.0089 m/s at 1e-3 and 0.026 m/s at
    5e-4 (the latter with the collision applied every second step, docs/dt-convergence.md's
    first table), a ratio of 2.9 that this bound rejects.  Pressure RMS: measured 65.7 / 49.5 Pa
    with the no-slip wall mirror (physics.wall_slip); before it, 31 / 49 Pa, which this bound
    rejected (then a strict expected failure).  The single-instant pressure at 5 s still
    misses the issue's 1.1x rule (docs/dt-convergence.md)."""
    res = box_pair(tmp_path_factory)
    at_1e3, at_5e4 = res[1e-3][k], res[5e-4][k]
    assert at_1e3 > 0
    assert at_5e4 <= 1.5 * at_1e3, (what, at_1e3, at_5e4)


@pytest.mark.serial_only
def test_dam_break_survives_the_wall_impact(tmp_path):
    """Martin & Moyce's column (a = 0.1 m) at dx = 1 cm with dt: auto, to 0.4 s: the surge
    hits the far wall (Z = 5) at about 0.22 s and runs up it.  The run completes, every fluid
    particle is accounted for, and none sits inside a solid."""
    out = tmp_path / "db"
    proc = run_cli([os.path.join(CASES, "dam_break_2d.yaml"), "--out", str(out), "--quiet",
                    "--set", "particles.spacing=0.01", "--set", "time.t_end=0.4",
                    "--set", "time.output_interval=0.02"])
    assert proc.returncode == 0, proc.stderr[-2000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and s["dt"] == "auto" and s["t_final"] == pytest.approx(0.4)
    assert s["n_fluid_final"] + s["n_spilled"] == s["n_fluid"]
    L = 0.5
    fronts, inside = [], 0
    for f in sorted(glob.glob(str(out / "snapshots" / "snap_*.h5"))):
        d = read_snapshot(f)
        x = d["position"][d["kind"] == FLUID]
        fronts.append(surge_front(x, 0.01))
        inside += int(np.sum((x[:, 0] < 0) | (x[:, 0] > L) | (x[:, 1] < 0)))
    assert max(fronts) >= L - 1e-9   # the surge reached the far wall
    assert inside == 0
    # the guards were in force, and summary.json counts them
    assert s["fluid_collisions"] > 0 and s["wall_contacts"] > 0 and s["solid_contacts"] >= 0
    # the far wall's gauge is dry until the surge arrives: its maximum is still a number
    assert np.isfinite(s["max_wall_elevation_right"]) and s["max_wall_elevation_right"] > -0.2


@pytest.mark.serial_only
def test_guards_switched_off_never_act(tmp_path):
    """With the three guards off (physics.fluid_contact, wall_contact, solid_gap = 0) their
    counts in summary.json are zero: the settings are honoured (bench/guards.py relies on it).
    The run's outcome is not asserted: with all three off at once this column stopped at
    0.082 s, a particle through a wall (docs/violent-flows.md), and it writes its summary
    either way."""
    out = tmp_path / "db"
    proc = run_cli([os.path.join(CASES, "dam_break_2d.yaml"), "--out", str(out), "--quiet",
                    "--set", "particles.spacing=0.01", "--set", "time.t_end=0.1", "--set", "output.snapshots=false",
                    "--set", "physics.fluid_contact=0", "--set", "physics.wall_contact=0",
                    "--set", "physics.solid_gap=0"])
    assert proc.returncode in (0, 3), proc.stderr[-2000:]   # 3: the run stopped (a physics failure)
    s = json.loads((out / "summary.json").read_text())
    assert s["steps"] > 10
    assert (s["fluid_collisions"], s["wall_contacts"], s["solid_contacts"]) == (0, 0, 0)
    assert s["config"]["physics"]["fluid_contact"] == 0


def test_keep_out_of_solids_projects_to_the_faces():
    case = load_case(os.path.join(CASES, "slosh_box_baffle.yaml"))
    x = np.array([[-0.01, 0.1], [0.81, 0.2], [0.4, -0.002], [0.10, 0.15], [0.4, 0.2], [-0.05, 0.9]])
    u = np.array([[-1.0, 0.0], [2.0, 1.0], [0.0, -3.0], [0.5, 0.0], [1.0, 1.0], [-1.0, 0.0]])
    fluid = np.ones(len(x), dtype=bool)
    gap = 0.0025
    n = keep_out_of_solids(case, x, u, fluid, gap)
    assert n == 4   # three into the tank walls, one into the left box; the free one and the one above the rim stay
    assert np.allclose(x[0], [gap, 0.1]) and u[0, 0] == 0.0
    assert np.allclose(x[1], [0.8 - gap, 0.2]) and u[1, 0] == 0.0 and u[1, 1] == 1.0
    assert np.allclose(x[2], [0.4, gap]) and u[2, 1] == 0.0
    # (0.10, 0.15) is at the box's centre column: nearest face is the left or right one, 5 cm away,
    # or the top/bottom one at 5 cm too; whichever, it is outside the box now
    assert not (0.05 - gap < x[3, 0] < 0.15 + gap and 0.10 - gap < x[3, 1] < 0.20 + gap)
    assert np.allclose(x[4], [0.4, 0.2]) and np.allclose(x[5], [-0.05, 0.9])


def test_collision_as_a_rate_is_dt_consistent():
    """physics.fluid_contact_time: the share of the collision's impulse per step is
    min(1, dt / tau), tau = k h / sqrt(2 g depth): halving dt halves it, so the impulse per
    second is the same; 0 keeps the whole impulse every step; the operator with the scaled
    restitution gives the scaled velocity change."""
    import math

    from sph_petsc.physics.scheme import SMACScheme, _no_phases, _NoHalo, _NoSolve

    dam = os.path.join(CASES, "dam_break_2d.yaml")
    per_step = SMACScheme(load_case(dam), _NoHalo(), _NoSolve(), _no_phases)
    assert per_step.contact_guards.collision_share(1e-3) == per_step.contact_guards.collision_share(1e-6) == 1.0
    case = load_case(dam, ["physics.fluid_contact_time=0.25"])
    rate = SMACScheme(case, _NoHalo(), _NoSolve(), _no_phases)
    tau = 0.25 * case.particles.h / math.sqrt(2 * case.fluid.gravity * case.fill.depth)
    assert rate.contact_guards.collision_share(2 * tau) == 1.0
    assert rate.contact_guards.collision_share(tau / 2) == pytest.approx(0.5)
    assert rate.contact_guards.collision_share(tau / 4) / (tau / 4) == pytest.approx(rate.contact_guards.collision_share(tau / 2) / (tau / 2))
    # two particles closing at 1 m/s within the contact radius: du scales with the share
    x = np.array([[0.0, 0.0], [0.005, 0.0]])
    u = np.array([[0.5, 0.0], [-0.5, 0.0]])
    nb = op.Neighbourhood(x, np.array([op.FLUID, op.FLUID]), 2, *neighbour_lists(x, 2, 0.012, np.arange(2)),
                          op.Kernel(2, 0.01, 0.012))
    e, share = 0.2, 0.3
    full = op.fluid_contact(nb, u, 0.008, e)
    part = op.fluid_contact(nb, u, 0.008, share * (1 + e) - 1)
    assert np.allclose(part, share * full) and full[0, 0] == pytest.approx(-0.6)
