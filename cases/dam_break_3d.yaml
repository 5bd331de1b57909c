# SPHERIC Test 2 (Kleefsman et al. 2005, J. Comput. Phys. 206:363; the seed's section 4 case):
# a 3D dam break in an open tank 3.22 x 1 x 1 m that hits a box 0.161 x 0.403 x 0.161 m.
# Geometry from ../shared/data/spheric_test2_geometry.json, mirrored so that the water column
# stands at x = 0 (x' = 3.22 - x, y' = y + 0.5), and rounded to whole 4 cm spacings:
#   tank 3.24 x 1.00 x 1.00 m, water 1.24 x 1.00 x 0.56 m (10 850 particles),
#   box x' = 2.40-2.56 m (front face 1.16 m from the gate; benchmark 1.1675 m),
#   y' = 0.30-0.70 m, z = 0-0.16 m.
# Sizes that are not whole spacings are the next issue's; so are the probes H1-H4 / P1-P8.
# The gate is removed at t = 0 (instantaneous); the experiment's gate lifts in a finite time.
name: dam_break_3d
dim: 3
particles:
  spacing: 0.04
  h_ratio: 1.2
tank:
  size: [3.24, 1.00, 1.00]
fill:
  depth: 0.56
  length: 1.24
fluid:
  density: 1000.0
  viscosity: 1.0e-6
  gravity: 9.81
time:
  dt: auto
  cfl: 0.25
  t_end: 6.0
  output_interval: 0.05
structures:
  - {type: box, name: obstacle, lo: [2.40, 0.30, 0.0], hi: [2.56, 0.70, 0.16]}
output:
  elevation_interval: 0.01
solver:
  # rebuilt every step: on this case a reused BoomerAMG hierarchy is stale within a step or
  # two of the violent phase, and the one-row-per-particle layout that reuse needs keeps
  # 25 000 dry wall particles as identity rows; with reuse the first 0.6 s took 1.28x as
  # long (bench/stale_pc.py, bench/results/stale_pc.md)
  pc_reuse: 0
