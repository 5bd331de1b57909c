"""Each rank's phase times and particle counts at the end of a two-rank run (issue 35 item 3).

    .venv/bin/python bench/results/issue35/rank_balance.py OUT [--set KEY=VALUE ...]

Runs cases/dam_break_3d.yaml (4 cm) on 2 ranks to t = 1.5 s (output.checkpoint_interval at the
end) unless OUT already holds a run, then prints each rank's phases from the last checkpoint
(the phase timers' state is every rank's) and its owned fluid and wall particles."""
import json
import sys

import numpy as np

from sph_petsc.core.particles import FLUID
from sph_petsc.io.checkpoint import Checkpoint, latest
from sph_petsc.run.runner import run_case

out = sys.argv[1]
sets = ["time.t_end=1.5", "output.snapshots=false"] + [a.split("=", 1)[1] if a.startswith("--set=") else a
                                                        for a in sys.argv[2:] if a != "--set"]
try:
    ck = Checkpoint(latest(out))
except Exception:
    s = run_case("dam_break_3d.yaml", out, sets, 2)
    print(s["status"], s["steps"], "steps", "wall %.1f s" % s["wall_seconds"], "version", s["version"])
    ck = Checkpoint(latest(out))


def find(d):
    if isinstance(d, dict):
        if "phase_seconds" in d and isinstance(d["phase_seconds"], list):
            return d["phase_seconds"]
        for v in d.values():
            r = find(v)
            if r is not None:
                return r
    return None


phases = find(ck.state)
kinds = [ck.rows(r, "kind") for r in range(len(phases))]
kinds = [k[0] if isinstance(k, (list, tuple)) else k for k in kinds]
names = list(phases[0])
print("| rank | fluid | wall | " + " | ".join(names) + " | sum | sum without halo, ppe_solve |")
print("|---" * (len(names) + 5) + "|")
for r, ph in enumerate(phases):
    k = np.asarray(kinds[r])
    tot = sum(ph.values())
    busy = tot - ph["halo"] - ph["ppe_solve"]
    print(f"| {r} | {int((k == FLUID).sum())} | {int((k != FLUID).sum())} | " + " | ".join(f"{ph[n]:.2f}" for n in names)
          + f" | {tot:.2f} | {busy:.2f} |")
