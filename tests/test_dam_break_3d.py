"""The 3D dam break past a box (SPHERIC Test 2, cases/dam_break_3d.yaml): sizes that are not
whole spacings, a short run on 1 and 2 ranks, and rank independence on 1, 2 and 4 ranks."""

import csv
import glob
import json
import os

import numpy as np
import pytest

from conftest import CASES, run_cli
from sph_petsc.physics import geometry
from sph_petsc.config.case import load_case
from sph_petsc.sph.neighbors import neighbour_lists
from sph_petsc.sph.operators import FLUID
from sph_petsc.io.output import read_snapshot

CASE = os.path.join(CASES, "dam_break_3d.yaml")
# the benchmark's sizes (bench/data/spheric_test2_geometry.json), mirrored as in the case file
WATER = (1.228, 1.0, 0.55)
BOX_LO, BOX_HI = np.array([2.3955, 0.2985, 0.0]), np.array([2.5565, 0.7015, 0.161])


def test_case_states_the_benchmark_geometry():
    case = load_case(CASE)
    assert case.tank.size == (3.22, 1.0, 1.0)
    assert (case.fill.length, case.fill.depth) == (1.228, 0.55)
    (box,) = case.structures
    assert np.allclose(box.lo, BOX_LO) and np.allclose(box.hi, BOX_HI)
    assert [g.name for g in case.probes.gauges] == ["H1", "H2", "H3", "H4"]
    assert [p.name for p in case.probes.pressure] == [f"P{k}" for k in range(1, 9)]
    # P1-P4 on the box's front face, P5-P8 on its top
    assert all(p.at[0] == BOX_LO[0] for p in case.probes.pressure[:4])
    assert all(p.at[2] == BOX_HI[2] for p in case.probes.pressure[4:])


@pytest.mark.parametrize("dx", [0.08, 0.05, 0.04, 0.03])
def test_sizes_that_are_not_whole_spacings_fill_within_one_layer(dx):
    """At each spacing the water's volume is within one layer of the stated one, no two
    particles are closer than 3/4 dx, the walls stand at the exact faces, the box's
    particles fill the box and no fluid particle is in it, and every mismatch is reported."""
    case = load_case(CASE, [f"particles.spacing={dx}"])
    x, kind, pid = geometry.generate(case)
    assert len(np.unique(pid)) == len(pid)
    fluid = kind == FLUID
    vol = fluid.sum() * dx ** 3
    exact = np.prod(WATER)
    area = 2 * (WATER[0] * WATER[1] + WATER[0] * WATER[2] + WATER[1] * WATER[2])
    assert abs(vol - exact) <= 0.5 * dx * area          # within half a layer on every face
    xf = x[fluid]
    for d, size in enumerate(WATER):                     # the column's extent, within dx/2 per face
        assert xf[:, d].min() - 0.5 * dx > -1e-9 and xf[:, d].max() + 0.5 * dx - size <= 0.5 * dx + 1e-9
    ip, _ = neighbour_lists(x, len(x), 0.75 * dx * (1 - 1e-9), pid)
    assert ip[-1] == 0
    size = np.array(case.tank.size)
    wall = x[~fluid]
    in_tank = np.all((wall[:, :2] > 0) & (wall[:, :2] < size[:2]), axis=1) & (wall[:, 2] > 0)
    boxed = np.all((wall > BOX_LO) & (wall < BOX_HI), axis=1)
    assert np.array_equal(in_tank, boxed)                # inside the tank only the box's particles
    n_box = np.prod([geometry.cells(b - a, dx) for a, b in zip(BOX_LO, BOX_HI)])
    assert boxed.sum() == n_box
    assert not np.any(np.all((xf > BOX_LO) & (xf < BOX_HI), axis=1))
    # the first wall layer is dx/2 outside each face (x = 3.22 m exactly, not 80 dx)
    layers = case.particles.layers
    right = wall[wall[:, 0] > size[0]]
    assert right[:, 0].min() == pytest.approx(size[0] + 0.5 * dx)
    assert right[:, 0].max() == pytest.approx(size[0] + (layers - 0.5) * dx)
    mismatch = geometry.lattice_mismatch(case)
    assert ("fill.length" in mismatch) == (abs(1.228 / dx - round(1.228 / dx)) > 1e-9)
    for key, (stated, held) in mismatch.items():
        assert abs(held - stated) <= 0.5 * dx + 1e-12, key


def test_whole_multiple_sizes_report_no_mismatch():
    case = load_case(os.path.join(CASES, "slosh_box_baffle.yaml"))
    assert geometry.lattice_mismatch(case) == {}


def test_two_wall_layers_fill_the_support():
    """ceil(2h/dx - 1/2) layers: a fluid particle at the face sees the last layer, not the one after."""
    case = load_case(CASE)
    h, dx, n = case.particles.h, case.particles.spacing, case.particles.layers
    assert n == 2
    assert (n - 0.5) * dx < 2 * h <= (n + 0.5) * dx


def _short(dx="0.08", t_end="0.6", extra=()):
    return [CASE, "--quiet", "--set", f"particles.spacing={dx}", "--set", f"time.t_end={t_end}",
            "--set", "time.output_interval=0.1", *extra]


@pytest.mark.serial_only
@pytest.mark.parametrize("ranks", [1, 2])
def test_short_dam_break_3d_with_obstacle(tmp_path, ranks):
    """dx = 8 cm to 0.6 s: the surge reaches the box (P1 wet, H1-H3 wet), every fluid
    particle is accounted for, none is inside a wall or the box, and the probes are written."""
    out = tmp_path / f"r{ranks}"
    proc = run_cli(_short() + ["--out", str(out)], ranks=ranks)
    assert proc.returncode == 0, proc.stderr[-2000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and s["t_final"] == pytest.approx(0.6) and s["ranks"] == ranks
    assert s["n_fluid_final"] + s["n_spilled"] == s["n_fluid"] and s["n_spilled"] == 0
    assert "fill.length" in s["lattice_mismatch"]            # 1.228 m is not whole 8 cm spacings
    # no preconditioner reuse, so the PPE's rows are its unknowns only: dry walls are not rows
    assert s["config"]["solver"]["pc_reuse"] == 0 and s["ppe_setups"] == s["steps"]
    assert s["ppe_rows_mean"] < s["n_fluid"] + 0.5 * s["n_wall"]
    size = np.array(s["config"]["tank"]["size"])
    for f in sorted(glob.glob(str(out / "snapshots" / "snap_*.h5"))):
        d = read_snapshot(f)
        x = d["position"][d["kind"] == FLUID]
        assert len(x) == s["n_fluid"]
        assert np.all(x[:, :2] > 0) and np.all(x[:, :2] < size[:2]) and np.all(x[:, 2] > 0)
        assert not np.any(np.all((x > BOX_LO) & (x < BOX_HI), axis=1))
    with open(out / "probes.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["time"] + [f"eta_H{k}" for k in range(1, 5)] + [f"p_P{k}" for k in range(1, 9)]
    assert len(rows) == s["steps"] + 1                        # probes.interval 0: every step
    late = rows[-1]
    assert all(np.isfinite(float(late[f"eta_H{k}"])) for k in (1, 2, 4))
    p1 = np.array([float(r["p_P1"]) for r in rows])
    assert np.nanmax(p1) > 1000.0                             # the surge has hit the box's face


@pytest.mark.serial_only
def test_rank_independence_3d(tmp_path):
    """The 3D dam break at dx = 8 cm to 0.15 s (before the impact), rtol 1e-12: 1, 2 and 4
    ranks (4 oversubscribed on 2 cores) agree per particle id."""
    out = {}
    for ranks in (1, 2, 4):
        o = tmp_path / f"r{ranks}"
        proc = run_cli(_short(t_end="0.15", extra=["--set", "solver.rtol=1e-12", "--set", "time.output_interval=0.15",
                                                   "--out", str(o)]), ranks=ranks)
        assert proc.returncode == 0, proc.stderr[-2000:]
        s = json.loads((o / "summary.json").read_text())
        assert s["ranks"] == ranks and s["config"]["solver"]["rtol"] == 1e-12   # in force
        out[ranks] = read_snapshot(str(o / "snapshots" / "snap_00001.h5"))
    dx, rho_g_h = 0.08, 1000 * 9.81 * 0.55
    for ranks in (2, 4):
        a, b = out[1], out[ranks]
        assert np.array_equal(a["gid"], b["gid"]) and a["step"] == b["step"] > 5
        assert np.abs(a["position"] - b["position"]).max() <= 1e-6 * dx
        assert np.abs(a["pressure"] - b["pressure"]).max() <= 1e-6 * rho_g_h
