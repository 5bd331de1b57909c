"""Figures of a run (matplotlib, files only, no screen needed).

    python -m sph_petsc.plot RUN_DIR [--out DIR] [--window 10 20] [--every 0.2] [--panels 6]
                             [--times T ...] [--no-gif]
    python -m sph_petsc.plot --compare RUN_DIR [RUN_DIR ...] [--out DIR] [--window 10 20]

For one run (files in ``RUN_DIR/figures`` unless ``--out``):

* ``snapshots_pressure.png``: the paper's Fig. 2 layout: particles coloured by pressure at
  the snapshot of highest wall elevation inside the steady-state window (default 10-20 s;
  the second half of a shorter run; early enough for all panels), then every ``--every``
  seconds;
* ``snapshots_velocity.png``: velocity vectors at the same instants (the paper's Fig. 3);
* ``wall_elevation.png``: the elevation at both end walls against time;
* ``probes.png``: the wave gauges and pressure probes, when the case had any;
* ``animation.gif``: every snapshot (at most 200 frames), coloured by pressure;

and for a 3D run, instead of the 2D snapshot panels and animation (the seed's Fig. 4):

* ``views_3d.png``: the fluid at ``--times`` (default 0.4, 0.6, 1.0, 1.6, 3 and 6 s, the
  ones the run reached) in a perspective view, from the side (x-z) and from above (x-y),
  coloured by speed, with the box structures outlined;
* ``animation.gif``: the side and top views of the snapshots (at most 80 frames).

``--compare`` overlays the left-wall elevation of several runs (``compare_elevation.png``)
and writes ``compare.md``, a table of the maximum rise at each wall inside the window.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import sys

import numpy as np

from .core.particles import FLUID


def _mpl():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def load_run(run_dir):
    """summary, elevation (t, left, right), probes (header, array) and snapshot list of a run."""
    with open(os.path.join(run_dir, "summary.json")) as fh:
        summary = json.load(fh)
    elev = np.loadtxt(os.path.join(run_dir, "wall_elevation.csv"), delimiter=",", skiprows=1, ndmin=2)
    probes = None
    path = os.path.join(run_dir, "probes.csv")
    if os.path.exists(path):
        with open(path) as fh:
            header = fh.readline().strip().split(",")
        probes = (header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2))
    snaps = sorted(glob.glob(os.path.join(run_dir, "snapshots", "snap_*.h5")))
    return summary, elev, probes, snaps


def snapshot_times(snaps):
    import h5py

    times = []
    for s in snaps:
        with h5py.File(s, "r") as f:
            times.append(float(f.attrs["time"]))
    return np.array(times)


def window(t_final, win):
    """The steady-state window, clipped to the run: (a, b); the second half if it is too short."""
    a, b = win
    if t_final < a + 1e-9:
        return 0.5 * t_final, t_final
    return a, min(b, t_final)


def peak_instant(elev, a, b):
    """Time of the highest wall elevation (either wall) inside [a, b]."""
    t = elev[:, 0]
    m = (t >= a) & (t <= b)
    if not m.any():
        m = np.ones(len(t), dtype=bool)
    e = np.maximum(elev[:, 1], elev[:, 2])
    k = np.nonzero(m)[0][np.argmax(e[m])]
    return float(t[k])


def _read(path):
    from .io.output import read_snapshot

    return read_snapshot(path)


def _frame(ax, d, size, what, vmin, vmax, quiver_step=2, lab=False):
    """One 2D panel; ``lab``: at the lab-frame positions of a moving tank (the velocities
    stay the tank frame's)."""
    x, kind = (d["lab_position"] if lab and "lab_position" in d else d["position"]), d["kind"]
    fluid = kind == FLUID
    ax.scatter(x[~fluid, 0], x[~fluid, -1], s=1.5, c="0.55", marker="s", linewidths=0)
    if what == "pressure":
        sc = ax.scatter(x[fluid, 0], x[fluid, -1], s=2.5, c=d["pressure"][fluid], cmap="viridis",
                        vmin=vmin, vmax=vmax, linewidths=0)
    else:
        u = d["velocity"][fluid][::quiver_step]
        xf = x[fluid][::quiver_step]
        sc = ax.quiver(xf[:, 0], xf[:, -1], u[:, 0], u[:, -1], np.hypot(u[:, 0], u[:, -1]), cmap="plasma",
                       angles="xy", scale_units="xy", scale=vmax, width=0.002)
    ax.set_aspect("equal")
    if lab:
        ax.set_xlim(x[:, 0].min() - 0.03, x[:, 0].max() + 0.03)
        ax.set_ylim(x[:, -1].min() - 0.03, min(x[:, -1].max(), x[:, -1].min() + 0.6) + 0.03)
    else:
        ax.set_xlim(-0.03, size[0] + 0.03)
        ax.set_ylim(-0.03, min(size[-1], 0.6) + 0.03)
    ax.set_title(f"t = {d['time']:.2f} s" + (" (lab frame)" if lab else ""), fontsize=9)
    return sc


def _boxes(case):
    return [st for st in case["structures"] if st["type"] == "box"]


def _view(ax, x, speed, case, axes_ab, vmax):
    """One projection of a 3D run's fluid: axes (a, b) drawn, sorted along the third so
    that the nearer particles are drawn last."""
    from matplotlib.patches import Rectangle

    a, b = axes_ab
    size = case["tank"]["size"]
    order = np.argsort(x[:, 3 - a - b] if b == 1 else -x[:, 1])
    sc = ax.scatter(x[order, a], x[order, b], c=speed[order], s=0.8, cmap="viridis", vmin=0, vmax=vmax,
                    linewidths=0)
    for st in _boxes(case):
        ax.add_patch(Rectangle((st["lo"][a], st["lo"][b]), st["hi"][a] - st["lo"][a], st["hi"][b] - st["lo"][b],
                               fill=False, ec="r", lw=1))
    ax.set_xlim(0, size[a])
    ax.set_ylim(0, size[b] * (0.6 if b == 2 else 1.0))
    ax.set_aspect("equal")
    ax.tick_params(labelsize=6)
    return sc


def _perspective(ax, x, speed, case, vmax, max_points=60000):
    size = case["tank"]["size"]
    step = max(1, int(np.ceil(len(x) / max_points)))
    xs, sp = x[::step], speed[::step]
    ax.scatter(xs[:, 0], xs[:, 1], xs[:, 2], c=sp, s=0.4, cmap="viridis", vmin=0, vmax=vmax, linewidths=0,
               depthshade=False)
    for st in _boxes(case):   # the box's edges
        lo, hi = np.asarray(st["lo"]), np.asarray(st["hi"])
        for d in range(3):
            for c in np.ndindex(2, 2):
                p0 = np.where(np.arange(3) == d, lo, 0.0)
                others = [k for k in range(3) if k != d]
                for k, bit in zip(others, c):
                    p0[k] = hi[k] if bit else lo[k]
                p1 = p0.copy()
                p1[d] = hi[d]
                ax.plot(*zip(p0, p1), color="r", lw=0.8)
    ax.set_xlim(0, size[0])
    ax.set_ylim(0, size[1])
    ax.set_zlim(0, 0.6 * size[2])
    ax.set_box_aspect((size[0], size[1], 0.6 * size[2]), zoom=1.0)
    ax.view_init(elev=28, azim=-60)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_zticks([])
    ax.set_axis_off()


def views_3d(run_dir, out, times=(0.4, 0.6, 1.0, 1.6, 3.0, 6.0), vmax=4.0):
    """The seed's Fig. 4 for a 3D run: perspective, side and top views at ``times``."""
    plt = _mpl()
    summary, _, _, snaps = load_run(run_dir)
    case = summary["config"]
    size = case["tank"]["size"]
    snap_t = snapshot_times(snaps)
    picks = sorted({int(np.argmin(np.abs(snap_t - t))) for t in times if t <= snap_t[-1] + 1e-9}) or [len(snaps) - 1]
    fig = plt.figure(figsize=(13, 1.55 * len(picks) + 0.7))
    grid = fig.add_gridspec(len(picks), 3, width_ratios=[1.2, 1.0, 1.0], left=0.0, right=0.9, top=0.93,
                            bottom=0.04, wspace=0.12, hspace=0.3)
    sc = None
    for row, k in enumerate(picks):
        d = _read(snaps[k])
        fluid = d["kind"] == FLUID
        x, speed = d["position"][fluid], np.linalg.norm(d["velocity"][fluid], axis=1)
        ax3 = fig.add_subplot(grid[row, 0], projection="3d")
        _perspective(ax3, x, speed, case, vmax)
        ax3.set_title(f"t = {float(d['time']):.2f} s", fontsize=8)
        sc = _view(fig.add_subplot(grid[row, 1]), x, speed, case, (0, 2), vmax)
        _view(fig.add_subplot(grid[row, 2]), x, speed, case, (0, 1), vmax)
    fig.axes[1].set_title("side view (x, z)", fontsize=8)
    fig.axes[2].set_title("top view (x, y)", fontsize=8)
    fig.colorbar(sc, cax=fig.add_axes([0.92, 0.25, 0.012, 0.5]), label="speed |u| [m/s]")
    fig.suptitle(f"{summary['case']}: fluid particles coloured by speed; box outlined in red "
                 f"(tank {size[0]:g} x {size[1]:g} x {size[2]:g} m)", fontsize=9)
    path = os.path.join(out, "views_3d.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def animation_3d(run_dir, out, vmax=4.0, max_frames=80):
    """Side and top views of every snapshot of a 3D run as a GIF."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    plt = _mpl()
    summary, _, _, snaps = load_run(run_dir)
    case = summary["config"]
    frames = snaps[::max(1, int(np.ceil(len(snaps) / max_frames)))]
    size = case["tank"]["size"]
    fig, axes = plt.subplots(2, 1, figsize=(7, 2.0 + 7 * (0.6 * size[2] + size[1]) / size[0]))

    def draw(k):
        d = _read(frames[k])
        fluid = d["kind"] == FLUID
        x, speed = d["position"][fluid], np.linalg.norm(d["velocity"][fluid], axis=1)
        for ax in axes:
            ax.clear()
        _view(axes[0], x, speed, case, (0, 2), vmax)
        _view(axes[1], x, speed, case, (0, 1), vmax)
        axes[0].set_title(f"{summary['case']}, t = {float(d['time']):.2f} s: side and top views, "
                          f"coloured by speed (0-{vmax:g} m/s)", fontsize=8)
        return []

    anim = FuncAnimation(fig, draw, frames=len(frames), blit=False)
    path = os.path.join(out, "animation.gif")
    anim.save(path, writer=PillowWriter(fps=10), dpi=72)
    plt.close(fig)
    return path


def plot_run(run_dir, out=None, win=(10.0, 20.0), every=0.2, panels=6, gif=True, times=None, lab=False):
    plt = _mpl()
    summary, elev, probes, snaps = load_run(run_dir)
    out = out or os.path.join(run_dir, "figures")
    os.makedirs(out, exist_ok=True)
    case = summary["config"]
    size = case["tank"]["size"]
    rho, g, depth = case["fluid"]["density"], case["fluid"]["gravity"], case["fill"]["depth"]
    written = []
    a, b = window(summary.get("t_final", elev[-1, 0]), win)

    fig, ax = plt.subplots(figsize=(8, 3.2))
    ax.plot(elev[:, 0], 100 * elev[:, 1], lw=0.8, label="left wall (x = 0)")
    ax.plot(elev[:, 0], 100 * elev[:, 2], lw=0.8, label="right wall (x = L)")
    ax.axvspan(a, b, color="0.92", zorder=0, label="steady-state window")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("rise above still water [cm]")
    ax.set_title(f"{summary['case']}: free-surface elevation at the end walls")
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    written.append(os.path.join(out, "wall_elevation.png"))
    fig.savefig(written[-1], dpi=120)
    plt.close(fig)

    if probes is not None:
        header, arr = probes
        eta = [k for k, h in enumerate(header) if h.startswith("eta_")]
        prs = [k for k, h in enumerate(header) if h.startswith("p_")]
        fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
        for k in eta:
            axes[0].plot(arr[:, 0], 100 * arr[:, k], lw=0.8, label=header[k][4:])
        for k in prs:
            axes[1].plot(arr[:, 0], arr[:, k] / 1000, lw=0.8, label=header[k][2:])
        axes[0].set_ylabel("gauge elevation [cm]")
        axes[1].set_ylabel("probe pressure [kPa]")
        axes[1].set_xlabel("time t [s]")
        for ax in axes:
            if ax.lines:
                ax.legend(fontsize=7, ncol=4)
        fig.suptitle(f"{summary['case']}: wave gauges and pressure probes")
        fig.tight_layout()
        written.append(os.path.join(out, "probes.png"))
        fig.savefig(written[-1], dpi=120)
        plt.close(fig)

    if snaps and summary.get("dim") == 3:
        written.append(views_3d(run_dir, out, **({"times": times} if times else {})))
        if gif:
            written.append(animation_3d(run_dir, out))
        return written
    if snaps:
        times = snapshot_times(snaps)
        # the highest elevation early enough in the window for all the panels to follow it
        t_peak = peak_instant(elev, a, max(a, min(b, times[-1]) - (panels - 1) * every))
        wanted = [t_peak + k * every for k in range(panels)]
        picks = []
        for tw in wanted:
            k = int(np.argmin(np.abs(times - tw)))
            if abs(times[k] - tw) <= 0.5 * every + 1e-9 and k not in picks:
                picks.append(k)
        if not picks:
            picks = [len(snaps) - 1]
        vmax_p = rho * g * depth * 1.2
        for what in ("pressure", "velocity"):
            ncol = min(3, len(picks))
            nrow = int(np.ceil(len(picks) / ncol))
            fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 2.6 * nrow + 0.6), squeeze=False)
            data = [_read(snaps[k]) for k in picks]
            vmax = vmax_p if what == "pressure" else max(
                0.05, max(np.hypot(*d["velocity"][d["kind"] == FLUID][:, [0, -1]].T).max() for d in data)) * 8
            sc = None
            for ax, d in zip(axes.flat, data):
                sc = _frame(ax, d, size, what, 0.0, vmax, lab=lab)
                ax.set_xlabel("x [m]", fontsize=8)
                ax.set_ylabel("z [m]", fontsize=8)
                ax.tick_params(labelsize=7)
            for ax in list(axes.flat)[len(data):]:
                ax.axis("off")
            if what == "pressure":
                fig.colorbar(sc, ax=axes, shrink=0.8, label="pressure p [Pa]")
                title = "particles coloured by pressure"
            else:
                fig.colorbar(sc, ax=axes, shrink=0.8, label="speed |u| [m/s]")
                title = f"velocity vectors (every second fluid particle; 1 m of arrow = {1 / vmax:.3g} m/s)"
            fig.suptitle(f"{summary['case']}: {title}\nfirst panel: highest wall elevation in "
                         f"{a:.1f}-{b:.1f} s, then every {every} s", fontsize=9)
            written.append(os.path.join(out, f"snapshots_{what}.png"))
            fig.savefig(written[-1], dpi=120)
            plt.close(fig)

        if gif:
            from matplotlib.animation import FuncAnimation, PillowWriter

            stride = max(1, int(np.ceil(len(snaps) / 200)))
            frames = snaps[::stride]
            fig, ax = plt.subplots(figsize=(6, 3.4))

            def draw(k):
                ax.clear()
                _frame(ax, _read(frames[k]), size, "pressure", 0.0, vmax_p, lab=lab)
                ax.set_xlabel("x [m]")
                ax.set_ylabel("z [m]")
                return []

            anim = FuncAnimation(fig, draw, frames=len(frames), blit=False)
            written.append(os.path.join(out, "animation.gif"))
            anim.save(written[-1], writer=PillowWriter(fps=10))
            plt.close(fig)
    return written


def compare(run_dirs, out, win=(10.0, 20.0)):
    plt = _mpl()
    os.makedirs(out, exist_ok=True)
    fig, ax = plt.subplots(figsize=(8, 3.6))
    rows = ["| run | case | excitation period [s] | window [s] | max rise left [cm] | max rise right [cm] |",
            "|---|---|---|---|---|---|"]
    for rd in run_dirs:
        summary, elev, _, _ = load_run(rd)
        a, b = window(summary.get("t_final", elev[-1, 0]), win)
        m = (elev[:, 0] >= a) & (elev[:, 0] <= b)
        motion = summary["config"]["motion"]
        period = motion["period"] if motion["type"] == "harmonic" else float("nan")
        ax.plot(elev[:, 0], 100 * elev[:, 1], lw=0.8, label=f"{summary['case']} (T = {period:.4g} s)")
        rows.append(f"| `{rd}` | {summary['case']} | {period:.4f} | {a:g}-{b:g} | "
                    f"{100 * elev[m, 1].max():.2f} | {100 * elev[m, 2].max():.2f} |")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("rise at the left wall [cm]")
    ax.set_title("free-surface elevation at the left wall")
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    paths = [os.path.join(out, "compare_elevation.png"), os.path.join(out, "compare.md")]
    fig.savefig(paths[0], dpi=120)
    plt.close(fig)
    with open(paths[1], "w") as fh:
        fh.write("\n".join(rows) + "\n")
    return paths


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m sph_petsc.plot", description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", help="run directories (one, or several with --compare)")
    ap.add_argument("--compare", action="store_true", help="overlay several runs")
    ap.add_argument("--out", help="output directory (default RUN_DIR/figures, or ./figures for --compare)")
    ap.add_argument("--window", type=float, nargs=2, default=(10.0, 20.0), metavar=("T0", "T1"))
    ap.add_argument("--every", type=float, default=0.2, help="seconds between snapshot panels")
    ap.add_argument("--panels", type=int, default=6)
    ap.add_argument("--times", type=float, nargs="+", help="3D: the times of views_3d.png [s]")
    ap.add_argument("--no-gif", dest="gif", action="store_false")
    ap.add_argument("--lab", action="store_true", help="2D snapshots at their lab-frame positions (a moving tank)")
    args = ap.parse_args(argv)
    for rd in args.runs:
        if not os.path.exists(os.path.join(rd, "summary.json")):
            print(f"plot: error: {rd} is not a run directory (no summary.json)", file=sys.stderr)
            return 2
    if args.compare:
        paths = compare(args.runs, args.out or "figures", tuple(args.window))
    else:
        if len(args.runs) != 1:
            print("plot: error: give one run directory, or --compare with several", file=sys.stderr)
            return 2
        paths = plot_run(args.runs[0], args.out, tuple(args.window), args.every, args.panels, args.gif, args.times,
                         args.lab)
    for p in paths:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
