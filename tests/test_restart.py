"""Checkpoint and restart (sph_petsc.io.checkpoint), and stopping on SIGTERM/SIGINT (sph_petsc.core.stop)."""

import json
import os
import shutil
import signal
import subprocess
import time

import numpy as np
import pytest
from mpi4py import MPI

from conftest import CASES, ROOT, cli_command, run_cli
from sph_petsc.io import checkpoint
from sph_petsc.run.runner import cores, kill_group
from sph_petsc.config.case import ConfigError, load_case
from sph_petsc.physics.solver_defaults import reuse_steps
from sph_petsc.run.simulation import Simulation
from sph_petsc.tools.compare_runs import compare_arrays, compare_csv, final_state

# the 2D dam break at 1 cm: about 100 adaptive steps to 0.2 s, a violent flow with
# migrations, the stale-preconditioner logic (pc_reuse 10) and a warm start in force
DAM = os.path.join(CASES, "dam_break_2d.yaml")
QUICK = ["particles.spacing=0.01", "time.t_end=0.2", "output.checkpoint_interval=0.05",
         "solver.initial_guess=previous", "output.elevation_interval=0.005"]


def test_resume_repeats_the_uninterrupted_run_bit_for_bit(shared_tmp, comm):
    """Resumed from a checkpoint half-way on the same rank count, a run ends in exactly the
    state of the run that went straight through, with the same CSV rows and snapshots."""
    case = load_case(DAM, QUICK)
    assert reuse_steps(case.solver.pc_reuse, case.dim) > 0 and case.solver.initial_guess == "previous"
    a, b = os.path.join(shared_tmp, "straight"), os.path.join(shared_tmp, "resumed")
    sa = Simulation(case, comm, a, quiet=True).run()
    assert sa["status"] == "ok" and sa["ppe_setups"] < sa["steps"]   # reuse was in force
    kept = checkpoint.list_checkpoints(a)
    assert len(kept) == checkpoint.KEEP   # 0.05 s apart to 0.2 s, and the final one: the last two kept
    if comm.Get_rank() == 0:
        shutil.copytree(a, b)
        os.remove(checkpoint.latest(b))   # as if killed after the checkpoint before the last
        with open(os.path.join(b, "checkpoints", "ckpt_999999999.h5.tmp"), "wb") as fh:
            fh.write(b"half-written")     # as a kill -9 during a write leaves it: never read
    comm.Barrier()
    start = checkpoint.Checkpoint(checkpoint.latest(b))
    assert 0 < start.step < sa["steps"] and start.ranks == comm.Get_size()
    sb = Simulation(case, comm, b, quiet=True, resume=start).run()
    assert sb["status"] == "ok" and sb["segments"] == 2 and sb["steps"] == sa["steps"]
    if comm.Get_rank() == 0:
        (ca, xa), (cb, xb) = final_state(a), final_state(b)
        diffs, bits = compare_arrays(xa, xb)
        assert bits, diffs
        assert ca.step == cb.step and ca.time == cb.time
        rows, d, same_text = compare_csv(os.path.join(a, "wall_elevation.csv"), os.path.join(b, "wall_elevation.csv"))
        assert same_text and rows == round(0.2 / 0.005) + 1
        rows, d, same_text = compare_csv(os.path.join(a, "loads.csv"), os.path.join(b, "loads.csv"))
        assert same_text and rows == sa["steps"] + 1   # every step, and the start
        rows, d, same_text = compare_csv(os.path.join(a, "budget.csv"), os.path.join(b, "budget.csv"))
        assert same_text and rows == round(0.2 / 0.005) + 1   # the work's integral continues exactly
        assert sorted(os.listdir(os.path.join(a, "snapshots"))) == sorted(os.listdir(os.path.join(b, "snapshots")))
        for k in ("ppe_iterations_mean", "ppe_setups", "ppe_retries", "migrations", "max_speed", "n_fluid_final"):
            assert sa[k] == sb[k], k
    comm.Barrier()


def test_resume_refuses_what_it_cannot_continue(tmp_path):
    run = tmp_path / "run"
    with pytest.raises(ConfigError, match="no such run directory"):
        checkpoint.resume_case(str(run))
    run.mkdir()
    with pytest.raises(ConfigError, match="no checkpoint"):
        checkpoint.resume_case(str(run))
    case = load_case(os.path.join(CASES, "hydrostatic.yaml"), ["time.t_end=0.003", "output.snapshots=false",
                                                                  "output.elevation_interval=0.001"])
    s = Simulation(case, MPI.COMM_SELF, str(run), quiet=True).run()
    assert s["checkpoint"] == checkpoint.latest(str(run)) and s["steps"] == 3   # the final one
    with pytest.raises(ConfigError) as e:   # the case is the checkpoint's
        checkpoint.resume_case(str(run), ["particles.spacing=0.005"])
    assert e.value.key == "particles.spacing" and "cannot be changed when resuming" in str(e.value)
    with pytest.raises(ConfigError) as e:   # a finished run continues only to a later end
        checkpoint.resume_case(str(run))
    assert e.value.key == "time.t_end" and "not after" in str(e.value)
    ck, longer = checkpoint.resume_case(str(run), ["time.t_end=0.005"])
    assert ck.step == 3 and longer.time.t_end == 0.005
    s = Simulation(longer, MPI.COMM_SELF, str(run), quiet=True, resume=ck).run()
    assert s["steps"] == 5 and s["segments"] == 2 and s["t_final"] == pytest.approx(0.005)
    rows = np.loadtxt(run / "wall_elevation.csv", delimiter=",", skiprows=1, ndmin=2)[:, 0]
    assert np.allclose(rows, np.arange(6) * 0.001)   # continued: no gap, no repeated time


@pytest.mark.serial_only
def test_resume_on_another_rank_count_agrees_to_round_off(tmp_path):
    """Written on 1 rank and resumed on 2, the run agrees with the 1-rank run to round-off
    (the tolerance of the rank-independence test: 1e-6 dx and 1e-6 rho g H)."""
    sets = [a for kv in QUICK + ["solver.rtol=1e-12"] for a in ("--set", kv)]
    a, b = tmp_path / "one", tmp_path / "two"
    r = run_cli([DAM, "--out", str(a), "--quiet"] + sets, ranks=1)
    assert r.returncode == 0, r.stderr
    shutil.copytree(a, b)
    os.remove(checkpoint.latest(str(b)))
    r = run_cli(["--resume", str(b), "--quiet"], ranks=2)
    assert r.returncode == 0, r.stderr
    (ca, xa), (cb, xb) = final_state(str(a)), final_state(str(b))
    assert cb.ranks == 2 and ca.ranks == 1 and ca.step == cb.step
    assert json.loads((b / "summary.json").read_text())["ranks"] == 2
    diffs, _ = compare_arrays(xa, xb)
    assert diffs["position"] <= 1e-6 * 0.01
    assert diffs["pressure"] <= 1e-6 * 1000 * 9.81 * 0.2


class _SignalAt:
    """A stop whose SIGTERM arrives after step ``step`` of ``sim`` (as StopSignals records
    one), and a second one after step ``again_step``."""

    def __init__(self, step, again_step=None):
        self.step, self.again_step, self.sim = step, again_step, None

    @property
    def signum(self):
        return signal.SIGTERM if self.sim is not None and self.sim.rs.step >= self.step else 0

    @property
    def again(self):
        return self.again_step is not None and self.sim is not None and self.sim.rs.step >= self.again_step


def _signalled(case, comm, out, stop):
    sim = Simulation(case, comm, out, quiet=True, stop=stop)
    stop.sim = sim
    return sim.run()


def test_a_signal_stops_at_once_without_reuse_or_on_a_second_signal(shared_tmp, comm):
    """In 3D (pc_reuse auto: 0) the signal's step is the checkpoint's; in 2D a second signal
    cuts the wait short, and the summary says that checkpoint is off the schedule."""
    case = load_case(os.path.join(CASES, "hydrostatic_3d.yaml"), ["time.t_end=0.02", "output.snapshots=false"])
    assert reuse_steps(case.solver.pc_reuse, case.dim) == 0
    s = _signalled(case, comm, os.path.join(shared_tmp, "3d"), _SignalAt(3))
    assert s["status"] == "interrupted" and s["steps"] == s["signal_step"] == 3 and s["signal_checkpoint_exact"]
    case = load_case(os.path.join(CASES, "slosh.yaml"), ["time.t_end=0.3", "output.snapshots=false",
                                                            "output.checkpoint_interval=0.1"])
    s = _signalled(case, comm, os.path.join(shared_tmp, "2d"), _SignalAt(150, again_step=152))
    assert s["status"] == "interrupted" and s["signal_step"] == 150 and s["steps"] == 152
    assert not s["signal_checkpoint_exact"]


def test_a_signal_off_the_reuse_schedule_resumes_bit_for_bit_on_the_defaults(shared_tmp, comm):
    """The seed's case on its defaults (pc_reuse auto: 20 in 2D), checkpoints every 0.1 s, a
    SIGTERM after step 150, where the straight run keeps its preconditioner: the run steps
    on to the step before the next rebuild (at most 20 steps), checkpoints there, and the
    resumed run ends bit-identical to the straight one."""
    sets = ["time.t_end=0.3", "output.checkpoint_interval=0.1", "output.snapshots=false"]
    case = load_case(os.path.join(CASES, "slosh.yaml"), sets)
    assert case.solver.pc_reuse == "auto" and reuse_steps(case.solver.pc_reuse, case.dim) == 20
    a, b = os.path.join(shared_tmp, "straight"), os.path.join(shared_tmp, "stopped")
    sa = Simulation(case, comm, a, quiet=True).run()
    assert sa["status"] == "ok" and sa["ppe_setups"] < sa["steps"] / 5   # reuse in force
    sb = _signalled(case, comm, b, _SignalAt(150))
    assert sb["status"] == "interrupted" and sb["signal_step"] == 150 and sb["signal_checkpoint_exact"]
    # it stepped on past the signal, to a step whose next solve rebuilds, within pc_reuse steps
    assert 150 < sb["steps"] <= 170, sb["steps"]
    assert checkpoint.Checkpoint(checkpoint.latest(b)).step == sb["steps"]
    ck, resumed = checkpoint.resume_case(b)
    sc = Simulation(resumed, comm, b, quiet=True, resume=ck).run()
    assert sc["status"] == "ok" and sc["steps"] == sa["steps"] == 300 and sc["segments"] == 2
    if comm.Get_rank() == 0:
        (ca, xa), (cb, xb) = final_state(a), final_state(b)
        diffs, bits = compare_arrays(xa, xb)
        assert bits, diffs
        assert compare_csv(os.path.join(a, "wall_elevation.csv"), os.path.join(b, "wall_elevation.csv"))[2]
        assert compare_csv(os.path.join(a, "loads.csv"), os.path.join(b, "loads.csv"))[2]
        assert compare_csv(os.path.join(a, "budget.csv"), os.path.join(b, "budget.csv"))[2]
        assert sa["ppe_setups"] == sc["ppe_setups"] and sa["ppe_iterations_mean"] == sc["ppe_iterations_mean"]
    comm.Barrier()


def _mpirun(args, log):
    cmd, env = cli_command(args, 2)
    return subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def _resume_ends_as_the_straight_run(tmp_path, out, sets):
    """--resume the stopped run in ``out`` on 2 ranks, run the case straight with ``sets``, and
    assert the two end bit for bit (final checkpoint and wall elevation)."""
    r = run_cli(["--resume", str(out), "--quiet"], ranks=2)
    assert r.returncode == 0, r.stderr
    straight = tmp_path / "straight"
    r = run_cli([DAM, "--out", str(straight), "--quiet"] + sets, ranks=2)
    assert r.returncode == 0, r.stderr
    diffs, bits = compare_arrays(final_state(str(straight))[1], final_state(str(out))[1])
    assert bits, diffs
    assert compare_csv(straight / "wall_elevation.csv", out / "wall_elevation.csv")[2]


def _ranks_of(pid):
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout.split()
    return [int(p) for p in out]


@pytest.mark.serial_only
@pytest.mark.parametrize("sig, to, code", [(signal.SIGTERM, "all", 143), (signal.SIGINT, "one", 130)])
def test_a_signal_stops_every_rank_with_a_checkpoint(tmp_path, sig, to, code):
    """Under mpirun -n 2, SIGTERM to the ranks (as a batch system sends it) or SIGINT to one
    rank only: every rank finishes the step, the checkpoint and summary (interrupted, with
    the resume command) are written, the exit code is 128 + N, and nothing hangs.  Resumed,
    the run ends where the uninterrupted one does, bit for bit, on the defaults: the
    preconditioner reused (pc_reuse auto, 20 in 2D), the checkpoint at the step before a
    rebuild (Simulation._stop_here)."""
    out = tmp_path / "run"
    sets = [a for kv in ["particles.spacing=0.01", "time.t_end=0.4", "output.checkpoint_interval=0",
                         "output.progress_interval=0.05"] for a in ("--set", kv)]
    with open(tmp_path / "log", "w") as log, cores(2):
        p = _mpirun([DAM, "--out", str(out)] + sets, log)
        deadline = time.time() + 120
        while time.time() < deadline and "step" not in (tmp_path / "log").read_text():
            time.sleep(0.2)   # the time loop is running
        ranks = _ranks_of(p.pid)
        assert len(ranks) == 2
        for r in (ranks if to == "all" else ranks[-1:]):
            os.kill(r, sig)
        rc = p.wait(timeout=120)   # no rank may hang
    text = (tmp_path / "log").read_text()
    assert rc == code, text
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["signal"] == sig.name
    assert s["resume"] == f"mpirun -n 2 python -m sph_petsc --resume {out}"
    assert 0 < s["t_final"] < 0.4 and s["checkpoint"] == checkpoint.latest(str(out))
    assert checkpoint.Checkpoint(s["checkpoint"]).step == s["steps"] and 0 <= s["steps"] - s["signal_step"] <= 20
    assert s["ppe_setups"] < s["steps"]   # the preconditioner was reused
    if sig == signal.SIGTERM:
        _resume_ends_as_the_straight_run(tmp_path, out, sets)


@pytest.mark.serial_only
def test_a_damaged_newest_checkpoint_falls_back_to_the_previous(tmp_path):
    """The newest checkpoint cut at a random byte, or with bytes of its data overwritten:
    --resume says on one line which file is bad, sets it aside (.corrupt) and continues from
    the previous checkpoint, and ends bit-identical to the straight run.  With both kept
    checkpoints damaged it is a one-line error, exit 2."""
    rng = np.random.default_rng(25)
    a = tmp_path / "straight"
    sets = [x for kv in QUICK for x in ("--set", kv)]
    proc = run_cli([DAM, "--out", str(a), "--quiet", *sets])
    assert proc.returncode == 0, proc.stderr
    kept = checkpoint.list_checkpoints(str(a))
    assert len(kept) == 2
    for damage in ("cut", "bytes"):
        b = tmp_path / f"resumed_{damage}"
        shutil.copytree(a, b)
        newest = checkpoint.latest(str(b))
        size = os.path.getsize(newest)
        if damage == "cut":
            with open(newest, "r+b") as fh:
                fh.truncate(int(rng.integers(1, size - 1)))
        else:   # the last quarter of the file holds the datasets' bytes
            with open(newest, "r+b") as fh:
                fh.seek(int(rng.integers(size // 2, size - 64)))
                fh.write(bytes(rng.integers(0, 256, 32, dtype=np.uint8)))
        proc = run_cli(["--resume", str(b), "--quiet"])
        assert proc.returncode == 0, proc.stderr
        warn = [ln for ln in proc.stderr.splitlines() if "unreadable" in ln]
        assert len(warn) == 1 and os.path.basename(newest) in warn[0], proc.stderr
        assert os.path.exists(newest + ".corrupt")
        (ca, xa), (cb, xb) = final_state(str(a)), final_state(str(b))
        assert compare_arrays(xa, xb)[1] and ca.step == cb.step
    c = tmp_path / "both"
    shutil.copytree(a, c)
    for path in checkpoint.list_checkpoints(str(c)):
        with open(path, "r+b") as fh:
            fh.truncate(100)
    proc = run_cli(["--resume", str(c), "--quiet"])
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "no readable checkpoint" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.serial_only
@pytest.mark.parametrize("launcher", ["mpirun", "run_mpi.sh"])
def test_a_rank_killed_outright_ends_the_job_and_resumes_bit_for_bit(tmp_path, launcher):
    """SIGKILL to one rank (a lost node, the out-of-memory killer): it gets no chance to
    checkpoint.  The job ends on its own within 60 s, under mpirun and under run_mpi.sh;
    --resume continues from the newest complete checkpoint and ends bit-identical to the
    straight run, on the defaults (the preconditioner reused, pc_reuse auto)."""
    out = tmp_path / "run"
    sets = [a for kv in ["particles.spacing=0.01", "time.t_end=0.3", "output.checkpoint_interval=0.05",
                         "output.progress_interval=0.05"] for a in ("--set", kv)]
    args = [DAM, "--out", str(out)] + sets
    with open(tmp_path / "log", "w") as log, cores(2):
        if launcher == "mpirun":
            p = _mpirun(args, log)
        else:
            from sph_petsc.run.runner import mpi_env

            p = subprocess.Popen([os.path.join(ROOT, "run_mpi.sh"), "-n", "2"] + args, cwd=ROOT, env=mpi_env(),
                                 stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        deadline = time.time() + 180
        while time.time() < deadline and len(checkpoint.list_checkpoints(str(out))) < 1:
            time.sleep(0.1)   # killed after the first checkpoint, mid-run
        assert checkpoint.list_checkpoints(str(out)), (tmp_path / "log").read_text()
        procs = subprocess.run(["pgrep", "-f", f"sph_petsc {DAM} --out {out}"], capture_output=True,
                               text=True).stdout.split()
        ranks = [int(q) for q in procs if int(q) != p.pid and "mpirun" not in open(f"/proc/{q}/cmdline").read()]
        assert len(ranks) == 2, procs
        t0 = time.time()
        os.kill(ranks[-1], signal.SIGKILL)
        try:
            rc = p.wait(timeout=60)
        finally:
            if p.poll() is None:
                kill_group(p)
        ended = time.time() - t0
    print(f"{launcher}: the job ended {ended:.1f} s after the SIGKILL, exit {rc}")
    assert rc != 0 and ended <= 60, (rc, ended)
    time.sleep(0.5)
    assert not subprocess.run(["pgrep", "-f", f"--out {out}"], capture_output=True, text=True).stdout.split()
    _resume_ends_as_the_straight_run(tmp_path, out, sets)


def _small_disk(path, size):
    """A tmpfs of ``size`` mounted at ``path`` (root), or None where mounting is not allowed."""
    os.makedirs(path, exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], capture_output=True)
    return path if r.returncode == 0 else None


@pytest.mark.serial_only
@pytest.mark.parametrize("ranks", [1, 2])
def test_a_full_disk_stops_the_run_cleanly(tmp_path, ranks):
    """The output's file system fills (a 1.5 MB tmpfs) during a run that writes snapshots
    every 5 ms: one line naming the file it could not write, exit 3, no rank left hanging, no
    .tmp left and every checkpoint in the directory whole (Checkpoint.verify)."""
    disk = _small_disk(tmp_path / "disk", "1500k")
    if disk is None:
        pytest.skip("cannot mount a tmpfs here")
    try:
        out = disk / "run"
        sets = [a for kv in ["particles.spacing=0.01", "time.t_end=0.5", "time.output_interval=0.005",
                             "output.checkpoint_interval=0.02"] for a in ("--set", kv)]
        proc = run_cli([DAM, "--out", str(out), "--quiet"] + sets, ranks=ranks, timeout=300)
        lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
        assert proc.returncode == 3, proc.stderr
        assert len(lines) == 1 and "cannot write" in lines[0] and str(out) in lines[0], proc.stderr
        assert "No space left on device" in lines[0] and "Traceback" not in proc.stderr
        assert not [f for f in os.listdir(out / "checkpoints") if f.endswith(".tmp")] \
            if (out / "checkpoints").exists() else True
        for path in checkpoint.list_checkpoints(str(out)):
            checkpoint.Checkpoint(path).verify()
        if (out / "summary.json").exists():
            assert json.loads((out / "summary.json").read_text())["status"].startswith("failed: cannot write")
    finally:
        subprocess.run(["umount", str(tmp_path / "disk")], capture_output=True)


# -- the resume command line, and checkpoints of earlier versions ----------------------

OLD_3D = os.path.join(ROOT, "tests", "data", "checkpoint_833710e_3d")   # written by 0.3.0+g833710e


@pytest.mark.parametrize("argv, ours, petsc", [
    (["--resume", "RUN", "-pc_type", "SOR"], ["--resume", "RUN"], ["-pc_type", "SOR"]),
    (["-pc_type", "SOR", "--resume", "RUN"], ["--resume", "RUN"], ["-pc_type", "SOR"]),
    (["-ksp_monitor", "--resume", "RUN", "-ksp_rtol", "1e-9", "--quiet"], ["--resume", "RUN", "--quiet"],
     ["-ksp_monitor", "-ksp_rtol", "1e-9"]),
    (["--resume=RUN", "-pc_type", "run.yaml"], ["--resume=RUN"], ["-pc_type", "run.yaml"]),
    (["--res", "RUN", "-pc_type", "SOR", "--set", "time.t_end=3"], ["--res", "RUN", "--set", "time.t_end=3"],
     ["-pc_type", "SOR"]),
    (["-pc_type", "gamg", "CASE.yaml", "--out", "O"], ["CASE.yaml", "--out", "O"], ["-pc_type", "gamg"]),
    (["CASE.yaml", "-pc_type", "gamg", "-ksp_atol", "-1"], ["CASE.yaml"], ["-pc_type", "gamg", "-ksp_atol", "-1"]),
    (["-ksp_monitor", "CASE.yaml"], ["CASE.yaml"], ["-ksp_monitor"]),
    (["-ksp_view", "-ksp_monitor", "CASE.yml", "--quiet"], ["CASE.yml", "--quiet"], ["-ksp_view", "-ksp_monitor"]),
    (["-options_file_yaml", "petsc.yaml", "CASE.yaml"], ["CASE.yaml"], ["-options_file_yaml", "petsc.yaml"]),
    (["CASE.yaml", "--set=time.t_end=1", "--out=O", "-ksp_monitor"], ["CASE.yaml", "--set=time.t_end=1", "--out=O"],
     ["-ksp_monitor"]),
    (["--resume", "RUN", "-ksp_converged_reason"], ["--resume", "RUN"], ["-ksp_converged_reason"]),
    (["-h"], ["-h"], []),
    (["--", "-odd.yaml"], ["--", "-odd.yaml"], []),
])
def test_petsc_options_are_split_from_ours_in_any_order(argv, ours, petsc):
    """A word after a PETSc option is its value (PETSc's reading), never the case file,
    except a .yaml word when no case was named and the line does not resume (then it is
    the case: ``-ksp_monitor CASE.yaml``).  With --resume every such word is PETSc's."""
    from sph_petsc.cli import build_parser, split_arguments

    assert split_arguments(argv) == (ours, petsc, [])
    if "--" not in argv:   # (after a bare --, every word is positional)
        assert split_arguments(argv + ["--frobnicate"])[2] == ["--frobnicate"]
    if "-h" not in ours:   # what argparse then makes of ours: the case or the run directory, never SOR
        args = build_parser().parse_args(ours)
        assert (args.case or args.resume) in ("RUN", "CASE.yaml", "CASE.yml", "-odd.yaml"), args


@pytest.mark.serial_only
@pytest.mark.avx512_off
def test_resume_of_an_old_3d_checkpoint_with_petsc_options_in_any_order(tmp_path):
    """A 3D checkpoint written by 0.3.0+g833710e (before Gauge.y became optional: its case
    says ``y: -1`` for mid-width, which this version reads as out of the tank) resumes, its
    gauges at mid-width as before; and --resume takes PETSc options before, between and
    after its own, the option's value never taken for a case file (the summary names the
    solver PETSc was given)."""
    ck = checkpoint.Checkpoint(checkpoint.latest(OLD_3D))
    assert ck.version is None and [g["y"] for g in ck.case["probes"]["gauges"]] == [-1.0, 0.03]
    _, case = checkpoint.resume_case(OLD_3D, ["time.t_end=0.02"])
    assert [g.y for g in case.probes.gauges] == [None, 0.03]
    orders = [["-pc_type", "jacobi", "--resume", "RUN", "--set", "time.t_end=0.02"],
              ["--resume", "RUN", "-pc_type", "jacobi", "--set", "time.t_end=0.02"],
              ["--resume", "RUN", "--set", "time.t_end=0.02", "-pc_type", "jacobi"]]
    for k, order in enumerate(orders):
        run = tmp_path / f"run{k}"
        shutil.copytree(OLD_3D, run)
        proc = run_cli([str(run) if a == "RUN" else a for a in order] + ["--quiet"])
        assert proc.returncode == 0, (order, proc.stderr)
        s = json.loads((run / "summary.json").read_text())
        assert s["solver"] == "cg+jacobi" and s["steps"] == 10 and s["segments"] == 2, order
        eta = np.loadtxt(run / "probes.csv", delimiter=",", skiprows=1)
        assert eta.shape == (3, 3) and np.all(np.abs(eta[:, 1:]) < 1e-3)   # still water, both gauges wet
        assert checkpoint.Checkpoint(checkpoint.latest(str(run))).version.startswith("0.3")


@pytest.mark.serial_only
def test_a_checkpoint_this_version_cannot_read_names_its_writer(tmp_path):
    """A checkpoint whose case holds a key this version does not know: one line, exit 2,
    naming the file and the version that wrote it."""
    import h5py

    run = tmp_path / "run"
    shutil.copytree(OLD_3D, run)
    path = checkpoint.latest(str(run))
    with h5py.File(path, "r+") as f:
        st = json.loads(f.attrs["state"])
        st["case"]["physics"]["retired_key"] = 1
        f.attrs["state"] = json.dumps(st)
    proc = run_cli(["--resume", str(run), "--set", "time.t_end=0.02", "--quiet"])
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert os.path.basename(path) in lines[0] and "version 0.3.0+g833710e (summary.json)" in lines[0], lines[0]
    assert "retired_key" in lines[0]
    # a state without a key this version reads (as a future or past format might be)
    with h5py.File(path, "r+") as f:
        st = json.loads(f.attrs["state"])
        del st["case"]["physics"]["retired_key"], st["migrations"], st["ppe"]["systems"]
        f.attrs["state"] = json.dumps(st)
        f.attrs["version"] = "0.9.0"
    proc = run_cli(["--resume", str(run), "--set", "time.t_end=0.02", "--quiet"])
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "written by version 0.9.0" in lines[0] and "migrations, ppe.systems" in lines[0], lines[0]
