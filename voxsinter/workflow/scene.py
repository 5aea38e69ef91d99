"""Scene files: the TOML description of a study (packing, agglomeration, sintering, measures,
outputs).

Every key has a default (so an empty file is the built-in default scene); an unknown key, a value of
the wrong type or an impossible value is a :class:`SceneError` (a ValueError) that names the key
and what is allowed, raised before any work starts. The defaults shared with the functions' keyword
defaults (packing, LPR, measures) are read from :mod:`voxsinter.core.defaults`, so a scene and a
function call left at their defaults agree.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import numbers
import sys
from pathlib import Path

from voxsinter.core import defaults as D
from voxsinter.core.errors import SceneError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "DEFAULT_SCENE",
    "SceneError",
    "load_scene",
    "quick_scene",
    "scene_hash",
    "scene_to_toml",
]

#: Format version of scene files this voxsinter understands (``version`` key).
SCENE_VERSION = 1


# ---- validators: each returns the cleaned value or raises SceneError naming the key -------------
def _int(lo=None, hi=None):
    def check(key, v):
        if isinstance(v, bool) or not isinstance(v, numbers.Integral):
            raise SceneError(f"{key} must be an integer, got {v!r}")
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise SceneError(f"{key} must be in [{lo}, {hi if hi is not None else 'inf'}], got {v}")
        return int(v)

    check.doc = f"integer in [{lo}, {hi if hi is not None else 'inf'}]"
    return check


def _float(lo=None, hi=None, lo_open=False, hi_open=False):
    def check(key, v):
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
            raise SceneError(f"{key} must be a finite number, got {v!r}")
        bad = (lo is not None and (v < lo or (lo_open and v == lo))) or (
            hi is not None and (v > hi or (hi_open and v == hi))
        )
        if bad:
            raise SceneError(f"{key} must be in {_range(lo, hi, lo_open, hi_open)}, got {v}")
        return float(v)

    check.doc = f"number in {_range(lo, hi, lo_open, hi_open)}"
    return check


def _range(lo, hi, lo_open, hi_open):
    left = "(" if lo_open else "["
    right = ")" if hi_open else "]"
    low = "-inf" if lo is None else lo
    high = "inf" if hi is None else hi
    return f"{left}{low}, {high}{right}"


def _bool(key, v):
    if not isinstance(v, bool):
        raise SceneError(f"{key} must be true or false, got {v!r}")
    return v


_bool.doc = "true or false"


def _choice(*allowed):
    def check(key, v):
        if v not in allowed:
            raise SceneError(f"{key} must be one of {', '.join(map(repr, allowed))}; got {v!r}")
        return v

    check.doc = "one of " + ", ".join(map(repr, allowed))
    return check


def _optional(inner):
    def check(key, v):
        if v is None or v == "" or (isinstance(v, str) and v.lower() == "none"):
            return None
        return inner(key, v)

    check.doc = f'{inner.doc}, or "none"'
    return check


def _path_or_none(key, v):
    if v is None or v == "" or v == "none":
        return None
    if not isinstance(v, str):
        raise SceneError(f"{key} must be a file path (string), got {v!r}")
    return v


_path_or_none.doc = "path to a compact .npz, or empty"


def _vv_list(key, v):
    if not isinstance(v, list) or not v:
        raise SceneError(f"{key} must be a non-empty list of solid fractions in (0, 1), got {v!r}")
    out = []
    for k, x in enumerate(v):
        if isinstance(x, bool) or not isinstance(x, numbers.Real) or not 0 < x < 1:
            raise SceneError(f"{key}[{k}] must be a solid fraction in (0, 1), got {x!r}")
        out.append(float(x))
    if any(b <= a for a, b in itertools.pairwise(out)):
        raise SceneError(f"{key} must be strictly increasing, got {out}")
    return out


_vv_list.doc = "increasing list of V_V^S targets in (0, 1)"


def _sphere_methods(key, v):
    allowed = ("mc", "qmc", "exact")
    if isinstance(v, str):
        v = [] if v.lower() == "none" else [v]
    if not isinstance(v, list):
        raise SceneError(f'{key} must be a list drawn from {allowed} (or "none"), got {v!r}')
    for x in v:
        if x not in allowed:
            raise SceneError(
                f"{key} entries must be one of {', '.join(map(repr, allowed))}; got {x!r}"
            )
    return list(dict.fromkeys(v))


_sphere_methods.doc = "list drawn from 'mc', 'qmc', 'exact' (or \"none\")"


def _directions(key, v):
    if v in (3, 13, "iur"):
        return v
    raise SceneError(f'{key} must be 3, 13 or "iur", got {v!r}')


_directions.doc = '3, 13 or "iur"'


def _axes(key, v):
    if (
        not isinstance(v, list)
        or not v
        or any(a not in (0, 1, 2) for a in v)
        or len(set(v)) != len(v)
    ):
        raise SceneError(f"{key} must be a list of distinct axes from 0, 1, 2, got {v!r}")
    return list(v)


_axes.doc = "list of distinct axes from 0, 1, 2"

# ---- the schema: section -> key -> (default, validator, description) ------------------------
SCHEMA: dict[str, dict[str, tuple]] = {
    "scene": {
        "name": (
            "alumina CV 0.24, isotropic",
            None,
            "a name for the study (used in figure titles)",
        ),
        "version": (SCENE_VERSION, _int(1), "scene format version"),
        "seed": (2005, _int(0), "master seed: every random stage derives its seed from it"),
    },
    "packing": {
        "compact": (None, _path_or_none, "load this compact instead of packing"),
        "n": (14301, _int(1, 5_000_000), "number of particles to pack"),
        "cv": (D.CV, _float(0, 2), "coefficient of variation of the radii"),
        "mean_overlap": (
            D.MEAN_OVERLAP,
            _float(0, 0.5, True, True),
            "mean overlap to calibrate to",
        ),
        "box": (
            D.PACKING_BOX,
            _float(1.0, 10.0),
            "side of the container (RVE = unit cube in its centre)",
        ),
    },
    "agglomeration": {
        "n_voids": (0, _int(0), "number of void centres k (0: no agglomeration)"),
        "void_radius": (0.0, _float(0, 0.5), "radius of each void ball"),
    },
    "sintering": {
        "model": ("isotropic", _choice("isotropic", "mass_conserving", "lpr"), "sintering model"),
        "vv": (
            [0.75, 0.85, 0.90, 0.95],
            _vv_list,
            "V_V^S at which steps are recorded (after green)",
        ),
        "include_green": (True, _bool, "record the green compact as the first step"),
        "mu_n": (D.LPR_MU_N, _float(0, None, True), "LPR normal viscosity"),
        "mu_t": (D.LPR_MU_T, _float(0, None, True), "LPR tangential viscosity"),
        "v0": (D.LPR_V0, _choice("size", "constant", "strain"), "LPR free sintering velocity"),
        "max_steps": (D.LPR_MAX_STEPS, _int(1), "LPR time-step limit"),
        "solver": (
            D.LPR_SOLVER,
            _choice("auto", "direct", "pardiso", "superlu", "cg", "amg"),
            "LPR linear solver",
        ),
        "max_move": (
            D.LPR_MAX_MOVE,
            _float(0, 0.5, True),
            "LPR: largest move per step, fraction of radius",
        ),
    },
    "measures": {
        "spheres": ([D.SPHERE_METHOD], _sphere_methods, "sphere-geometry methods"),
        "n_points": (D.N_POINTS, _int(1000, 10**10), "points for mc/qmc sphere measures"),
        "voxels": (D.VOXELS, _int(0, 4096), "voxels per RVE side for image measures (0: none)"),
        "directions": (D.DIRECTIONS, _directions, "test-line directions of the image measures"),
        "grain_boundaries": (True, _bool, "label image and S_V^SS from voxels"),
        "tessellation": (True, _bool, "SKIZ tessellation of sections and SAF-CA maps"),
        "tessellation_every": (
            D.TESSELLATION_EVERY,
            _int(1),
            "voxel spacing between tessellated sections",
        ),
        "tessellation_axes": ([0, 1, 2], _axes, "axes normal to the tessellated sections"),
        "tessellation_min_vv": (0.7, _float(0, 1), "tessellate only steps at or above this V_V"),
    },
    "outputs": {
        "tiff": (True, _bool, "write the voxel RVE of each step as an ImageJ TIFF"),
        "figures": (True, _bool, "write figures/"),
        "views": (True, _bool, "write 3-D views (pyvista, or matplotlib fallback)"),
        "save_compacts": (True, _bool, "write each step's compact as .npz"),
    },
}


def _defaults() -> dict:
    return {sec: {k: copy.deepcopy(v[0]) for k, v in keys.items()} for sec, keys in SCHEMA.items()}


#: The built-in default scene: a reference-like alumina compact (14,301 spheres, CV 0.24, 0.5%
#: mean overlap), isotropic sintering measured at green, 0.75, 0.85, 0.90 and 0.95.
DEFAULT_SCENE = _defaults()


def load_scene(scene: str | Path | dict | None = None) -> dict:
    """Read and validate a scene: a TOML path, a TOML string, a dict, or None (the default scene).

    Returns a complete scene dict (every key present).

    Raises
    ------
    SceneError
        For an unknown section or key, a bad value, or an unreadable file, naming the key.

    Examples
    --------
    >>> s = load_scene({"packing": {"n": 500}})
    >>> s["packing"]["n"], s["packing"]["cv"]
    (500, 0.24)
    >>> load_scene({"packing": {"nn": 5}})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    voxsinter.core.errors.SceneError: unknown key packing.nn; allowed keys in [packing]: ...
    """
    source = "<dict>"
    if scene is None:
        raw: dict = {}
    elif isinstance(scene, dict):
        raw = copy.deepcopy(scene)
    elif isinstance(scene, (str, Path)):
        text, source = _read_text(scene)
        try:
            raw = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SceneError(f"{source} is not valid TOML: {exc}") from None
    else:
        raise TypeError(
            f"scene must be a path, a TOML string, a dict or None, got {type(scene).__name__}"
        )
    out = _defaults()
    for sec, values in raw.items():
        if sec not in SCHEMA:
            raise SceneError(f"unknown section [{sec}] in {source}; allowed: {', '.join(SCHEMA)}")
        if not isinstance(values, dict):
            raise SceneError(f"[{sec}] must be a table of keys, got {values!r}")
        for key, value in values.items():
            if key not in SCHEMA[sec]:
                raise SceneError(
                    f"unknown key {sec}.{key}; allowed keys in [{sec}]: {', '.join(SCHEMA[sec])}"
                )
            validator = SCHEMA[sec][key][1]
            out[sec][key] = value if validator is None else validator(f"{sec}.{key}", value)
    if out["scene"]["version"] > SCENE_VERSION:
        raise SceneError(
            f"scene.version is {out['scene']['version']}; this voxsinter reads scene format "
            f"version {SCENE_VERSION} or older: upgrade voxsinter"
        )
    if not isinstance(out["scene"]["name"], str):
        raise SceneError(f"scene.name must be a string, got {out['scene']['name']!r}")
    if out["measures"]["voxels"] and out["measures"]["voxels"] < 16:
        raise SceneError(
            f"measures.voxels must be 0 (none) or at least 16, got {out['measures']['voxels']}"
        )
    if out["measures"]["tessellation"] and not out["measures"]["voxels"]:
        raise SceneError("measures.tessellation needs voxel images: set measures.voxels > 0")
    if not out["measures"]["spheres"] and not out["measures"]["voxels"]:
        raise SceneError("measures: ask for at least one of measures.spheres or measures.voxels")
    return out


def _read_text(scene) -> tuple[str, str]:
    path = Path(scene)
    looks_like_path = isinstance(scene, Path) or (
        "\n" not in str(scene) and "=" not in str(scene) and str(scene).endswith(".toml")
    )
    if looks_like_path or (isinstance(scene, str) and path.suffix == ".toml"):
        try:
            return path.read_text(encoding="utf-8"), str(path)
        except FileNotFoundError:
            raise SceneError(f"scene file {path} does not exist") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise SceneError(f"scene file {path} cannot be read: {exc}") from None
    return str(scene), "<string>"


def quick_scene(scene: dict) -> dict:
    """A smaller, faster version of ``scene`` (for ``--quick`` and smoke tests)."""
    s = copy.deepcopy(scene)
    s["packing"]["n"] = min(s["packing"]["n"], 2000)
    s["measures"]["n_points"] = min(s["measures"]["n_points"], 200_000)
    if s["measures"]["voxels"]:
        s["measures"]["voxels"] = min(s["measures"]["voxels"], 96)
        s["measures"]["tessellation_every"] = max(s["measures"]["tessellation_every"], 12)
    return s


def scene_hash(scene: dict) -> str:
    """A short stable hash of a validated scene (to check a resume uses the same scene)."""
    text = json.dumps(scene, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def scene_to_toml(scene: dict) -> str:
    """Write a validated scene back as TOML text (None values are written as "none")."""
    lines = []
    for sec, values in scene.items():
        lines.append(f"[{sec}]")
        for key, value in values.items():
            lines.append(f"{key} = {_toml_value(value)}")
        lines.append("")
    return "\n".join(lines)


def _toml_value(v) -> str:
    if v is None:
        return '"none"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)


def scene_reference() -> str:
    """Markdown table of every scene key with its default and allowed values (for the README)."""
    rows = ["| key | default | allowed | meaning |", "| --- | --- | --- | --- |"]
    for sec, keys in SCHEMA.items():
        for key, (default, validator, doc) in keys.items():
            allowed = getattr(validator, "doc", "string") if validator else "string"
            rows.append(f"| `{sec}.{key}` | `{_toml_value(default)}` | {allowed} | {doc} |")
    return "\n".join(rows)
