"""Command line::

    python -m sph_petsc CASE.yaml [--out DIR] [--set key=value ...] [--force] [PETSc options]
    python -m sph_petsc --resume RUN_DIR [--set time.t_end=T] [PETSc options]

This is the only module that initialises PETSc: the PETSc options of the command line
(:func:`split_arguments`, in any order with ours) are handed to ``petsc4py.init`` before
anything imports ``petsc4py.PETSc``.  Before anything
is generated or written, the pre-flight checks (:mod:`sph_petsc.run.preflight`) refuse a
case that would not fit in memory (``--force`` overrides) or whose PETSc options PETSc
rejects.

Exit codes: 0 success, 2 bad input (case file, ``--set``, unknown ``--option``, a failed
pre-flight check: one line, nothing written), 3 a run that stopped on a collective error
(PPE not converged, blow-up), 128 + N a run stopped by signal N (SIGTERM 143, SIGINT 130)
after its checkpoint and summary; any other failure on one rank aborts all ranks
(``MPI_Abort``, code 1) so that no rank is left hanging.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import traceback

EXIT_BAD_INPUT = 2
EXIT_RUN_FAILED = 3


from .run.runner import one_thread_per_rank as _one_thread_per_rank  # noqa: E402


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse's default prints usage too)
        raise SystemExit(_fail(f"{self.prog}: error: {message}", EXIT_BAD_INPUT))


def _fail(line, code):
    rank = int(os.environ.get("OMPI_COMM_WORLD_RANK", os.environ.get("PMI_RANK", "0")))
    if rank == 0:
        print(line, file=sys.stderr, flush=True)
    return code


def build_parser():
    p = _Parser(prog="sph-petsc", description="MPI-parallel SMAC-SPH with a PETSc pressure Poisson solve. "
                "Any further -option is passed to PETSc (e.g. -ksp_monitor, -pc_type gamg, -log_view).")
    p.add_argument("case", nargs="?", help="case file (YAML)")
    p.add_argument("--resume", metavar="RUN_DIR", help="continue the run in RUN_DIR from its newest checkpoint")
    p.add_argument("--out", help="output directory (default: runs/<case file name>)")
    p.add_argument("--force", action="store_true", help="run even if the memory estimate exceeds the available memory, "
                   "the run takes more than 1e9 steps or the tank motion passes 100 g")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a case value, e.g. --set time.t_end=2 (repeatable)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--threads", type=int, default=1, metavar="N",
                   help="Numba threads per rank for the passes over the pairs (default 1; ranks x threads = cores)")
    return p


# our options that take a value (argparse's prefixes of them are ours too)
_VALUED = ("--resume", "--out", "--set", "--threads")
_FLAGS = ("--force", "--quiet", "--help")


def _ours(token):
    """The long option of ours that ``token`` names (a unique prefix, as argparse allows),
    or None."""
    name = token.split("=", 1)[0]
    hits = [o for o in _VALUED + _FLAGS if o == name] or [o for o in _VALUED + _FLAGS if o.startswith(name)]
    return hits[0] if len(hits) == 1 else None


def split_arguments(argv):
    """(ours, petsc, unknown): the command line split before argparse sees it.

    A token of one dash that is not a number (``-pc_type``) starts a PETSc option, and the
    token after it is its value unless that begins with a dash (a negative number is a
    value) -- PETSc's own reading, so ``--resume RUN -pc_type SOR`` and ``-pc_type SOR
    --resume RUN`` give PETSc ``-pc_type SOR`` in either order, and nothing of PETSc's is
    ever taken for the case file.  One exception keeps ``-ksp_monitor CASE.yaml`` working:
    a ``.yaml``/``.yml`` word after a PETSc option, when no case file has been named yet,
    no later word ends in ``.yaml`` (``-options_file_yaml petsc.yaml CASE.yaml``) and the
    command line has no ``--resume``, is the case file.  Tokens of two dashes are ours
    (with the next token as the value of those that take one); an unknown one is returned
    in ``unknown``; ``-h`` is ours.
    """
    from .config.case import is_number

    resuming = any(_ours(a) == "--resume" for a in argv if a.startswith("--"))
    ours, petsc, unknown = [], [], []
    k, case_seen = 0, False
    while k < len(argv):
        a = argv[k]
        if a == "--":   # everything after a bare -- is positional, as in argparse
            ours += argv[k:]
            break
        if a.startswith("--"):
            o = _ours(a)
            if o is None:
                unknown.append(a)
            else:
                ours.append(a)
                if o in _VALUED and "=" not in a and k + 1 < len(argv):
                    ours.append(argv[k + 1])
                    k += 1
        elif a in ("-h",):
            ours.append(a)
        elif a.startswith("-") and len(a) > 1 and not is_number(a):
            petsc.append(a)
            nxt = argv[k + 1] if k + 1 < len(argv) else None
            yaml_case = not resuming and not case_seen and nxt is not None and \
                nxt.lower().endswith((".yaml", ".yml")) and not any(
                    t.lower().endswith((".yaml", ".yml")) and not t.startswith("-") for t in argv[k + 2:])
            if nxt is not None and (not nxt.startswith("-") or is_number(nxt)) and not yaml_case:
                petsc.append(nxt)
                k += 1
        else:
            ours.append(a)
            case_seen = True
        k += 1
    return ours, petsc, unknown


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    _one_thread_per_rank()
    parser = build_parser()
    ours, rest, unknown = split_arguments(argv)
    if unknown:
        return _fail(f"sph-petsc: error: unknown option {unknown[0]} (PETSc options take one dash)", EXIT_BAD_INPUT)
    args = parser.parse_args(ours)
    if args.threads < 1 or args.threads > (os.cpu_count() or 1):
        return _fail(f"sph-petsc: error: --threads {args.threads}: give 1 to {os.cpu_count()} (this machine's cores)",
                     EXIT_BAD_INPUT)
    if "numba" not in sys.modules:   # Numba reads its thread count once, at import
        os.environ["NUMBA_NUM_THREADS"] = str(args.threads)
    if (args.case is None) == (args.resume is None):
        return _fail("sph-petsc: error: give a case file or --resume RUN_DIR (one of them)", EXIT_BAD_INPUT)
    if args.resume and args.out:
        return _fail("sph-petsc: error: --resume continues in RUN_DIR itself; --out cannot be given with it",
                     EXIT_BAD_INPUT)
    from .core.stop import StopSignals

    stop = StopSignals().install()   # from here on a SIGTERM/SIGINT ends the run at a step boundary

    from .config.case import ConfigError, load_case

    checkpoint = None
    try:
        if args.resume:
            from .io.checkpoint import resume_case

            checkpoint, case = resume_case(args.resume, args.overrides)
            rest = checkpoint.state.get("petsc_args", []) + rest   # the run's PETSc options; new ones win
        else:
            case = load_case(args.case, args.overrides)
    except ConfigError as e:
        return _fail(f"sph-petsc: error: {e}", EXIT_BAD_INPUT)

    from .run.runner import start

    comm = start(rest, args.quiet)
    if checkpoint is not None and checkpoint.skipped and comm.Get_rank() == 0:
        for path, reason in checkpoint.skipped:   # out of the way of the next checkpoints and resumes
            print(f"sph-petsc: warning: checkpoint {path} is unreadable ({reason}); resuming from "
                  f"{os.path.basename(checkpoint.path)}", file=sys.stderr, flush=True)
            if os.path.exists(path):
                os.replace(path, path + ".corrupt")

    from .run import preflight

    try:   # collective: every rank reaches the same verdict from the same inputs
        preflight.check(case, comm, force=args.force, petsc_args=rest)
    except ConfigError as e:
        return _fail(f"sph-petsc: error: {e}", EXIT_BAD_INPUT)

    from .parallel.decomposition import MigrationError
    from .io.output import OutputError
    from .parallel.ppe import SolverError
    from .run.runner import run
    from .run.simulation import BlowUpError

    out = args.resume or args.out or os.path.join("runs", os.path.splitext(os.path.basename(args.case))[0])
    try:
        summary = run(case, out, comm, quiet=args.quiet, resume=checkpoint, stop=stop, petsc_args=rest,
                      threads=args.threads)
    except (SolverError, MigrationError, BlowUpError, OutputError) as e:
        where = f"summary in {out}/summary.json" if os.path.exists(os.path.join(out, "summary.json")) else \
            "no room for summary.json"
        return _fail(f"sph-petsc: run stopped: {e} ({where})", EXIT_RUN_FAILED)
    except Exception:
        traceback.print_exc()
        sys.stderr.flush()
        comm.Abort(1)
    if summary.get("signal"):
        return 128 + int(signal.Signals[summary["signal"]])
    if comm.Get_rank() == 0:
        logging.getLogger("sph_petsc").info("output in %s", out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
