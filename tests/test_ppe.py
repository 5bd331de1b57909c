"""The PPE solver (sph_petsc.parallel.ppe): preconditioner reuse and its rules, option precedence, the
split into MPIAIJ blocks, and BoomerAMG's defaults by dimension and size."""

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from sph_petsc.parallel.ppe import PPESolver


def laplacian_1d(n, shift, tiny=None):
    """CSR of a 1D Dirichlet Laplacian plus shift*I on n rows owned by this rank (global cols);
    row ``tiny``, if given, is the decoupled identity row 1e-10 p_tiny = b_tiny."""
    comm = MPI.COMM_WORLD
    r, p = comm.Get_rank(), comm.Get_size()
    lo, hi = r * n // p, (r + 1) * n // p
    ptr, cols, vals = [0], [], []
    for i in range(lo, hi):
        row = [(i, 1e-10)] if i == tiny else \
            [(i, 2.0 + shift)] + [(j, -1.0) for j in (i - 1, i + 1) if 0 <= j < n and j != tiny]
        cols += [c for c, _ in row]
        vals += [v for _, v in row]
        ptr.append(len(cols))
    return np.array(ptr), np.array(cols), np.array(vals), lo, hi


def test_reused_preconditioner_and_warm_start_give_the_same_solutions():
    """Across a sequence of changing SPD systems, reuse and a warm start must not change
    the converged solutions, and reuse must skip most set-ups.  The shift varies by 2 %
    between steps: with CG stopping on the true residual, 5 % took a stale preconditioner
    from 3 to 7-8 iterations on this 1D system (where AMG is nearly exact), and the
    rebuild rule (+3 iterations) fired every other step."""
    sols = {}
    for reuse, warm in ((0, False), (5, False), (5, True)):
        s = PPESolver(MPI.COMM_WORLD, rtol=1e-12, max_it=1000, pc_reuse=reuse)
        out = []
        for k in range(12):
            ptr, cols, vals, lo, hi = laplacian_1d(400, 0.01 * (1 + 0.02 * (k % 3)))
            s.assemble(ptr, cols, vals)
            x, its = s.solve(np.sin(0.05 * np.arange(lo, hi)) + 0.01 * k, out[-1] if warm and out else None)
            out.append(x)
        sols[(reuse, warm)] = np.concatenate(out)
        if reuse:
            assert s.setups <= 4
        else:
            assert s.setups == 12
        s.destroy()
    ref = sols[(0, False)]
    for key, v in sols.items():
        assert np.abs(v - ref).max() <= 1e-8 * np.abs(ref).max(), key


def test_gamg_rebuilt_every_step_with_an_unchanged_layout():
    """Rebuilding every step (pc_reuse 0) with GAMG: two systems with the same row layout but
    different couplings (so different coarse levels) must both solve.  A reset KSP kept
    GAMG's coarse levels and failed with "Cannot change local size of Amat after use"."""
    s = PPESolver(MPI.COMM_WORLD, rtol=1e-10, max_it=1000, pc_reuse=0, petsc_options={"pc_type": "gamg"})
    try:
        n = 900
        comm = MPI.COMM_WORLD
        r, p = comm.Get_rank(), comm.Get_size()
        lo, hi = r * n // p, (r + 1) * n // p
        for stride in (1, 30, 1, 30):   # a 1D chain, then a 2D-like 30 x 30 grid, in turn
            ptr, cols, vals = [0], [], []
            for i in range(lo, hi):
                nb = [j for j in (i - 1, i + 1) if 0 <= j < n]
                if stride > 1:
                    nb += [j for j in (i - stride, i + stride) if 0 <= j < n]
                cols += [i] + nb
                vals += [len(nb) + 0.01] + [-1.0] * len(nb)
                ptr.append(len(cols))
            s.assemble(np.array(ptr), np.array(cols), np.array(vals))
            x, its = s.solve(np.ones(hi - lo))
            assert s.ksp.getPC().getType() == "gamg"   # the setting under test was in force
            assert np.all(np.isfinite(x)) and its > 0
        assert s.setups == 4
    finally:
        s.destroy()


def _tiny_system(s):
    ptr, cols, vals, lo, hi = laplacian_1d(40, 0.1)
    s.assemble(ptr, cols, vals)
    s.solve(np.ones(hi - lo))


def test_solver_options_do_not_leak_between_solvers():
    """The options one solver inserts (code defaults, the case's petsc_options) are gone
    from PETSc's global database after its calls, so a second solver in the same process
    runs with its own: the first solver's pc_type once fixed every later one's."""
    from petsc4py import PETSc

    opts = PETSc.Options()
    before = opts.getAll()
    a = PPESolver(MPI.COMM_WORLD, petsc_options={"pc_type": "gamg", "pc_gamg_threshold": 0.02})
    _tiny_system(a)
    assert a.ksp.getPC().getType() == "gamg"
    assert opts.getAll() == before   # nothing left behind
    b = PPESolver(MPI.COMM_WORLD)
    _tiny_system(b)
    assert b.ksp.getPC().getType() == "hypre" and b.ksp.getPC().getHYPREType() == "boomeramg"
    assert b.ksp.getType() == "cg" and b.ksp.getNormType() == PETSc.KSP.NormType.UNPRECONDITIONED
    a.destroy()
    b.destroy()


def test_command_line_options_win_over_the_case():
    """An option already in the database (as the command line puts it there) is not
    overwritten by the case's, and stays there after the solver's calls."""
    from petsc4py import PETSc

    opts = PETSc.Options()
    assert not opts.hasName("pc_type")
    opts.setValue("pc_type", "jacobi")
    try:
        s = PPESolver(MPI.COMM_WORLD, petsc_options={"pc_type": "gamg"})
        _tiny_system(s)
        assert s.ksp.getPC().getType() == "jacobi"
        assert opts.getString("pc_type") == "jacobi"
        s.destroy()
    finally:
        opts.delValue("pc_type")


def test_split_csr_reproduces_the_rows_in_sorted_blocks():
    """The diagonal/off-diagonal split handed to PETSc without a copy: every entry lands
    in the right block with the right (local or global) column, and every row of each
    block is sorted, as MatCreateMPIAIJWithSplitArrays requires."""
    from sph_petsc.parallel.ppe import split_csr

    rng = np.random.default_rng(3)
    n, first, n_global = 60, 100, 300
    ptr, cols, vals = [0], [], []
    for i in range(n):
        c = rng.choice(n_global, size=rng.integers(0, 25), replace=False)
        cols += list(c)
        vals += list(rng.normal(size=len(c)))
        ptr.append(len(cols))
    ptr, cols, vals = np.array(ptr), np.array(cols, dtype=np.int32), np.array(vals)
    di, dj, da, oi, oj, oa = split_csr(ptr, cols, vals, first, first + n)
    for i in range(n):
        want = dict(zip(cols[ptr[i]:ptr[i + 1]], vals[ptr[i]:ptr[i + 1]]))
        d = list(zip(dj[di[i]:di[i + 1]] + first, da[di[i]:di[i + 1]]))
        o = list(zip(oj[oi[i]:oi[i + 1]], oa[oi[i]:oi[i + 1]]))
        assert all(first <= c < first + n for c, _ in d) and not any(first <= c < first + n for c, _ in o)
        assert dict(d + o) == want and len(d) + len(o) == len(want)
        assert all(np.diff([c for c, _ in d]) > 0) and all(np.diff([c for c, _ in o]) > 0)


def test_stale_preconditioner_cannot_fake_convergence():
    """Reuse a preconditioner built for a matrix with a tiny identity row on the ordinary
    Laplacian: on PETSc's preconditioned norm CG 'converged' in one iteration with a true
    residual of 100 % (the failure seen in the slosh case with a stale BoomerAMG).  The
    solver stops on the true residual, so the answer must satisfy the tolerance."""
    comm = MPI.COMM_WORLD
    n, rtol = 40, 1e-8
    s = PPESolver(comm, rtol=rtol, max_it=500, petsc_options={"pc_type": "jacobi"}, pc_reuse=10)
    ptr, cols, vals, lo, hi = laplacian_1d(n, 0.0, tiny=20)
    b = np.ones(hi - lo)
    s.assemble(ptr, cols, vals)
    s.solve(b)
    s.assemble(*laplacian_1d(n, 0.0)[:3])
    x, _ = s.solve(b)
    assert s.ksp.getPC().getType() == "jacobi" and s.ksp.getNormType() == PETSc.KSP.NormType.UNPRECONDITIONED
    xv, bv = s.A.createVecRight(), s.A.createVecLeft()
    xv.array[:] = x
    bv.array[:] = b
    res = s.A.createVecLeft()
    s.A.mult(xv, res)
    res.aypx(-1.0, bv)
    assert res.norm() <= 10 * rtol * bv.norm()
    s.destroy()


def test_stale_preconditioner_gives_up_at_a_bound_tied_to_the_fresh_count():
    """Alternate two systems with one row layout, so that every reused preconditioner is
    built for the other matrix and fails.  Each solve must cost at most the leash
    (2 n_fresh + 2) plus one fresh solve, step after step, never up to max_it.  The old
    rule stored the failed attempt's iterations in n_fresh, so the leash grew each step
    until a stale solve ran to max_it (the 200-507 iterations of the 3D dam break)."""
    comm = MPI.COMM_WORLD
    n = 200
    s = PPESolver(comm, rtol=1e-10, max_it=5000, petsc_options={"pc_type": "jacobi"}, pc_reuse=10)
    ptr, cols, vals, lo, hi = laplacian_1d(n, 0.01)
    scale = 10.0 ** (1 * np.sin(0.37 * np.arange(n)))   # D A D: Jacobi undoes D, a stale Jacobi does not
    rows = np.repeat(np.arange(lo, hi), np.diff(ptr))
    systems = [(ptr, cols, vals, lo, hi), (ptr, cols, vals * scale[rows] * scale[cols], lo, hi)]
    fresh = []
    for a in systems:   # each system's fresh iteration count, from a solver without reuse
        f = PPESolver(comm, rtol=1e-10, max_it=5000, petsc_options={"pc_type": "jacobi"}, pc_reuse=0)
        f.assemble(*a[:3])
        fresh.append(f.solve(np.ones(a[4] - a[3]))[1])
        f.destroy()
    its = []
    for k in range(40):
        a = systems[k % 2]
        s.assemble(*a[:3])
        its.append(s.solve(np.ones(a[4] - a[3]))[1])
    assert s.ksp.getPC().getType() == "jacobi"   # the setting under test was in force
    bound = 2 * max(fresh) + 2 + max(fresh)
    assert max(its) <= bound, (its, fresh)
    assert s.retries >= 5   # the stale preconditioners did fail: the leash was exercised
    assert s.retries <= 12  # and the back-off (1, 2, 4 ... steps) spaced the attempts out
    assert s.wasted_iterations <= s.retries * (2 * max(fresh) + 2)
    s.destroy()


def test_boomeramg_defaults_by_dimension_and_size():
    """The code's BoomerAMG settings follow the case's dimension and size, and the case's
    own solver.petsc_options win over them (the measurements: docs/performance.md)."""
    from sph_petsc.parallel.ppe import SMALL_2D, solver_options
    small = solver_options(1e-8, 500, None, 2, 3162)
    large = solver_options(1e-8, 500, None, 2, SMALL_2D)
    three = solver_options(1e-8, 500, None, 3, 26782)
    assert small["pc_hypre_boomeramg_coarsen_type"] == "PMIS" and small["pc_hypre_boomeramg_P_max"] == 4
    assert "pc_hypre_boomeramg_coarsen_type" not in large   # hypre's Falgout
    assert three["pc_hypre_boomeramg_coarsen_type"] == "HMIS" and three["pc_hypre_boomeramg_strong_threshold"] == 0.5
    for o in (small, large, three):
        assert o["pc_hypre_boomeramg_relax_type_down"] == "SOR/Jacobi"
        assert o["pc_hypre_boomeramg_relax_type_up"] == "backward-SOR/Jacobi"
    case = solver_options(1e-8, 500, {"pc_hypre_boomeramg_coarsen_type": "Falgout"}, 2, 3162)
    assert case["pc_hypre_boomeramg_coarsen_type"] == "Falgout"
    other = solver_options(1e-8, 500, {"pc_type": "gamg"}, 2, 3162)
    assert not any(k.startswith("pc_hypre_boomeramg") for k in other)   # only for BoomerAMG
