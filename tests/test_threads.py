"""Threads within a rank (sph_petsc.core.threads): each threaded kernel gives the same result
for any split of its rows into chunks (so for any thread count), and agrees with the
serial kernel to rounding; a run on 2 threads is the run on 1 to the solver tolerance."""

import json
import os

import numpy as np
import pytest
from test_fused import DT, DX, NU, RHO, scene

from sph_petsc.sph import boundary, fused, operators as op
from sph_petsc.sph.blocks import Layout
from sph_petsc.sph.terms import Fluid, Form, Guards, Relaxation
from sph_petsc.io.checkpoint import Checkpoint, latest
from sph_petsc.sph.neighbors import NeighbourSearch, _prepare
from sph_petsc.core.threads import _Twin

from conftest import CASES, run_cli

CHUNKS = (1, 3, 8)


def flat(out):
    return [a for o in out for a in (flat(o) if isinstance(o, tuple) else [o])]


def same_for_every_split(kernel, args):
    """The threaded kernel on each chunk count: equal arrays; returns them and the serial ones."""
    outs = [kernel.threaded(*args, c) for c in CHUNKS]
    for other in outs[1:]:
        for a, b in zip(flat(outs[0]), flat(other), strict=True):
            assert np.array_equal(a, b)
    return outs[0], kernel.serial(*args, 1)


def close_to_rounding(got, ref):
    for a, b in zip(got, ref):
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        assert a.shape == b.shape
        assert np.abs(a - b).max(initial=0.0) <= 1e-12 * max(np.abs(b).max(initial=0.0), 1e-300)


def test_the_hot_kernels_are_twins():
    for k in (op._geometry, fused.predict, fused.ppe_system, fused.correct, fused.guards_and_shift):
        assert isinstance(k, _Twin)


@pytest.mark.parametrize("dim", [2, 3])
def test_threaded_kernels_are_split_independent_and_serial_to_rounding(dim):
    nb, code, n0, u, p, rng = scene(dim, seed=2)
    k, g = nb.kernel, nb.geo
    close_to_rounding(*same_for_every_split(op._geometry, (nb.x, nb.kind, *nb.csr, k.h, k.alpha, k.vol, k.eta2,
                                                             k.w_dx)))
    force = rng.normal(size=(len(nb.x), dim))
    form = Form(pressure_in_predictor=False, wall_force=True, moment=True)
    close_to_rounding(*same_for_every_split(fused.predict, (g.pairs, g.lmat, u, u, p, force, Fluid(RHO, NU), DT,
                                                             form)))
    unknown = code == boundary.UNKNOWN
    own_num = np.where(unknown, np.cumsum(unknown) - 1, -1)
    row = np.where(unknown, own_num, code)
    count = int(unknown.sum())
    grad_p = -RHO * op.pressure_acceleration(nb, p, RHO)
    args = (g.pairs, (g.lmat, g.density, g.moment), u, p, grad_p, force,
            Layout(row.astype(np.int64), own_num.astype(np.int64), 0.0, -p, count // 3, 2 * count // 3),
            Fluid(RHO, NU), Relaxation(20.0, 0.01, n0), DT, form)
    (di, dj, da), (oi, oj, oa), rhs = same_for_every_split(fused.ppe_system, args)[0]
    ref = fused.ppe_system.serial(*args, 1)
    assert np.array_equal(di, ref[0][0]) and np.array_equal(dj, ref[0][1])
    assert np.array_equal(oi, ref[1][0]) and np.array_equal(oj, ref[1][1]) and len(oj) > 0
    close_to_rounding((da, oa, rhs), (ref[0][2], ref[1][2], ref[2]))
    close_to_rounding(*same_for_every_split(fused.correct, (g.pairs, g.lmat, p, u, RHO, DT)))
    guarded, serial = same_for_every_split(fused.guards_and_shift, (g.pairs, 20 * u, code == boundary.DIRICHLET,
                                                                    g.grad_c, Guards(0.95 * DX, 0.2, 0.95 * DX, k.h,
                                                                                     2.0), DT))
    assert guarded[2] == serial[2] > 0 and guarded[3] == serial[3] > 0   # collisions, wall contacts
    close_to_rounding(guarded[:2], serial[:2])


@pytest.mark.parametrize("dim", [2, 3])
def test_threaded_neighbour_scan_is_the_serial_one(dim):
    rng = np.random.default_rng(dim)
    x = rng.uniform(0, 0.2 if dim == 2 else 0.08, (3000, dim))
    pid = rng.permutation(len(x))
    search = NeighbourSearch(0.024)
    ref = search(x, 2500, pid)
    for n_chunks in CHUNKS:
        for capacity in (0, 10 ** 7):   # too small a first buffer retries; a large one is used as is
            s = NeighbourSearch(0.024)
            s._capacity = capacity
            indptr = np.zeros(2501, dtype=np.int64)
            lo_cell, ncell, start, order, xs = _prepare(x, pid, 0.024)
            indices = s._threaded((x, xs, 2500, lo_cell, 0.024, ncell, start, order, 0.024 ** 2), 2500, indptr,
                                  n_chunks)
            assert np.array_equal(indptr, ref[0]) and np.array_equal(indices, ref[1])


@pytest.mark.serial_only
def test_a_run_on_two_threads_is_the_run_on_one(tmp_path):
    runs = {}
    for threads in (1, 2):
        out = str(tmp_path / f"t{threads}")
        r = run_cli([os.path.join(CASES, "slosh.yaml"), "--out", out, "--quiet", "--threads", str(threads),
                     "--set", "time.t_end=0.05", "--set", "output.snapshots=false"])
        assert r.returncode == 0, r.stderr
        with open(os.path.join(out, "summary.json")) as fh:
            assert json.load(fh)["threads"] == threads   # the setting was in force
        ck = Checkpoint(latest(out))
        runs[threads] = ck.rows(None, "gid", "position", "velocity", "pressure")
    (g1, x1, u1, p1), (g2, x2, u2, p2) = runs[1], runs[2]
    a, b = np.argsort(g1), np.argsort(g2)
    assert np.array_equal(g1[a], g2[b])
    # rounding, amplified only by where CG stops (rtol 1e-8): as between two rank counts
    assert np.abs(x1[a] - x2[b]).max() <= 1e-9 * DX
    assert np.abs(u1[a] - u2[b]).max() <= 1e-6 * np.abs(u1).max()
    assert np.abs(p1[a] - p2[b]).max() <= 1e-6 * np.abs(p1).max()


@pytest.mark.serial_only
def test_a_thread_count_beyond_the_cores_is_a_one_line_error(tmp_path):
    r = run_cli([os.path.join(CASES, "slosh.yaml"), "--out", str(tmp_path / "x"), "--threads", "999"])
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "--threads 999" in r.stderr
    assert not os.path.exists(tmp_path / "x")


def test_a_bundles_cached_type_is_the_type_numba_would_give():
    """core.threads.bundle: a kernel-argument named tuple is typed from a cache keyed by its
    fields' dtypes, layouts and flags, and the type is Numba's own (so the compiled kernels
    match); another layout or dtype is another type."""
    import numba
    from numba.core import types as nb_types

    from sph_petsc.sph.terms import Fluid, Pairs

    x = np.zeros((5, 2))
    pr = Pairs(x, np.zeros(5, np.int8), 5, np.zeros(6, np.int64), np.zeros(7, np.int32), np.zeros(7), np.zeros(7),
               np.zeros(7), 1e-4)
    want = nb_types.BaseTuple.from_types([numba.typeof(v) for v in pr], Pairs)
    assert numba.typeof(pr) == want and numba.typeof(pr) is numba.typeof(pr)
    other = pr._replace(x=np.zeros((5, 4))[:, ::2])   # a strided x: layout A
    assert numba.typeof(other) != want and numba.typeof(other).types[0].layout == "A"
    assert numba.typeof(Fluid(1000.0, 1e-6)) == nb_types.NamedUniTuple(nb_types.float64, 2, Fluid)
