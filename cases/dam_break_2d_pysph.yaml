# PySPH's 2D dam break scene (pysph/examples/dam_break_2d.py; Muta et al. 2019 run it with
# SISPH): a water column 1 m wide and 2 m high at the left wall of a 4 m x 4 m tank, dx = 2 cm,
# 1 s, which takes the surge through the far-wall impact (about t = 0.5 s) and the run-up.
name: dam_break_2d_pysph
dim: 2
particles:
  spacing: 0.02
  h_ratio: 1.2
tank:
  size: [4.0, 4.0]
fill:
  depth: 2.0
  length: 1.0
fluid:
  density: 1000.0
  viscosity: 1.0e-6
  gravity: 9.81
time:
  dt: auto
  cfl: 0.25
  t_end: 1.0
  output_interval: 0.02
