"""Studies as declarations: a case, its variants, repeats, metrics and the table's columns.

A benchmark module declares ``STUDY = Study(...)`` and ``main = STUDY.main``;
``python -m bench NAME`` runs it.  Each variant runs ``--repeat`` times, interleaved
(every variant once, then again), one job at a time, so that the machine's noise hits all
of them alike and no two timed jobs share the cores.  The table has one row per variant,
from its median run by wall time (:func:`sph_petsc.post.analysis.median_run`), with the
declared columns and, below it, the phase table; the raw summaries go to the JSON file.  The files are ``OUT/NAME.md`` and ``.json``, or
``NAME_<case>`` for a case other than the study's own.

Why not automan (the study runner of PySPH's authors): it keeps a run's output directory
as a cache and re-runs only missing cases, and schedules cases over the cores.  A speed
study needs fresh runs every time, repeated and interleaved one at a time, and its
metrics come from ``summary.json`` through :mod:`sph_petsc.post.analysis`, so the part of
automan that would be used is a loop over variants.  Its caching would fit the long
accuracy ladders (``bench/accuracy.py``), which are not converted yet.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from dataclasses import dataclass, field
from typing import Callable

from bench.common import RESULTS, phase_table, write_results
from sph_petsc.post.analysis import median_run
from sph_petsc.run.runner import run_case


@dataclass
class Variant:
    """One configuration of a study: its label, ``--set`` overrides, rank count and further
    CLI arguments (``--threads``, PETSc options)."""
    label: str
    overrides: tuple = ()
    ranks: int = 2
    args: tuple = ()


@dataclass
class Column:
    """A table column: its header and its value from a run's summary (``fmt`` formats it)."""
    header: str
    value: Callable[[dict], object]
    fmt: str = "{}"

    def cell(self, summary):
        try:
            return self.fmt.format(self.value(summary))
        except (KeyError, TypeError, ValueError, ZeroDivisionError):
            return "-"


def key(name, header=None, fmt="{}", scale=1.0):
    """A column that shows ``summary[name]`` (times ``scale``)."""
    return Column(header or name, lambda s: s[name] * scale if scale != 1.0 else s[name], fmt)


def metric_columns(names, metrics, fmt="{:.2f}"):
    """One column per (name, metric): header "<name> <label>", value ``summary[f"{name}_{key}"]``,
    for ``metrics`` as (label, key) pairs (e.g. a sensor's peak ratio, added by a study's measure)."""
    return [Column(f"{n} {label}", (lambda n, k: lambda s: s[f"{n}_{k}"])(n, k), fmt)
            for n in names for label, k in metrics]


WALL = key("wall_seconds", "time loop [s]", "{:.2f}")
STEPS = key("steps")
MS_PER_STEP = key("seconds_per_step", "ms/step", "{:.2f}", 1e3)
PPE_ITS = key("ppe_iterations_mean", "PPE its mean", "{:.1f}")
SETUPS = key("ppe_setups", "PC set-ups")


@dataclass
class Study:
    """``variants(args)`` and ``overrides(args)`` (common to every variant) take the parsed
    command line, so a study's own ``options`` (argparse flags) can shape them;
    ``footer(medians, args)`` adds lines under the table (medians: label -> summary)."""
    name: str
    doc: str
    case: str
    variants: Callable[[argparse.Namespace], list]
    columns: list
    overrides: Callable[[argparse.Namespace], list] = lambda args: []
    options: list = field(default_factory=list)     # (flags, argparse keyword arguments)
    # measure(run_dir, args): further numbers of a run from its directory (sph_petsc.post.analysis),
    # merged into its summary before the directory is removed
    measure: Callable[[str, argparse.Namespace], dict] = lambda run_dir, args: {}
    repeats: int = 1
    footer: Callable[[dict, argparse.Namespace], list] = lambda medians, args: []

    def parser(self):
        ap = argparse.ArgumentParser(prog=f"python -m bench {self.name}", description=self.doc,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
        ap.add_argument("--repeat", type=int, default=self.repeats, help="runs of each variant (median)")
        ap.add_argument("--case", default=self.case, help="case file in cases/ (default %(default)s)")
        ap.add_argument("--set", dest="extra", action="append", default=[], metavar="KEY=VALUE",
                        help="a further override for every variant")
        ap.add_argument("--out", default=RESULTS, help="where the table goes (default bench/results)")
        for flags, kw in self.options:
            ap.add_argument(*flags, **kw)
        return ap

    def run(self, args):
        """{label: [summary of each repeat]}: every variant once per repeat, in order."""
        variants = self.variants(args)
        runs = {v.label: [] for v in variants}
        common = list(self.overrides(args)) + args.extra
        with tempfile.TemporaryDirectory() as tmp:
            for k in range(args.repeat):
                for i, v in enumerate(variants):
                    out = os.path.join(tmp, f"{i}_{k}")
                    s = run_case(args.case, out, common + list(v.overrides), v.ranks, list(v.args))
                    if s.get("status") == "ok":
                        s.update(self.measure(out, args))
                    runs[v.label].append(s)
                    print(f"{v.label}: {s['status'][:60]}, {s['wall_seconds']:.1f} s", flush=True)
        return runs

    def table(self, runs, args):
        medians = {label: median_run(ss) for label, ss in runs.items()}
        versions = sorted({s.get("version", "?") for ss in runs.values() for s in ss if "version" in s})
        lines = [f"sph_petsc {', '.join(versions) or '?'}: `cases/{args.case}` "
                 f"({' '.join(list(self.overrides(args)) + args.extra) or 'as shipped'}), median of {args.repeat} "
                 "run(s) of each variant, one run at a time.", "",
                 "| variant | status | " + " | ".join(c.header for c in self.columns) + " |",
                 "|---|---|" + "---|" * len(self.columns)]
        for label, s in medians.items():
            if s is None:
                lines.append(f"| {label} | {runs[label][0]['status'][:60]} |" + " |" * len(self.columns))
                continue
            lines.append(f"| {label} | ok | " + " | ".join(c.cell(s) for c in self.columns) + " |")
        tail = self.footer(medians, args) if all(medians.values()) else []
        return "\n".join(lines + ([""] + tail if tail else []) + ["", phase_table(list(medians.items()))])

    def main(self, argv=None):
        args = self.parser().parse_args(argv)
        os.makedirs(args.out, exist_ok=True)
        runs = self.run(args)
        name = self.name if args.case == self.case else f"{self.name}_{os.path.splitext(os.path.basename(args.case))[0]}"
        write_results(args.out, name, self.table(runs, args), runs)
        return 0
