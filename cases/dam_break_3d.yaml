# SPHERIC Test 2 (Kleefsman et al. 2005, J. Comput. Phys. 206:363; the seed's section 4 case):
# a 3D dam break in an open tank 3.22 x 1 x 1 m that hits a box 0.161 x 0.403 x 0.161 m.
# Geometry and probes from ../shared/data/spheric_test2_geometry.json, in metres as the
# benchmark states them, mirrored so that the water column stands at x = 0:
#   x' = 3.22 - x, y' = y + 0.5 (the benchmark's y runs from -0.5 to 0.5), z' = z.
# At dx = 4 cm the lattice holds the tank as 80 x 25 x 25 spacings (3.20 m), the water as
# 31 x 25 x 14 (1.24 x 1 x 0.56 m) and the box as 4 x 10 x 4 (0.16 x 0.40 x 0.16 m); the
# start line and summary.json list every mismatch (sph_petsc/physics/geometry.py).
# The gate is removed at t = 0 (instantaneous); the experiment's door is pulled up by a
# falling weight in a finite time, which this case does not model (docs/spheric-test2.md).
name: dam_break_3d
dim: 3
particles:
  spacing: 0.04
  h_ratio: 1.2
tank:
  size: [3.22, 1.0, 1.0]
fill:
  depth: 0.55
  length: 1.228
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
  # benchmark x in [0.6635, 0.8245], y in [-0.2015, 0.2015], z in [0, 0.161]
  - {type: box, name: obstacle, lo: [2.3955, 0.2985, 0.0], hi: [2.5565, 0.7015, 0.161]}
probes:
  interval: 0.0            # every step: an impact peak lasts a few steps
  gauges:                  # vertical wave probes on the centre line, benchmark x -> 3.22 - x
    - {name: H1, x: 1.732, y: 0.5}   # benchmark x = 1.488, 0.504 m downstream of the gate
    - {name: H2, x: 2.228, y: 0.5}   # 0.992
    - {name: H3, x: 2.724, y: 0.5}   # 0.496, behind the box
    - {name: H4, x: 0.582, y: 0.5}   # 2.638, in the reservoir
  pressure:                # on the box's front face (x' = 2.3955) and top (z = 0.161), y on the centre line
    - {name: P1, at: [2.3955, 0.5, 0.021]}
    - {name: P2, at: [2.3955, 0.5, 0.061]}
    - {name: P3, at: [2.3955, 0.5, 0.101]}
    - {name: P4, at: [2.3955, 0.5, 0.141]}
    - {name: P5, at: [2.4165, 0.5, 0.161]}
    - {name: P6, at: [2.4565, 0.5, 0.161]}
    - {name: P7, at: [2.4965, 0.5, 0.161]}
    - {name: P8, at: [2.5365, 0.5, 0.161]}
  wall_sensors:            # P1-P8 as the experiment measures: the pressure on the face over the sensor's
    # membrane (about 9 mm across, spheric_test2_geometry.json), sampled at 1 kHz (the data's rate)
    - {name: P1, at: [2.3955, 0.5, 0.021], normal: "-x", diameter: 0.009, rate: 1000}
    - {name: P2, at: [2.3955, 0.5, 0.061], normal: "-x", diameter: 0.009, rate: 1000}
    - {name: P3, at: [2.3955, 0.5, 0.101], normal: "-x", diameter: 0.009, rate: 1000}
    - {name: P4, at: [2.3955, 0.5, 0.141], normal: "-x", diameter: 0.009, rate: 1000}
    - {name: P5, at: [2.4165, 0.5, 0.161], normal: "+z", diameter: 0.009, rate: 1000}
    - {name: P6, at: [2.4565, 0.5, 0.161], normal: "+z", diameter: 0.009, rate: 1000}
    - {name: P7, at: [2.4965, 0.5, 0.161], normal: "+z", diameter: 0.009, rate: 1000}
    - {name: P8, at: [2.5365, 0.5, 0.161], normal: "+z", diameter: 0.009, rate: 1000}
output:
  elevation_interval: 0.01
solver:
  # rebuilt every step: a reused BoomerAMG hierarchy is stale within a step or two of the
  # violent phase, and reuse needs one PPE row per particle, dry walls included
  # (bench/results/ppe_replay_3d_reuse.md: 1.15-1.25x slower with reuse)
  pc_reuse: 0
  # hypre's advice for 3D (hypre manual, BoomerAMG): strong threshold 0.5, HMIS coarsening
  # with ext+i interpolation truncated to 4 entries a row, aggressive coarsening on the
  # first level; 1.6-2.0x cheaper per PPE than PETSc's settings on this case's systems
  # (bench/results/ppe_replay_3d.md)
  petsc_options:
    pc_hypre_boomeramg_strong_threshold: 0.5
    pc_hypre_boomeramg_coarsen_type: HMIS
    pc_hypre_boomeramg_interp_type: ext+i
    pc_hypre_boomeramg_P_max: 4
    pc_hypre_boomeramg_agg_nl: 1
