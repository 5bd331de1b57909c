"""Internal structures, probes, natural-period extraction, figures and the XDMF index."""

import os
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest
from mpi4py import MPI

from conftest import CASES
from sph_petsc.config.case import load_case
from sph_petsc.physics.geometry import generate, inside_structures
from sph_petsc.sph.neighbors import neighbour_lists
from sph_petsc.sph.operators import FLUID
from sph_petsc.io.output import read_snapshot
from sph_petsc.run.simulation import Simulation
from sph_petsc.tools.natural_period import extract

BOX_3D = ["structures=[{type: box, lo: [0.06, 0.0, 0.04], hi: [0.12, 0.08, 0.10]},"
          " {type: plate, points: [[0.16, 0.0], [0.16, 0.14]], thickness: 0.04, span: [0.0, 0.06]}]"]


def cases_with_structures():
    return [load_case(os.path.join(CASES, "slosh_l_baffle.yaml")),
            load_case(os.path.join(CASES, "slosh_box_baffle.yaml")),
            load_case(os.path.join(CASES, "hydrostatic_3d.yaml"), BOX_3D)]


@pytest.mark.parametrize("k", [0, 1, 2])
def test_structures_do_not_overlap_and_remove_the_fluid_inside(k):
    case = cases_with_structures()[k]
    x, kind, pid = generate(case)
    dx = case.particles.spacing
    assert len(np.unique(pid)) == len(pid)
    ip, _ = neighbour_lists(x, len(x), 0.99 * dx, pid)
    assert ip[-1] == 0                                  # no two particles closer than dx
    fluid = kind == FLUID
    assert not inside_structures(case, x[fluid]).any()
    n_struct = int(inside_structures(case, x[~fluid]).sum())
    assert n_struct > 0
    base = load_case(os.path.join(CASES, "hydrostatic_3d.yaml" if k == 2 else "slosh.yaml"))
    xb, kb, _ = generate(base)
    # every structure site below the water line took exactly one fluid particle's place
    removed = int((kb == FLUID).sum() - fluid.sum())
    assert removed == int(inside_structures(case, xb[kb == FLUID]).sum()) > 0


@pytest.mark.slow
@pytest.mark.parametrize("name, overrides", [
    ("slosh_l_baffle", ["time.t_end=0.6", "motion.amplitude=0.02", "time.output_interval=0.3"]),
    ("hydrostatic_3d", BOX_3D + ["time.t_end=0.3", "motion={type: harmonic, axis: x, amplitude: 0.01, period: 0.6}",
                                 "time.output_interval=0.1"]),
])
def test_no_fluid_enters_a_structure_in_a_forced_run(comm, shared_tmp, name, overrides):
    case = load_case(os.path.join(CASES, f"{name}.yaml"), overrides)
    s = Simulation(case, comm, shared_tmp, quiet=True).run()
    assert s["status"] == "ok" and s["n_fluid_final"] == s["n_fluid"]
    comm.Barrier()
    snaps = sorted(f for f in os.listdir(os.path.join(shared_tmp, "snapshots")) if f.endswith(".h5"))
    assert len(snaps) >= 3
    for f in snaps:
        d = read_snapshot(os.path.join(shared_tmp, "snapshots", f))
        fluid = d["kind"] == FLUID
        assert not inside_structures(case, d["position"][fluid]).any(), f
    assert s["max_speed"] > 0.01                        # the tank really moved the water


def test_natural_period_extraction_recovers_a_damped_oscillation():
    t = np.arange(0, 6, 0.01)
    period, zeta = 1.137, 0.02
    wn = 2 * np.pi / period / np.sqrt(1 - zeta ** 2)
    s = 0.004 + 0.01 * np.exp(-zeta * wn * t) * np.sin(wn * np.sqrt(1 - zeta ** 2) * t)
    p, z, cycles = extract(t, s)
    assert abs(p - period) < 0.002 and abs(z - zeta) < 0.002 and cycles >= 4
    with pytest.raises(ValueError):
        extract(t, np.full_like(t, 0.3))


def test_natural_period_extraction_is_not_fooled_by_extra_crossings():
    """A splashing wall adds zero crossings; the fit must still find the first mode (with
    the up-crossing start the box case's decay was fitted at 0.598 s instead of 1.16 s)."""
    t = np.arange(0, 4.4, 0.01)
    period, zeta = 1.16, 0.01
    wd = 2 * np.pi / period
    s = np.exp(-zeta * wd * t) * np.sin(wd * t) + 0.4 * np.sin(5.3 * wd * t + 0.7)
    p, z, _ = extract(t, s)
    assert abs(p - period) < 0.02


def test_gauges_and_pressure_probes_read_still_water(comm, shared_tmp):
    case = load_case(os.path.join(CASES, "slosh_box_baffle.yaml"),
                     ["time.t_end=0.05", "motion.type=none", "output.snapshots=false",
                      "probes.gauges=[{x: 0.005}, {x: 0.10}, {x: 0.40}]", "probes.pressure=[{at: [0.0, 0.05]}]"])
    Simulation(case, comm, shared_tmp, quiet=True).run()
    comm.Barrier()
    data = np.loadtxt(os.path.join(shared_tmp, "probes.csv"), delimiter=",", skiprows=1)
    dx, rho, g = 0.01, 1000.0, 9.81
    assert np.all(np.abs(data[:, 1:4]) < 0.1 * dx)      # gauges at a wall, above the box, mid-tank
    assert abs(data[-1, 4] - rho * g * 0.25) < 0.02 * rho * g * 0.30


def test_gauge_under_a_structure_reads_its_underside_unless_water_rides_over():
    """A solid across the gauge line is not water: wet up to a lip at 0.32-0.35 m reads the
    lip's underside, not its top; water standing on the lip as well reads its own level."""
    from sph_petsc.sph.probes import Gauges

    case = load_case(os.path.join(CASES, "slosh_l_lid.yaml"))
    g = Gauges(case, gauges=[], pressure=[])
    z = g.z
    lip = (z >= 0.32) & (z <= 0.35)
    cw = np.where(lip, 1.0, 0.0)
    under = np.where(z < 0.32, 1.0, 0.0)
    assert abs(g.surface(under, cw) - 0.32) < 0.003
    over = np.where((z < 0.32) | ((z > 0.35) & (z < 0.37)), 1.0, 0.0)
    assert abs(g.surface(over, cw) - 0.37) < 0.003
    low = np.where(z < 0.28, 1.0, 0.0)                    # open water below the lip
    assert abs(g.surface(low, cw) - 0.28) < 0.003


@pytest.mark.serial_only
def test_plot_compare_and_xdmf(tmp_path):
    from sph_petsc import plot

    comm = MPI.COMM_WORLD
    runs = []
    for name in ("slosh", "slosh_box_baffle"):
        out = str(tmp_path / name)
        case = load_case(os.path.join(CASES, f"{name}.yaml"), ["time.t_end=0.15", "time.output_interval=0.025"])
        Simulation(case, comm, out, quiet=True).run()
        runs.append(out)
    written = plot.plot_run(runs[1], str(tmp_path / "fig"), win=(0.05, 0.15), every=0.025, panels=3)
    names = {os.path.basename(p) for p in written}
    assert names == {"wall_elevation.png", "probes.png", "snapshots_pressure.png", "snapshots_velocity.png",
                     "animation.gif"}
    for p in written:
        assert os.path.getsize(p) > 1000
    paths = plot.compare(runs, str(tmp_path / "cmp"), win=(0.05, 0.15))
    assert all(os.path.getsize(p) > 100 for p in paths)
    assert "slosh_box_baffle" in open(paths[1]).read()
    assert plot.main([runs[0], "--out", str(tmp_path / "cli"), "--no-gif", "--window", "0.05", "0.15"]) == 0
    # the XDMF index parses and every DataItem names an existing dataset of the right shape
    snapdir = os.path.join(runs[1], "snapshots")
    root = ET.parse(os.path.join(snapdir, "snapshots.xdmf")).getroot()
    grids = root.findall("./Domain/Grid/Grid")
    assert len(grids) == 7
    times = [float(g.find("Time").get("Value")) for g in grids]
    assert np.allclose(times, np.arange(7) * 0.025)
    for item in root.iter("DataItem"):
        fname, ds = item.text.strip().split(":/")
        with h5py.File(os.path.join(snapdir, fname), "r") as f:
            assert ds in f
            assert tuple(int(v) for v in item.get("Dimensions").split()) == f[ds].shape
    attrs = {a.get("Name") for a in grids[0].findall("Attribute")}
    assert attrs == {"velocity", "pressure", "kind", "gid", "lab_position"}   # a moving tank (harmonic surge)
    lab = ET.parse(os.path.join(snapdir, "snapshots_lab.xdmf")).getroot().findall("./Domain/Grid/Grid")
    assert len(lab) == 7 and lab[0].find("Geometry/DataItem").text.strip().endswith(":/lab_position")
    assert {a.get("Name") for a in lab[0].findall("Attribute")} == {"velocity", "pressure", "kind", "gid", "position"}


def test_the_seeds_l_spans_the_still_water_and_the_lid_does_not():
    """The seed's L is overtopped ("the water rides up over the top of the structure"): its
    arm spans the still-water level.  The lid variant is the same L with the arm raised
    clear of it; nothing else differs."""
    seed = load_case(os.path.join(CASES, "slosh_l_baffle.yaml"))
    lid = load_case(os.path.join(CASES, "slosh_l_lid.yaml"))
    depth = seed.fill.depth

    def arms(case):
        return [s for s in case.structures if s.points[0][1] == s.points[1][1]]   # horizontal plates

    for arm in arms(seed):
        z = arm.points[0][1]
        assert z - arm.thickness / 2 < depth < z + arm.thickness / 2
    for arm in arms(lid):
        assert arm.points[0][1] - arm.thickness / 2 > depth
    assert [(a.thickness, abs(a.points[1][0] - a.points[0][0])) for a in arms(seed)] == \
           [(a.thickness, abs(a.points[1][0] - a.points[0][0])) for a in arms(lid)]
    assert seed.probes.wall_gauges == lid.probes.wall_gauges


def test_natural_period_signal_from_two_named_gauges(tmp_path):
    """--gauges fits eta_LEFT - eta_RIGHT from probes.csv; an unknown name is an error."""
    from sph_petsc.tools.natural_period import signal

    t = np.arange(0, 4.0, 0.01)
    a = 0.01 * np.sin(2 * np.pi * t / 0.83)
    with open(tmp_path / "probes.csv", "w") as fh:
        fh.write("time,eta_x020,eta_centre,eta_x060,p_left\n")
        for row in zip(t, a, 0 * a, -a, 0 * a):
            fh.write(",".join(f"{v:.6e}" for v in row) + "\n")
    tt, s = signal(str(tmp_path), ["x020", "x060"])
    assert np.allclose(s, 2 * a, atol=1e-7)
    period, _, _ = extract(tt, s)
    assert abs(period - 0.83) < 0.005
    with pytest.raises(ValueError, match="no gauge 'nope'"):
        signal(str(tmp_path), ["x020", "nope"])
