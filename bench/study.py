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
accuracy ladders (``bench/accuracy.py``); they run fresh here too.

Ladders (:func:`ladder`: a variant per spacing, with the matching step) and cross-run
columns (:func:`successive_order`, :func:`ladder_order`, :func:`against_first`: a number
computed from several runs of a group) make the resolution studies declarations too.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
from dataclasses import dataclass, field
from typing import Callable

from bench.common import RESULTS, phase_table, write_results
from sph_petsc.post.analysis import median_run, observed_order
from sph_petsc.run.runner import run_case


@dataclass
class Variant:
    """One configuration of a study: its label, ``--set`` overrides, rank count and further
    CLI arguments (``--threads``, PETSc options); optionally its own case file, the values
    of its row's own columns (``cells``, read by :func:`cell`), its own ``measure``, the
    ``group`` whose rows its cross-run columns compare (a ladder), and ``once``: run in the
    first repeat only."""
    label: str
    overrides: tuple = ()
    ranks: int = 2
    args: tuple = ()
    case: str | None = None
    cells: dict = field(default_factory=dict)
    measure: Callable | None = None
    group: object = None
    once: bool = False


def ladder(spacings, label, ranks=2, dt=None, overrides=(), **kw):
    """A resolution ladder: one :class:`Variant` per spacing, ``particles.spacing=dx`` and,
    with ``dt`` (a function of dx, or a value such as "auto"), the matching ``time.dt``;
    ``label(dx)`` names a level, ``cells`` gets ``dx``; further keywords go to every Variant."""
    step = (lambda dx: [] if dt is None else [f"time.dt={dt(dx) if callable(dt) else dt}"])
    cells = kw.pop("cells", {})
    return [Variant(label(dx), [f"particles.spacing={dx}", *step(dx), *overrides], ranks,
                    cells=dict(cells, dx=dx), **kw) for dx in spacings]


@dataclass
class Column:
    """A table column: its header and its value from a row (a run's summary, with ``_v`` the
    variant's label, case and cells, and ``_repeats`` every ok run of it); ``fmt`` formats
    it.  A cross-run column (``cross=True``) computes ``value(row, group, k)`` from the rows
    of its group (a ladder, in order; ``k`` is this row's place in it)."""
    header: str
    value: Callable
    fmt: str = "{}"
    cross: bool = False

    def cell(self, row, group=None):
        try:
            k = next(i for i, x in enumerate(group) if x is row) if self.cross else None
            return self.fmt.format(self.value(row, group, k) if self.cross else self.value(row))
        except (KeyError, TypeError, ValueError, ZeroDivisionError, IndexError, StopIteration):
            return "-"


def key(name, header=None, fmt="{}", scale=1.0):
    """A column that shows ``summary[name]`` (times ``scale``)."""
    return Column(header or name, lambda s: s[name] * scale if scale != 1.0 else s[name], fmt)


def cell(name, header=None, fmt="{}"):
    """A column that shows the variant's own value ``cells[name]`` (or its label or case)."""
    return Column(header or name, lambda s: s["_v"][name], fmt)


def over_repeats(header, value, fmt="{:.2f}"):
    """The median over the variant's ok runs of ``value(summary)``."""
    return Column(header, lambda s: statistics.median(value(r) for r in s["_repeats"]), fmt)


def metric_columns(names, metrics, fmt="{:.2f}"):
    """One column per (name, metric): header "<name> <label>", value ``summary[f"{name}_{key}"]``,
    for ``metrics`` as (label, key) pairs (e.g. a sensor's peak ratio, added by a study's measure)."""
    return [Column(f"{n} {label}", (lambda n, k: lambda s: s[f"{n}_{k}"])(n, k), fmt)
            for n in names for label, k in metrics]


def successive_order(error, header="p (successive)", fmt="{:.2f}"):
    """Cross-run: the observed order between this level and the previous one of the ladder
    (error ~ dx^p, :func:`sph_petsc.post.analysis.observed_order`); blank on the first."""
    return Column(header, lambda r, g, k: "" if k == 0 else fmt.format(observed_order(
        [abs(x.get(error(x), float("nan"))) for x in g[k - 1:k + 1]], [x["_v"]["dx"] for x in g[k - 1:k + 1]])),
        cross=True)


def ladder_order(error, header="p (ladder)", fmt="{:.2f}"):
    """Cross-run: the least-squares order over the whole ladder."""
    return Column(header, lambda r, g, k: observed_order([abs(x.get(error(x), float("nan"))) for x in g],
                                                         [x["_v"]["dx"] for x in g]), fmt, cross=True)


def against_first(value, header, fmt="{:.1e}"):
    """Cross-run: ``value(row, first)`` against the group's first ok row (the reference run)."""
    return Column(header, lambda r, g, k: value(r, next(x for x in g if x.get("status") == "ok")), fmt, cross=True)


LABEL = cell("label", "variant")
STATUS = Column("status", lambda s: s["status"][:60])
PARTICLES = Column("particles", lambda s: s["n_fluid"] + s["n_wall"])
WALL = key("wall_seconds", "time loop [s]", "{:.2f}")
STEPS = key("steps")
MS_PER_STEP = key("seconds_per_step", "ms/step", "{:.2f}", 1e3)
PPE_ITS = key("ppe_iterations_mean", "PPE its mean", "{:.1f}")
SETUPS = key("ppe_setups", "PC set-ups")


def public(summary):
    """A summary without the keys that only the table sees (``_``...)."""
    return {k: v for k, v in summary.items() if not k.startswith("_")}


@dataclass
class Study:
    """``variants(args)`` and ``overrides(args)`` (common to every variant) take the parsed
    command line, so a study's own ``options`` (argparse flags) can shape them;
    ``footer(medians, args)`` adds lines under the table (medians: label -> summary; only
    when every variant has an ok run, unless ``footer_all`` is False).  ``case`` None: the
    variants name their cases (no ``--case``).  ``lead``: the table starts with the
    variant's label and status; else ``columns`` are the whole row.  ``rows(summary)``
    makes a variant several rows (each a dict; ``_key`` keeps cross-run groups apart);
    ``title(args, runs)`` replaces the first line (empty: none); ``phases`` adds the phase table."""
    name: str
    doc: str
    case: str | None
    variants: Callable[[argparse.Namespace], list]
    columns: list
    overrides: Callable[[argparse.Namespace], list] = lambda args: []
    options: list = field(default_factory=list)     # (flags, argparse keyword arguments)
    # measure(run_dir, args): further numbers of a run from its directory (sph_petsc.post.analysis),
    # merged into its summary before the directory is removed; keys "_..." stay out of the JSON
    measure: Callable[[str, argparse.Namespace], dict] = lambda run_dir, args: {}
    repeats: int = 1
    footer: Callable[[dict, argparse.Namespace], list] = lambda medians, args: []
    footer_all: bool = True
    lead: bool = True
    rows: Callable[[dict], list] = lambda s: [s]
    title: Callable | None = None
    phases: bool = True
    filename: Callable | None = None   # filename(args): the results' name, unless --name

    def parser(self):
        ap = argparse.ArgumentParser(prog=f"python -m bench {self.name}", description=self.doc,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
        ap.add_argument("--repeat", type=int, default=self.repeats, help="runs of each variant (median)")
        if self.case:
            ap.add_argument("--case", default=self.case, help="case file in cases/ (default %(default)s)")
        ap.add_argument("--set", dest="extra", action="append", default=[], metavar="KEY=VALUE",
                        help="a further override for every variant (after the variant's own)")
        ap.add_argument("--out", default=RESULTS, help="where the table goes (default bench/results)")
        ap.add_argument("--name", default=None, help="file name of the results (OUT/NAME.md, .json)")
        for flags, kw in self.options:
            ap.add_argument(*flags, **kw)
        ap.set_defaults(case=self.case)
        return ap

    def run(self, args):
        """{label: [summary of each repeat]}: every variant once per repeat, in order."""
        variants = self.variants(args)
        runs = {v.label: [] for v in variants}
        common = list(self.overrides(args))
        with tempfile.TemporaryDirectory() as tmp:
            for k in range(args.repeat):
                for i, v in enumerate(variants):
                    if v.once and k:
                        continue
                    out = os.path.join(tmp, f"{i}_{k}")
                    s = run_case(v.case or args.case, out, common + list(v.overrides) + args.extra, v.ranks, list(v.args))
                    if s.get("status") == "ok":
                        s.update((v.measure or self.measure)(out, args))
                    runs[v.label].append(s)
                    print(f"{v.label}: {s['status'][:60]}, {s['wall_seconds']:.1f} s", flush=True)
        return runs

    def table(self, runs, args):
        medians, groups = {}, {}
        for v in self.variants(args):
            ss, m = runs[v.label], median_run(runs[v.label])
            s = dict(m or ss[0], _v=dict(v.cells, label=v.label, case=v.case or args.case),
                     _repeats=[x for x in ss if x.get("status") == "ok"])
            medians[v.label] = s if m else None
            for r in self.rows(s):
                groups.setdefault((v.group, r.get("_key")), []).append(r)
        group = {id(r): g for g in groups.values() for r in g}
        if self.title:
            lines = [self.title(args, runs), ""] if self.title(args, runs) else []
        else:
            versions = sorted({s.get("version", "?") for ss in runs.values() for s in ss if "version" in s})
            lines = [f"sph_petsc {', '.join(versions) or '?'}: `cases/{args.case}` "
                     f"({' '.join(list(self.overrides(args)) + args.extra) or 'as shipped'}), median of {args.repeat} "
                     "run(s) of each variant, one run at a time.", ""]
        lead = ["variant", "status"] if self.lead else []
        lines += ["| " + " | ".join(lead + [c.header for c in self.columns]) + " |",
                  "|" + "---|" * (len(lead) + len(self.columns))]
        for r in (r for g in groups.values() for r in g):   # a group's rows together, in their order
            if self.lead and r.get("status") != "ok":
                lines.append(f"| {r['_v']['label']} | {r['status'][:60]} |" + " |" * len(self.columns))
                continue
            cells = ([r["_v"]["label"], "ok"] if self.lead else []) + [c.cell(r, group[id(r)]) for c in self.columns]
            lines.append("| " + " | ".join(cells) + " |")
        ok = all(medians.values()) or not self.footer_all
        tail = self.footer(medians, args) if ok else []
        lines += [""] + tail if tail else []
        if self.phases:
            lines += ["", phase_table([(label, m and public(m)) for label, m in medians.items()])]
        return "\n".join(lines)

    def main(self, argv=None):
        args = self.parser().parse_args(argv)
        os.makedirs(args.out, exist_ok=True)
        runs = self.run(args)
        name = args.name or (self.filename(args) if self.filename else self.name if args.case == self.case else
                             f"{self.name}_{os.path.splitext(os.path.basename(args.case))[0]}")
        write_results(args.out, name, self.table(runs, args), {k: [public(s) for s in ss] for k, ss in runs.items()})
        return 0
