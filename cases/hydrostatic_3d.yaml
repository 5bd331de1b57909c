# A small 3D box of still water: proves the 3D path (kernel, walls, PPE) end to end.
name: hydrostatic_3d
dim: 3
particles:
  spacing: 0.02
  h_ratio: 1.2
tank:
  size: [0.20, 0.12, 0.20]
fill:
  depth: 0.12
time:
  dt: 2.0e-3
  t_end: 0.2
  output_interval: 0.1
