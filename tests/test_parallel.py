"""Slab decomposition: migration conserves particles, halos are complete, empty slabs work,
results do not depend on the rank count, and the CLI run writes what it promises."""

import json
import os

import numpy as np
import pytest
from mpi4py import MPI

from conftest import CASES, run_cli
from sph_petsc.parallel.decomposition import SlabDecomposition
from sph_petsc.io.output import read_snapshot
from sph_petsc.core.particles import FLUID, WALL, Particles

SUPPORT = 0.024


def random_particles(comm, n_global, seed, lo=0.0, hi=1.0):
    """Each rank gets its slice of one global random set (ids 0..n_global-1)."""
    rng = np.random.default_rng(seed)
    x = np.column_stack([rng.uniform(lo, hi, n_global), rng.uniform(0, 0.3, n_global)])
    r, p = comm.Get_rank(), comm.Get_size()
    sl = slice(r * n_global // p, (r + 1) * n_global // p)
    pid = np.arange(n_global)[sl]
    return Particles(x[sl], np.zeros_like(x[sl]), np.zeros(len(pid)), np.zeros(len(pid), np.int8), pid), x


def gather_ids(comm, parts):
    ids = comm.allgather(parts.pid[:parts.n_owned])
    return np.sort(np.concatenate(ids))


@pytest.mark.parametrize("skin", [0.0, 0.01])
def test_migration_conserves_particles_over_many_steps(comm, skin):
    n = 3000
    parts, _ = random_particles(comm, n, seed=3)
    dec = SlabDecomposition(comm, 2, SUPPORT, 0.0, 1.0, skin=skin)
    parts = dec.maybe_rebalance(parts, 0.0025, force=True)
    rng = np.random.default_rng(100 + comm.Get_rank())
    drift = 0.004  # per step, well under the support: a strong flow to the right
    for step in range(200):
        parts.x[:, 0] += drift + rng.uniform(-0.01, 0.01, parts.n_owned)
        parts = dec.migrate(parts)
        parts = dec.maybe_rebalance(parts, 0.0025)
        lo, hi = dec.slab
        ok = bool(np.all((parts.x[:, 0] >= lo - skin) & (parts.x[:, 0] < hi + skin)))
        assert comm.allreduce(ok, op=MPI.LAND)
    assert np.array_equal(gather_ids(comm, parts), np.arange(n))
    if comm.Get_size() > 1:
        assert dec.n_rebalance >= 2  # the water moved: the slabs followed it


def test_halo_is_complete_and_updates(comm):
    n = 2000
    parts, x_all = random_particles(comm, n, seed=5)
    dec = SlabDecomposition(comm, 2, SUPPORT, 0.0, 1.0)
    parts = dec.maybe_rebalance(parts, 0.0025, force=True)
    dec.exchange_halo(parts)
    lo, hi = dec.slab
    expect = np.nonzero(((x_all[:, 0] > lo - SUPPORT) & (x_all[:, 0] < lo)) |
                        ((x_all[:, 0] >= hi) & (x_all[:, 0] < hi + SUPPORT)))[0]
    ghosts = parts.pid[parts.n_owned:]
    assert np.array_equal(np.sort(ghosts), expect)
    field = parts.pid.astype(float) * 2.0
    field[parts.n_owned:] = -1.0
    dec.update_ghosts(field)
    assert np.array_equal(field[parts.n_owned:], ghosts * 2.0)
    # an int64 field rides in the same message as its bits: exact beyond 2**53, where a
    # float64 would round (the PPE's row numbers travel this way with u*)
    big = parts.pid.astype(np.int64) + 2 ** 60 + 1
    big[parts.n_owned:] = -1
    vec = np.zeros((parts.n_total, 2))
    dec.update_ghosts(vec, big)
    assert big.dtype == np.int64
    assert np.array_equal(big[parts.n_owned:], ghosts.astype(np.int64) + 2 ** 60 + 1)


def test_halo_is_complete_with_a_skin(comm):
    """Lazy ownership: after drifts smaller than the skin no particle migrates, yet every
    particle within the support of an owned particle is on its rank (owned or ghost)."""
    n, skin = 2000, 0.01
    parts, _ = random_particles(comm, n, seed=11)
    dec = SlabDecomposition(comm, 2, SUPPORT, 0.0, 1.0, skin=skin)
    parts = dec.maybe_rebalance(parts, 0.0025, force=True)
    rng = np.random.default_rng(7 + comm.Get_rank())
    n_mig = dec.n_migrations
    parts.x[:, 0] += rng.uniform(-0.99 * skin, 0.99 * skin, parts.n_owned)
    parts = dec.migrate(parts)
    assert dec.n_migrations == n_mig   # nothing went further than the skin
    dec.exchange_halo(parts)
    x_all = np.concatenate(comm.allgather(parts.x[:parts.n_owned]))
    id_all = np.concatenate(comm.allgather(parts.pid[:parts.n_owned]))
    local = set(parts.pid.tolist())
    for i in range(parts.n_owned):
        near = np.abs(x_all - parts.x[i]).max(axis=1) < SUPPORT
        near &= np.hypot(*(x_all - parts.x[i]).T) < SUPPORT
        assert set(id_all[near].tolist()) <= local
    if comm.Get_size() > 1:
        lo, hi = dec.slab   # some particle is owned outside its slab, within the skin
        x0 = parts.x[:parts.n_owned, 0]
        assert comm.allreduce(bool(np.any((x0 < lo) | (x0 >= hi))), op=MPI.LOR)


def test_empty_slab(comm):
    """All particles on one side: the other slabs are empty, and everything still works."""
    n = 500
    parts, _ = random_particles(comm, n, seed=7, lo=0.0, hi=0.1)
    size = comm.Get_size()
    dec = SlabDecomposition(comm, 2, SUPPORT, 0.0, 1.0, imbalance_tol=1e9)  # never rebalance
    dec._set_bounds(np.concatenate(([-np.inf], np.linspace(0.5, 0.9, size - 1), [np.inf])))
    for step in range(5):  # every particle ends on rank 0, a partner of the slab next to it
        parts.x[:, 0] += 0.001
        parts = dec.migrate(parts)
        dec.exchange_halo(parts)
    assert np.array_equal(gather_ids(comm, parts), np.arange(n))
    if size > 1:
        assert comm.allreduce(parts.n_owned == 0, op=MPI.LOR)  # some rank is empty


@pytest.mark.serial_only
def test_rank_independence(tmp_path):
    """100 steps of the slosh case, rtol 1e-12: 1 and 2 ranks agree per particle id."""
    out = {}
    for ranks in (1, 2):
        o = tmp_path / f"r{ranks}"
        r = run_cli([os.path.join(CASES, "slosh.yaml"), "--out", str(o), "--quiet",
                     "--set", "time.t_end=0.1", "--set", "time.output_interval=0.1",
                     "--set", "solver.rtol=1e-12"], ranks=ranks, timeout=600)
        assert r.returncode == 0, r.stderr
        s = json.loads((o / "summary.json").read_text())
        assert s["ranks"] == ranks and s["config"]["solver"]["rtol"] == 1e-12   # in force
        out[ranks] = read_snapshot(str(o / "snapshots" / "snap_00001.h5"))
    a, b = out[1], out[2]
    assert np.array_equal(a["gid"], b["gid"]) and a["step"] == b["step"] == 100
    dx, rho_g_h = 0.01, 1000 * 9.81 * 0.3
    assert np.abs(a["position"] - b["position"]).max() <= 1e-6 * dx
    assert np.abs(a["pressure"] - b["pressure"]).max() <= 1e-6 * rho_g_h


@pytest.mark.serial_only
def test_cli_run_outputs_and_log_view(tmp_path):
    o = tmp_path / "run"
    r = run_cli([os.path.join(CASES, "slosh.yaml"), "--out", str(o), "--set", "time.t_end=0.05",
                 "--set", "time.output_interval=0.025", "-log_view", "-ksp_type", "cg"], ranks=2, timeout=300)
    assert r.returncode == 0, r.stderr
    s = json.loads((o / "summary.json").read_text())
    for key in ("case", "ranks", "dim", "n_fluid", "n_wall", "steps", "t_end", "wall_seconds", "total_seconds",
                "seconds_per_step", "ppe_iterations_mean", "ppe_iterations_max", "max_speed", "n_fluid_final",
                "max_wall_elevation_left", "max_wall_elevation_right"):
        assert key in s, key
    assert s["ranks"] == 2 and s["steps"] == 50 and s["n_fluid_final"] == s["n_fluid"] == 2400
    assert s["solver"] == "cg+hypre/boomeramg"   # -ksp_type cg and the code's default PC in force
    assert s["n_wall"] == 762
    assert sorted(os.listdir(o / "snapshots")) == ["snap_00000.h5", "snap_00001.h5", "snap_00002.h5", "snapshots.xdmf",
                                                   "snapshots_lab.xdmf"]   # the tank moves: a lab-frame index too
    d = read_snapshot(str(o / "snapshots" / "snap_00002.h5"))
    assert len(d["gid"]) == 3162 and np.array_equal(d["gid"], np.arange(3162))
    assert (o / "wall_elevation.csv").read_text().startswith("time,left,right")
    for stage in ("SPH neighbours", "SPH halo exchange", "SPH operators", "PPE assembly", "PPE solve", "Output"):
        assert stage in r.stdout, stage


@pytest.mark.serial_only
def test_ksp_failure_stops_all_ranks(tmp_path):
    r = run_cli([os.path.join(CASES, "slosh.yaml"), "--out", str(tmp_path / "f"), "--set", "time.t_end=0.01",
                 "-ksp_max_it", "1", "-ksp_rtol", "1e-14", "-pc_type", "jacobi"], ranks=2, timeout=120)
    assert r.returncode == 3, r.stderr
    assert "DIVERGED_MAX_IT" in r.stderr
    s = json.loads((tmp_path / "f" / "summary.json").read_text())
    assert s["status"].startswith("failed")
    assert s["solver"] == "cg+jacobi"   # the command line's -pc_type was in force


def test_rebalance_equalises_the_weighted_work(comm):
    """Slabs balance the work of particle_work (fluid 1, wall 0.25), not the count: a dense
    fluid block on the left and walls on the right end up with equal work per rank."""
    from sph_petsc.run.simulation import WALL_WORK, particle_work

    n = 4000
    parts, x = random_particles(comm, n, seed=5)
    kind = (x[:, 0] > 0.4).astype(np.int8)          # fluid left of 0.4, wall right of it
    parts.kind[:] = kind[parts.pid]
    dec = SlabDecomposition(comm, 2, SUPPORT, 0.0, 1.0, weight=particle_work)
    parts = dec.maybe_rebalance(parts, 0.001, force=True)
    w = particle_work(parts)
    work = np.array(comm.allgather(w.sum()))
    total_work = ((kind == FLUID).sum() + WALL_WORK * (kind == WALL).sum())
    assert work.sum() == pytest.approx(total_work)
    assert work.max() / work.mean() - 1.0 < 0.02
    if comm.Get_size() > 1:   # by count the split would sit at x = 0.5; by work well left of it
        counts = np.array(comm.allgather(parts.n_owned))
        assert counts.max() / counts.mean() - 1.0 > 0.2
    assert np.array_equal(gather_ids(comm, parts), np.arange(n))


@pytest.mark.serial_only
def test_slabs_thinner_than_the_support_agree_with_one_rank(tmp_path):
    """4 ranks on a 10 cm tank at dx = 2 cm: slabs of 4.5 cm against a support of 4.8 cm
    (2h), so halos reach past the neighbouring slab.  A standing wave for 30 steps agrees
    with one rank per particle id (issue 13 reported slabs this thin as a hang: it was the
    ranks compiling the Numba kernels all at once, see scheme.SMACScheme.warmup)."""
    sets = ["--set", "tank.size=[0.1, 0.4]", "--set", "particles.spacing=0.02", "--set", "fill.depth=0.2",
            "--set", "initial.velocity=standing_wave", "--set", "initial.amplitude=0.01",
            "--set", "time.t_end=0.03", "--set", "time.output_interval=0.03", "--set", "solver.rtol=1e-12",
            "--quiet"]
    out = {}
    for ranks in (1, 4):
        o = tmp_path / f"r{ranks}"
        r = run_cli([os.path.join(CASES, "hydrostatic.yaml"), "--out", str(o)] + sets, ranks=ranks, timeout=300)
        assert r.returncode == 0, r.stderr
        s = json.loads((o / "summary.json").read_text())
        assert s["ranks"] == ranks and s["steps"] == 30
        out[ranks] = read_snapshot(str(o / "snapshots" / "snap_00001.h5"))
    a, b = out[1], out[4]
    assert np.array_equal(a["gid"], b["gid"])
    assert np.abs(a["position"] - b["position"]).max() <= 1e-6 * 0.02
    assert np.abs(a["velocity"]).max() > 1e-3   # the wave moves


def test_a_runs_slabs_rebalance_within_the_tolerance(comm, shared_tmp):
    """A run's slabs use IMBALANCE_TOL (3 %): in a 2D dam break at 1.5 cm, whose water moves
    across the slabs, the ranks' weighted work (particle_work) ends within it of the mean,
    and on two ranks the slabs have followed the water (rebalances after the first)."""
    from sph_petsc.config.case import load_case
    from sph_petsc.run.simulation import IMBALANCE_TOL, Simulation, particle_work

    case = load_case(os.path.join(CASES, "dam_break_2d.yaml"), ["particles.spacing=0.015", "time.t_end=0.4",
                                                                 "output.snapshots=false"])
    sim = Simulation(case, comm, shared_tmp, quiet=True)
    assert sim.decomp.imbalance_tol == IMBALANCE_TOL == 0.03
    steps = sim.run()["steps"]
    imb = sim.decomp.imbalance(particle_work(sim.parts).sum())
    assert imb <= IMBALANCE_TOL + 0.01   # the last step's motion after the last check
    if comm.Get_size() > 1:
        assert 2 <= sim.decomp.n_rebalance <= steps // 5, (sim.decomp.n_rebalance, steps)   # not every step


def test_a_split_that_cannot_get_within_the_tolerance_is_not_redone(comm):
    """Three columns of equal work cannot be split evenly over two ranks (the best split is
    2 : 1, 33 % over the mean): after the first split the slabs stay, however often the
    rebalance is asked, and moves_next says so; a move that helps is still made."""
    parts, x = random_particles(comm, 300, seed=3)
    col = np.array([0.1, 0.5, 0.9])[parts.pid % 3]
    parts.x[:, 0] = col
    dec = SlabDecomposition(comm, 2, SUPPORT, 0.0, 1.0, imbalance_tol=0.03)
    parts = dec.maybe_rebalance(parts, 0.01, force=True)
    first = dec.n_rebalance
    for _ in range(5):
        parts = dec.maybe_rebalance(parts, 0.01)
        assert not dec.moves_next(parts)
    assert dec.n_rebalance == first
    assert np.array_equal(gather_ids(comm, parts), np.arange(300))
    if comm.Get_size() == 2:
        assert dec.imbalance(parts.n_owned) == pytest.approx(1 / 3, abs=0.01)
        # now the columns spread out: a better split exists, and it is made
        parts.x[:, 0] = np.linspace(0.05, 0.95, 300)[parts.pid]
        assert dec.moves_next(parts)
        parts = dec.maybe_rebalance(parts, 0.01)
        assert dec.n_rebalance == first + 1 and dec.imbalance(parts.n_owned) < 0.03
