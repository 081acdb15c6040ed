"""Checkpoint files: everything a run needs to continue exactly, written atomically.

A checkpoint is taken at the start of a step (state at t_n, before the mesh of t_n is
made): every particle's state at all time levels the integrators use
(:meth:`fsi.particles.protocols.Particle.checkpoint`), the rigid integrator's and the coupling
scheme's history (the last mesh's F0, A and rigid-mode responses, IQN-ILS's kept
secants), the step counter, time, window position, the explicit stable step, the
last step's coupling result, and the runner's own counters; with the case as run and
the versions. Since the meshes are deterministic functions of the state, a run
resumed from it repeats the uninterrupted run to every digit.

The file is one ``.npz``: the arrays, and a JSON description of the nesting that
holds them (no pickle). It is written to a temporary file, flushed to disk and
renamed over the previous one, so a kill while writing leaves the previous
checkpoint usable.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

NAME = "checkpoint.npz"
REQUIRED = ("simulation", "runner", "case", "versions")  # what the runner writes


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be read or does not belong to this run."""


def _encode(obj: Any, arrays: list[np.ndarray]) -> Any:
    if isinstance(obj, np.ndarray):
        arrays.append(obj)
        return {"__array__": len(arrays) - 1}
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, dict):
        if any(not isinstance(k, str) for k in obj):
            raise TypeError("checkpoint dict keys must be strings")
        return {"__dict__": {k: _encode(v, arrays) for k, v in obj.items()}}
    if isinstance(obj, list | tuple):
        kind = "__list__" if isinstance(obj, list) else "__tuple__"
        return {kind: [_encode(v, arrays) for v in obj]}
    if obj is None or isinstance(obj, bool | int | float | str):
        return obj
    raise TypeError(f"cannot checkpoint a {type(obj).__name__}")


def _decode(obj: Any, arrays: Any) -> Any:
    if isinstance(obj, dict):
        if "__array__" in obj:
            return np.array(arrays[f"a{obj['__array__']}"])
        if "__dict__" in obj:
            return {k: _decode(v, arrays) for k, v in obj["__dict__"].items()}
        if "__list__" in obj:
            return [_decode(v, arrays) for v in obj["__list__"]]
        if "__tuple__" in obj:
            return tuple(_decode(v, arrays) for v in obj["__tuple__"])
        raise CheckpointError(f"unknown entry {sorted(obj)} in a checkpoint")
    return obj


def write(path: str | Path, state: dict[str, Any]) -> float:
    """Write ``state`` (nested dicts/lists/tuples of arrays and numbers) atomically;
    the seconds it took."""
    import time

    t0 = time.perf_counter()
    path = Path(path)
    arrays: list[np.ndarray] = []
    meta = json.dumps(_encode(state, arrays))
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "wb") as fh:
            entries: dict[str, np.ndarray] = {"meta": np.array(meta)}
            entries.update({f"a{i}": a for i, a in enumerate(arrays)})
            np.savez(fh, allow_pickle=False, **entries)
            fh.flush()
            os.fsync(fh.fileno())
    except OSError:
        tmp.unlink(missing_ok=True)  # the previous checkpoint stays as it was
        raise
    os.replace(tmp, path)
    return time.perf_counter() - t0


def read(path: str | Path) -> dict[str, Any]:
    """The state written by :func:`write`."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no checkpoint (the run wrote none yet)")
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            state = _decode(meta, data)
    except Exception as err:  # a torn or foreign file: zipfile, OSError, ValueError...
        raise CheckpointError(f"{path}: not a readable checkpoint: {err}") from None
    missing = [k for k in REQUIRED if not isinstance(state, dict) or k not in state]
    if missing:
        raise CheckpointError(f"{path}: not a checkpoint of this fsi (no {', '.join(missing)})")
    return state
