# Still water at rest in the seed's tank: p must stay rho g (h - z) and the water still.
name: hydrostatic
dim: 2
particles:
  spacing: 0.01
  h_ratio: 1.2
tank:
  size: [0.80, 0.40]
fill:
  depth: 0.30
time:
  dt: 1.0e-3
  t_end: 1.0
  output_interval: 0.5
