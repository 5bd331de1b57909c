"""A run stopped by SIGTERM and resumed against the same run straight through.

    python -m bench resume_check [--case cases/dam_break_3d.yaml] [--ranks 2]
                                 [--kill-after 600 | --after-checkpoints N] [--out DIR]
                                 [--set key=value ...] [--results FILE]

1. ``run_mpi.sh -n RANKS CASE --out DIR/straight``: the whole run;
2. ``run_mpi.sh -n RANKS CASE --out DIR/resumed``, sent SIGTERM (as a batch system does)
   ``--kill-after`` wall seconds after it started (or once ``--after-checkpoints`` N
   checkpoints were written); it must exit with 143, leaving
   ``status: interrupted`` in its summary and a checkpoint;
3. ``run_mpi.sh -n RANKS --resume DIR/resumed``: the rest;
4. ``python -m sph_petsc.tools.compare_runs DIR/straight DIR/resumed``.

Prints the exit codes, wall times, the step the signal stopped, and the comparison, and
writes them to ``bench/results/resume_check.md``.  The runs are made one after the other,
never two at once.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from bench.common import ROOT
from sph_petsc.run.runner import mpi_env



DEFAULT_RESULTS = os.path.join(ROOT, "bench", "results", "resume_check.md")


def run(cmd, log, kill_after=None, after_checkpoints=None, run_dir=None):
    """Run ``cmd``; SIGTERM it ``kill_after`` wall seconds after its start, or as soon as
    ``run_dir`` holds ``after_checkpoints`` checkpoints (counted by their steps: only the
    newest two are kept)."""
    t0 = time.perf_counter()
    with open(log, "w") as fh:
        # mpi_env: this process has MPI initialised (sph_petsc imports mpi4py), whose
        # variables would make the nested mpirun fail at once
        p = subprocess.Popen(cmd, cwd=ROOT, env=mpi_env(), stdout=fh, stderr=subprocess.STDOUT, start_new_session=True)
        if kill_after is not None:
            try:
                p.wait(timeout=kill_after)
            except subprocess.TimeoutExpired:
                p.send_signal(signal.SIGTERM)
        elif after_checkpoints:
            from sph_petsc.io.checkpoint import list_checkpoints

            seen = set()
            while p.poll() is None:
                seen.update(list_checkpoints(run_dir))
                if len(seen) >= after_checkpoints:
                    p.send_signal(signal.SIGTERM)
                    break
                time.sleep(0.02)
        rc = p.wait()
    return rc, time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", default="cases/dam_break_3d.yaml")
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--kill-after", type=float, default=600.0)
    ap.add_argument("--after-checkpoints", type=int, default=0,
                    help="SIGTERM once this many checkpoints were written (instead of --kill-after)")
    ap.add_argument("--out", default=os.path.join(ROOT, "runs", "resume_check"))
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--results", default=DEFAULT_RESULTS)
    args = ap.parse_args(argv)
    sets = [a for kv in args.overrides for a in ("--set", kv)]
    mpi = [os.path.join(ROOT, "run_mpi.sh"), "-n", str(args.ranks)]
    a, b = os.path.join(args.out, "straight"), os.path.join(args.out, "resumed")
    for d in (a, b):
        shutil.rmtree(d, ignore_errors=True)
    os.makedirs(args.out, exist_ok=True)
    rc_a, wall_a = run(mpi + [args.case, "--out", a, "--quiet"] + sets, os.path.join(args.out, "straight.log"))
    rc_b1, wall_b1 = run(mpi + [args.case, "--out", b, "--quiet"] + sets, os.path.join(args.out, "resumed_1.log"),
                         kill_after=None if args.after_checkpoints else args.kill_after,
                         after_checkpoints=args.after_checkpoints, run_dir=b)
    with open(os.path.join(b, "summary.json")) as fh:
        s1 = json.load(fh)
    rc_b2, wall_b2 = run(mpi + ["--resume", b, "--quiet"], os.path.join(args.out, "resumed_2.log"))
    cmp = subprocess.run([sys.executable, "-m", "sph_petsc.tools.compare_runs", a, b], cwd=ROOT, env=mpi_env(),
                         capture_output=True, text=True)
    with open(os.path.join(a, "summary.json")) as fh:
        sa = json.load(fh)
    with open(os.path.join(b, "summary.json")) as fh:
        sb = json.load(fh)
    when = f"once {args.after_checkpoints} checkpoints exist" if args.after_checkpoints else \
        f"after {args.kill_after:g} s"
    lines = [
        f"# Stopped by SIGTERM and resumed, against straight through",
        "",
        f"Command: `python -m bench resume_check --case {args.case} --ranks {args.ranks} "
        + (f"--after-checkpoints {args.after_checkpoints}" if args.after_checkpoints else
           f"--kill-after {args.kill_after:g}") + "".join(f" --set {kv}" for kv in args.overrides)
        + (f" --results {os.path.relpath(args.results, ROOT)}" if args.results != DEFAULT_RESULTS else "") + "`",
        "",
        f"Version: {sa.get('version')}. The signal was seen after step {s1.get('signal_step')}; the checkpoint "
        f"is at step {s1['steps']}, the step before the next preconditioner rebuild "
        f"(`solver.pc_reuse` {sa['config']['solver']['pc_reuse']}).",
        "",
        "| run | exit code | wall [s] | steps | t_final [s] | status |",
        "|---|---|---|---|---|---|",
        f"| straight | {rc_a} | {wall_a:.0f} | {sa['steps']} | {sa['t_final']:.6g} | {sa['status']} |",
        f"| SIGTERM {when} | {rc_b1} | {wall_b1:.0f} | {s1['steps']} | {s1['t_final']:.6g} | "
        f"{s1['status']} |",
        f"| `--resume` | {rc_b2} | {wall_b2:.0f} | {sb['steps']} | {sb['t_final']:.6g} | {sb['status']} |",
        "",
        "`python -m sph_petsc.tools.compare_runs straight resumed` (exit code "
        f"{cmp.returncode}):",
        "",
        "```",
        cmp.stdout.strip(),
        "```",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    os.makedirs(os.path.dirname(args.results), exist_ok=True)
    with open(args.results, "w") as fh:
        fh.write(text)
    ok = rc_a == 0 and rc_b1 == 143 and s1["status"] == "interrupted" and rc_b2 == 0 and cmp.returncode == 0
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
