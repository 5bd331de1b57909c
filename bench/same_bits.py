"""Two checkouts, the same bits? The seed's case and SPHERIC Test 2, before and after a change.

    .venv/bin/python -m bench same_bits --before REF [--after REF] [--repeat 1] [--only seed t2]

Runs each scenario from a checkout of ``--before`` (a git worktree made in a temporary
directory) and of ``--after`` (default: this working tree), one run at a time, before and
after interleaved, on 2 ranks through the CLI, and compares the runs with
``python -m sph_petsc.tools.compare_runs``: the final checkpoint, every CSV series and
every snapshot, bit for bit.  The scenarios: ``seed`` (``cases/slosh.yaml`` as shipped,
20 s at Δt = 1e-3) and ``t2`` (``cases/dam_break_3d.yaml`` at 8 cm to 0.5 s).  With
``--repeat N`` each scenario runs N times from each checkout and the table gives the median
loop time (``wall_seconds``) of each and their ratio: the speed check of a refactoring.
Writes OUT/same_bits.md and .json.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

from sph_petsc.run.runner import mpi_env, mpirun

from bench.common import RESULTS, ROOT, write_results

SCENARIOS = {"seed": ["cases/slosh.yaml"],
             "t2": ["cases/dam_break_3d.yaml", "--set", "particles.spacing=0.08", "--set", "time.t_end=0.5"]}


def checkout(ref, tmp):
    """A directory holding ``ref``: this tree for None, else a detached worktree."""
    if ref is None:
        return ROOT
    path = os.path.join(tmp, ref.replace("/", "_"))
    subprocess.run(["git", "worktree", "add", "--detach", "-f", path, ref], cwd=ROOT, check=True,
                   capture_output=True)
    return path


def run(tree, args, out):
    env = dict(mpi_env(), PYTHONPATH=tree)
    proc = subprocess.run(mpirun(2, "-m", "sph_petsc", *args, "--out", out, "--quiet"), cwd=tree, env=env,
                          capture_output=True, text=True)
    if proc.returncode:
        raise SystemExit(f"same_bits: {tree}: exit {proc.returncode}: {proc.stderr.strip()[-400:]}")
    with open(os.path.join(out, "summary.json")) as fh:
        return json.load(fh)["wall_seconds"]


def main():
    ap = argparse.ArgumentParser(prog="bench same_bits", description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True)
    ap.add_argument("--after", default=None, help="a git ref (default: this working tree)")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--only", nargs="+", choices=list(SCENARIOS), default=list(SCENARIOS))
    ap.add_argument("--results", default=RESULTS)
    a = ap.parse_args()
    rows, raw = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"before": checkout(a.before, tmp), "after": checkout(a.after, tmp)}
        try:
            for name in a.only:
                times = {"before": [], "after": []}
                for k in range(a.repeat):
                    for side in ("before", "after"):
                        out = os.path.join(tmp, f"{name}-{side}-{k}")
                        times[side].append(run(trees[side], SCENARIOS[name], out))
                cmp = subprocess.run([sys.executable, "-m", "sph_petsc.tools.compare_runs",
                                      os.path.join(tmp, f"{name}-before-0"), os.path.join(tmp, f"{name}-after-0")],
                                     cwd=ROOT, env=mpi_env(), capture_output=True, text=True)
                med = {s: statistics.median(v) for s, v in times.items()}
                raw[name] = {"times": times, "same_bits": cmp.returncode == 0, "compare": cmp.stdout}
                rows.append(f"| {name} | {'yes' if cmp.returncode == 0 else 'no'} | {med['before']:.1f} | "
                            f"{med['after']:.1f} | {med['after'] / med['before']:.3f} |")
                print(cmp.stdout)
        finally:
            for side in ("before", "after"):
                if trees[side] != ROOT:
                    subprocess.run(["git", "worktree", "remove", "--force", trees[side]], cwd=ROOT)
    head = [f"`--before {a.before}` against `--after {a.after or 'working tree'}`, {a.repeat} run(s) each, "
            "interleaved; loop time (summary.json wall_seconds), median:", "",
            "| scenario | bit-identical | before [s] | after [s] | after / before |", "|---|---|---|---|---|"]
    write_results(a.results, "same_bits", "\n".join(head + rows), raw)
    return 0 if all(r["same_bits"] for r in raw.values()) else 1
