"""Tank motion (``motion``, :mod:`sph_petsc.physics.motion`): the tank-frame body force against the
kinematics, the motion file against the harmonic it samples, and the section's bad inputs.

The body force of the tank frame is checked without its formula: a point that moves with a
constant velocity u in the tank frame has no relative acceleration, so the force it feels
there must be f = R^T (g - X''), X(t) its lab-frame path, whose second derivative is taken
by finite differences.  This holds term by term only if the translation, Euler, Coriolis
and centrifugal terms are all right.
"""

import os

import numpy as np
import pytest

from conftest import CASES
from sph_petsc.config.case import ConfigError, load_case
from sph_petsc.run import preflight
from sph_petsc.physics.motion import TankMotion

SLOSH = os.path.join(CASES, "slosh.yaml")
BOX3D = os.path.join(CASES, "hydrostatic_3d.yaml")


def lab_path(m, t, r0, u, t0):
    return m.lab_positions(t, (r0 + u * (t - t0))[None, :])[0]


def finite_difference_force(m, t0, r0, u, g, h=1e-4):
    x = [lab_path(m, t0 + k * h, r0, u, t0) for k in (-2, -1, 0, 1, 2)]
    acc = (-x[0] + 16 * x[1] - 30 * x[2] + 16 * x[3] - x[4]) / (12 * h * h)
    s = m.state(t0)
    grav = np.zeros(m.dim)
    grav[-1] = -g
    rt = s.R.T if m.dim == 3 else s.R.T[np.ix_([0, 2], [0, 2])]
    return rt @ (grav - acc)


SIX_DOF = ["motion.type=harmonic", "motion.surge={amplitude: 0.02, period: 1.3, phase: 30}",
           "motion.sway={amplitude: 0.01, period: 0.9}", "motion.heave={amplitude: 0.015, period: 1.1, phase: 90}",
           "motion.roll={amplitude: 4, period: 1.7, phase: 10}", "motion.pitch={amplitude: 6, period: 1.2}",
           "motion.yaw={amplitude: 3, period: 2.1, phase: 45}", "motion.ramp=0.8"]


@pytest.mark.parametrize("dim", [2, 3])
def test_tank_frame_force_is_the_kinematics(dim):
    if dim == 3:
        case = load_case(BOX3D, SIX_DOF + ["motion.centre=[0.05, 0.1, 0.02]"])
    else:
        case = load_case(SLOSH, [s for s in SIX_DOF if not s.split("=")[0].endswith(("sway", "roll", "yaw"))]
                         + ["motion.amplitude=0"])
    m = TankMotion(case)
    assert m.rotates and m.dim == dim
    rng = np.random.default_rng(3)
    for t0 in (0.3, 0.8, 1.7):   # inside the ramp, at its end, after it
        x = rng.uniform(0, 0.3, size=(5, dim))
        u = rng.normal(size=(5, dim))
        f = m.force(t0, x, u)
        for k in range(5):
            ref = finite_difference_force(m, t0, x[k], u[k], case.fluid.gravity)
            assert np.allclose(f[k], ref, rtol=0, atol=2e-5 * np.abs(ref).max()), (t0, f[k], ref)


def test_surge_shorthand_keeps_its_force():
    case = load_case(SLOSH)
    m = TankMotion(case)
    a, T = case.motion.amplitude, case.motion.period
    w = 2 * np.pi / T
    for t in (0.0, 0.1, 0.77):
        # two computations of sin (math.sin in the motion, np.sin here, which NumPy may send to
        # AVX-512 code): equal to a few ulp, not bit for bit
        np.testing.assert_array_max_ulp(m.uniform_force(t), np.array([a * w * w * np.sin(w * t), -case.fluid.gravity]),
                                        maxulp=4)
    assert not m.rotates
    f = m.force(0.1, np.zeros((3, 2)), np.ones((3, 2)))
    assert f.shape == (3, 2) and np.all(f == m.uniform_force(0.1))


def test_phase_writes_a_cosine():
    case = load_case(SLOSH, ["motion.amplitude=0", "motion.surge={amplitude: 0.01, period: 2.0, phase: 90}"])
    m = TankMotion(case)
    assert m.state(0.0).d[0] == pytest.approx(0.01)
    assert m.state(0.5).d[0] == pytest.approx(0.0, abs=1e-12)
    rad = load_case(SLOSH, ["motion.amplitude=0", "motion.angle_unit=rad",
                            f"motion.surge={{amplitude: 0.01, period: 2.0, phase: {np.pi / 2}}}"])
    assert TankMotion(rad).state(0.3).d[0] == pytest.approx(m.state(0.3).d[0])


def write_record(path, t, cols, sep=","):
    with open(path, "w") as fh:
        fh.write("# a motion record\n" + sep.join(["t"] + list(cols)) + "\n")
        for k in range(len(t)):
            fh.write(sep.join(f"{v:.12g}" for v in [t[k]] + [c[k] for c in cols.values()]) + "\n")


@pytest.mark.parametrize("sep", [",", " "])
def test_file_motion_reproduces_the_harmonic(tmp_path, sep):
    """A record of surge and pitch sampled at 200 Hz, cubic-spline interpolated: the pose and
    the body force within the interpolation error of the harmonic's (O((w dt)^2) in the
    acceleration)."""
    harmonic = load_case(SLOSH, ["motion.amplitude=0", "motion.surge={amplitude: 0.01, period: 1.1}",
                                 "motion.pitch={amplitude: 3, period: 1.1, phase: 40}"])
    t = np.arange(0, 25.0, 0.005)
    w = 2 * np.pi / 1.1
    path = tmp_path / "record.csv"
    write_record(path, t, {"x": 0.01 * np.sin(w * t), "pitch": 3 * np.sin(w * t + np.radians(40))}, sep)
    rec = load_case(SLOSH, ["motion.type=file", f"motion.file={path}", "motion.amplitude=0"])
    mh, mf = TankMotion(harmonic), TankMotion(rec)
    x = np.array([[0.1, 0.05], [0.7, 0.3]])
    u = np.array([[0.1, -0.2], [0.0, 0.3]])
    for t0 in (0.52, 3.3, 19.9):
        fh, ff = mh.force(t0, x, u), mf.force(t0, x, u)
        assert np.allclose(ff, fh, atol=2e-3 * np.abs(fh).max()), (t0, ff, fh)
        assert np.allclose(mf.state(t0).angles, mh.state(t0).angles, atol=1e-7)


def test_motion_file_beside_the_case(tmp_path):
    t = np.linspace(0, 30, 301)
    write_record(tmp_path / "rec.txt", t, {"z": 0.01 * np.sin(t)}, " ")
    with open(SLOSH) as fh:
        text = fh.read()
    case_file = tmp_path / "case.yaml"
    case_file.write_text(text.replace("motion:", "motion:\n  file: rec.txt", 1))
    case = load_case(str(case_file), ["motion.type=file", "motion.amplitude=0"])
    assert case.motion.file == str(tmp_path / "rec.txt")
    assert TankMotion(case).state(1.0).d[2] == pytest.approx(0.01 * np.sin(1.0), abs=1e-6)


BAD_RECORDS = [
    ("t,x\n0,0\n1,0\n0.5,0\n2,0\n3,0\n", "must increase"),
    ("t,x\n0,0\n1,0\n2,0\n3,0\n", "too short"),
    ("t,x,heel\n0,0,0\n10,0,0\n20,0,0\n30,0,0\n", "unknown column 'heel'"),
    ("t,x\n0,0\n10,nan\n20,0\n30,0\n", "non-finite"),
    ("t,x\n0,0\n30,0\n", "at least 4 rows"),
    ("t,x\n0,0\n10,a\n20,0\n30,0\n", "not numbers"),
    ("x,z\n0,0\n10,0\n20,0\n30,0\n", "column t"),
    ("t,x,roll\n0,0,0\n10,0,1\n20,0,0\n30,0,0\n", "needs dim 3"),
]


@pytest.mark.parametrize("text,message", BAD_RECORDS)
def test_bad_motion_files_are_one_line_errors(tmp_path, text, message):
    path = tmp_path / "rec.csv"
    path.write_text(text)
    case = load_case(SLOSH, ["motion.type=file", f"motion.file={path}", "motion.amplitude=0"])
    with pytest.raises(ConfigError) as e:   # read where the motion is made: in preflight, --force or not
        preflight.check_motion(case, force=True)
    assert e.value.key == "motion.file" and message in str(e.value) and "\n" not in str(e.value)


def test_a_bad_motion_file_stops_a_run_from_python_before_anything_is_written(tmp_path):
    """The motion file is read where the motion is made; a run started from Python
    (runner.run, not the CLI's preflight) refuses it too, before its run directory exists."""
    from sph_petsc.run.runner import run

    path = tmp_path / "rec.csv"
    path.write_text("t,x\n0,0\n0.1,0\n0.2,0\n0.3,0\n")   # too short for t_end
    case = load_case(SLOSH, ["motion.type=file", f"motion.file={path}", "motion.amplitude=0"])
    out = tmp_path / "run"
    with pytest.raises(ConfigError) as e:
        run(case, str(out))
    assert e.value.key == "motion.file" and "too short" in str(e.value)
    assert not out.exists()


@pytest.mark.parametrize("sets,key", [
    (["motion.roll={amplitude: 1, period: 1}", "motion.type=harmonic"], "motion.roll"),   # 2D has no roll
    (["motion.type=none", "motion.pitch={amplitude: 1, period: 1}"], "motion.pitch"),
    (["motion.type=file"], "motion.file"),
    (["motion.file=x.csv"], "motion.file"),
    (["motion.centre=[0.1]"], "motion.centre"),
    (["motion.pitch={amplitude: 1, period: 0}", "motion.type=harmonic"], "motion.pitch.period"),
    (["motion.type=file", "motion.file=/nonexistent/rec.csv"], "motion.file"),
    (["motion.ramp=1e-308"], "motion.ramp"),
    (["motion.ramp=1e308"], "motion.ramp"),
])
def test_bad_motion_sections(sets, key):
    """(and a ramp that is neither 0 nor 1e-6 to 1e6 s: its t_r^2 would vanish or overflow)"""
    with pytest.raises(ConfigError) as e:   # the case's own checks, or the motion file's in preflight
        preflight.check_motion(load_case(SLOSH, sets), force=True)
    assert e.value.key == key, str(e.value)


@pytest.mark.parametrize("sets, key, g", [
    (["motion.amplitude=1e12"], "motion.amplitude", "3.12e+12 g"),
    (["motion.amplitude=1e308"], "motion.amplitude", "inf g"),
    (["motion.period=1e-308"], "motion.period", "inf g"),
    (["motion.amplitude=50", "motion.period=0.5"], "motion.amplitude", "805 g"),
    (["motion.amplitude=0", "motion.type=harmonic", "motion.heave={amplitude: 1, period: 0.05}"],
     "motion.heave.period", "1.61e+03 g"),
    # 30 deg at 0.05 s, at the corner 0.93 m from the bottom centre: (30 pi/180) w^2 r + ...
    (["motion.amplitude=0", "motion.type=harmonic", "motion.pitch={amplitude: 30, period: 0.05}"],
     "motion.pitch.period", "785 g"),
    # a steady spin of 1e5 deg/s: centripetal w^2 r = (1745 rad/s)^2 x 0.93 m
    (["motion.amplitude=0", "motion.type=harmonic", "motion.pitch={amplitude: 0, period: 1, rate: 1e5}"],
     "motion.pitch.rate", "2.89e+05 g"),
    # a 30 deg heel ramped in over 10 ms: the smooth step's r'' (5.77 / t_r^2) x 0.52 rad x 0.93 m
    (["motion.amplitude=0", "motion.type=harmonic", "motion.pitch={amplitude: 0, period: 1, mean: 30}",
      "motion.ramp=0.01"], "motion.ramp", "3.09e+03 g"),
    # a drift at 2000 m/s: no acceleration, but faster than sound in water
    (["motion.amplitude=0", "motion.type=harmonic", "motion.surge={amplitude: 0, period: 1, rate: 2000}"],
     "motion.surge.rate", "2e+03 m/s"),
])
def test_absurd_motions_are_refused_before_the_run(sets, key, g):
    """A tank motion whose peak acceleration passes 100 g (or speed the speed of sound in
    water) is a ConfigError naming the key and the acceleration in g; --force lets it run.
    A (2 pi / T)^2 for the harmonics: 1e12 m at the seed's period is 3.12e12 g.  The key is
    the period where the amplitude would pass at a period of 1 s."""
    from sph_petsc.run import preflight

    case = load_case(SLOSH, sets)
    with pytest.raises(ConfigError) as e:
        preflight.check_motion(case)
    assert e.value.key == key and g in str(e.value) and "--force" in str(e.value), str(e.value)
    preflight.check_motion(case, force=True)


def test_every_shipped_motion_and_a_large_real_one_pass():
    """The shipped moving cases, and a violent but real motion (a 2 g surge: 0.1 m at 0.45 s)
    pass the motion bound; its peak is A w^2 to the sampling's 0.2 %."""
    import glob

    from sph_petsc.run import preflight

    moving = [load_case(f) for f in sorted(glob.glob(os.path.join(CASES, "*.yaml")))]
    moving = [c for c in moving if c.motion.type != "none"]
    assert len(moving) >= 6
    for case in moving:
        preflight.check_motion(case)
    big = load_case(SLOSH, ["motion.amplitude=0.1", "motion.period=0.45", "time.t_end=200"])
    preflight.check_motion(big)
    acc = TankMotion(big).peaks(200)["surge"][0]
    assert acc == pytest.approx(0.1 * (2 * np.pi / 0.45) ** 2, rel=2e-3) and 1.5 < acc / 9.80665 < 2.5


@pytest.mark.parametrize("seed", range(6))
def test_motion_peaks_match_a_dense_sampling(seed):
    """TankMotion.peaks against the largest |q''| (and |q''| r + q'^2 r for a rotation) of
    the scalar _dof the run uses, sampled every 20 us over the whole run: random harmonics
    with phase, mean, ramp, and a run shorter than a period.  Within 1 %, never below by more."""
    rng = np.random.default_rng(seed)
    T = rng.uniform(0.3, 2.0)
    sets = ["motion.amplitude=0", "motion.type=harmonic", f"motion.ramp={rng.choice([0.0, rng.uniform(0.05, 1.0)])}",
            f"motion.heave={{amplitude: {rng.uniform(0.001, 0.05)}, period: {T}, phase: {rng.uniform(0, 360)}}}",
            f"motion.pitch={{amplitude: {rng.uniform(0.5, 8)}, period: {rng.uniform(0.3, 2)}, "
            f"phase: {rng.uniform(0, 360)}, mean: {rng.uniform(-5, 5)}}}",
            f"time.t_end={rng.choice([0.2 * T, 3.0])}"]
    case = load_case(SLOSH, sets)
    m = TankMotion(case)
    got = m.peaks(case.time.t_end)
    r = np.hypot(0.4, 0.84)   # the corner farthest from the bottom centre
    t = np.arange(0.0, case.time.t_end, 2e-5)
    for name in ("heave", "pitch"):
        q = np.array([m._dof(name, float(x)) for x in t])
        dense = np.abs(q[:, 2]) * r + q[:, 1] ** 2 * r if name == "pitch" else np.abs(q[:, 2])
        assert got[name][0] == pytest.approx(dense.max(), rel=1e-2), (name, sets)
        assert got[name][0] >= dense.max() * (1 - 2e-3)


def test_an_absurd_motion_record_is_refused(tmp_path):
    """A record whose surge jumps 1 km in 0.01 s: refused, naming motion.file and its column."""
    from sph_petsc.run import preflight

    t = np.arange(0, 21, 0.01)
    x = np.where(t > 5, 1000.0, 0.0)
    write_record(tmp_path / "rec.csv", t, {"x": x}, ",")
    case = load_case(SLOSH, ["motion.type=file", f"motion.file={tmp_path / 'rec.csv'}", "motion.amplitude=0"])
    with pytest.raises(ConfigError) as e:
        preflight.check_motion(case)
    assert e.value.key == "motion.file" and "column x" in str(e.value) and " g (" in str(e.value)


@pytest.mark.serial_only
@pytest.mark.parametrize("amplitude", ["1e12", "1e308"])
def test_an_absurd_amplitude_is_one_line_exit_2_and_nothing_written(tmp_path, amplitude):
    from conftest import run_cli

    out = tmp_path / "run"
    proc = run_cli([SLOSH, "--out", str(out), "--set", f"motion.amplitude={amplitude}"])
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and "motion.amplitude" in lines[0] and " g " in lines[0], \
        proc.stderr
    assert not out.exists()


# -- runs ----------------------------------------------------------------------------
def run_slosh(tmp_path, name, sets, ranks=1):
    from conftest import run_cli

    out = tmp_path / name
    proc = run_cli([SLOSH, "--out", str(out), "--quiet", "--set", "motion.amplitude=0", *sum((["--set", s] for s in sets), [])],
                   ranks)
    assert proc.returncode == 0, proc.stderr
    return out


def lab_surface(snapshot, dx):
    """(end-to-end tilt, RMS about the fitted line) of the water surface in the lab frame,
    in spacings: the highest fluid particle of each lab-frame column of width dx, two
    columns from each wall left out."""
    from sph_petsc.core.particles import FLUID

    lab = snapshot["lab_position"][snapshot["kind"] == FLUID]
    cols = np.floor(lab[:, 0] / dx).astype(int)
    cs = [c for c in np.unique(cols) if (cols == c).sum() > 3][2:-2]
    xc = (np.array(cs) + 0.5) * dx
    tops = np.array([lab[cols == c, 1].max() for c in cs])
    fit = np.polyfit(xc, tops, 1)
    return abs(fit[0]) * (xc[-1] - xc[0]) / dx, float(np.std(tops - np.polyval(fit, xc))) / dx


@pytest.mark.serial_only
def test_tilted_and_held_tank_settles_level(tmp_path):
    """The seed's tank pitched to 5 degrees over 6 s (5.4 natural periods, a smooth ramp) and
    held to 12 s (dx = 2 cm, dt = 2 ms): in the lab frame the surface is level within a
    spacing, it is tilted against the tank by the angle, and the flow has died down (the
    speeds of the last second within 2e-3 sqrt(g h); docs/validation.md has the numbers)."""
    from sph_petsc.post.analysis import snapshots, summary

    dx = 0.02
    out = run_slosh(tmp_path, "tilt", ["motion.pitch={mean: 5, amplitude: 0}", "motion.ramp=6", "time.t_end=12",
                                       "time.output_interval=1", f"particles.spacing={dx}", "time.dt=0.002"])
    snaps = snapshots(out)
    assert snaps[-1]["time"] == pytest.approx(12.0)
    tilt, rms = lab_surface(snaps[-1], dx)
    assert tilt < 1.0 and rms < 1.0, (tilt, rms)
    # against the tank the surface is tilted by the angle: tan 5 deg over the tank's length
    from sph_petsc.core.particles import FLUID

    x = snaps[-1]["position"][snaps[-1]["kind"] == FLUID]
    cols = np.floor(x[:, 0] / dx).astype(int)
    cs = np.unique(cols)[2:-2]
    tops = np.array([x[cols == c, 1].max() for c in cs])
    assert np.polyfit((cs + 0.5) * dx, tops, 1)[0] == pytest.approx(np.tan(np.radians(5)), rel=0.1)
    speed = max(np.sqrt((s["velocity"][s["kind"] == FLUID] ** 2).sum(axis=1)).max() for s in snaps[-2:])
    assert speed < 2e-3 * np.sqrt(9.81 * 0.3), speed
    motion = np.loadtxt(out / "motion.csv", delimiter=",", skiprows=1)
    assert motion[-1, 3] == pytest.approx(5.0) and np.all(np.diff(motion[:, 3]) >= -1e-12)
    assert summary(out)["config"]["motion"]["pitch"]["mean"] == 5


@pytest.mark.serial_only
def test_small_pitch_against_linear_theory(tmp_path):
    """The seed's tank (dx = 1 cm) pitched about its bottom centre by 0.1 degree at a period of
    1.5 s, ramped in over one period: the wall elevations over the first 3 periods against
    linear potential theory (analysis.pitch_sloshing_linear), RMS within 5 % of the
    theory's amplitude at each wall."""
    from sph_petsc.post.analysis import pitch_sloshing_linear, wall_elevation

    out = run_slosh(tmp_path, "pitch", ["motion.pitch={amplitude: 0.1, period: 1.5}", "motion.ramp=1.5",
                                        "time.t_end=4.5", "output.snapshots=false"])
    case = load_case(SLOSH, ["motion.amplitude=0", "motion.pitch={amplitude: 0.1, period: 1.5}", "motion.ramp=1.5"])
    m = TankMotion(case)
    assert m.centre[-1] == 0.0 and m.rotates

    def rates(tt):
        s = m.state(tt)
        return s.angles[1], s.omega[1]

    t, left, right = wall_elevation(out)
    L, dx = case.tank.size[0], case.particles.spacing
    eta = pitch_sloshing_linear(L, case.fill.depth, 0.0, rates, t, [-(L / 2 - dx / 2), L / 2 - dx / 2])
    amp = np.abs(eta).max()
    assert amp > 2e-3   # resonance lifts 0.7 mm of static tilt to about 2.6 mm
    for sim, ref in ((left, eta[0]), (right, eta[1])):
        assert np.sqrt(np.mean((sim - ref) ** 2)) < 0.05 * amp


@pytest.mark.serial_only
def test_file_motion_run_reproduces_the_harmonic_run(tmp_path):
    """A 2D pitch of 0.5 degree at 1.5 s given as a harmonic and as a record sampled at 100 Hz:
    the wall elevations over 2 s agree within 2 % of their range (the spline's error in the
    body force is about 1e-3 of it)."""
    t = np.arange(0, 3.0, 0.01)
    w = 2 * np.pi / 1.5
    path = tmp_path / "pitch.csv"
    write_record(path, t, {"pitch": 0.5 * np.sin(w * t)})
    common = ["time.t_end=2", "output.snapshots=false", "particles.spacing=0.02"]
    a = run_slosh(tmp_path, "harmonic", ["motion.pitch={amplitude: 0.5, period: 1.5}"] + common)
    b = run_slosh(tmp_path, "file", ["motion.type=file", f"motion.file={path}"] + common)
    ea = np.loadtxt(a / "wall_elevation.csv", delimiter=",", skiprows=1)
    eb = np.loadtxt(b / "wall_elevation.csv", delimiter=",", skiprows=1)
    assert np.array_equal(ea[:, 0], eb[:, 0])
    span = np.ptp(ea[:, 1:])
    assert span > 5e-3 and np.abs(ea[:, 1:] - eb[:, 1:]).max() < 0.02 * span


@pytest.mark.serial_only
def test_lab_frame_outputs_and_two_ranks(tmp_path):
    """A rolling, heaving 3D box on 2 ranks: motion.csv has the pose, each snapshot's
    /lab_position is TankMotion.lab_positions of /position, and snapshots_lab.xdmf takes it as
    the geometry."""
    from conftest import run_cli
    from sph_petsc.post.analysis import snapshots

    out = tmp_path / "box"
    sets = ["motion.type=harmonic", "motion.roll={amplitude: 3, period: 0.8}",
            "motion.heave={amplitude: 0.005, period: 0.6, phase: 90}", "time.t_end=0.2", "time.output_interval=0.1"]
    proc = run_cli([BOX3D, "--out", str(out), "--quiet", *sum((["--set", s] for s in sets), [])], 2)
    assert proc.returncode == 0, proc.stderr
    m = TankMotion(load_case(BOX3D, sets))
    head = open(out / "motion.csv").readline().strip().split(",")
    assert head == ["time", "x", "y", "z", "roll_deg", "pitch_deg", "yaw_deg"]
    rows = np.loadtxt(out / "motion.csv", delimiter=",", skiprows=1)
    k = int(np.argmin(abs(rows[:, 0] - 0.15)))
    assert rows[k, 4] == pytest.approx(np.degrees(m.state(rows[k, 0]).angles[0]), abs=1e-5)
    for d in snapshots(out):
        assert np.allclose(d["lab_position"], m.lab_positions(d["time"], d["position"]), atol=1e-12)
    xdmf = open(out / "snapshots" / "snapshots_lab.xdmf").read()
    assert "lab_position</DataItem></Geometry>" in xdmf.replace("\n", "")


def paraboloid_fit(snapshot, dx, omega, size, g=9.81):
    """(curvature of the water depth against r^2, RMS of depth - (omega^2 r^2 / 2g + c) in
    spacings): depths from the fluid count of square columns 2 dx wide (count dx^3 / (2 dx)^2,
    which the particles' arrangement does not bias), r from the spin axis."""
    from sph_petsc.core.particles import FLUID

    x = snapshot["position"][snapshot["kind"] == FLUID]
    w = 2 * dx
    keys, count = np.unique(np.floor(x[:, :2] / w).astype(int), axis=0, return_counts=True)
    depth = count * dx ** 3 / w ** 2
    r2 = (((keys + 0.5) * w - np.asarray(size[:2]) / 2) ** 2).sum(axis=1)
    dev = depth - omega ** 2 * r2 / (2 * g)
    return float(np.polyfit(r2, depth, 1)[0]), float(np.std(dev)) / dx


@pytest.mark.serial_only
def test_spinning_tank_has_the_paraboloid(tmp_path):
    """cases/rotating_tank_3d.yaml (8 rad/s about the vertical centre line) at dx = 1.25 cm for
    2 s: the water's depth against r^2 has the curvature Omega^2 / 2g within 10 %, and lies on
    the paraboloid within a spacing (RMS over the columns)."""
    from conftest import run_cli
    from sph_petsc.post.analysis import snapshots

    dx = 0.0125
    out = tmp_path / "spin"
    proc = run_cli([os.path.join(CASES, "rotating_tank_3d.yaml"), "--out", str(out), "--quiet",
                    "--set", f"particles.spacing={dx}", "--set", "time.t_end=2"])
    assert proc.returncode == 0, proc.stderr
    case = load_case(os.path.join(CASES, "rotating_tank_3d.yaml"))
    omega = np.radians(case.motion.yaw.rate)
    assert omega == pytest.approx(8.0, rel=1e-6) and TankMotion(case).rotates
    snap = snapshots(out)[-1]
    assert snap["time"] == pytest.approx(2.0)
    curvature, rms = paraboloid_fit(snap, dx, omega, case.tank.size)
    assert curvature == pytest.approx(omega ** 2 / (2 * 9.81), rel=0.10)
    assert rms < 1.0
