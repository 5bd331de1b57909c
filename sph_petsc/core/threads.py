"""Threads within a rank: each hot kernel compiled twice, serial and Numba-parallel.

A rank normally runs one thread (``run_mpi.sh`` and the CLI set ``NUMBA_NUM_THREADS=1``),
and the cores are filled with ranks.  On a cluster node it is common to run fewer ranks
with several threads each (ranks x threads = cores); ``--threads N`` asks for that.  Only
the Numba passes over the pairs are threaded (the neighbour scan, the geometry, the
predictor, the PPE rows, the corrector, the guards); the PETSc/hypre solve and the halo
stay on one thread per rank.

A threaded kernel splits its rows into contiguous chunks (``numba.prange`` over chunks,
a plain loop over the rows of a chunk, scratch arrays per chunk).  A row's sums run over
its neighbours in the same order whatever the chunk, so the threaded kernels give the same
bits for any chunk or thread count.  They agree with the serial kernels to rounding only
(a few ulp): Numba compiles the body of a parallel loop as a function of its own, and
under ``fastmath`` the compiler may order a row's floating-point operations differently
there.  So ``--threads 1`` keeps the serial kernels and the results of earlier versions,
and a run on T > 1 threads equals the run on 1 to rounding, which then grows as any
rounding change does in a flow (``tests/test_threads.py``).  The serial kernels see one
chunk, so their loops are the original single loop.

``kernel`` keeps one source for both variants: the threaded twin is a copy of the Python
function under another qualified name, so Numba's on-disk cache keeps the two apart (the
cache is keyed by file, qualified name and line, not by ``parallel=``).
"""

import types

import numpy as np
from numba import njit
from numba.core import types as nb_types
from numba.core.typing.typeof import typeof_impl

_threads = 1
CHUNKS_PER_THREAD = 4   # a few chunks per thread even out rows of unequal cost (walls, surface)


def use(n):
    """Run the threaded kernels on ``n`` threads (1: the serial kernels)."""
    global _threads
    n = int(n)
    if n > 1:
        import numba

        if n > numba.config.NUMBA_NUM_THREADS:
            raise ValueError(f"{n} threads asked, but Numba was started with NUMBA_NUM_THREADS="
                             f"{numba.config.NUMBA_NUM_THREADS}")
        numba.set_num_threads(n)
    _threads = n


def count():
    return _threads


def n_chunks():
    return 1 if _threads == 1 else CHUNKS_PER_THREAD * _threads


class _Twin:
    def __init__(self, fn, options):
        self.py_func = fn
        self.serial = njit(**options)(fn)
        twin = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__ + "_threads", fn.__defaults__,
                                  fn.__closure__)
        twin.__qualname__ = fn.__qualname__ + "_threads"
        twin.__module__, twin.__doc__ = fn.__module__, fn.__doc__
        self.threaded = njit(parallel=True, **options)(twin)
        self.__doc__, self.__name__, self.__module__ = fn.__doc__, fn.__name__, fn.__module__
        self.__wrapped__ = fn

    def __call__(self, *args):
        """The kernel with the chunk count appended as its last argument."""
        return (self.serial if _threads == 1 else self.threaded)(*args, n_chunks())


def kernel(**options):
    """``@kernel(cache=True, ...)`` on a function whose last parameter is ``n_chunks`` and
    whose outer loop is ``for c in prange(n_chunks)`` over :func:`chunk` bounds."""
    return lambda fn: _Twin(fn, options)


@njit(cache=True, inline="always")
def chunk(c, n_chunks, n):
    """Rows ``[lo, hi)`` of chunk ``c`` of ``n_chunks`` over ``n`` rows."""
    return c * n // n_chunks, (c + 1) * n // n_chunks


def bundle(cls):
    """Register a NamedTuple class of kernel arguments (a bundle: ``sph.terms.Pairs``, ...)
    with a cached Numba type.

    Numba's dispatcher types a plain tuple or an array in C, but a named tuple goes through
    its Python ``typeof``, which builds and interns a fresh tuple type from every field's
    type: 50-200 us per bundle per call with Numba 0.56, a millisecond per step over the
    bundles of one step (measured on the seed's case, 2 ranks).  Here the type is looked up
    by a key of what decides it (each array's dtype, ndim, layout and flags, each scalar's
    Python type) and built, as Numba would (``BaseTuple.from_types``), only once per key."""
    cache = {}

    @typeof_impl.register(cls)
    def _typeof_bundle(val, c):
        key = tuple((v.dtype, v.ndim, v.flags.c_contiguous, v.flags.f_contiguous, v.flags.writeable,
                     v.flags.aligned) if isinstance(v, np.ndarray) else type(v) for v in val)
        ty = cache.get(key)
        if ty is None:
            ty = cache[key] = nb_types.BaseTuple.from_types([typeof_impl(v, c) for v in val], cls)
        return ty

    return cls
