"""Particle-distribution quality of a run over time: interior kernel sum, pressure and velocity noise.

    .venv/bin/python bench/particle_quality.py RUN_DIR [--times 1 3 5 7 10 20]

For the snapshot nearest each time: the mean and minimum kernel sum n_i / n_0 of the
interior fluid (3 cm < z < 20 cm, away from the surface; n_0 of a full lattice; a mean below
1 means the water has expanded), the 99.5th percentile of the fluid height, and the RMS
deviation of the fluid pressure from rho g (h - z), and the particle-scale velocity noise: the
RMS over the interior fluid particles with at least 14 fluid neighbours of |u_i - <u>_i|, where
<u>_i = (W(0) u_i + sum_j W_ij u_j) / (W(0) + sum_j W_ij) is the Shepard mean of the velocity
over the fluid in i's support.  A smooth flow has <u>_i = u_i + O(h^2); scatter at the particle
scale (collision impulses, shifting, flickering surface flags) shows up directly.
"""

import argparse
import glob
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from sph_petsc import operators as op  # noqa: E402
from sph_petsc.boundary import full_lattice_density  # noqa: E402
from sph_petsc.config import case_from_dict  # noqa: E402
from sph_petsc.kernels import normalisation, w  # noqa: E402
from sph_petsc.neighbors import neighbour_lists  # noqa: E402
from sph_petsc.output import read_snapshot  # noqa: E402


def velocity_noise(x, u, inner, h, alpha, vol, min_neighbours=14):
    """RMS of |u_i - Shepard mean of u over i's fluid support| over ``inner`` particles
    (``x``, ``u``: fluid particles only, so the walls' zero velocity does not enter)."""
    n = len(x)
    ip, ind = neighbour_lists(x, n, 2 * h, np.arange(n))
    wk = op.pair_cache(x, n, ip, ind, h, alpha, vol, 0.0)[0]
    row = np.repeat(np.arange(n), np.diff(ip))
    w0 = w(0.0, h, alpha)
    den = w0 + np.bincount(row, weights=wk, minlength=n)
    mean = np.stack([(w0 * u[:, d] + np.bincount(row, weights=wk * u[ind, d], minlength=n)) / den
                     for d in range(x.shape[1])], axis=1)
    sel = inner & (np.diff(ip) >= min_neighbours)
    if not sel.any():
        return float("nan")
    return float(np.sqrt((((u - mean)[sel]) ** 2).sum(axis=1).mean()))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run")
    ap.add_argument("--times", type=float, nargs="+", default=[1, 3, 5, 7, 10, 20])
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
        dens, _, _ = op.surface_indicators(x, n, ip, ind, h, alpha, dx ** dim, w(dx, h, alpha))
        fluid = d["kind"] == 0
        inner = fluid & (x[:, -1] > 0.03) & (x[:, -1] < 0.2)
        z, p = x[fluid, -1], d["pressure"][fluid]
        rms = np.sqrt(np.mean((p - rho * g * np.maximum(depth - z, 0.0)) ** 2))
        noise = velocity_noise(x[fluid], d["velocity"][fluid], inner[fluid], h, alpha, dx ** dim)
        print(f"| {times[k]:.2f} | {(dens[inner] / n0).mean():.3f} | {(dens[inner] / n0).min():.3f} | "
              f"{np.percentile(z, 99.5):.3f} | {rms:.0f} | {noise:.4f} |")


if __name__ == "__main__":
    main()
