"""Speed against a peer code on the same dam breaks, measured in one run.

    .venv/bin/python -m bench peers [--scenes 2d 3d] [--t3d 0.6] [--dx2d 0.005] [--out bench/results]

The peer is SPlisHSPlasH's DFSPH (Bender & Koschier 2015, divergence-free SPH, adaptive
CFL step; ``pip install pysplishsplash==2.19.0``, a single-precision build, 2 OpenMP
threads).  It is installed, if missing, into a venv outside the repository
(``$SPH_PEERS_VENV``, default ``~/.cache/sph_petsc/peers-venv``).  Its import needs
``LD_PRELOAD=/lib/x86_64-linux-gnu/libGLdispatch.so.0`` on this machine, its scene paths
must be absolute, and it is driven by ``base.setTimeStepCB(cb); base.runSimulation()``.

Scenes, built from our case files so that both codes see the same geometry, spacing
(particle radius dx/2) and duration:

* ``2d``: ``cases/dam_break_2d.yaml`` (Martin & Moyce, a = 0.1 m), to 0.25 s;
  front error = RMS of Z - Z_exp against ``bench/data/dambreak2d_martin_moyce1952_front.csv``,
  with the same front definition for both codes (``sph_petsc.sph.probes.surge_front``: the far
  edge of the furthest column at least 2 dx deep);
* ``3d``: ``cases/dam_break_3d.yaml`` (SPHERIC Test 2 at 4 cm, the box obstacle), to
  ``--t3d`` seconds.

sph_petsc runs on 2 MPI ranks with ``time.dt: auto``; the two codes run one after the
other, never at once.  The measure is wall time per simulated second of the time loop
(our ``wall_seconds``: after start-up and JIT warm-up; the peer's: from its first time step
to its last, which leaves out its scene set-up and the volume maps that it builds lazily
inside ``runSimulation``, 42 s for the 2D scene at 5 mm), and the ratio ours / peer.  Prints a markdown table and
writes ``OUT/peers.md`` and ``OUT/peers.json``.  The peer runs in the measure of our run of the
scene, right after it (the study's jobs stay one at a time).
"""

import json
import math
import os
import subprocess
import sys
import tempfile

import numpy as np

from bench.accuracy import DATA
from bench.common import phase_table
from bench.study import Column, Study, Variant, cell, key, public
from sph_petsc.config.case import load_case
from sph_petsc.post.analysis import front_record, record_error, reference_points, summary
from sph_petsc.run.runner import CASES
from sph_petsc.sph.probes import surge_front

PEER = "pysplishsplash==2.19.0"
VENV = os.environ.get("SPH_PEERS_VENV", os.path.expanduser("~/.cache/sph_petsc/peers-venv"))
PRELOAD = "/lib/x86_64-linux-gnu/libGLdispatch.so.0"

CUBE = """v -0.5 -0.5 -0.5\nv 0.5 -0.5 -0.5\nv 0.5 0.5 -0.5\nv -0.5 0.5 -0.5
v -0.5 -0.5 0.5\nv 0.5 -0.5 0.5\nv 0.5 0.5 0.5\nv -0.5 0.5 0.5
f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 4 8 7\nf 4 7 3\nf 1 5 8\nf 1 8 4\nf 2 3 7\nf 2 7 6
"""

# runs inside the peer's venv: the scene, a callback that samples the fluid at output times
DRIVER = r"""
import json, sys, time
import numpy as np
import pysplishsplash as sph
scene, out, every = sys.argv[1], sys.argv[2], float(sys.argv[3])
base = sph.Exec.SimulatorBase()
base.init(useGui=False, sceneFile=scene, outputDir=out + "/peer_out")
state = {"steps": 0, "next": 0.0, "t": [], "x": [], "first": None, "last": None}
def sample():
    fm = sph.Simulation.getCurrent().getFluidModel(0)
    n = fm.numActiveParticles()
    state["x"].append(np.array([fm.getPosition(i) for i in range(n)]).tolist())
def cb():
    state["steps"] += 1
    t = sph.TimeManager.getCurrent().getTime()
    now = (time.perf_counter(), t)
    if state["first"] is None:   # the volume maps are built lazily, before the first step
        state["first"] = now
    state["last"] = now
    if every > 0 and t >= state["next"]:
        state["t"].append(t)
        sample()
        state["next"] += every
base.setTimeStepCB(cb)
base.initSimulation()
t0 = time.perf_counter()
base.runSimulation()
wall = time.perf_counter() - t0
fm = sph.Simulation.getCurrent().getFluidModel(0)
(w0, t0s), (w1, t1s) = state["first"], state["last"]
res = {"wall_seconds": w1 - w0, "sim_span": t1s - t0s, "setup_seconds": w0 - t0, "run_seconds": wall,
       "t_final": sph.TimeManager.getCurrent().getTime(), "steps": state["steps"],
       "n_fluid": fm.numActiveParticles(), "front_t": state["t"], "samples": state["x"]}
json.dump(res, open(out + "/peer.json", "w"))
base.cleanup()
"""


def ensure_peer():
    """The peer's interpreter, installing it into the venv if missing."""
    py = os.path.join(VENV, "bin", "python")
    if os.path.exists(py) and subprocess.run([py, "-c", "import importlib.util as u; "
                                              "assert u.find_spec('pysplishsplash')"]).returncode == 0:
        return py
    print(f"installing {PEER} into {VENV}", file=sys.stderr)
    # the wheels are for CPython 3.11: the PATH python3 (not Debian's /usr/bin/python3, 3.11 too but without pip)
    subprocess.run(["python3", "-m", "venv", VENV], check=True)
    subprocess.run([py, "-m", "pip", "install", "-q", PEER], check=True)
    return py


def peer_scene(case, t_end, path_obj):
    """A SPlisHSPlasH scene of our case: y is up there, so (x, y, z)_ours -> (x, z, y)_peer."""
    dim, dx = case.dim, case.particles.spacing
    size = list(case.tank.size)
    L, H = size[0], size[-1]
    W = size[1] if dim == 3 else dx
    def box(lo, hi, depth=dx):   # ours -> peer: translation (centre) and scale; 2D: the plane z = 0
        lo3 = [lo[0], lo[-1], lo[1] if dim == 3 else -depth]
        hi3 = [hi[0], hi[-1], hi[1] if dim == 3 else depth]
        return [0.5 * (a + b) for a, b in zip(lo3, hi3)], [b - a for a, b in zip(lo3, hi3)]
    # volume maps at one cell per spacing; in 2D the map's z resolution is the peer's own 2D
    # example's (DamBreakModel_2D.json: 20), the plane being z = 0
    res = lambda s: [max(10, int(math.ceil(v / dx))) for v in s[:2]] + \
        ([max(10, int(math.ceil(s[2] / dx)))] if dim == 3 else [20])
    # SPlisHSPlasH's volume-map boundary holds the fluid about one spacing from its faces (its
    # own examples start the water 1.5 spacings away); our lattice starts half a spacing from
    # the face, and in the peer that squeezes the first layer: the 2D column blew up in the
    # first steps and the 3D run crawled at 0.35 ms steps.  So the peer's solid faces are set
    # half a spacing back from ours (tank walls out, structures in), and both codes hold the
    # same particles, each at its own rest distance from the walls.
    g = 0.5 * dx
    t_c, t_s = box([-g] * dim, [v + g for v in size], depth=L)   # 2D: no z faces near the plane
    bodies = [{"geometryFile": path_obj, "translation": t_c, "scale": t_s, "isDynamic": False, "isWall": True,
               "mapInvert": True, "mapThickness": 0.0, "mapResolution": res(t_s)}]
    for st in case.structures:
        if st.type == "box":
            lo = [a + g if a > 0.0 else a for a in st.lo]   # a face on the floor stays on it
            hi = [b - g for b in st.hi]
            c, s = box(lo, hi, depth=L)
            bodies.append({"geometryFile": path_obj, "translation": c, "scale": s, "isDynamic": False,
                           "isWall": False, "mapThickness": 0.0, "mapResolution": res(s)})
    length = case.fill.length or L
    # SPlisHSPlasH fills a block with round(extent / dx) - 1 particles a direction, so the
    # block is one spacing larger than the water: the same lattice as ours (2D: z is ignored)
    f_lo, f_hi = box([0.0] * dim, [length] + ([W] if dim == 3 else []) + [case.fill.depth], depth=0.5 * L)
    start = [c - 0.5 * s - 0.5 * dx for c, s in zip(f_lo, f_hi)]
    end = [c + 0.5 * s + 0.5 * dx for c, s in zip(f_lo, f_hi)]
    # solver settings: the peer's own dam-break examples (data/Scenes/DamBreakModel.json and
    # DamBreakModel_2D.json of 2.19.0): CFL factor 1, steps of at most 5 ms, DFSPH density
    # error 0.05 % (3D) / 0.1 % (2D) and divergence error 0.1 %.  Since 2.x the solver and
    # viscosity parameters live in their namespaces ("DFSPH", "Standard viscosity"); at the
    # top level they are ignored silently.
    return {"Configuration": {"particleRadius": 0.5 * dx, "sim2D": dim == 2, "simulationMethod": 4,
                              "gravitation": [0.0, -case.fluid.gravity, 0.0], "cflMethod": 1, "cflFactor": 1,
                              "cflMaxTimeStepSize": 0.005, "boundaryHandlingMethod": 2, "stopAt": t_end,
                              "DFSPH": {"minIterations": 2, "maxIterations": 100,
                                        "maxError": 0.05 if dim == 3 else 0.1, "maxIterationsV": 100,
                                        "maxErrorV": 0.1, "enableDivergenceSolver": True}},
            "Materials": [{"id": "Fluid", "density0": case.fluid.density, "viscosityMethod": 1,
                           "Standard viscosity": {"viscosity": case.fluid.viscosity}}],
            "RigidBodies": bodies,
            "FluidBlocks": [{"id": "Fluid", "denseMode": 0, "start": start, "end": end, "translation": [0.0, 0.0, 0.0],
                             "scale": [1.0, 1.0, 1.0]}]}


def run_peer(case, t_end, every, tmp):
    py = ensure_peer()
    obj = os.path.join(tmp, "cube.obj")
    with open(obj, "w") as fh:
        fh.write(CUBE)
    scene = os.path.join(tmp, "scene.json")
    with open(scene, "w") as fh:
        json.dump(peer_scene(case, t_end, obj), fh)
    drv = os.path.join(tmp, "driver.py")
    with open(drv, "w") as fh:
        fh.write(DRIVER)
    env = dict(os.environ, LD_PRELOAD=PRELOAD, OMP_NUM_THREADS="2")
    proc = subprocess.run([py, drv, scene, tmp, str(every)], env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        return {"status": f"failed (exit {proc.returncode}): {proc.stderr.strip()[-200:]}"}
    with open(os.path.join(tmp, "peer.json")) as fh:
        r = json.load(fh)
    r["status"] = "ok"
    # peer (x, y up, z) -> ours (x, [y,] z)
    r["fronts"] = [surge_front(np.array(s)[:, [0, 1]] if case.dim == 2 else np.array(s)[:, [0, 2, 1]],
                               case.particles.spacing) for s in r.pop("samples")]
    return r


SCENES = {   # case file, simulated time, overrides, front sampling interval
    "2d": ("dam_break_2d.yaml", lambda a: a.t2d, lambda a: [f"particles.spacing={a.dx2d}", f"time.t_end={a.t2d}",
                                                            "time.output_interval=0.005"], 0.005),
    "3d": ("dam_break_3d.yaml", lambda a: a.t3d, lambda a: [f"time.t_end={a.t3d}", "time.output_interval=0",
                                                            "output.snapshots=false"], 0.0),
}


def against_peer(scene):
    """Ours (the run just made): its wall time per simulated second and front error; then the
    peer on the same scene, one code after the other (:func:`run_peer`)."""
    case_file, t_end, over, every = SCENES[scene]

    def measure(run_dir, args):
        case = load_case(os.path.join(CASES, case_file), over(args))
        ours = {"wall_per_sim_second": summary(run_dir)["wall_seconds"] / summary(run_dir)["t_final"]}
        if scene == "2d":
            ours["front_rms"] = record_error(*reference_points(DATA), *front_record(run_dir, case.particles.spacing, 0.1, 9.81))
        with tempfile.TemporaryDirectory() as tmp:
            peer = run_peer(case, t_end(args), every, tmp)
        if peer["status"] == "ok" and peer.get("t_final"):
            # the peer's time loop is timed from its first step to its last (its volume
            # maps, built lazily before the first step, are set-up, like our warm-up)
            peer["wall_per_sim_second"] = peer["wall_seconds"] / peer.get("sim_span", peer["t_final"])
            if scene == "2d" and peer["fronts"]:
                peer["front_rms"] = record_error(*reference_points(DATA), np.array(peer["front_t"]) * math.sqrt(2 * 9.81 / 0.1),
                                                 np.array(peer["fronts"]) / 0.1)
        return dict(ours, peer=peer, ratio=ours["wall_per_sim_second"] / peer.get("wall_per_sim_second", float("nan")),
                    dx=case.particles.spacing, t_end=t_end(args))
    return measure


def show(v, fmt):
    return fmt % v if isinstance(v, (int, float)) and v == v else "-"


def both(header, name, fmt):
    """Ours / the peer's ``name``."""
    return Column(header, lambda s: f"{show(s.get(name), fmt)} / {show(s['peer'].get(name), fmt)}")


STUDY = Study(
    name="peers", doc=__doc__, case=None, lead=False, phases=False,
    variants=lambda a: [Variant(sc, SCENES[sc][2](a), a.ranks, case=SCENES[sc][0], measure=against_peer(sc))
                        for sc in a.scenes],
    options=[(("--scenes",), dict(nargs="+", default=["2d", "3d"], choices=list(SCENES))),
             (("--dx2d",), dict(type=float, default=0.005)), (("--t2d",), dict(type=float, default=0.25)),
             (("--t3d",), dict(type=float, default=0.6)), (("--ranks",), dict(type=int, default=2))],
    title=lambda a, runs: f"sph_petsc {next((s[0].get('version') for s in runs.values() if s[0].get('version')), '?')}, "
                          "2 ranks, against SPlisHSPlasH DFSPH (2 OpenMP threads):",
    footer=lambda m, a: ["Ours, " + phase_table([(sc, s and public(s)) for sc, s in m.items()])], footer_all=False,
    columns=[cell("label", "scene"), key("dx", "dx [m]"), key("t_end", "simulated [s]"),
             Column("fluid particles (ours / DFSPH)", lambda s: f"{s['n_fluid']} / {s.get('peer', {}).get('n_fluid', '-')}"),
             Column("status", lambda s: f"{s['status'][:40]} / {s.get('peer', {}).get('status', 'not run')[:40]}"),
             both("steps", "steps", "%d"), both("wall s per simulated s", "wall_per_sim_second", "%.1f"),
             Column("ratio ours/DFSPH", lambda s: show(s["ratio"], "%.1f")),
             both("front RMS in Z (ours / DFSPH)", "front_rms", "%.3f")])
main = STUDY.main

if __name__ == "__main__":
    main()
