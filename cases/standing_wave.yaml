# First sloshing mode of the seed's tank (L = 0.8 m, h = 0.3 m), small amplitude, free decay.
# Starts from a flat surface with the velocity field of the linear mode (amplitude 1 cm);
# linear theory: omega^2 = g k tanh(k h), k = pi / L -> T1 = 1.1133 s.
name: standing_wave
dim: 2
particles:
  spacing: 0.01
  h_ratio: 1.2
tank:
  size: [0.80, 0.50]
fill:
  depth: 0.30
initial:
  velocity: standing_wave
  amplitude: 0.01
  mode: 1
time:
  dt: 1.0e-3
  t_end: 4.5
  output_interval: 0.5
output:
  elevation_interval: 0.005
