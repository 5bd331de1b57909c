"""Motion files (``motion.type: file``): the table of a tank motion record, read and checked.

Reading only: :class:`sph_petsc.physics.motion.TankMotion` turns the columns into cubic
splines and refuses a record that does not fit the case (``motion.file``, a one-line
ConfigError).
"""

from __future__ import annotations

import numpy as np

from ..config.case import FILE_COLUMNS


def read_motion_file(path):
    """(t, {dof: values}) of a motion file: a header line naming the columns (t and any of
    x, y, z, roll, pitch, yaw), comma- or whitespace-separated, then one row per time.
    Raises ValueError with a one-line reason."""
    try:
        with open(path) as fh:
            lines = [ln for ln in fh.read().splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    except OSError as e:
        raise ValueError(f"cannot read '{path}': {e.strerror}") from None
    except UnicodeDecodeError:
        raise ValueError(f"'{path}' is not a text file") from None
    if len(lines) < 2:
        raise ValueError(f"'{path}' needs a header line and rows")
    split = (lambda s: [c.strip() for c in s.split(",")]) if "," in lines[0] else str.split
    names = [c.lower() for c in split(lines[0])]
    unknown = [c for c in names if c != "t" and c not in FILE_COLUMNS]
    if unknown:
        raise ValueError(f"unknown column '{unknown[0]}' in '{path}' (columns are t, {', '.join(FILE_COLUMNS)})")
    if "t" not in names or len(set(names)) != len(names):
        raise ValueError(f"the header of '{path}' must name a column t and each column once, got {names}")
    rows = []
    for k, ln in enumerate(lines[1:], start=2):
        cells = split(ln)
        try:
            vals = [float(c) for c in cells]
        except ValueError:
            raise ValueError(f"row {k} of '{path}' is not numbers: {ln.strip()[:60]!r}") from None
        if len(vals) != len(names):
            raise ValueError(f"row {k} of '{path}' has {len(vals)} values for {len(names)} columns")
        rows.append(vals)
    data = np.array(rows)
    if not np.all(np.isfinite(data)):
        raise ValueError(f"'{path}' holds a non-finite value")
    t = data[:, names.index("t")]
    if len(t) < 4:
        raise ValueError(f"'{path}' needs at least 4 rows for its cubic spline, got {len(t)}")
    if np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0))
        raise ValueError(f"the time column of '{path}' must increase, but row {k + 3} ({t[k + 1]}) follows {t[k]}")
    return t, {FILE_COLUMNS[c]: data[:, i] for i, c in enumerate(names) if c != "t"}
