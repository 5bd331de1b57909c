# 2D dam break (Martin & Moyce 1952, their n^2 = 2): a water column a = 0.1 m wide and
# 2a = 0.2 m high at the left wall of a tank 5a long, released at t = 0.  The surge front
# runs along the bottom; the accuracy benchmark (bench/accuracy.py) compares its position
# with bench/data/dambreak2d_martin_moyce1952_front.csv in the nondimensional form
# Z = x_front / a against T = t sqrt(2 g / a), up to the far wall (Z = 5).
name: dam_break_2d
dim: 2
particles:
  spacing: 0.005
  h_ratio: 1.2
tank:
  size: [0.50, 0.30]
fill:
  depth: 0.20
  length: 0.10
fluid:
  density: 1000.0
  viscosity: 1.0e-6
  gravity: 9.81
time:
  dt: auto
  t_end: 0.25
  output_interval: 0.01
solver:
  rtol: 1.0e-8
  max_it: 500
