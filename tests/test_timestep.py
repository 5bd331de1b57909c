"""The adaptive time step: its three limits, and output times that the steps land on."""

import glob
import json
import math
import os

import numpy as np
import pytest

from conftest import CASES, run_cli
from sph_petsc.io.output import read_snapshot
from sph_petsc.physics.timestep import OutputClock, stable_dt


def test_stable_dt_is_the_smallest_limit():
    h, cfl = 0.012, 0.25
    dt, name = stable_dt(cfl, h, u_max=2.0, f_max=9.81, nu=1e-6)
    assert name == "advective" and dt == pytest.approx(cfl * h / 2.0)
    dt, name = stable_dt(cfl, h, u_max=0.0, f_max=9.81, nu=1e-6)
    assert name == "body force" and dt == pytest.approx(cfl * math.sqrt(h / 9.81))
    dt, name = stable_dt(cfl, h, u_max=0.01, f_max=0.0, nu=1.0)
    assert name == "viscous" and dt == pytest.approx(0.125 * h * h)


def test_clock_lands_on_every_output_time_in_equal_steps():
    clock = OutputClock({"snapshot": 0.013, "probes": 0.01, "off": 0.0}, t_end=0.1)
    assert set(clock.intervals) == {"snapshot", "probes"}
    t, seen, limit = 0.0, [], 0.0017
    while t < 0.1 * (1 - 1e-12):
        dt, lands, t_next = clock.fit(t, limit)
        assert 0 < dt <= limit * (1 + 1e-12)
        t = t_next if lands else t + dt
        for name in clock.due(t, 1e-9 * dt):
            seen.append((name, t))
    want = sorted([("snapshot", 0.013 * k) for k in range(1, 8)] + [("probes", 0.01 * k) for k in range(1, 11)],
                  key=lambda p: p[1])
    assert [n for n, _ in seen] == [n for n, _ in want]
    assert np.allclose([t for _, t in seen], [t for _, t in want], rtol=0, atol=1e-15)
    assert t == 0.1


@pytest.mark.serial_only
def test_auto_dt_respects_its_limits_and_hits_the_output_times(tmp_path):
    """A 2D dam break with dt: auto: the step starts at the body-force limit, shrinks as
    the surge speeds up (the advective limit binds), and every snapshot and probe row sits
    on a multiple of its interval (0.013 s is a multiple of no step)."""
    out = tmp_path / "run"
    proc = run_cli([os.path.join(CASES, "dam_break_2d.yaml"), "--out", str(out), "--quiet",
                    "--set", "particles.spacing=0.01", "--set", "time.dt=auto", "--set", "time.t_end=0.12",
                    "--set", "time.output_interval=0.013", "--set", "output.elevation_interval=0.01"])
    assert proc.returncode == 0, proc.stderr[-2000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["dt"] == "auto" and s["status"] == "ok"
    h, cfl, g = 0.012, 0.25, 9.81
    assert s["dt_max"] <= cfl * math.sqrt(h / g) * (1 + 1e-9)
    # the surge reaches about 1 m/s: the advective limit must have bound the steps after it
    assert s["max_speed"] > 0.5
    assert s["dt_min"] <= cfl * h / s["max_speed"] * (1 + 1e-9)
    assert s["dt_min"] < 0.8 * s["dt_max"]
    times = sorted(float(read_snapshot(p)["time"]) for p in glob.glob(str(out / "snapshots" / "snap_*.h5")))
    assert np.allclose(times, 0.013 * np.arange(len(times)), rtol=0, atol=1e-12)
    assert len(times) == 10   # 0, 0.013, ..., 0.117
    rows = np.loadtxt(out / "wall_elevation.csv", delimiter=",", skiprows=1, usecols=0)
    assert np.allclose(rows, 0.01 * np.arange(len(rows)), rtol=0, atol=1e-9) and len(rows) == 13
