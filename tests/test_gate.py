"""The dam-break gate (``gate``): a wall block against the water column, lifted as
s(t) = a t^2 / 2 up to the speed V, then at V (``physics.gate.LiftingGate.lift``).

Checked: the lift law; the block (at the column's face, its own id range, no overlap with
the water); in a run, the gate's particles follow s(t) exactly, and no water passes the
gate above its lower edge (it blocks what it covers); a gate much faster than the flow
releases the column as the instantaneous removal does.
"""

import os

import numpy as np
import pytest

from conftest import CASES, run_cli
from sph_petsc.post.analysis import front_record, snapshots
from sph_petsc.config.case import load_case
from sph_petsc.physics.gate import LiftingGate
from sph_petsc.physics.geometry import counts, fill_extent, gate_block, gate_ids, generate
from sph_petsc.core.particles import FLUID, WALL

DAM = os.path.join(CASES, "dam_break_2d.yaml")


def test_lift_law():
    g = LiftingGate(load_case(DAM, ["gate.speed=1.5"]))
    assert g.lift(0.0) == 0.0 and g.lift(0.1) == pytest.approx(0.15)
    ga = LiftingGate(load_case(DAM, ["gate.speed=1.5", "gate.acceleration=30.0"]))   # full speed at t = 0.05 s
    assert ga.lift(0.02) == pytest.approx(0.5 * 30 * 0.02 ** 2)
    t1 = 0.05
    assert ga.lift(t1) == pytest.approx(0.5 * 30 * t1 ** 2)
    assert ga.lift(0.2) == pytest.approx(1.5 * 0.2 - 1.5 ** 2 / 60)   # V t - V^2 / 2a
    dt = 1e-7
    assert (ga.lift(t1 + dt) - ga.lift(t1 - dt)) / (2 * dt) == pytest.approx(1.5, rel=1e-5)   # C1 at V / a


@pytest.mark.parametrize("dim", [2, 3])
def test_gate_block_at_the_column_face(dim):
    extra = ["dim=3", "tank.size=[0.5, 0.1, 0.3]"] if dim == 3 else []
    case = load_case(DAM, ["gate.speed=1.0", "particles.spacing=0.01", *extra])
    dx = case.particles.spacing
    x, kind, pid = generate(case)
    lo, hi = gate_ids(case)
    gate = (pid >= lo) & (pid < hi)
    assert gate.sum() == gate_block(case).size > 0 and np.all(kind[gate] == WALL)
    assert len(np.unique(pid)) == len(pid)
    face = fill_extent(case)[0]
    fluid = kind == FLUID
    assert x[fluid, 0].max() == pytest.approx(face - dx / 2)
    assert x[gate, 0].min() == pytest.approx(face + dx / 2)
    assert x[gate, 0].max() == pytest.approx(face + (case.particles.layers - 0.5) * dx)
    assert x[gate, -1].min() == pytest.approx(dx / 2) and x[gate, -1].max() > x[fluid, -1].max()
    assert counts(case) == (fluid.sum(), (~fluid).sum())
    # without a gate the ids and the particles are those of before
    plain = load_case(DAM, ["particles.spacing=0.01", *extra])
    xp, kp, pp = generate(plain)
    assert gate_ids(plain) == (0, 0) and len(pp) == len(pid) - gate.sum()
    assert np.array_equal(np.sort(pp), np.sort(pid[~gate]))


@pytest.mark.serial_only
def test_gate_needs_a_column_and_room(tmp_path):
    proc = run_cli([os.path.join(CASES, "slosh.yaml"), "--out", str(tmp_path / "a"), "--set", "gate.speed=1"])
    assert proc.returncode == 2 and "gate.speed" in proc.stderr and "fill.length" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    proc = run_cli([DAM, "--out", str(tmp_path / "b"), "--set", "gate.speed=1", "--set", "fill.length=0.5"])
    assert proc.returncode == 2 and "room" in proc.stderr


@pytest.mark.serial_only
def test_gate_lifts_and_blocks_what_it_covers(tmp_path):
    """A slow gate (0.5 m/s against sqrt(2 g H) = 2 m/s under a 0.2 m column): its particles
    stand at s(t) at every snapshot, and all water past the gate plane is below its lower
    edge plus a spacing; the front trails the instantaneous release (by a spacing or more
    from 0.1 s)."""
    dx, v = 0.01, 0.5
    runs = {}
    for speed in (0.0, v):
        out = tmp_path / f"v{speed}"
        proc = run_cli([DAM, "--out", str(out), "--quiet", "--set", f"particles.spacing={dx}",
                        "--set", f"gate.speed={speed}", "--set", "time.t_end=0.2", "--set", "time.output_interval=0.05"])
        assert proc.returncode == 0, proc.stderr
        runs[speed] = out
    case = load_case(DAM, [f"gate.speed={v}", f"particles.spacing={dx}"])
    lo, hi = gate_ids(case)
    face = fill_extent(case)[0]
    seen = 0
    for d in snapshots(runs[v]):
        t, x, kind, pid = d["time"], d["position"], d["kind"], d["gid"]
        gate = (pid >= lo) & (pid < hi)
        assert gate.sum() == hi - lo
        assert x[gate, -1].min() == pytest.approx(dx / 2 + v * t, abs=1e-9)
        past = (kind == FLUID) & (x[:, 0] > face + dx)
        if past.any():
            seen += 1
            assert x[past, -1].max() < v * t + dx, t
    assert seen >= 3
    Tg, Zg = front_record(runs[v], dx, 0.1, 9.81)
    T0, Z0 = front_record(runs[0.0], dx, 0.1, 9.81)
    assert np.all(Zg <= Z0) and np.all(Zg[2:] <= Z0[2:] - dx / 0.1 + 1e-9)   # from 0.1 s on, by a spacing or more


@pytest.mark.serial_only
def test_a_fast_gate_is_the_instant_release(tmp_path):
    """A gate at 20 m/s clears the 0.2 m column in 10 ms: the front at 0.15 s is the
    instantaneous release's within two spacings."""
    dx = 0.01
    fronts = []
    for speed in (0.0, 20.0):
        out = tmp_path / f"v{speed}"
        proc = run_cli([DAM, "--out", str(out), "--quiet", "--set", f"particles.spacing={dx}",
                        "--set", f"gate.speed={speed}", "--set", "time.t_end=0.15", "--set", "time.output_interval=0.05"])
        assert proc.returncode == 0, proc.stderr
        fronts.append(front_record(out, dx, 0.1, 9.81)[1][-1])
    assert abs(fronts[1] - fronts[0]) * 0.1 <= 2 * dx
