"""Checkpoints: the whole state of a run at the end of a step, so that it can be continued.

One HDF5 file per checkpoint, ``RUN_DIR/checkpoints/ckpt_<step, 9 digits>.h5``::

    /position  (N, D)  /velocity (N, D)  /pressure (N,)  /kind (N,)  /gid (N,)
    /pressure_rate (N,)
                       the owned particles, rank after rank, each rank's rows in the
                       order of its arrays
    /rows      (P,)    owned particles per rank
    /iterations, /dt   one entry per step so far (the summary's statistics)
    attrs: time, step, ranks, case (the validated case, JSON), state (JSON, below),
           crc32 (JSON: the CRC-32 of each dataset's bytes)

``state`` holds everything else a step depends on or the outputs continue from: the
slab bounds, the PPE's reuse counters, the output clock, the next snapshot number and
the byte length of each CSV file at the checkpoint, the guard counts and phase times
per rank, and the running maxima of the summary.

Continuing bit for bit.  A step's result depends on the particles' values *and on
their order in each rank's arrays* (the order of every SPH sum), on the slab bounds, and
on the state of the PPE solver.  On the same rank count each rank reads its own rows back
in their order and the bounds are restored, so the resumed run repeats the uninterrupted
one bit for bit.  The preconditioner itself (a BoomerAMG hierarchy) is not stored: with
``solver.pc_reuse > 0`` the step after every checkpoint rebuilds it, in the run that
writes the checkpoint as in the run that resumes from it, so both follow the same path;
a signal's checkpoint waits for the step before a scheduled rebuild
(``Simulation._stop_here``), so it is on that path too.  Bit for bit holds on the same
machine and build: another CPU (AVX-512 or not) or another NumPy, hypre or compiler rounds
differently, and two machines agree to the solver tolerance.  On another rank count the particles are redistributed and the slabs
rebalanced from scratch; the result then agrees to round-off, as any two rank counts do.

Atomic.  The file is written as ``ckpt_<step>.h5.tmp`` and renamed (``os.replace`` is
atomic on POSIX), so a ``kill -9`` at any moment leaves the previous checkpoint whole; a
leftover ``.tmp`` is never read.  The two newest checkpoints are kept.

Damaged.  A newest checkpoint that cannot be read whole (cut short by a full disk, or its
bytes damaged: :meth:`Checkpoint.verify`, against the CRC-32 of each dataset) is passed over on ``--resume``: the run says which
file is bad and why on one line, renames it ``.corrupt`` and continues from the previous one.
Only when none is readable is it an error.
"""

from __future__ import annotations

import glob
import json
import os
import re

import numpy as np

from .output import guarded

PARTICLE_FIELDS = ("position", "velocity", "pressure", "kind", "gid", "pressure_rate")
KEEP = 2
_NAME = re.compile(r"ckpt_(\d{9})\.h5$")


def _h5py():
    import h5py

    return h5py


def directory(run_dir):
    return os.path.join(run_dir, "checkpoints")


def list_checkpoints(run_dir):
    """Complete checkpoints of a run, oldest first (``.tmp`` files are not checkpoints)."""
    found = []
    for path in glob.glob(os.path.join(directory(run_dir), "ckpt_*.h5")):
        m = _NAME.search(path)
        if m:
            found.append((int(m.group(1)), path))
    return [p for _, p in sorted(found)]


def latest(run_dir):
    paths = list_checkpoints(run_dir)
    return paths[-1] if paths else None


def _counts(chunks):
    return np.array([len(c) for c in chunks], dtype=np.int64)


def write(comm, run_dir, step, t, parts, series, state):
    """Write a checkpoint collectively; rank 0 renames it into place and prunes old ones.

    ``series``: one value per step so far (name -> list, rank 0's is
    written); ``state``: a JSON-serialisable dict (rank 0's is written).
    """
    h5py = _h5py()
    n = parts.n_owned
    per_rank = {"position": parts.x[:n], "velocity": parts.u[:n], "pressure": parts.p[:n],
                "kind": parts.kind[:n], "gid": parts.pid[:n], "pressure_rate": parts.p_rate[:n]}
    gathered = {k: comm.gather(np.ascontiguousarray(v), root=0) for k, v in per_rank.items()}
    path = os.path.join(directory(run_dir), f"ckpt_{step:09d}.h5")
    if comm.Get_rank() == 0:
        from .. import version as _version

        version = _version()
        tmp = path + ".tmp"

        def write():
            os.makedirs(directory(run_dir), exist_ok=True)
            with h5py.File(tmp, "w") as f:
                sums = {}
                for name, data in [(k, np.concatenate(c)) for k, c in gathered.items()] + \
                        [("rows", _counts(gathered["pressure"]))] + [(k, np.asarray(v)) for k, v in series.items()]:
                    f.create_dataset(name, data=data)
                    sums[name] = _crc(data)
                f.attrs.update({"time": t, "step": step, "ranks": comm.Get_size(), "state": json.dumps(state),
                                "crc32": json.dumps(sums), "version": version})
                f.flush()
                os.fsync(f.id.get_vfd_handle())
            os.replace(tmp, path)
        if guarded(path, write):   # a failed write (a full disk) leaves no file: the .tmp goes
            for old in list_checkpoints(run_dir)[:-KEEP]:
                os.remove(old)
        elif os.path.exists(tmp):
            os.remove(tmp)
    comm.Barrier()
    return path


class Checkpoint:
    """A checkpoint read back: attrs, state, and this rank's rows."""

    def __init__(self, path):
        h5py = _h5py()
        self.path = path
        with h5py.File(path, "r") as f:
            self.time = float(f.attrs["time"])
            self.step = int(f.attrs["step"])
            self.ranks = int(f.attrs["ranks"])
            self.state = json.loads(f.attrs["state"])
            # the version that wrote it (attribute since 0.3.1; earlier ones: their summary.json)
            self.version = str(f.attrs["version"]) if "version" in f.attrs else None
            self.iterations = f["iterations"][()].tolist()
            self.dt = f["dt"][()].tolist()

    skipped = ()   # (path, reason) of newer checkpoints that resume_case passed over

    @property
    def case(self):
        return self.state["case"]

    def verify(self):
        """Read every dataset whole and check that they agree with each other and with the
        attributes; raise ValueError if not (a file cut short, or its bytes damaged)."""
        h5py = _h5py()
        with h5py.File(self.path, "r") as f:
            counts = f["rows"][()]
            n = int(counts.sum())
            if len(counts) != self.ranks or np.any(counts < 0):
                raise ValueError(f"rows {counts.tolist()} do not match {self.ranks} ranks")
            for name in PARTICLE_FIELDS:
                if name not in f:
                    if name == "pressure_rate":
                        continue
                    raise ValueError(f"no /{name}")
                data = f[name][()]
                if len(data) != n:
                    raise ValueError(f"/{name} has {len(data)} rows, /rows says {n}")
                if data.dtype.kind == "f" and not np.all(np.isfinite(data)):
                    raise ValueError(f"/{name} holds a non-finite value")
            if len(self.iterations) != self.step or len(self.dt) != self.step:
                raise ValueError(f"{len(self.dt)} step entries for step {self.step}")
            if "case" not in self.state:
                raise ValueError("its state has no case")
            sums = json.loads(f.attrs["crc32"]) if "crc32" in f.attrs else {}   # (checkpoints before 0.4 have none)
            for name, crc in sums.items():
                if _crc(f[name][()]) != crc:
                    raise ValueError(f"/{name} does not match its checksum")

    def rows(self, rank=None, *names):
        """This rank's rows of per-rank fields, in one read of the file (``rank`` None:
        every row); one array for one name, a tuple for several."""
        h5py = _h5py()
        out = []
        with h5py.File(self.path, "r") as f:
            counts = f["rows"][()]
            for name in names:
                if name not in f and name == "pressure_rate":   # written before 0.3: start from no rate
                    out.append(np.zeros(int(counts.sum() if rank is None else counts[rank])))
                    continue
                if rank is None:
                    out.append(f[name][()])
                else:
                    start = int(counts[:rank].sum())
                    out.append(f[name][start:start + int(counts[rank])])
        return out[0] if len(out) == 1 else tuple(out)

    def particles(self, rank=None):
        """(x, u, p, kind, gid, p_rate) of one rank's rows, or of all rows."""
        return self.rows(rank, *PARTICLE_FIELDS)


def _crc(data):
    """CRC-32 of an array's bytes (zlib), to tell a damaged checkpoint from a whole one."""
    import zlib

    return zlib.crc32(np.ascontiguousarray(data).tobytes())


def _reason(exc):
    """One line about why a checkpoint could not be read."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text[:160]


def required_state():
    """The keys of a checkpoint's ``state`` that a resume reads without a default: the run
    state's saved fields (sph_petsc.core.runstate) and the components' (sph_petsc.core.state:
    the slabs' bounds and counters, the guard counts, the phase times, the PPE's counters,
    the output clock, the outputs' snapshots, CSV lengths and maxima, the next checkpoint)."""
    from dataclasses import fields

    from ..core.runstate import RunState

    return [f.name for f in fields(RunState) if f.metadata.get("saved")] + \
        ["case", "bounds", "rebalances", "migrations", "guard_counts", "phase_seconds", "ppe",
         "clock", "snap_index", "snapshots", "csv_bytes", "max_elev", "next_checkpoint"]


def upgrade_case(raw):
    """A checkpoint's case (a dict) in the keys of this version.

    The case in a checkpoint is the validated case of the version that wrote it.  Each
    change of a key's meaning since checkpoints exist is undone here, oldest first:

    * ``probes.gauges[].y``: until ``efb2eae`` (0.3.0 development builds) ``-1`` stood for
      "mid-width" (the default); since then that is ``null``.
    """
    for g in (raw.get("probes") or {}).get("gauges") or ():
        if isinstance(g, dict) and g.get("y") == -1:
            g["y"] = None
    return raw


def written_by(ck, run_dir):
    """The version that wrote a checkpoint: its attribute, else the run's summary.json, else
    'a version before 0.3.1'."""
    if ck.version:
        return f"version {ck.version}"
    try:
        with open(os.path.join(run_dir, "summary.json")) as fh:
            return f"version {json.load(fh)['version']} (summary.json)"
    except (OSError, ValueError, KeyError, TypeError):
        return "a version before 0.3.1 (no version recorded)"


# --set keys a resumed run may change: the rest of the case is the checkpoint's
RESUMABLE = ("time.t_end", "output.checkpoint_interval", "output.progress_interval")


def resume_case(run_dir, overrides=()):
    """(checkpoint, case) to continue ``run_dir`` from its newest checkpoint, or ConfigError."""
    from ..config.case import ConfigError, apply_override, case_from_dict

    if not os.path.isdir(run_dir):
        raise ConfigError("", f"--resume {run_dir}: no such run directory")
    paths = list_checkpoints(run_dir)
    if not paths:
        raise ConfigError("", f"--resume {run_dir}: no checkpoint in {directory(run_dir)}")
    ck, skipped = None, []
    for path in reversed(paths):   # the newest readable one; a corrupt or cut file is passed over
        try:
            ck = Checkpoint(path)
            ck.verify()
            break
        except Exception as e:   # h5py raises OSError, KeyError, ValueError, RuntimeError... for a damaged file
            skipped.append((path, _reason(e)))
            ck = None
    if ck is None:
        raise ConfigError("", f"--resume {run_dir}: no readable checkpoint ("
                          + "; ".join(f"{os.path.basename(p)}: {r}" for p, r in skipped) + ")")
    ck.skipped = skipped
    missing = [k for k in required_state() if k not in ck.state] + \
        [f"ppe.{k}" for k in ("rows_assembled", "systems", "_layout") if k not in ck.state.get("ppe", {})]
    if missing:
        raise ConfigError("", f"--resume {run_dir}: {os.path.basename(ck.path)} was written by "
                              f"{written_by(ck, run_dir)}, whose state this version cannot continue: it has no "
                              f"{', '.join(missing)}")
    raw = upgrade_case(json.loads(json.dumps(ck.case)))
    for assignment in overrides:
        key = assignment.split("=", 1)[0].strip()
        if key not in RESUMABLE:
            raise ConfigError(key, f"cannot be changed when resuming (the checkpoint's case continues; "
                                   f"--set takes {', '.join(RESUMABLE)})")
        apply_override(raw, assignment)
    try:
        case = case_from_dict(raw)
    except ConfigError as e:
        if any(a.split("=", 1)[0].strip() == e.key for a in overrides):
            raise   # the --set's own value
        raise ConfigError("", f"--resume {run_dir}: {os.path.basename(ck.path)} was written by "
                              f"{written_by(ck, run_dir)}, whose case this version cannot read: {e}") from None
    if not case.time.t_end > ck.time * (1 + 1e-12):
        raise ConfigError("time.t_end", f"{case.time.t_end} s is not after the checkpoint's time {ck.time:.6g} s "
                                        f"(continue a finished run with --set time.t_end=LATER)")
    return ck, case
