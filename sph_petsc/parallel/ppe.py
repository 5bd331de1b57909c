"""Distributed pressure Poisson solve: local CSR arrays in, PETSc MPIAIJ + KSP out.

Knows nothing of SPH.  Each rank passes the rows it owns (contiguous global numbers,
offset by an exclusive scan) as CSR with *global* column indices.  They are split into the
MPIAIJ "diagonal" block (columns this rank owns, local numbers) and "off-diagonal" block
(global numbers), each row sorted by column, and handed to PETSc without a copy
(``MatCreateMPIAIJWithSplitArrays``; ``MatCreateSeqAIJWithArrays`` on one rank): the
preallocation is exact by construction, and no ``MatSetValues`` runs.  The arrays live as
long as the matrix (petsc4py keeps a reference), and no second copy is made
(``MatMPIAIJSetPreallocationCSR`` would insert the rows one by one into one).

Options follow the usual precedence: code defaults (CG + hypre BoomerAMG), then the
case file's ``solver`` section, then anything on the command line (``-ksp_type``,
``-pc_type``, ``-pc_hypre_boomeramg_*``, ``-ksp_rtol``, ``-options_file`` ...), which
wins.  The defaults and the case's options belong to one solver: they are in PETSc's
global options database only while that solver creates, sets up or runs its KSP
(:class:`ScopedOptions`), so that two solvers in one process never see each other's
settings, while the command line's options are seen by all.
"""

from __future__ import annotations

from contextlib import contextmanager

import numpy as np
from numba import njit
from petsc4py import PETSc

from ..core.csr import sort_segment
from .numbering import exscan


class SolverError(RuntimeError):
    """The KSP did not converge; raised on every rank (the reason is collective)."""


# CG stops on the true residual, ||b - A x|| <= rtol ||b|| ("unpreconditioned" norm), not on
# PETSc's default for CG, the preconditioned residual ||B (b - A x)||: with a reused (stale)
# preconditioner the two part company, and the preconditioned one can report convergence
# far from the solution (docs/alternatives.md; regression test in tests/test_bench.py).
# Set only for CG (GMRES with left preconditioning, say, cannot use this norm).
CODE_DEFAULTS = {"ksp_type": "cg", "pc_type": "hypre", "pc_hypre_type": "boomeramg"}
CG_DEFAULTS = {"ksp_norm_type": "unpreconditioned"}

# BoomerAMG's code defaults by dimension and size, in force whenever the PC is hypre's
# BoomerAMG (the case's solver.petsc_options and the command line win over them):
#   all: one forward Gauss-Seidel sweep down and one backward sweep up (hypre's own default
#       order, a symmetric V-cycle as CG needs) instead of PETSc's symmetric sweep both ways:
#       half the smoothing work for about 10 % more iterations;
#   2D, fewer than SMALL_2D particles: PMIS coarsening with extended+i interpolation
#       truncated to 4 entries a row (De Sterck, Yang & Heys 2006; De Sterck, Falgout,
#       Nolting & Yang 2008): fewer, sparser coarse levels, which pays where hypre's fixed
#       costs dominate; from SMALL_2D on, hypre's Falgout coarsening with classical
#       interpolation (PETSc's settings), 1.3x cheaper at 156 000 particles;
#   3D: hypre's advice for 3D problems (hypre manual, BoomerAMG): strong threshold 0.5, HMIS
#       coarsening with ext+i interpolation truncated to 4 entries, aggressive coarsening on
#       the first level, which keeps the operator complexity of the 3D pair Laplacian low.
# Measured in docs/performance.md (SMALL_2D lies between the two 2D sizes measured, 3162
# and 156 488 particles; the crossover itself was not measured).
SWEEPS = {"pc_hypre_boomeramg_relax_type_down": "SOR/Jacobi", "pc_hypre_boomeramg_relax_type_up": "backward-SOR/Jacobi"}
SMALL_2D = 20000
BOOMERAMG_DEFAULTS = {
    "2d_small": dict(SWEEPS, pc_hypre_boomeramg_coarsen_type="PMIS", pc_hypre_boomeramg_interp_type="ext+i",
                     pc_hypre_boomeramg_P_max=4),
    "2d_large": dict(SWEEPS),
    "3d": dict(SWEEPS, pc_hypre_boomeramg_strong_threshold=0.5, pc_hypre_boomeramg_coarsen_type="HMIS",
               pc_hypre_boomeramg_interp_type="ext+i", pc_hypre_boomeramg_P_max=4, pc_hypre_boomeramg_agg_nl=1),
}


def boomeramg_defaults(dim, n_particles=None):
    """The BoomerAMG code defaults for a case of ``dim`` and ``n_particles`` (None: small)."""
    if dim == 3:
        return BOOMERAMG_DEFAULTS["3d"]
    if dim == 2:
        return BOOMERAMG_DEFAULTS["2d_large" if (n_particles or 0) >= SMALL_2D else "2d_small"]
    return {}


def _option_text(v):
    if v is None:
        return None
    if isinstance(v, bool):
        return "true" if v else "false"
    return str(v)


def solver_options(rtol, max_it, petsc_options=None, dim=None, n_particles=None):
    """The options a PPE solver puts into PETSc's database: the code's defaults, the case's
    tolerances and ``solver.petsc_options``, for CG (unless the command line chose another
    KSP) the stopping test on the true residual, and for BoomerAMG (unless the case or the
    command line chose another PC) :func:`boomeramg_defaults` for ``dim`` and ``n_particles``."""
    options = dict(CODE_DEFAULTS, ksp_rtol=rtol, ksp_max_it=max_it)
    options.update(petsc_options or {})
    db = PETSc.Options()
    if db.getString("ksp_type", _option_text(options["ksp_type"])) == "cg":
        options = dict(CG_DEFAULTS, **options)
    if db.getString("pc_type", _option_text(options["pc_type"])) == "hypre" and \
            db.getString("pc_hypre_type", _option_text(options.get("pc_hypre_type"))) == "boomeramg":
        options = dict(boomeramg_defaults(dim, n_particles), **options)
    return options


class ScopedOptions:
    """Options that one solver puts into PETSc's options database for the time of a call.

    ``with scope(): ...`` inserts every option that the database does not already hold
    (an option given on the command line wins) and removes exactly those again on exit.
    PETSc reads options not only in ``KSPSetFromOptions`` but also when a preconditioner
    is set up (the level smoothers of GAMG and PCMG, say), so every call that can set up
    or run the KSP is made inside the scope.
    """

    def __init__(self, options: dict):
        self.options = {k: _option_text(v) for k, v in options.items()}

    @contextmanager
    def __call__(self):
        opts = PETSc.Options()
        added = [k for k in self.options if not opts.hasName(k)]
        for k in added:
            opts.setValue(k, self.options[k])
        try:
            yield
        finally:
            for k in added:
                opts.delValue(k)


_REASONS = {getattr(PETSc.KSP.ConvergedReason, k): k for k in dir(PETSc.KSP.ConvergedReason)
            if not k.startswith("_") and isinstance(getattr(PETSc.KSP.ConvergedReason, k), int)}


@njit(cache=True)
def split_csr(indptr, cols, vals, first, last):
    """Split local rows with global columns into the diagonal block (columns in
    [first, last), renumbered from 0) and the off-diagonal block (global columns), each
    row sorted by column.  Returns (di, dj, da, oi, oj, oa), indices as int32.

    The diagonal block is sorted by two stable counting sorts (by column, then by row):
    O(nnz), where an insertion sort of each row is O(row length^2) per row (timings in
    docs/performance.md).  The off-diagonal rows are short or empty and use insertion sort.
    """
    n = indptr.shape[0] - 1
    di = np.zeros(n + 1, dtype=np.int32)
    oi = np.zeros(n + 1, dtype=np.int32)
    by_col = np.zeros(n + 1, dtype=np.int32)
    for i in range(n):
        nd = 0
        for k in range(indptr[i], indptr[i + 1]):
            c = cols[k]
            if first <= c < last:
                nd += 1
                by_col[c - first + 1] += 1
        di[i + 1] = di[i] + nd
        oi[i + 1] = oi[i] + (indptr[i + 1] - indptr[i] - nd)
    for c in range(n):
        by_col[c + 1] += by_col[c]
    nnz_d = di[n]
    tmp_row = np.empty(nnz_d, dtype=np.int32)
    tmp_col = np.empty(nnz_d, dtype=np.int32)
    tmp_val = np.empty(nnz_d)
    oj = np.empty(oi[n], dtype=np.int32)
    oa = np.empty(oi[n])
    for i in range(n):   # pass 1: diagonal entries by column (stable: rows stay in order)
        q = oi[i]
        for k in range(indptr[i], indptr[i + 1]):
            c = cols[k]
            if first <= c < last:
                p = by_col[c - first]
                by_col[c - first] += 1
                tmp_row[p] = i
                tmp_col[p] = c - first
                tmp_val[p] = vals[k]
            else:
                oj[q] = c
                oa[q] = vals[k]
                q += 1
        sort_segment(oj, oa, oi[i], oi[i + 1])
    dj = np.empty(nnz_d, dtype=np.int32)
    da = np.empty(nnz_d)
    fill = di[:-1].copy()
    for p in range(nnz_d):   # pass 2: by row; within a row the columns arrive in order
        i = tmp_row[p]
        dj[fill[i]] = tmp_col[p]
        da[fill[i]] = tmp_val[p]
        fill[i] += 1
    return di, dj, da, oi, oj, oa


class ReusePolicy:
    """When a PPE solve rebuilds its preconditioner (``solver.pc_reuse``): no PETSc here,
    only counts, so that every rank takes the same decision and a checkpoint can hold it.

    The rule is the rent-or-buy argument of online algorithms (the ski-rental problem): a
    kept preconditioner costs, at each solve, the iterations beyond the fresh count that
    the system's drift has added; a rebuild costs one set-up, about ``SETUP_COST``
    iterations.  So the preconditioner is rebuilt once the extra iterations since its
    set-up add up to one set-up, which is never more than twice the cost of the best
    choice in hindsight.  It serves at most ``pc_reuse`` solves, and after a stale solve
    gave up at its leash (:meth:`stale_limit`) reuse waits 1, 2, 4 ... steps (the
    back-off).  A changed row layout, or ``pc_reuse`` = 0, always rebuilds.
    """

    STATE = ("setups", "retries", "wasted_iterations", "since_setup", "its_fresh", "its_last", "backoff", "wait",
             "extra")
    # one BoomerAMG set-up in CG iterations (V-cycle plus MatMult): 15-19 on the seed case's
    # 3162 rows on this machine (the cost model of docs/performance.md, bench/cost_model.py)
    SETUP_COST = 20

    def __init__(self, pc_reuse):
        self.pc_reuse = pc_reuse
        self.setups = 0              # preconditioner set-ups so far
        self.retries = 0             # stale solves that gave up and were repeated fresh
        self.wasted_iterations = 0   # the iterations of those stale attempts
        self.since_setup = 0         # solves since the last set-up
        self.its_fresh = None        # iterations of the last solve with a fresh preconditioner
        self.its_last = 0            # iterations of the last solve
        self.backoff = 0             # steps to skip reuse after a stale solve gave up (doubles)
        self.wait = 0
        self.extra = 0               # iterations beyond the fresh count since the last set-up

    def expired(self):
        return self.since_setup >= self.pc_reuse or self.extra >= self.SETUP_COST or self.wait > 0

    def rebuild_due(self):
        """Whether the next solve on the same rows rebuilds."""
        return self.pc_reuse == 0 or self.its_fresh is None or self.expired()

    def decide(self, same_layout):
        """Whether this solve rebuilds (and a step of the back-off passes)."""
        if not same_layout or self.pc_reuse == 0 or self.its_fresh is None:
            return True
        rebuild = self.expired()
        self.wait = max(0, self.wait - 1)
        return rebuild

    def stale_limit(self, max_it):
        """Iteration leash of a solve with a reused preconditioner:
        max(2 n_fresh + 2, n_fresh + SETUP_COST).

        Past it, a rebuild plus a fresh solve would have been cheaper, so the solve stops
        and is repeated with a rebuilt preconditioner; the worst case costs one leash, one
        set-up and one fresh solve, never max_it.  n_fresh is the iteration count of the
        last solve with a freshly built preconditioner.
        """
        return min(max_it, max(2 * self.its_fresh + 2, self.its_fresh + self.SETUP_COST))

    def record(self, rebuilt, its, its_fresh, gave_up):
        """After a solve: ``its`` iterations in all, ``its_fresh`` of them with a fresh
        preconditioner (None if none was built), ``gave_up`` when a stale attempt was
        abandoned first."""
        if gave_up:
            self.retries += 1
            self.wasted_iterations += its - its_fresh
            # while stale preconditioners keep failing (a violent phase), wait 1, 2, 4 ...
            # steps (at most pc_reuse) before the next attempt at reuse
            self.backoff = min(max(1, 2 * self.backoff), self.pc_reuse)
            self.wait = self.backoff
        elif not rebuilt:
            self.backoff = 0
        if rebuilt or gave_up:
            # the reference count is the fresh solve's alone: counting the failed stale
            # attempt in it would raise the next leash each time (31 -> 124 -> 403 -> max_it)
            self.its_fresh, self.since_setup = its_fresh, 0
            self.extra = 0
            self.setups += 1
        else:
            self.extra += max(0, its - self.its_fresh)
        self.since_setup += 1
        self.its_last = its


class PPESolver:
    """Assemble and solve A x = b each step with one persistent KSP; the preconditioner
    is rebuilt or kept by a :class:`ReusePolicy`."""

    def __init__(self, comm, rtol=1e-8, max_it=500, petsc_options=None, pc_reuse=0, dim=None, n_particles=None):
        self.comm = comm
        # objects told of each system: observer.assembled(diag, offdiag) before PETSc takes
        # the blocks, observer.solved(rhs, solution, iterations) after the solve (bench/ppe_replay.py)
        self.observers = []
        self.policy = ReusePolicy(pc_reuse)
        self.rows_assembled = 0      # global rows over all assembled systems (summary: rows per system)
        self.systems = 0
        self.options = ScopedOptions(solver_options(rtol, max_it, petsc_options, dim, n_particles))
        self._fresh_next = False     # the next solve builds a new KSP and preconditioner
        self.ksp = self._new_ksp()
        self.max_it = self.ksp.getTolerances()[3]   # after the options: -ksp_max_it wins
        self.A = None
        self._layout = None

    pc_reuse = property(lambda self: self.policy.pc_reuse)
    # the summary's counters
    setups = property(lambda self: self.policy.setups)
    retries = property(lambda self: self.policy.retries)
    wasted_iterations = property(lambda self: self.policy.wasted_iterations)

    # -- checkpoints (sph_petsc.io.checkpoint) -----------------------------------------
    # -- the state interface (sph_petsc.core.state) ------------------------------------
    def state(self):
        """The counters that decide the next solves (the same on every rank), under ``ppe``."""
        d = {k: getattr(self.policy, k) for k in ReusePolicy.STATE}
        d.update(rows_assembled=int(self.rows_assembled), systems=int(self.systems),
                 _layout=[int(r) for r in self._layout] if self._layout else None)
        return {"ppe": d}

    def restore(self, state, same_ranks=True):
        """Continue from :meth:`state`; the next solve builds a fresh preconditioner, as it
        does after the checkpoint in the run that wrote it (:meth:`rebuild_next`).  The row
        layout is kept only on the same rank count."""
        state, same_layout = state["ppe"], same_ranks
        for k in ReusePolicy.STATE:
            setattr(self.policy, k, state.get(k, 0))   # (a key a later version added starts at 0)
        self.rows_assembled, self.systems = state["rows_assembled"], state["systems"]
        lay = state["_layout"]
        self._layout = tuple(lay) if (lay and same_layout) else None
        self._fresh_next = True

    def rebuild_next(self):
        """Make the next solve start from a new KSP with a freshly built preconditioner
        (a checkpoint cannot store a preconditioner, so both sides of one rebuild it; the
        scheme renumbers its rows only before a rebuild)."""
        self._fresh_next = True

    def rebuild_due(self):
        """Whether the next solve builds a new preconditioner whatever its matrix (the same
        on every rank; PETSc is not asked)."""
        return self._fresh_next or self.policy.rebuild_due()

    def _new_ksp(self):
        ksp = PETSc.KSP().create(comm=self.comm)
        with self.options():
            ksp.setFromOptions()
        return ksp

    def assemble(self, indptr, cols, vals):
        """Build the distributed matrix from this rank's rows, given as CSR with global
        column numbers (split into PETSc's blocks by :func:`split_csr`); see
        :meth:`assemble_blocks`."""
        n = len(indptr) - 1
        first = exscan(self.comm, n)
        di, dj, da, oi, oj, oa = split_csr(indptr, cols, vals, first, first + n)
        return self.assemble_blocks((di, dj, da), (oi, oj, oa))

    def assemble_blocks(self, diag, offdiag):
        """Build the distributed matrix from this rank's rows split as MPIAIJ stores them:
        ``diag`` = (indptr, cols, vals) of the columns this rank owns (numbered from 0),
        ``offdiag`` the same with global columns; int32 indices, rows sorted by column.
        The arrays are handed to PETSc without a copy, and PETSc renumbers the off-diagonal
        columns in place (to its compact ghost numbering): they are the matrix's from here on.

        Without preconditioner reuse the KSP is replaced by a new one first, which frees the
        last step's BoomerAMG hierarchy and matrix before the new matrix is built: the peak
        memory then holds one system, not two (bench/profile.py).  Not ``KSPReset``: GAMG
        keeps its coarse levels through a reset, and when two steps have the same row
        layout it fails with "Cannot change local size of Amat after use".
        """
        for o in self.observers:
            o.assembled(diag, offdiag)
        if self.pc_reuse == 0:
            self.ksp.destroy()
            self.ksp = self._new_ksp()
        if self.A is not None:
            self.A.destroy()
        n = len(diag[0]) - 1
        csr = diag if self.comm.size == 1 else (diag, offdiag)
        A = PETSc.Mat().createAIJWithArrays(size=((n, None), (n, None)), csr=csr, comm=self.comm)
        A.setOption(PETSc.Mat.Option.SYMMETRIC, True)   # (created assembled)
        A.setOption(PETSc.Mat.Option.SPD, True)
        self.A = A
        rows = A.getSize()[0]
        self.rows_assembled += rows
        self.systems += 1
        return rows

    def _prepare(self):
        """The KSP for this solve, and whether it rebuilds its preconditioner."""
        layout = tuple(self.A.getOwnershipRanges())   # the same on every rank, so the choice is collective
        same_layout = layout == self._layout
        # PETSc cannot change the sizes of a set-up KSP.  KSPReset is not enough for every
        # preconditioner (GAMG keeps its coarse-level sizes: "Cannot change local size of
        # Amat after use"), so a new KSP is made from the options database; without
        # reuse assemble_blocks() has just made one, which has never been set up
        if self.pc_reuse > 0 and (not same_layout or self._fresh_next):
            self.ksp.destroy()
            self.ksp = self._new_ksp()
        self._layout = layout
        rebuild = self.policy.decide(same_layout) or self._fresh_next
        self._fresh_next = False
        return rebuild

    def _run(self, b, x, rebuild, max_it):
        """One KSP solve; the options scope only where PETSc may read options (a set-up)."""
        self.ksp.getPC().setReusePreconditioner(not rebuild)
        self.ksp.setTolerances(max_it=max_it)
        if rebuild:
            with self.options():
                self.ksp.solve(b, x)
        else:
            self.ksp.solve(b, x)
        return self.ksp.getConvergedReason(), self.ksp.getIterationNumber()

    def solve(self, rhs, guess=None):
        """Solve with the last assembled matrix from the initial guess ``guess`` (this rank's
        rows; None = zero); return (solution, iterations).

        A solve with a kept preconditioner stops at the policy's leash
        (:meth:`ReusePolicy.stale_limit`) and is then repeated with a rebuilt one.
        Raises :class:`SolverError` (on all ranks) if the KSP diverged.
        """
        A = self.A
        if A.getSize()[0] == 0:
            return np.zeros(0), 0
        rebuild = self._prepare()
        rhs = np.ascontiguousarray(rhs, dtype=np.float64)
        sol = np.zeros(len(rhs)) if guess is None else np.array(guess, dtype=np.float64)
        b = A.createVecLeft()
        b.placeArray(rhs)
        x = A.createVecRight()
        x.placeArray(sol)
        self.ksp.setInitialGuessNonzero(guess is not None)
        self.ksp.setOperators(A)
        reason, its = self._run(b, x, rebuild, self.max_it if rebuild else self.policy.stale_limit(self.max_it))
        its_fresh = its if rebuild else None
        gave_up = reason < 0 and not rebuild
        if gave_up:   # the stale preconditioner gave up at its leash: rebuild it and solve again
            sol[:] = 0.0 if guess is None else guess
            reason, its_fresh = self._run(b, x, True, self.max_it)
            its += its_fresh
        self.policy.record(rebuild, its, its_fresh, gave_up)
        b.resetArray()
        x.resetArray()
        b.destroy()
        x.destroy()
        if reason < 0:
            raise SolverError(f"PPE solve did not converge: {_REASONS.get(reason, reason)} after {its} iterations "
                              f"(residual {self.ksp.getResidualNorm():.3e})")
        for o in self.observers:
            o.solved(rhs, sol, its)
        return sol, its

    def describe(self):
        pc = self.ksp.getPC()
        return f"{self.ksp.getType()}+{pc.getType()}" + (f"/{pc.getHYPREType()}" if pc.getType() == "hypre" else "")

    def summary(self):
        """The solver's counters for summary.json."""
        return {"ppe_setups": self.setups,
                # PPE unknowns per system: without reuse, dry walls and surface particles are not rows
                "ppe_rows_mean": self.rows_assembled / max(self.systems, 1),
                "ppe_retries": self.retries, "ppe_wasted_iterations": self.wasted_iterations}

    def destroy(self):
        if self.A is not None:
            self.A.destroy()
        self.ksp.destroy()
