"""Saving result dataclasses (ShapePlan, Rollout) to ``.npz`` and reading them back without loss.

Arrays are stored as arrays; every other field goes into one JSON string (``meta``), so
floats round-trip exactly (JSON writes the shortest repr) and no pickle is involved.
"""

from __future__ import annotations

import json
import os
from dataclasses import fields
from pathlib import Path

import numpy as np

__all__ = ["save_record", "load_record"]


def save_record(record, path: str | os.PathLike, arrays: tuple[str, ...]) -> Path:
    """Write the dataclass ``record`` to ``path``: the fields named in ``arrays`` as arrays.

    The parent folder is created if missing, as for every output of shapeplan.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = {f.name: getattr(record, f.name) for f in fields(record) if f.name not in arrays}
    with open(path, "wb") as fh:
        np.savez(fh, meta=np.array(json.dumps(meta)), **{name: np.asarray(getattr(record, name)) for name in arrays})
    return path


def load_record(cls, path: str | os.PathLike, arrays: tuple[str, ...]):
    """Read a ``cls`` written by :func:`save_record`."""
    with np.load(path, allow_pickle=False) as data:
        meta = json.loads(str(data["meta"]))
        values = {name: data[name] for name in arrays}
    return cls(**values, **meta)
