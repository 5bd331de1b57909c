"""A soak: the seed's slosh for 200 s on 2 ranks, straight and interrupted 10 times.

    .venv/bin/python -m bench soak [--t-end 200] [--stops 10] [--seed 3] [--ranks 2] [--out bench/results]

Three runs of ``cases/slosh.yaml`` on its defaults (its fixed dt = 1e-3 s, the
preconditioner reused: a signal's checkpoint waits for the step before the next rebuild,
``Simulation._stop_here``), without snapshots (200 s of them would be 2000 files a run):

* to a tenth of ``--t-end`` (at most 20 s), for the peak memory of a short run;
* straight to ``--t-end``;
* to ``--t-end`` under ``run_mpi.sh``, sent SIGTERM ``--stops`` times at random wall-clock
  moments (seeded) and resumed each time with ``--resume``.

It reports whether the interrupted run's final checkpoint, wall elevation and probe records
are bit-identical to the straight run's; the peak resident memory (summed over the ranks)
at 200 s against 20 s; and, at every stop, the fluid particles accounted for (n_fluid =
n_fluid_final + n_spilled) and the fluid's kernel-sum volume
(``sph_petsc.post.analysis.kernel_volume``) against the start.  Writes OUT/soak.md and .json.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import tempfile
import time

from bench.common import ROOT, parser, write_results
from sph_petsc.post.analysis import kernel_volume
from sph_petsc.io.checkpoint import Checkpoint, latest
from sph_petsc.run.runner import mpi_env, run_cli
from sph_petsc.tools.compare_runs import compare_arrays, compare_csv, final_state

CASE = os.path.join(ROOT, "cases", "slosh.yaml")


def volume_at(run_dir, path=None):
    ck = Checkpoint(path or latest(run_dir))
    x, _, _, kind, _, _ = ck.particles(None)
    case = ck.case["particles"]
    return ck.time, kernel_volume(x, kind, case["spacing"], case["spacing"] * case["h_ratio"])


def main(argv=None):
    ap = parser(__doc__)
    ap.add_argument("--t-end", type=float, default=200.0)
    ap.add_argument("--stops", type=int, default=10)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--set", dest="extra", action="append", default=[])
    args = ap.parse_args(argv)
    rng = random.Random(args.seed)
    common = ["output.snapshots=false"] + args.extra
    sets = [a for kv in common for a in ("--set", kv)]
    res = {"t_end": args.t_end, "ranks": args.ranks, "overrides": common}
    with tempfile.TemporaryDirectory() as tmp:
        short, straight, stopped = (os.path.join(tmp, n) for n in ("short", "straight", "stopped"))
        t_short = min(20.0, args.t_end / 10)
        r = run_cli([CASE, "--out", short, "--quiet", "--set", f"time.t_end={t_short}"] + sets, args.ranks)
        assert r.returncode == 0, r.stderr
        s20 = json.load(open(os.path.join(short, "summary.json")))
        t0 = time.time()
        r = run_cli([CASE, "--out", straight, "--quiet", "--set", f"time.t_end={args.t_end}"] + sets, args.ranks)
        assert r.returncode == 0, r.stderr
        straight_seconds = time.time() - t0
        s200 = json.load(open(os.path.join(straight, "summary.json")))
        print(f"straight: {straight_seconds:.0f} s", flush=True)
        # the interrupted run: SIGTERM at random moments of each segment's wall time
        segments, cmd = [], [os.path.join(ROOT, "run_mpi.sh"), "-n", str(args.ranks), CASE, "--out", stopped,
                             "--quiet", "--set", f"time.t_end={args.t_end}"] + sets
        mean_segment = straight_seconds / (args.stops + 1)
        for k in range(args.stops + 1):
            p = subprocess.Popen(cmd, cwd=ROOT, env=mpi_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 text=True, start_new_session=True)
            if k < args.stops:
                wait = rng.uniform(0.3, 1.7) * mean_segment
                try:
                    p.wait(timeout=wait)
                except subprocess.TimeoutExpired:
                    os.kill(p.pid, signal.SIGTERM)   # run_mpi.sh forwards it to the ranks
            out, err = p.communicate(timeout=3600)
            s = json.load(open(os.path.join(stopped, "summary.json")))
            t_ck, vol = volume_at(stopped)
            segments.append({"rc": p.returncode, "status": s["status"], "t": s["t_final"], "steps": s["steps"],
                             "signal_step": s.get("signal_step"),
                             "n_fluid": s["n_fluid"], "n_fluid_final": s["n_fluid_final"],
                             "n_spilled": s["n_spilled"], "checkpoint_t": t_ck, "kernel_volume": vol})
            print(segments[-1], flush=True)
            if s["status"] == "ok":
                break
            cmd = [os.path.join(ROOT, "run_mpi.sh"), "-n", str(args.ranks), "--resume", stopped, "--quiet"]
        (ca, xa), (cb, xb) = final_state(straight), final_state(stopped)
        diffs, bits = compare_arrays(xa, xb)
        csv_same = {f: compare_csv(os.path.join(straight, f), os.path.join(stopped, f))[2]
                    for f in ("wall_elevation.csv", "probes.csv")}
        first = sorted(os.listdir(os.path.join(straight, "checkpoints")))
        _, vol_end = volume_at(straight)
        from sph_petsc.config.case import load_case
        from sph_petsc.physics.geometry import counts

        case = load_case(CASE)
        vol_lattice = counts(case)[0] * case.particles.spacing ** case.dim
        res.update({"bit_identical": bits and ca.step == cb.step, "max_diffs": diffs, "csv_identical": csv_same,
                    "segments": segments, "stops": sum(1 for s in segments if s["status"] == "interrupted"),
                    "t_short": t_short, "rss_20s": s20["peak_memory_bytes"], "rss_200s": s200["peak_memory_bytes"],
                    "rss_growth": s200["peak_memory_bytes"] / s20["peak_memory_bytes"] - 1,
                    "straight_seconds": straight_seconds, "kernel_volume_end": vol_end,
                    "lattice_volume": vol_lattice, "checkpoints_kept": first})
    ok_count = all(s["n_fluid"] == s["n_fluid_final"] + s["n_spilled"] for s in res["segments"])
    vols = [s["kernel_volume"] for s in res["segments"]]
    lines = [f"Soak (bench/soak.py): `cases/slosh.yaml` to {args.t_end:g} s on {args.ranks} ranks "
             f"({' '.join(common)}), straight and stopped by SIGTERM {res['stops']} times at random moments "
             f"(seed {args.seed}), resumed each time. Version {s200.get('version')}; "
             f"`python -m bench soak --t-end {args.t_end:g} --stops {args.stops} --seed {args.seed}`"
             + "".join(f" --set {kv}" for kv in args.extra) + ".", "",
             "| check | result |", "|---|---|",
             f"| interrupted run against the straight one: final checkpoint | "
             f"{'bit-identical' if res['bit_identical'] else 'differs: ' + str(res['max_diffs'])} |",
             "| the same: wall_elevation.csv, probes.csv | "
             + ", ".join(f"{f}: {'identical' if v else 'differs'}" for f, v in res["csv_identical"].items()) + " |",
             f"| peak RSS (sum over ranks), {res['t_short']:g} s / {args.t_end:g} s | {res['rss_20s'] / 2 ** 20:.0f} / "
             f"{res['rss_200s'] / 2 ** 20:.0f} MiB: {100 * res['rss_growth']:+.1f} % |",
             f"| fluid accounted for at every stop (n_fluid = n_fluid_final + n_spilled) | "
             f"{'yes' if ok_count else 'no'} ({res['segments'][0]['n_fluid']} fluid particles, "
             f"{res['segments'][-1]['n_spilled']} spilled at the end) |",
             f"| kernel-sum volume at the stops, against the lattice's {vol_lattice:.4f} m^2 | "
             + ", ".join(f"{v / vol_lattice - 1:+.3%}" for v in vols) + " |",
             f"| straight run | {res['straight_seconds']:.0f} s |", "",
             "| segment | exit | status | t reached [s] | signal seen after step | steps | checkpoint at [s] |",
             "|---|---|---|---|---|---|---|"]
    for k, s in enumerate(res["segments"]):
        lines.append(f"| {k} | {s['rc']} | {s['status']} | {s['t']:.3f} | {s['signal_step'] or ''} | {s['steps']} | "
                     f"{s['checkpoint_t']:.3f} |")
    write_results(args.out, "soak", "\n".join(lines), json.loads(json.dumps(res, default=str)))
    return 0 if res["bit_identical"] and ok_count else 1


if __name__ == "__main__":
    raise SystemExit(main())
