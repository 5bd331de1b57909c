"""One way to run a case from Python: in this process (on its MPI ranks), or as a new
``mpirun`` job.  Tests, benchmarks and tools run cases through here; the command line
(:mod:`sph_petsc.cli`) is the same path with argument parsing and exit codes.

In this process::

    comm = runner.start()                       # one thread per rank, PETSc initialised once
    summary = runner.run(case, "runs/x", comm)  # collective: every rank calls it

As a job (returns its summary.json, or a stand-in whose status says why there is none)::

    summary = runner.run_case("slosh.yaml", "runs/x", ["time.t_end=1"], ranks=2)
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CASES = os.path.join(ROOT, "cases")


def one_thread_per_rank():
    """Ranks fill the cores: one OpenMP, BLAS and Numba thread each unless set otherwise."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def ensure_petsc4py():
    """Debian installs petsc4py under $PETSC_DIR; find it when PETSC_DIR is unset."""
    import glob

    try:
        import petsc4py  # noqa: F401
        return
    except ImportError:
        pass
    for d in sorted(glob.glob("/usr/lib/petscdir/petsc*/x86_64-linux-gnu-real")) + \
            sorted(glob.glob("/usr/lib/petscdir/petsc*/*-real")):
        site = os.path.join(d, "lib", "python3", "dist-packages")
        if os.path.isdir(os.path.join(site, "petsc4py")):
            os.environ.setdefault("PETSC_DIR", d)
            sys.path.append(site)
            return


def setup_logging(rank, quiet):
    """Rank 0 reports progress on stdout; the other ranks only speak up for errors."""
    import logging

    handler = logging.StreamHandler(sys.stdout if rank == 0 else sys.stderr)
    fmt = "%(message)s" if rank == 0 else f"[rank {rank}] %(levelname)s %(message)s"
    handler.setFormatter(logging.Formatter(fmt))
    log = logging.getLogger("sph_petsc")
    log.handlers[:] = [handler]
    log.propagate = False
    log.setLevel(logging.ERROR if rank else (logging.WARNING if quiet else logging.INFO))


def start(petsc_args=(), quiet=True):
    """This process's ranks ready to run cases: threads, PETSc initialised (once, with
    ``petsc_args``), logging.  Returns ``MPI.COMM_WORLD``."""
    one_thread_per_rank()
    ensure_petsc4py()
    import petsc4py
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    petsc4py.init([sys.argv[0]] + list(petsc_args), comm=comm)
    setup_logging(comm.Get_rank(), quiet)
    return comm


def run(case, out, comm=None, *, quiet=True, resume=None, stop=None, petsc_args=(), threads=1):
    """Run ``case`` (a :class:`sph_petsc.config.case.Case`) into ``out`` on ``comm``'s ranks
    (default: :func:`start`'s); collective.  Returns the summary; a collective error
    (:data:`sph_petsc.run.simulation.COLLECTIVE_ERRORS`) propagates after summary.json."""
    from .simulation import Simulation

    comm = comm if comm is not None else start(petsc_args, quiet)
    return Simulation(case, comm, out, quiet=quiet, resume=resume, stop=stop, petsc_args=petsc_args,
                      threads=threads).run()


def mpi_env(threads=1):
    """The environment of an ``mpirun`` started from Python: root and oversubscription
    allowed, one thread per rank, nothing inherited from an enclosing ``mpirun``."""
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1", OMP_NUM_THREADS=str(threads))
    for k in [k for k in env if k.startswith(("OMPI_COMM_WORLD", "PMIX_", "OMPI_MCA_ess", "OMPI_MCA_orte"))]:
        env.pop(k)
    return env


def mpirun(ranks, *args):
    """The command line that runs this interpreter with ``args`` on ``ranks`` MPI ranks."""
    return ["mpirun", "-n", str(ranks), "--bind-to", "none", "--quiet", sys.executable, *args]


class cores:
    """``with cores(n):`` hold ``n`` of the machine's cores for a job while several callers
    share them; a no-op unless ``SPH_PETSC_CORE_SLOTS`` names a directory (run_tests.sh sets
    it for the tests that start their own jobs, run on a worker per core).

    Each core is a lock file (``flock``) in that directory, ``SPH_PETSC_CORE_COUNT`` of them.
    A job of ``n`` > 1 cores takes slots 0 .. n-1 in that order, waiting for each; a job of
    one core takes any free slot, else waits for the last.  So no core runs two jobs' ranks
    at once (Open MPI's ranks spin while they wait: a two-rank job beside another job on two
    cores runs several times slower), and no two jobs wait on each other: a multi-core job
    waits holding lower slots only, a one-core job never waits holding one."""

    def __init__(self, n):
        self.n, self.fds = n, []

    def __enter__(self):
        import fcntl

        d = os.environ.get("SPH_PETSC_CORE_SLOTS")
        if not d:
            return self
        total = max(1, int(os.environ.get("SPH_PETSC_CORE_COUNT", "1")))
        slots = [os.path.join(d, f"core{k}") for k in range(total)]
        if min(self.n, total) == 1:
            for path in reversed(slots):
                fd = os.open(path, os.O_CREAT | os.O_RDWR)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    self.fds.append(fd)
                    return self
                except BlockingIOError:
                    os.close(fd)
            order = slots[-1:]
        else:
            order = slots[:min(self.n, total)]
        try:
            for path in order:
                fd = os.open(path, os.O_CREAT | os.O_RDWR)
                self.fds.append(fd)
                fcntl.flock(fd, fcntl.LOCK_EX)
        except BaseException:   # interrupted while waiting: release what was taken
            self.__exit__()
            raise
        return self

    def __exit__(self, *exc):
        for fd in self.fds:
            os.close(fd)    # closing the descriptor releases its lock
        self.fds = []
        return False


def job_cores(args, ranks):
    """The cores a job of ``ranks`` ranks with these CLI arguments keeps busy (``--threads``)."""
    args = list(args)
    threads = 1
    for k, a in enumerate(args):
        if a == "--threads" and k + 1 < len(args):
            threads = int(args[k + 1])
        elif a.startswith("--threads="):
            threads = int(a.split("=", 1)[1])
    return ranks * threads


def run_cli(args, ranks=1, timeout=None):
    """``python -m sph_petsc ARGS`` as an ``mpirun`` job of ``ranks`` ranks; the
    CompletedProcess (stdout and stderr as text).  Past ``timeout`` seconds the whole job
    (mpirun and its ranks: its own process group) is killed and TimeoutExpired raised, so
    that no rank is left running.  The job holds its :class:`cores`."""
    cmd = mpirun(ranks, "-m", "sph_petsc", *args)
    with cores(job_cores(args, ranks)):
        proc = subprocess.Popen(cmd, cwd=ROOT, env=mpi_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, start_new_session=True)
        try:
            out, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            kill_group(proc)
            out, err = proc.communicate()
            raise subprocess.TimeoutExpired(cmd, timeout, out, err) from None
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def _descendants(pid):
    """The pids of every process below ``pid`` (Linux: the parent links in /proc/*/stat)."""
    children = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as fh:
                stat = fh.read()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])   # the field after the state
        children.setdefault(ppid, []).append(int(entry))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), ()):
            out.append(c)
            todo.append(c)
    return out


def kill_group(proc):
    """SIGKILL to a job started with ``start_new_session`` and all its processes.

    Open MPI puts each rank in a process group of its own, so the job's group holds mpirun
    only: the ranks, found below it first, are killed one by one (else they would live on
    until they noticed that mpirun is gone, about a second later)."""
    import signal

    below = _descendants(proc.pid)
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    for pid in below:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def run_case(case, out, overrides=(), ranks=1, args=(), timeout=None):
    """Run a case file (a name in ``cases/``, or a path) as a job into ``out``, with the
    ``--set`` ``overrides`` and further CLI ``args``; its summary.json, or a stand-in with
    ``status: aborted: <the last line of stderr>`` when it wrote none."""
    cmd = [os.path.join(CASES, case), "--out", out, "--quiet", *args]
    for o in overrides:
        cmd += ["--set", o]
    proc = run_cli(cmd, ranks, timeout)
    path = os.path.join(out, "summary.json")
    if not os.path.exists(path):   # the run aborted before writing its summary
        last = [ln for ln in proc.stderr.splitlines() if ln.strip()][-1:] if proc.stderr else ["?"]
        return {"status": f"aborted: {last[0][:120]}", "n_fluid": 0, "n_wall": 0, "steps": 0, "wall_seconds": 0.0,
                "seconds_per_step": float("nan"), "ppe_iterations_mean": float("nan"),
                "phase_seconds": {k: float("nan") for k in ("ppe_solve", "ppe_assembly")}}
    with open(path) as fh:
        summary = json.load(fh)
    if proc.returncode != 0:
        summary["stderr"] = proc.stderr.strip().splitlines()[-1:] if proc.stderr else []
    return summary
