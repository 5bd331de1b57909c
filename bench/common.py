"""What the benchmarks share: the repository root, the markdown table of a run's phases,
and writing a result table.  Runs are started through :mod:`sph_petsc.run.runner` and
measured with :mod:`sph_petsc.post.analysis` (median run, phase rows and shares)."""

import argparse
import json
import os
import subprocess
import sys

from sph_petsc.post.analysis import phase_row
from sph_petsc.core.timing import PHASES

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RESULTS = os.path.join(ROOT, "bench", "results")


def phase_table(runs):
    """Markdown table of the phases of ``runs``, a list of (label, summary), in ms per step
    (max over ranks), with the time of the loop outside the phases as "rest"."""
    head = "| run | steps | ms/step | " + " | ".join(PHASES) + " | rest |"
    lines = ["Phases in ms per step (max over ranks):", "", head, "|" + "---|" * (len(PHASES) + 4)]
    for label, s in runs:
        if s is None or s.get("status") != "ok":
            lines.append(f"| {label} | {'' if s is None else s.get('status', '')[:40]} |" + " |" * (len(PHASES) + 2))
            continue
        row = phase_row(s)
        lines.append(f"| {label} | {s['steps']} | {1e3 * s['wall_seconds'] / max(s['steps'], 1):.2f} | "
                     + " | ".join(f"{row[k]:.2f}" for k in PHASES) + f" | {row['rest']:.2f} |")
    return "\n".join(lines)


def parser(doc, out=RESULTS):
    """The command line of a bench program: ``python -m bench NAME``, its docstring as help,
    and ``--out`` (default ``out``; None: no such option)."""
    ap = argparse.ArgumentParser(prog=f"python -m bench {os.path.basename(sys.argv[0]).split()[-1].removesuffix('.py')}",
                                 description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    if out is not None:
        ap.add_argument("--out", default=out, help="where the results go (default %(default)s)")
    return ap


def run_worker(module, ranks, *args):
    """``python -m MODULE ARGS`` as an mpirun job of ``ranks`` ranks (a bench's worker, which
    starts its ranks with :func:`sph_petsc.run.runner.start`); raises on a failure."""
    from sph_petsc.run.runner import cores, mpi_env, mpirun

    with cores(ranks):
        subprocess.run(mpirun(ranks, "-m", module, *args), env=mpi_env(), cwd=ROOT, check=True)


def write_results(out_dir, name, table, raw):
    """Print the markdown table and write it to OUT/NAME.md, the raw numbers to OUT/NAME.json."""
    print(table)
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, f"{name}.md"), "w") as fh:
        fh.write(table + "\n")
    with open(os.path.join(out_dir, f"{name}.json"), "w") as fh:
        json.dump(raw, fh, indent=1)


def stored_run(out, spec, names=("summary.json",)):
    """The stored outcome of the run in ``out`` if it was made with this very ``spec`` (its
    ``spec.json``: case, overrides, ranks): the first of ``names`` there, else None.  The
    benches' run cache: a finished run with the same spec is not made again."""
    try:
        with open(os.path.join(out, "spec.json")) as fh:
            if json.load(fh) != spec:
                return None
    except (OSError, ValueError):
        return None
    for name in names:
        path = os.path.join(out, name)
        if os.path.exists(path):
            with open(path) as fh:
                return json.load(fh)
    return None


def record_spec(out, spec):
    """Write ``out/spec.json``, which :func:`stored_run` reads."""
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "spec.json"), "w") as fh:
        json.dump(spec, fh, indent=1)

