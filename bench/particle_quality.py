"""Particle-distribution quality of a run over time: interior kernel sum and pressure noise.

    .venv/bin/python bench/particle_quality.py RUN_DIR [--times 1 3 5 7 10 20]

For the snapshot nearest each time: the mean and minimum kernel sum n_i / n_0 of the
interior fluid (3 cm < z < 20 cm, away from the surface; n_0 of a full lattice; a mean below
1 means the water has expanded), the 99.5th percentile of the fluid height, and the RMS
deviation of the fluid pressure from rho g (h - z).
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
    print("| t [s] | interior n/n0 mean | min | fluid top (99.5 %) [m] | RMS p - rho g (h - z) [Pa] |")
    print("|---|---|---|---|---|")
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
        print(f"| {times[k]:.2f} | {(dens[inner] / n0).mean():.3f} | {(dens[inner] / n0).min():.3f} | "
              f"{np.percentile(z, 99.5):.3f} | {rms:.0f} |")


if __name__ == "__main__":
    main()
