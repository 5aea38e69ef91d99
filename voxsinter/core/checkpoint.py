"""Checkpoint files of long runs (a packing, an LPR run): the request, the state, the schedule.

A checkpoint is a versioned ``.npz`` file (:mod:`voxsinter.core.npz`, written atomically) holding
the run's arrays and one JSON text ``meta``. ``meta`` carries the request: the arguments that
fix the run's result. A call that resumes compares its own request with the saved one and is
refused, with a ValueError naming the argument, when they differ; the rest of ``meta`` (where
the run had got to) belongs to the run.

Examples
--------
>>> import tempfile
>>> from pathlib import Path
>>> path = Path(tempfile.mkdtemp()) / "run.npz"
>>> _ = save_checkpoint(path, "example", 1, {"request": {"n": 3}}, x=np.arange(3.0))
>>> meta, arrays = load_checkpoint(path, "example", 1, "example checkpoint")
>>> check_request(path, meta["request"], {"n": 3}, context="by a call with ")
>>> arrays["x"].tolist()
[0.0, 1.0, 2.0]
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from voxsinter.core.npz import json_default, read_json, read_npz, write_npz
from voxsinter.core.validation import as_float

__all__ = [
    "SaveClock",
    "as_json",
    "check_request",
    "first_difference",
    "load_checkpoint",
    "save_checkpoint",
]


def as_json(value: Any) -> Any:
    """``value`` as it reads back from JSON (numpy arrays to lists, tuples to lists, ...)."""
    return json.loads(json.dumps(value, default=json_default))


def save_checkpoint(
    path: str | os.PathLike, fmt: str, version: int, meta: Mapping[str, Any], **arrays: Any
) -> Path:
    """Write ``meta`` (as JSON text) and ``arrays`` to ``path`` atomically; returns the path."""
    text = json.dumps(meta, default=json_default, allow_nan=True)
    return write_npz(path, fmt, version, meta=np.str_(text), **arrays)


def load_checkpoint(
    path: str | os.PathLike, fmt: str, version: int, what: str
) -> tuple[dict, dict[str, np.ndarray]]:
    """(meta, arrays) of a file written by :func:`save_checkpoint`.

    Refuses another format, a newer version and a corrupt file with a ValueError that names the
    file and ``what`` ("packing checkpoint", "LPR checkpoint").
    """
    arrays = read_npz(path, fmt, version, what)
    if "meta" not in arrays:
        raise ValueError(f"{path} is not a readable voxsinter {what} file: no 'meta'")
    meta = read_json(path, arrays.pop("meta"), what)
    if not isinstance(meta, dict):
        raise ValueError(f"{path} is not a readable voxsinter {what} file: 'meta' is not a dict")
    return meta, arrays


def first_difference(
    saved: Mapping[str, Any], request: Mapping[str, Any], *, ignore: tuple[str, ...] = ()
) -> str | None:
    """The first key (``request``'s order, then ``saved``'s) whose values differ, or None.

    ``request`` is compared as it reads back from JSON (:func:`as_json`), so numpy values match
    the saved lists; keys in ``ignore`` may differ.
    """
    mine = as_json(dict(request))
    for k in [*mine, *(k for k in saved if k not in mine)]:
        if k not in ignore and (k not in saved or k not in mine or saved[k] != mine[k]):
            return k
    return None


def check_request(
    path: str | os.PathLike,
    saved: Mapping[str, Any],
    request: Mapping[str, Any],
    *,
    context: str,
    ignore: tuple[str, ...] = (),
    labels: Mapping[str, str] | None = None,
) -> None:
    """Refuse to resume from ``path`` when its saved request differs from this call's.

    Parameters
    ----------
    path : str or PathLike
        The checkpoint (named in the message).
    saved, request : Mapping
        The request saved in the file and this call's (compared by :func:`first_difference`).
    context : str
        Says who wrote the file, ending in a space: the message is "checkpoint PATH was written
        {context}another KEY (SAVED; this call: MINE); give the same arguments to resume".
    ignore : tuple of str
        Keys that may differ (limits a resumed run may change).
    labels : Mapping, optional
        Text to name a key by instead of "KEY (SAVED; this call: MINE)".

    Raises
    ------
    ValueError
        Naming the first key that differs.
    """
    k = first_difference(saved, request, ignore=ignore)
    if k is None:
        return
    label = (labels or {}).get(k)
    if label is None:
        mine = as_json(dict(request)).get(k)
        label = f"{k} ({saved.get(k)!r}; this call: {mine!r})"
    raise ValueError(
        f"checkpoint {path} was written {context}another {label}; give the same arguments to resume"
    )


class SaveClock:
    """When the next checkpoint is due: ``every`` seconds of wall time after the last save.

    Parameters
    ----------
    every : float
        Seconds between saves, >= 0 (0: whenever asked). Named ``checkpoint_every`` in errors.
    """

    __slots__ = ("every", "last")

    def __init__(self, every: float):
        self.every = as_float(every, "checkpoint_every", min_value=0.0)
        self.last = time.monotonic()

    def due(self) -> bool:
        """Whether ``every`` seconds have passed since the last :meth:`saved`."""
        return time.monotonic() - self.last >= self.every

    def saved(self) -> None:
        """Note that a checkpoint was written now."""
        self.last = time.monotonic()
