"""The checkpoint file of one LPR run: its parameters, where it had got to, and its solver state.

The file (format ``voxsinter.lpr_checkpoint``, version 1) holds the run's problem (viscosities,
contact law and weights, V0, solver) and settings, a digest of the green compact, the step,
model time, status and ``rng`` state, the current compact, the last velocities (the warm start),
the Verlet pair list with the positions it was built at, the recorded history, and, for the
neck law's AMG solve, the centres and radii its current hierarchy was built from (the resumed
run builds the same hierarchy again, so that it continues bit for bit).
:mod:`voxsinter.core.checkpoint` writes, reads and matches it. Files written before the renames
of ``measure`` / ``sphere_method`` to ``vv_method`` and of ``weight`` to ``contact_weight`` (and
without ``contact_law``: the point-contact law) are read in today's names.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
from pathlib import Path

import numpy as np

from voxsinter.core import checkpoint as ckpt
from voxsinter.core.compact import Compact
from voxsinter.core.measures import Measures

__all__ = ["CHECKPOINT_FORMAT", "CHECKPOINT_VERSION", "digest", "load_run", "save_run"]

CHECKPOINT_FORMAT = "voxsinter.lpr_checkpoint"
CHECKPOINT_VERSION = 1
# settings a resumed run may change (limits and display); every other one must match
_MUTABLE_SETTINGS = ("until_vv", "max_steps", "progress", "record_every")
_MUTABLE_PROBLEM = ("solver", "tol")  # e.g. to get past a failed solve
_WHAT = "LPR checkpoint"


def digest(compact: Compact) -> str:
    """SHA-256 of a compact's centres, radii and RVE (what identifies the green compact).

    Examples
    --------
    >>> import voxsinter as vs
    >>> len(digest(vs.Compact([[0.5, 0.5, 0.5]], [0.1])))
    64
    """
    h = hashlib.sha256()
    for a in (compact.centers, compact.radii, compact.rve):
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()


def settings_dict(settings) -> dict:
    """The run settings as a JSON-able dict (without ``extra``)."""
    return {k: v for k, v in dataclasses.asdict(settings).items() if k != "extra"}


def saved_settings(saved: dict) -> dict:
    """A checkpoint's settings in today's names: ``measure`` (whose "auto" was "exact") and
    ``sphere_method`` became ``vv_method``."""
    out = dict(saved)
    if "measure" in out and "sphere_method" not in out and "vv_method" not in out:
        old = out.pop("measure")
        out["vv_method"] = "exact" if old == "auto" else old
    if "sphere_method" in out and "vv_method" not in out:
        out["vv_method"] = out.pop("sphere_method")
    return out


def saved_problem(saved: dict) -> dict:
    """A checkpoint's problem in today's names (``weight`` became ``contact_weight``; files
    without ``contact_law`` are of the point-contact law)."""
    out = dict(saved)
    if "weight" in out and "contact_weight" not in out:
        out["contact_weight"] = out.pop("weight")
    out.setdefault("contact_law", "point")
    return out


def read(path) -> tuple[dict, dict]:
    """(meta, arrays) of an LPR checkpoint; refuses other, newer or corrupt files."""
    meta, arrays = ckpt.load_checkpoint(path, CHECKPOINT_FORMAT, CHECKPOINT_VERSION, _WHAT)
    try:
        for k in ("pairs_i", "pairs_j"):
            arrays[k] = arrays[k].astype(np.int64)
    except KeyError as exc:
        raise ValueError(f"{path} is not a readable voxsinter {_WHAT} file: {exc}") from None
    return meta, arrays


def save_run(run, path: str | os.PathLike) -> Path:
    """Write the whole state of an :class:`~voxsinter.LPRRun` to ``path`` (atomically)."""
    path = Path(path)
    cur = run._current
    comp = cur.compact
    cache = run._cache
    source = cache.source if cache.ml is not None else None
    meta = {
        "problem": run._prob.describe(),
        "settings": settings_dict(run._set),
        "green_digest": run._green_digest,
        "step": run._step,
        "time": run._time,
        "status": run.status,
        "warned": run._warned,
        "rng": run._rng.bit_generator.state,
        "current": {
            "dt": cur.dt,
            "vv": cur.vv,
            "shrinkage": cur.shrinkage,
            "measures": dataclasses.asdict(cur.measures),
            "solve": None if cur.solve is None else dataclasses.asdict(cur.solve),
            "n_contacts": cur.n_contacts,
            "contacts_seconds": cur.contacts_seconds,
            "assembly_seconds": cur.assembly_seconds,
            "rebuilt": cur.rebuilt,
        },
        "amg_iters0": None if source is None else cache.iters0,
        "amg_excess": None if source is None else cache.excess,
        "compact_info": comp.info,
        "history": run.history,
    }
    empty = np.zeros(0)
    arrays = {
        "centers": comp.centers,
        "radii": comp.radii,
        "box": comp.box,
        "rve": comp.rve,
        "target": run._target,
        "velocities": empty if run.velocities is None else run.velocities,
        "pairs_i": empty if run._pairs is None else run._pairs[0],
        "pairs_j": empty if run._pairs is None else run._pairs[1],
        "ref_centers": empty if run._ref is None else run._ref[0],
        "ref_radii": empty if run._ref is None else run._ref[1],
        "amg_centers": empty if source is None else source[0],
        "amg_radii": empty if source is None else source[1],
        "amg_pairs_i": empty if source is None else source[2],
        "amg_pairs_j": empty if source is None else source[3],
    }
    ckpt.save_checkpoint(
        path,
        CHECKPOINT_FORMAT,
        CHECKPOINT_VERSION,
        meta,
        has_velocities=np.bool_(run.velocities is not None),
        has_pairs=np.bool_(run._pairs is not None),
        has_amg=np.bool_(source is not None),
        **arrays,
    )
    return path


def load_run(cls, path, green, problem, settings, rng, every, *, state_cls):
    """An :class:`~voxsinter.LPRRun` (class ``cls``, states of class ``state_cls``) continued
    from the checkpoint ``path``.

    The green compact, the problem and the settings must be those of the run that wrote it
    (but for ``_MUTABLE_PROBLEM`` and ``_MUTABLE_SETTINGS``); ValueError otherwise.
    """
    from voxsinter.sintering._lpr_assembly import SolveInfo

    meta, arr = read(path)
    ckpt.check_request(
        path,
        {"green_digest": meta["green_digest"]},
        {"green_digest": digest(green)},
        context="by a run of ",
        labels={"green_digest": "green compact"},
    )
    ckpt.check_request(
        path,
        saved_problem(meta["problem"]),
        problem.describe(),
        context="with other LPR parameters: ",
        ignore=_MUTABLE_PROBLEM,
    )
    ckpt.check_request(
        path,
        saved_settings(meta["settings"]),
        settings_dict(settings),
        context="with other LPR settings: ",
        ignore=_MUTABLE_SETTINGS,
    )
    # everything that follows from the green compact is derived again, as in a new run
    run = cls(green, problem, settings, rng, checkpoint=path, checkpoint_every=every)
    rng.bit_generator.state = meta["rng"]
    run.velocities = arr["velocities"] if arr["has_velocities"] else None
    run._pairs = (arr["pairs_i"], arr["pairs_j"]) if arr["has_pairs"] else None
    run._ref = (arr["ref_centers"], arr["ref_radii"]) if arr["has_pairs"] else None
    run._time, run._step, run._warned = meta["time"], meta["step"], meta["warned"]
    cur = meta["current"]
    comp = Compact(
        arr["centers"], arr["radii"], box=arr["box"], rve=arr["rve"], info=meta["compact_info"]
    )
    run._current = state_cls(
        compact=comp,
        step=run._step,
        time=run._time,
        dt=cur["dt"],
        vv=cur["vv"],
        measures=Measures(**cur["measures"]),
        shrinkage=cur["shrinkage"],
        solve=None if cur["solve"] is None else SolveInfo(**cur["solve"]),
        n_contacts=cur["n_contacts"],
        contacts_seconds=cur["contacts_seconds"],
        assembly_seconds=cur["assembly_seconds"],
        rebuilt=cur["rebuilt"],
    )
    run.states = [run._current]
    run.history = meta["history"]
    if meta["status"] == "boundary":
        run.status = "boundary"
    # the AMG hierarchy of the neck law's iterative solve, rebuilt from where it was built
    same_solver = meta["problem"].get("solver") == problem.solver
    if "has_amg" in arr and arr["has_amg"] and run._pairs is not None and same_solver:
        pairs = (arr["amg_pairs_i"], arr["amg_pairs_j"]) if "amg_pairs_i" in arr else run._pairs
        problem.build_hierarchy(arr["amg_centers"], arr["amg_radii"], *pairs, run._cache)
        run._cache.iters0 = meta.get("amg_iters0")
        run._cache.excess = meta.get("amg_excess") or 0
    return run
