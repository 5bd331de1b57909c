"""Compare the final states and the time series of two runs of the same case.

    python -m sph_petsc.tools.compare_runs RUN_A RUN_B

Prints, for the newest checkpoint of each run (the final state; particles matched by
their persistent id), the largest difference of position, velocity and pressure, and
whether they are equal bit for bit; then the same for every CSV time series (its rows and
times must match) and every snapshot both runs hold.  Exit code 0 when everything is
bit-identical, 1 otherwise (2 for a run directory without a checkpoint).
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from ..io.checkpoint import Checkpoint, latest

FIELDS = ("position", "velocity", "pressure")


def _by_gid(arrays):
    order = np.argsort(arrays["gid"])
    return {k: v[order] for k, v in arrays.items()}


def compare_arrays(a, b):
    """(max |a - b| over FIELDS, bit-identical?) for two dicts of arrays with gid."""
    a, b = _by_gid(a), _by_gid(b)
    if not np.array_equal(a["gid"], b["gid"]):
        return {k: np.inf for k in FIELDS}, False
    diffs = {k: float(np.max(np.abs(a[k] - b[k]))) if len(a[k]) else 0.0 for k in FIELDS}
    return diffs, all(np.array_equal(a[k], b[k]) for k in FIELDS)


def final_state(run_dir):
    path = latest(run_dir)
    if path is None:
        return None, None
    ck = Checkpoint(path)
    x, u, p, kind, gid, _ = ck.particles(None)
    return ck, {"position": x, "velocity": u, "pressure": p, "gid": gid}


def compare_csv(path_a, path_b):
    """(rows, max |difference| of the values, identical text?) of two CSV time series."""
    ta, tb = open(path_a).read(), open(path_b).read()
    a = np.loadtxt(path_a, delimiter=",", skiprows=1, ndmin=2)
    b = np.loadtxt(path_b, delimiter=",", skiprows=1, ndmin=2)
    if a.shape != b.shape or not np.array_equal(a[:, 0], b[:, 0]):
        return len(a), np.inf, False
    d = np.abs(a[:, 1:] - b[:, 1:])
    d = d[np.isfinite(d)]
    return len(a), float(d.max()) if d.size else 0.0, ta == tb


def main(argv=None):
    ap = argparse.ArgumentParser(prog="compare_runs", description=__doc__.split("\n\n")[1])
    ap.add_argument("run_a")
    ap.add_argument("run_b")
    args = ap.parse_args(argv)
    same = True
    states = [final_state(r) for r in (args.run_a, args.run_b)]
    for r, (ck, _) in zip((args.run_a, args.run_b), states):
        if ck is None:
            print(f"compare_runs: error: no checkpoint in {r}", file=sys.stderr)
            return 2
    (ca, sa), (cb, sb) = states
    diffs, bits = compare_arrays(sa, sb)
    same &= bits and ca.step == cb.step
    print(f"final state: step {ca.step} / {cb.step}, t = {ca.time:.9g} / {cb.time:.9g} s, "
          f"{len(sa['gid'])} / {len(sb['gid'])} particles")
    print("  max |difference|: " + ", ".join(f"{k} {v:.3g}" for k, v in diffs.items()) +
          ("  (bit-identical)" if bits else ""))
    for name in ("wall_elevation.csv", "probes.csv"):
        pa, pb = (os.path.join(r, name) for r in (args.run_a, args.run_b))
        if os.path.exists(pa) and os.path.exists(pb):
            rows, d, text = compare_csv(pa, pb)
            same &= text
            print(f"{name}: {rows} rows, max |difference| {d:.3g}" + ("  (identical)" if text else ""))
    snaps = [sorted(f for f in os.listdir(os.path.join(r, "snapshots")) if f.endswith(".h5"))
             if os.path.isdir(os.path.join(r, "snapshots")) else [] for r in (args.run_a, args.run_b)]
    if snaps[0] or snaps[1]:
        from ..io.output import read_snapshot

        worst, all_bits = 0.0, snaps[0] == snaps[1]
        for name in sorted(set(snaps[0]) & set(snaps[1])):
            a, b = (read_snapshot(os.path.join(r, "snapshots", name)) for r in (args.run_a, args.run_b))
            d, bits = compare_arrays({k: a[k] for k in FIELDS + ("gid",)}, {k: b[k] for k in FIELDS + ("gid",)})
            worst = max(worst, max(d.values()))
            all_bits &= bits
        same &= all_bits
        print(f"snapshots: {len(snaps[0])} / {len(snaps[1])}, max |difference| {worst:.3g}" +
              ("  (bit-identical)" if all_bits else ""))
    print("runs are bit-identical" if same else "runs differ")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
