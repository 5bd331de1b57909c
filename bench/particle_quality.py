"""Particle-distribution quality of a run over time: interior kernel sum, pressure and velocity noise.

    .venv/bin/python -m bench particle_quality RUN_DIR [--times 1 3 5 7 10 20] [--map T [--map-out PNG]]

For the snapshot nearest each time: the mean and minimum kernel sum n_i / n_0 of the
interior fluid (3 cm < z < 20 cm, away from the surface; n_0 of a full lattice; a mean below
1 means the water has expanded), the 99.5th percentile of the fluid height, and the RMS
deviation of the fluid pressure from rho g (h - z), and the particle-scale velocity noise: the
RMS over the interior fluid particles with at least 14 fluid neighbours of |u_i - <u>_i|, where
<u>_i = (W(0) u_i + sum_j W_ij u_j) / (W(0) + sum_j W_ij) is the Shepard mean of the velocity
over the fluid in i's support.  A smooth flow has <u>_i = u_i + O(h^2); scatter at the particle
scale (collision impulses, shifting, flickering surface flags) shows up directly.  With
``--map T`` it also splits that deviation, over all fluid particles of the snapshot nearest T,
into those next to a solid, the free-surface layer and the bulk, and plots it.
"""

import glob
import os

import numpy as np

from bench.common import parser
from sph_petsc.sph import operators as op
from sph_petsc.post.analysis import hydrostatic_rms, velocity_deviation, velocity_noise
from sph_petsc.sph.boundary import full_lattice_density
from sph_petsc.config.case import case_from_dict
from sph_petsc.sph.kernels import normalisation
from sph_petsc.sph.neighbors import neighbour_lists
from sph_petsc.io.output import read_snapshot
from sph_petsc.core.particles import FLUID


def noise_map(d, h, alpha, vol, out_png, min_neighbours=14):
    """Where the velocity noise sits: the RMS deviation of fluid particles next to a solid
    (a wall or structure particle within the support), of the free-surface layer (fewer
    than ``min_neighbours`` fluid neighbours) and of the rest (the bulk), and a scatter plot
    of the per-particle deviation.  Returns {region: (particles, RMS [m/s])}."""
    x, kind = d["position"], d["kind"]
    fluid = kind == FLUID
    dev, nb = velocity_deviation(x[fluid], d["velocity"][fluid], h, alpha, vol)
    ip, ind = neighbour_lists(x, len(x), 2 * h, d["gid"])
    solid_nb = np.add.reduceat(np.r_[(kind[ind] != 0).astype(np.int64), 0], ip[:-1])[:len(x)]
    solid_nb[np.diff(ip) == 0] = 0
    near_solid = (solid_nb > 0)[fluid]
    surface = (nb < min_neighbours) & ~near_solid
    bulk = ~near_solid & ~surface
    regions = {"next to a solid": near_solid, "free-surface layer": surface, "bulk": bulk}
    out = {k: (int(m.sum()), float(np.sqrt((dev[m] ** 2).mean())) if m.any() else float("nan"))
           for k, m in regions.items()}
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    xf = x[fluid]
    fig, ax = plt.subplots(figsize=(9, 4.5))
    ax.scatter(x[~fluid, 0], x[~fluid, -1], s=2, c="0.75")
    sc = ax.scatter(xf[:, 0], xf[:, -1], s=4, c=dev, cmap="magma_r", vmin=0, vmax=max(float(np.percentile(dev, 99)), 1e-6))
    fig.colorbar(sc, ax=ax, label="|u - Shepard mean| [m/s]")
    ax.set_aspect("equal")
    ax.set_title(f"particle-scale velocity deviation, t = {float(d['time']):.2f} s")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return out


def main():
    ap = parser(__doc__, out=None)
    ap.add_argument("run")
    ap.add_argument("--times", type=float, nargs="+", default=[1, 3, 5, 7, 10, 20])
    ap.add_argument("--map", type=float, metavar="T",
                    help="also: where the noise sits at the snapshot nearest T (regions, and a PNG)")
    ap.add_argument("--map-out", default=None, help="PNG of --map (default RUN/velocity_noise_T.png)")
    args = ap.parse_args()
    files = sorted(glob.glob(os.path.join(args.run, "snapshots", "snap_*.h5")))
    import h5py
    import yaml

    with h5py.File(files[0], "r") as f:
        case = case_from_dict(yaml.safe_load(f.attrs["case"]))
    times = []
    for fn in files:
        with h5py.File(fn, "r") as f:
            times.append(float(f.attrs["time"]))
    dx, h = case.particles.spacing, case.particles.h
    dim, depth = case.dim, case.fill.depth
    rho, g = case.fluid.density, case.fluid.gravity
    alpha = normalisation(dim, h)
    n0 = full_lattice_density(dim, dx, h, alpha)
    print("| t [s] | interior n/n0 mean | min | fluid top (99.5 %) [m] | RMS p - rho g (h - z) [Pa] "
          "| velocity noise [m/s] |")
    print("|---|---|---|---|---|---|")
    for t in args.times:
        k = int(np.argmin(np.abs(np.array(times) - t)))
        d = read_snapshot(files[k])
        x = d["position"]
        n = len(x)
        ip, ind = neighbour_lists(x, n, 2 * h, d["gid"])
        dens = op.Neighbourhood(x, d["kind"], n, ip, ind, op.Kernel(dim, dx, h)).geo.density
        fluid = d["kind"] == FLUID
        inner = fluid & (x[:, -1] > 0.03) & (x[:, -1] < 0.2)
        z, p = x[fluid, -1], d["pressure"][fluid]
        rms = hydrostatic_rms(z, p, depth, rho, g)
        noise = velocity_noise(x[fluid], d["velocity"][fluid], inner[fluid], h, alpha, dx ** dim)
        print(f"| {times[k]:.2f} | {(dens[inner] / n0).mean():.3f} | {(dens[inner] / n0).min():.3f} | "
              f"{np.percentile(z, 99.5):.3f} | {rms:.0f} | {noise:.4f} |")
    if args.map is not None:
        k = int(np.argmin(np.abs(np.array(times) - args.map)))
        png = args.map_out or os.path.join(args.run, f"velocity_noise_{times[k]:g}.png")
        regions = noise_map(read_snapshot(files[k]), h, alpha, dx ** dim, png)
        print(f"\nvelocity deviation by region at t = {times[k]:.2f} s (all fluid particles; {png}):\n")
        print("| region | particles | RMS [m/s] |")
        print("|---|---|---|")
        for name, (cnt, r) in regions.items():
            print(f"| {name} | {cnt} | {r:.4f} |")


if __name__ == "__main__":
    main()
