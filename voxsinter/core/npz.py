"""Versioned, pickle-free ``.npz`` files: written atomically, read with their format checked.

Every file carries a ``format`` tag and an integer ``format_version``; a reader refuses another
format, a newer version and a corrupt archive with a ValueError that names the file.
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from voxsinter.core.atomic import atomic_path


def json_default(obj: Any) -> Any:
    """``json.dumps(default=...)`` for numpy scalars and arrays."""
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"value of type {type(obj).__name__} is not JSON-serialisable")


def write_npz(path: str | os.PathLike, fmt: str, version: int, **arrays: Any) -> Path:
    """Write ``arrays`` with the format tag and version to ``path`` (atomically)."""
    path = Path(path)
    with atomic_path(path, suffix=".npz") as tmp, open(tmp, "wb") as fh:
        np.savez(fh, format=fmt, format_version=np.int64(version), **arrays)
    return path


def read_npz(path: str | os.PathLike, fmt: str, version: int, what: str) -> dict[str, np.ndarray]:
    """The arrays of a file written by :func:`write_npz` (without the tag and version).

    ``what`` names the kind of file in the error messages ("compact", "LPR checkpoint").
    """
    path = Path(path)
    try:
        # open the file ourselves: np.load(path) leaks its handle when the zip is corrupt
        with open(path, "rb") as fh:
            try:
                data = np.load(fh, allow_pickle=False)
            except ValueError:
                # neither a zip nor an .npy header: numpy takes it for a pickle and says so
                raise ValueError(
                    f"{path} is not a readable voxsinter {what} file (not an .npz archive)"
                ) from None
            if not hasattr(data, "files"):  # a bare .npy array, not an .npz archive
                raise ValueError(f"{path} is not a voxsinter {what} file (not an .npz)")
            with data:
                found = str(data["format"]) if "format" in data.files else None
                if found != fmt:
                    raise ValueError(f"{path} is not a voxsinter {what} file (format {found!r})")
                v = int(data["format_version"])
                if v > version:
                    raise ValueError(
                        f"{path} has {what} format version {v}; this voxsinter reads up to "
                        f"version {version}: upgrade voxsinter"
                    )
                if v < 1:
                    raise ValueError(f"{path} has an invalid {what} format version {v}")
                return {k: data[k] for k in data.files if k not in ("format", "format_version")}
    except (zipfile.BadZipFile, OSError, EOFError, KeyError) as exc:
        if isinstance(exc, FileNotFoundError):
            raise
        raise ValueError(f"{path} is not a readable voxsinter {what} file: {exc}") from None


def read_json(path: str | os.PathLike, text: Any, what: str) -> Any:
    """``json.loads(text)`` with a ValueError naming the file when it is corrupt."""
    try:
        return json.loads(str(text))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path} is not a readable voxsinter {what} file: {exc}") from None
