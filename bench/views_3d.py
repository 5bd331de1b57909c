"""Side and top views of a 3D run's fluid at chosen times, coloured by speed.

    .venv/bin/python bench/views_3d.py RUN_DIR --times 0.4 0.8 1.6 3 6 --out FIG.png

Reads the run's HDF5 snapshots (the one nearest each time), draws the fluid particles seen
from the side (x-z) and from above (x-y), and outlines the box structures of the case.
"""

import argparse
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
from sph_petsc.config import case_from_dict  # noqa: E402
from sph_petsc.output import read_snapshot  # noqa: E402
from sph_petsc.plot import load_run, snapshot_times  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run")
    ap.add_argument("--times", type=float, nargs="+", required=True)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    summary, _, _, files = load_run(args.run)
    case = case_from_dict(summary["config"])
    times = snapshot_times(files)
    L, W, H = case.tank.size
    fig, axes = plt.subplots(len(args.times), 2, figsize=(11, 1.9 * len(args.times)), squeeze=False,
                             gridspec_kw={"width_ratios": [L / H, L / W]})
    for row, t in zip(axes, args.times):
        d = read_snapshot(files[int(np.argmin(np.abs(times - t)))])
        fluid = d["kind"] == 0
        x, speed = d["position"][fluid], np.linalg.norm(d["velocity"][fluid], axis=1)
        for ax, (a, b), (la, lb) in zip(row, [(0, 2), (0, 1)], [(L, H * 0.6), (L, W)]):
            order = np.argsort(x[:, 3 - a - b])   # along the axis not drawn (y side-on, z from above)
            sc = ax.scatter(x[order, a], x[order, b], c=speed[order], s=1.0, cmap="viridis", vmin=0, vmax=4,
                            linewidths=0)
            for st in case.structures:
                if st.type == "box":
                    ax.add_patch(Rectangle((st.lo[a], st.lo[b]), st.hi[a] - st.lo[a], st.hi[b] - st.lo[b],
                                           fill=False, ec="r", lw=1))
            ax.set_xlim(0, la)
            ax.set_ylim(0, lb)
            ax.set_aspect("equal")
            ax.tick_params(labelsize=7)
        row[0].set_ylabel(f"t = {float(d['time']):.2f} s", fontsize=8)
    axes[0, 0].set_title("side view (x, z)", fontsize=9)
    axes[0, 1].set_title("top view (x, y)", fontsize=9)
    fig.colorbar(sc, ax=axes, shrink=0.5, label="speed [m/s]")
    fig.savefig(args.out, dpi=110)
    print(args.out)


if __name__ == "__main__":
    main()
