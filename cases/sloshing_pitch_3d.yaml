# Akyildiz & Unal (2006, Ocean Eng. 33:2135, Fig. 5): a 3D rectangular tank 0.92 m long,
# 0.46 m wide and 0.62 m high, 75 % full (0.465 m of water), pitched about the centre of its
# bottom by 4 degrees at 2 rad/s, theta = 4 deg sin(2 t), without baffles.  Pressure
# transducer 2 is on the +x wall 0.17 m above the bottom, transducer 8 on the -x wall
# 0.45 m above it, both on the centre plane y = 0.23 m (the data files' headers, from PySPH's
# reading of the paper: ../shared/data/sloshing_akyildiz2006_pitch_{2,8}.csv).
# Sign: a positive pitch lowers the +x end (sph_petsc.physics.motion); the record of transducer 2
# rises first, so the experiment's tank lowers the +x end first, as here.
# Compared by `python -m bench pitch_3d` (docs/validation.md).  The forcing (2 rad/s) is far
# below the first mode (5.55 rad/s): the surface mostly follows the tilt.
name: sloshing_pitch_3d
dim: 3
particles:
  spacing: 0.02
  h_ratio: 1.2
tank:
  size: [0.92, 0.46, 0.62]
fill:
  depth: 0.465
fluid:
  density: 1000.0
  viscosity: 1.0e-6
  gravity: 9.81
time:
  dt: auto
  t_end: 10.0
  output_interval: 0.5
motion:
  type: harmonic
  pitch: {amplitude: 4.0, period: 3.14159265, phase: 0.0}   # 2 rad/s; about the bottom centre (the default centre)
  angle_unit: deg
probes:
  interval: 0.01
  wall_sensors:            # the transducers as points on the wall faces (their size is not in the data)
    - {name: T2, at: [0.92, 0.23, 0.17], normal: "-x"}
    - {name: T8, at: [0.0, 0.23, 0.45], normal: "+x"}
output:
  elevation_interval: 0.01
