import time, sys, atexit
from numba.core import dispatcher
orig = dispatcher.Dispatcher.compile
rec = []
depth = [0]
def timed(self, sig):
    depth[0] += 1
    t = time.perf_counter()
    try:
        return orig(self, sig)
    finally:
        depth[0] -= 1
        pf = getattr(self, "py_func", None); rec.append((time.perf_counter() - t, depth[0], f"{getattr(pf, '__module__', None)}.{getattr(pf, '__qualname__', None)}"))
dispatcher.Dispatcher.compile = timed
def report():
    tot = sum(r[0] for r in rec if r[1] == 0)
    print(f"TOTAL top-level compile {tot:.1f}s", file=sys.stderr)
    for r in sorted(rec, reverse=True)[:30]:
        print(f"{r[0]:7.2f} d{r[1]} {r[2]}", file=sys.stderr)
atexit.register(report)
import runpy
sys.argv = ["sph_petsc"] + sys.argv[1:]
runpy.run_module("sph_petsc", run_name="__main__")
