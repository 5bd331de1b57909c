# The seed's sloshing tank with an L-type structure on each end wall (Asai, Sugi & Sonoda,
# section 3.2).  The paper gives no dimensions; these follow the spirit of Muto, Kasai &
# Nakahara (1988): a horizontal arm 3 cm thick leaving each end wall 8 cm below the still
# water (z = 0.22-0.25 m), 13 cm long, and at its tip a vertical lip 3 cm thick rising
# to z = 0.34 m, 4 cm above the still water (x = 0.10-0.13 m from the wall).  Water trapped
# behind the lip rides over its top when the surface at the wall rises.
# Excitation: A = 0.33 cm at this configuration's own first-mode period, measured by
#     ./run_mpi.sh -n 2 -m sph_petsc.tools.natural_period cases/slosh_l_baffle.yaml
# (see README, "The seed's sloshing study").
name: slosh_l_baffle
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
  dt: 1.0e-3
  t_end: 20.0
  output_interval: 0.05
motion:
  type: harmonic
  axis: x
  amplitude: 0.0033
  period: 1.1363
structures:
  - {type: polyline, name: L_left, points: [[0.0, 0.235], [0.115, 0.235], [0.115, 0.325]], thickness: 0.03}
  - {type: polyline, name: L_right, points: [[0.80, 0.235], [0.685, 0.235], [0.685, 0.325]], thickness: 0.03}
probes:
  gauges:
    - {x: 0.005, name: left_wall}
    - {x: 0.20, name: x020}
    - {x: 0.40, name: centre}
    - {x: 0.795, name: right_wall}
  pressure:
    - {at: [0.0, 0.05], name: left_wall_z005}
    - {at: [0.0, 0.29], name: left_wall_z029}
