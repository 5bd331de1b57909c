"""Checkpoints: the whole state of a run at the end of a step, so that it can be continued.

One HDF5 file per checkpoint, ``RUN_DIR/checkpoints/ckpt_<step, 9 digits>.h5``::

    /position  (N, D)  /velocity (N, D)  /pressure (N,)  /kind (N,)  /gid (N,)
    /pressure_rate (N,)
                       the owned particles, rank after rank, each rank's rows in the
                       order of its arrays
    /rows      (P,)    owned particles per rank
    /iterations, /dt   one entry per step so far (the summary's statistics)
    attrs: time, step, ranks, case (the validated case, JSON), state (JSON, below)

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
writes the checkpoint as in the run that resumes from it, so both follow the same path
(a checkpoint taken on a signal is off that schedule: the resumed run then agrees to the
solver tolerance).  On another rank count the particles are redistributed and the slabs
rebalanced from scratch; the result then agrees to round-off, as any two rank counts do.

Atomic.  The file is written as ``ckpt_<step>.h5.tmp`` and renamed (``os.replace`` is
atomic on POSIX), so a ``kill -9`` at any moment leaves the previous checkpoint whole; a
leftover ``.tmp`` is never read.  The two newest checkpoints are kept.
"""

from __future__ import annotations

import glob
import json
import os
import re

import numpy as np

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
        os.makedirs(directory(run_dir), exist_ok=True)
        tmp = path + ".tmp"
        with h5py.File(tmp, "w") as f:
            for name, chunks in gathered.items():
                f.create_dataset(name, data=np.concatenate(chunks))
            f.create_dataset("rows", data=_counts(gathered["pressure"]))
            for name, values in series.items():
                f.create_dataset(name, data=np.asarray(values))
            f.attrs.update({"time": t, "step": step, "ranks": comm.Get_size(), "state": json.dumps(state)})
            f.flush()
            os.fsync(f.id.get_vfd_handle())
        os.replace(tmp, path)
        for old in list_checkpoints(run_dir)[:-KEEP]:
            os.remove(old)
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
            self.iterations = f["iterations"][()].tolist()
            self.dt = f["dt"][()].tolist()

    @property
    def case(self):
        return self.state["case"]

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


# --set keys a resumed run may change: the rest of the case is the checkpoint's
RESUMABLE = ("time.t_end", "output.checkpoint_interval", "output.progress_interval")


def resume_case(run_dir, overrides=()):
    """(checkpoint, case) to continue ``run_dir`` from its newest checkpoint, or ConfigError."""
    from .config import ConfigError, apply_override, case_from_dict

    if not os.path.isdir(run_dir):
        raise ConfigError("", f"--resume {run_dir}: no such run directory")
    path = latest(run_dir)
    if path is None:
        raise ConfigError("", f"--resume {run_dir}: no checkpoint in {directory(run_dir)}")
    try:
        ck = Checkpoint(path)
    except (OSError, KeyError, ValueError) as e:
        raise ConfigError("", f"checkpoint '{path}' cannot be read ({e})") from None
    raw = json.loads(json.dumps(ck.case))
    for assignment in overrides:
        key = assignment.split("=", 1)[0].strip()
        if key not in RESUMABLE:
            raise ConfigError(key, f"cannot be changed when resuming (the checkpoint's case continues; "
                                   f"--set takes {', '.join(RESUMABLE)})")
        apply_override(raw, assignment)
    case = case_from_dict(raw)
    if not case.time.t_end > ck.time * (1 + 1e-12):
        raise ConfigError("time.t_end", f"{case.time.t_end} s is not after the checkpoint's time {ck.time:.6g} s "
                                        f"(continue a finished run with --set time.t_end=LATER)")
    return ck, case
