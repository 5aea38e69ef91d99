"""Scene files: the TOML description of a study (packing, agglomeration, sintering, measures,
outputs) or of an ensemble of studies (``scene.realizations``, ``variants``).

Every key has a default (so an empty file is the built-in default scene); an unknown key, a value of
the wrong type or an impossible value is a :class:`SceneError` (a ValueError) that names the key
and what is allowed, raised before any work starts. The defaults shared with the functions' keyword
defaults (packing, LPR, measures) are read from :mod:`voxsinter.core.defaults`, so a scene and a
function call left at their defaults agree.

Besides its sections, a scene may list ``variants``: an array of tables, each with a ``name`` and
overrides of keys of the sections packing, agglomeration, sintering and measures (checked by the
same validators), for instance::

    [[variants]]
    name = "isotropic"

    [[variants]]
    name = "lpr"
    sintering = { model = "lpr" }

Each variant is the scene with its overrides applied (:func:`apply_variant`); an ensemble
(:mod:`voxsinter.workflow.ensemble`) runs every variant on every realization, the first variant
being the reference of the paired differences. A scene's validated dict always has a
``variants`` list (empty: no variants).
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import numbers
import re
import sys
from pathlib import Path
from typing import Any

from voxsinter.core import defaults as D
from voxsinter.core.errors import SceneError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "DEFAULT_SCENE",
    "VARIANT_SECTIONS",
    "SceneError",
    "apply_variant",
    "curve_sources",
    "is_ensemble",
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


def _set_doc(fn: Any, text: str) -> None:
    """Attach the one-line description a scene key's checker shows in messages."""
    fn.doc = text


def _bool(key, v):
    if not isinstance(v, bool):
        raise SceneError(f"{key} must be true or false, got {v!r}")
    return v


_set_doc(_bool, "true or false")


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


_set_doc(_path_or_none, "path to a compact .npz, or empty")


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


_set_doc(_vv_list, "increasing list of V_V^S targets in (0, 1)")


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


_set_doc(_sphere_methods, "list drawn from 'mc', 'qmc', 'exact' (or \"none\")")


def _directions(key, v):
    if v in (3, 13, "iur"):
        return v
    raise SceneError(f'{key} must be 3, 13 or "iur", got {v!r}')


_set_doc(_directions, '3, 13 or "iur"')


def _axes(key, v):
    if (
        not isinstance(v, list)
        or not v
        or any(a not in (0, 1, 2) for a in v)
        or len(set(v)) != len(v)
    ):
        raise SceneError(f"{key} must be a list of distinct axes from 0, 1, 2, got {v!r}")
    return list(v)


_set_doc(_axes, "list of distinct axes from 0, 1, 2")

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
        "realizations": (
            D.REALIZATIONS,
            _int(1),
            "realizations (packings from seeds spawned from scene.seed; > 1: an ensemble)",
        ),
    },
    "packing": {
        "compact": (None, _path_or_none, "load this compact instead of packing"),
        "n": (14301, _int(1, 5_000_000), "number of particles to pack"),
        "cv": (D.CV, _float(0, 2), "coefficient of variation of the radii"),
        "method": (
            D.PACKING_METHOD,
            _choice("roll", "mc"),
            "deposition: roll (drop and roll to rest on three supports) or mc (the reference's "
            "potential-function Monte Carlo)",
        ),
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
        "contact_law": (
            "point",
            _choice("point", "neck"),
            "LPR contact law: point contacts (the reference) or finite necks",
        ),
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
        "voxels_per_radius": (
            0.0,
            _float(0, 200),
            "voxels per mean particle radius R/h of the voxel RVE (0: use measures.voxels)",
        ),
        "extrapolate": (
            True,
            _bool,
            "also report voxel estimates extrapolated to zero voxel size (grids N, N/2, N/4)",
        ),
        "directions": (D.DIRECTIONS, _directions, "test-line directions of the image measures"),
        "grain_boundaries": (True, _bool, "label image and S_V^SS from voxels"),
        "tessellation": (True, _bool, "SKIZ tessellation of sections and SAF-CA maps"),
        "section_pixels_per_radius": (
            D.SECTION_PIXELS_PER_RADIUS,
            _float(0, 500),
            "R/h of the tessellated sections, cut from the spheres (0: planes of the voxel RVE)",
        ),
        "tessellation_every": (
            D.TESSELLATION_EVERY,
            _int(1),
            "pixel spacing between tessellated sections",
        ),
        "tessellation_axes": ([0, 1, 2], _axes, "axes normal to the tessellated sections"),
        "tessellation_min_vv": (0.7, _float(0, 1), "tessellate only steps at or above this V_V"),
        "min_pore_area": (
            0,
            _int(0),
            "pores below this many pixels are filled before tessellating",
        ),
        "min_pore_radius": (
            D.MIN_PORE_RADIUS,
            _float(0, 1),
            "sections: pores of area below pi (f R)^2 are filled too (f in mean radii)",
        ),
        "include_edge_cells": (False, _bool, "count the cells of pores touching a section edge"),
        "topology": (
            True,
            _bool,
            "exact topology of each step: Betti numbers, Euler characteristic, open and closed"
            " porosity, void spanning (vs.sphere_topology)",
        ),
        "pore_closure": (
            "auto",
            _choice("auto", "bisection", "path", "none"),
            "pore-closure point (closed porosity = porosity / 2, void stops spanning):"
            " bisection on the isotropically grown green compact, read off the steps, or auto"
            " (bisection for the isotropic model, else the steps)",
        ),
        "map_weight": (
            "number",
            _choice("number", "area"),
            "SAF-CA map frequency by number of cells or by cell area",
        ),
    },
    "outputs": {
        "tiff": (True, _bool, "write the voxel RVE of each step as an ImageJ TIFF"),
        "figures": (True, _bool, "write figures/"),
        "views": (True, _bool, "write 3-D views (pyvista, or matplotlib fallback)"),
        "save_compacts": (True, _bool, "write each step's compact as .npz"),
        "realization_outputs": (
            False,
            _bool,
            "ensembles: also write each realization's TIFFs, compacts, figures and views",
        ),
    },
}

#: Sections a variant may override (``scene`` and ``outputs`` are the ensemble's own).
VARIANT_SECTIONS = ("packing", "agglomeration", "sintering", "measures")
#: What a variant's name may be: it names a folder (``realizations/r00/<name>/``).
_VARIANT_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
#: Keys of a scene that only an ensemble reads, with the values that make a plain study; a scene
#: hash leaves them out at these values, so the hash of a single study's scene did not change
#: when ensembles came.
_ENSEMBLE_DEFAULTS = {
    ("scene", "realizations"): D.REALIZATIONS,
    ("outputs", "realization_outputs"): False,
}


def _defaults() -> dict:
    out: dict = {
        sec: {k: copy.deepcopy(v[0]) for k, v in keys.items()} for sec, keys in SCHEMA.items()
    }
    out["variants"] = []
    return out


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
    variants = raw.pop("variants", [])
    for sec, values in raw.items():
        if sec not in SCHEMA:
            raise SceneError(
                f"unknown section [{sec}] in {source}; allowed: {', '.join(SCHEMA)}, variants"
            )
        if not isinstance(values, dict):
            raise SceneError(f"[{sec}] must be a table of keys, got {values!r}")
        for key, value in values.items():
            out[sec][key] = _check_key(sec, key, value, f"{sec}.{key}")
    if out["scene"]["version"] > SCENE_VERSION:
        raise SceneError(
            f"scene.version is {out['scene']['version']}; this voxsinter reads scene format "
            f"version {SCENE_VERSION} or older: upgrade voxsinter"
        )
    if not isinstance(out["scene"]["name"], str):
        raise SceneError(f"scene.name must be a string, got {out['scene']['name']!r}")
    _check_consistency(out, "")
    out["variants"] = _check_variants(variants, out)
    return out


def _check_key(sec: str, key: str, value, where: str):
    """The validated value of ``sec.key`` (named ``where`` in errors)."""
    if key not in SCHEMA[sec]:
        raise SceneError(f"unknown key {where}; allowed keys in [{sec}]: {', '.join(SCHEMA[sec])}")
    validator = SCHEMA[sec][key][1]
    return value if validator is None else validator(where, value)


def _check_consistency(out: dict, where: str) -> None:
    """Checks across keys of one (merged) scene; ``where`` prefixes the message (a variant)."""
    sn = out["sintering"]
    if sn["contact_law"] == "point" and sn["solver"] in ("cg", "amg"):
        raise SceneError(
            f'{where}sintering.solver = {sn["solver"]!r} needs sintering.contact_law = "neck": '
            "the point-contact system is nearly singular along rolling and twisting, and its "
            'iterative solves do not converge (use "auto" or "direct")'
        )
    ms = out["measures"]
    if ms["voxels"] and ms["voxels"] < 16:
        raise SceneError(
            f"{where}measures.voxels must be 0 (none) or at least 16, got {ms['voxels']}"
        )
    if ms["tessellation"] and not (ms["voxels"] or ms["section_pixels_per_radius"]):
        raise SceneError(
            f"{where}measures.tessellation needs sections: set measures.section_pixels_per_radius"
            " > 0 (cut from the spheres) or measures.voxels > 0 (planes of the voxel RVE)"
        )
    if ms["voxels_per_radius"] and not ms["voxels"]:
        raise SceneError(
            f"{where}measures.voxels_per_radius needs voxel measures: measures.voxels = 0 "
            "turns them off"
        )
    if not ms["spheres"] and not ms["voxels"]:
        raise SceneError(
            f"{where}measures: ask for at least one of measures.spheres or measures.voxels"
        )


def _check_variants(raw, scene: dict) -> list[dict]:
    """The validated ``variants`` list: each ``{"name": ..., <section>: {key: value}}`` with only
    the overridden keys, every value validated, every merged scene consistent."""
    allowed = ", ".join(("name", *VARIANT_SECTIONS))
    if not isinstance(raw, list) or not all(isinstance(v, dict) for v in raw):
        raise SceneError(
            f"variants must be a list of tables ({{name = ..., <section> = {{...}}}}), got {raw!r}"
        )
    out: list[dict] = []
    for i, variant in enumerate(raw):
        name = variant.get("name")
        if not isinstance(name, str) or not _VARIANT_NAME.fullmatch(name):
            raise SceneError(
                f"variants[{i}].name must be a non-empty name of letters, digits, '.', '_' or "
                f"'-' (it names a folder), got {name!r}"
            )
        if name in {v["name"] for v in out}:
            raise SceneError(f"variants[{i}].name: {name!r} names two variants; names are unique")
        where = f"variants[{i}] ({name})"
        clean: dict = {"name": name}
        for sec, values in variant.items():
            if sec == "name":
                continue
            if sec in ("scene", "outputs"):
                raise SceneError(
                    f"{where}: [{sec}] cannot be overridden by a variant; a variant overrides "
                    f"keys of {', '.join(VARIANT_SECTIONS)}"
                )
            if sec not in VARIANT_SECTIONS:
                raise SceneError(f"unknown key variants[{i}].{sec}; allowed keys: {allowed}")
            if not isinstance(values, dict):
                raise SceneError(f"variants[{i}].{sec} must be a table of keys, got {values!r}")
            clean[sec] = {
                key: _check_key(sec, key, value, f"variants[{i}].{sec}.{key}")
                for key, value in values.items()
            }
        _check_consistency(apply_variant(scene, clean), f"{where}: ")
        out.append(clean)
    return out


def apply_variant(scene: dict, variant: dict) -> dict:
    """The scene of one variant: ``scene`` with the variant's overrides, and no variants.

    Parameters
    ----------
    scene : dict
        A validated scene.
    variant : dict
        One entry of ``scene["variants"]`` (``{"name": ..., <section>: {key: value}}``).

    Returns
    -------
    dict
        A new scene dict (``scene`` is not changed).

    Examples
    --------
    >>> s = load_scene({"variants": [{"name": "lpr", "sintering": {"model": "lpr"}}]})
    >>> v = apply_variant(s, s["variants"][0])
    >>> v["sintering"]["model"], s["sintering"]["model"], v["variants"]
    ('lpr', 'isotropic', [])
    """
    out = copy.deepcopy({k: v for k, v in scene.items() if k != "variants"})
    for sec in VARIANT_SECTIONS:
        out[sec].update(copy.deepcopy(variant.get(sec, {})))
    out["variants"] = []
    return out


def is_ensemble(scene: dict) -> bool:
    """Whether a validated scene describes an ensemble: more than one realization, or variants.

    Examples
    --------
    >>> is_ensemble(load_scene(None)), is_ensemble(load_scene({"scene": {"realizations": 3}}))
    (False, True)
    """
    return scene["scene"]["realizations"] > 1 or bool(scene.get("variants"))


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
    """A smaller, faster version of ``scene`` (for ``--quick`` and smoke tests).

    Every variant is shrunk too: the quick scene's variant is the quick version of the variant's
    scene.
    """
    s = _quick_sections(scene)
    base = _quick_sections(apply_variant(scene, {}))
    variants = []
    for variant in scene.get("variants", []):
        quick = _quick_sections(apply_variant(scene, variant))
        clean: dict = {"name": variant["name"]}
        for sec in VARIANT_SECTIONS:
            keys = {
                k: v
                for k, v in quick[sec].items()
                if k in variant.get(sec, {}) or v != base[sec][k]
            }
            if keys:
                clean[sec] = keys
        variants.append(clean)
    s["variants"] = variants
    return s


def _quick_sections(scene: dict) -> dict:
    s = copy.deepcopy(scene)
    s["packing"]["n"] = min(s["packing"]["n"], 2000)
    s["measures"]["n_points"] = min(s["measures"]["n_points"], 200_000)
    if s["measures"]["voxels"]:
        s["measures"]["voxels"] = min(s["measures"]["voxels"], 96)
        s["measures"]["voxels_per_radius"] = min(s["measures"]["voxels_per_radius"], 6.0)
        s["measures"]["tessellation_every"] = max(s["measures"]["tessellation_every"], 12)
    s["measures"]["section_pixels_per_radius"] = min(
        s["measures"]["section_pixels_per_radius"], 6.0
    )
    return s


def scene_hash(scene: dict) -> str:
    """A short stable hash of a validated scene (to check a resume uses the same scene).

    The ensemble keys at their plain-study values (one realization, no variants, no
    realization outputs) are left out, so a single study's hash is the one it had before
    ensembles existed.
    """
    plain = copy.deepcopy(scene)
    for (sec, key), value in _ENSEMBLE_DEFAULTS.items():
        if sec in plain and plain[sec].get(key, value) == value:
            plain[sec].pop(key, None)
    if not plain.get("variants"):
        plain.pop("variants", None)
    text = json.dumps(plain, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def scene_to_toml(scene: dict) -> str:
    """Write a validated scene back as TOML text (None values are written as "none"; the
    variants, if any, as ``[[variants]]`` tables at the end)."""
    lines = []
    for sec, values in scene.items():
        if sec == "variants":
            continue
        lines.append(f"[{sec}]")
        for key, value in values.items():
            lines.append(f"{key} = {_toml_value(value)}")
        lines.append("")
    for variant in scene.get("variants", []):
        lines.append("[[variants]]")
        lines.append(f"name = {_toml_value(variant['name'])}")
        for sec in VARIANT_SECTIONS:
            if sec in variant:
                keys = ", ".join(f"{k} = {_toml_value(v)}" for k, v in variant[sec].items())
                lines.append(f"{sec} = {{ {keys} }}")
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
    rows.append(
        '| `variants` | `[]` | list of tables `{name = "...", <section> = {key = value}}`, '
        f"sections {', '.join(VARIANT_SECTIONS)}; names unique | variants run on every "
        "realization (the first is the reference of the paired differences) |"
    )
    return "\n".join(rows)


def curve_sources(scene: dict) -> list[str]:
    """Column prefixes of a scene's Sbar_SS vs V_V^S curves: every sphere method, and the voxels
    (single and extrapolated) when they see grain boundaries.

    Examples
    --------
    >>> curve_sources(load_scene({"measures": {"spheres": ["exact", "mc"]}}))
    ['spheres_exact', 'spheres_mc', 'voxels', 'voxels_extrapolated']
    """
    ms = scene["measures"]
    sources = [f"spheres_{m}" for m in ms["spheres"]]
    if ms["voxels"] and ms["grain_boundaries"]:
        sources.append("voxels")
        if ms["extrapolate"]:
            sources.append("voxels_extrapolated")
    return sources
