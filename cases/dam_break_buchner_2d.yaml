# 2D dam break with wall pressure (Buchner 2002, the set-up of Colagrossi & Landrini 2003):
# a water column H = 0.6 m high and 2H = 1.2 m wide at the left wall of a tank 5.366 H =
# 3.22 m long, released at t = 0 (the gate is not modelled).  The surge hits the right wall,
# runs up it and falls back as a plunging wave.  Two pressure sensors on the right wall at
# z = 0.16 m (P1) and 0.584 m (P2), from the headers of
# bench/data/dambreak2d_buchner2002_wallpressure_P*.csv (copies of ../shared/data, which
# give the records as p / (rho g H) against t sqrt(g / H)).  The sensors' membrane and
# sampling rate are not in the data: 9 mm and 1 kHz are assumed, as for the MARIN sensors
# of SPHERIC Test 2.  `python -m bench buchner` runs the ladder against the records.
name: dam_break_buchner_2d
dim: 2
particles:
  spacing: 0.01            # H / 60
  h_ratio: 1.2
tank:
  size: [3.22, 2.0]        # open above: the run-up stays below 2 m
fill:
  depth: 0.6
  length: 1.2
fluid:
  density: 1000.0
  viscosity: 1.0e-6
  gravity: 9.81
time:
  dt: auto
  t_end: 1.9               # t sqrt(g/H) = 7.7, past the end of both records
  output_interval: 0.05
probes:
  wall_sensors:
    - {name: P1, at: [3.22, 0.16], normal: "-x", diameter: 0.009, rate: 1000}
    - {name: P2, at: [3.22, 0.584], normal: "-x", diameter: 0.009, rate: 1000}
