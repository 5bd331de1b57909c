# The seed's tank (80 cm wide, 30 cm of water, 1 cm particles) driven by a motion record:
# surge and pitch from slosh_motion_record.csv (a synthetic irregular record shipped beside
# this file: t [s], x [m], pitch [deg]; the header names the columns), interpolated by a
# cubic spline (sph_petsc.physics.motion).  The record starts at rest and covers 12 s.
name: slosh_motion_file
dim: 2
particles:
  spacing: 0.01
  h_ratio: 1.2
tank:
  size: [0.80, 0.84]
fill:
  depth: 0.30
fluid:
  density: 1000.0
  viscosity: 1.0e-6
  gravity: 9.81
time:
  dt: auto
  t_end: 12.0
  output_interval: 0.1
motion:
  type: file
  file: slosh_motion_record.csv
  angle_unit: deg
