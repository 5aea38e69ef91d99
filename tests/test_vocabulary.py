"""One vocabulary: a keyword means one thing across the public API.

``VOCABULARY`` is the single source: every keyword option used by two or more public functions
(or class constructors), with its meaning, its type, its allowed values and its default. A
function that uses a listed keyword with another default, another annotated type or another set
of allowed values (the ``{...}`` of its numpydoc entry) fails ``test_keyword_agrees``; a keyword
that two public functions share and the table does not list fails
``test_every_shared_keyword_is_in_the_vocabulary``. ``OWN`` lists the few uses of a word with a
meaning of its own in one function, each with the reason.

``scripts/keyword_table.py`` prints the same introspection as a markdown table.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import re
from collections import defaultdict
from typing import Any, NamedTuple

import pytest

import voxsinter as vs
from voxsinter.core import defaults as D


class Word(NamedTuple):
    meaning: str
    types: tuple[str, ...]  # accepted annotations, normalized by _norm
    default: Any
    allowed: frozenset | None = None  # the values the word may take (None: not an enumeration)


_EMPTY = inspect.Parameter.empty
ARRAY = "ArrayLike|None"
TARGETS = ("float | ArrayLike | None",)
PATH = ("str | os.PathLike | None",)

VOCABULARY: dict[str, Word] = {
    # ---- data selection and grids
    "window": Word(
        "measured/rendered region ((x0, y0, z0), (x1, y1, z1)); default compact.rve",
        (ARRAY, "ArrayLike|None|float"),
        None,
    ),
    "shape": Word("voxel grid (nz, ny, nx) or one side", ("None|int|tuple[int,int,int]",), None),
    "pixel_size": Word("voxel or pixel side in RVE units", ("None|float",), None),
    "pixels_per_radius": Word("resolution R/h, voxels per mean radius", ("None|float",), None),
    "spacing": Word("voxel size of an image, per axis or one", ("ArrayLike|None|float",), None),
    "labels": Word("render grain labels (True) or a bool solid", ("bool",), False),
    "chunks": Word("dask chunks of a chunked image", ("Any",), None),
    "client": Word("dask.distributed client to compute on", ("Any",), None),
    "unit": Word("length unit written with an image", ("str",), "rve"),
    # ---- measures
    "method": Word(
        "method of the sphere-geometry measures",
        ("str",),
        D.SPHERE_METHOD,
        frozenset({"exact", "qmc", "mc"}),
    ),
    "n_points": Word("points of the sampled sphere measures", ("int",), D.N_POINTS),
    "directions": Word(
        "test-line directions of the 3-D image measures",
        ("int|str",),
        D.DIRECTIONS,
        frozenset({3, 13, "iur"}),
    ),
    "radius": Word("mean particle radius, to report R/h", ("None|float",), None),
    "precision": Word("gudhi's predicates", ("str",), "fast", frozenset({"fast", "safe", "exact"})),
    "n_lines": Word("random test lines of the iur directions", ("int",), 20_000),
    "extrapolate": Word("Richardson extrapolation to zero voxel size", ("bool",), False),
    "rng": Word(
        "randomness: a Generator, an int seed or None (fresh entropy)",
        ("Generator|None|int|random.Generator", "None|int|random.Generator"),
        None,
    ),
    "progress": Word("show progress bars", ("bool",), False),
    # ---- tessellation and maps
    "every": Word("voxel spacing between tessellated sections", ("int",), D.TESSELLATION_EVERY),
    "include_edge": Word("keep the cells whose pore touches the edge", ("bool",), False),
    "min_pore_area": Word("pores below this many pixels are filled", ("int",), 0),
    "connectivity": Word("pore connectivity of a section", ("int",), 1, frozenset({1, 2})),
    "backend": Word(
        "distance-transform backend", ("str",), "auto", frozenset({"auto", "edt", "scipy"})
    ),
    "bins": Word("(SAF, CA) bins of the SAF-CA maps", ("int|tuple[int,int]",), D.MAP_BINS),
    "saf_range": Word("SAF range of the SAF-CA maps", ("tuple[float,float]",), D.SAF_RANGE),
    "ca_range": Word(
        "CA/SA range of the maps (None: from the data)", ("None|tuple[float,float]",), None
    ),
    "smooth": Word(
        "standard deviation, in bins, of the Gaussian smoothing of a map (0: none)",
        ("float",),
        1.0,
    ),
    "smoothed": Word(
        "follow each map's smoothed peak (True) or its raw most frequent bin",
        ("bool",),
        True,
    ),
    "contact_law": Word(
        "LPR contact law: the reference's point contacts or finite necks",
        ("str",),
        "point",
        frozenset({"point", "neck"}),
    ),
    "contact_weight": Word(
        "LPR weight of a contact's forces", ("str",), "area", frozenset({"area", "none"})
    ),
    "weight": Word(
        "what a map counts: cells ('number') or their areas",
        ("str",),
        "number",
        frozenset({"number", "area"}),
    ),
    # ---- sintering
    "vv": Word(
        "target (or label) densities V_V^S",
        (*TARGETS, "float | None", ARRAY, "Sequence[float] | None"),
        None,
    ),
    "scale": Word("radius factors s >= 1", TARGETS, None),
    "shrinkage": Word("linear shrinkages e", TARGETS, None),
    "model": Word(
        "sintering model",
        ("str",),
        "isotropic",
        frozenset({"isotropic", "mass_conserving", "lpr"}),
    ),
    "vv_method": Word(
        "source of V_V^S that a sintering solver aims its targets with",
        ("str",),
        D.VV_METHOD,
        frozenset({"exact", "qmc", "lattice", "mc"}),
    ),
    "tol": Word("tolerance on V_V^S of the isotropic solve", ("float",), 1e-4),
    "stop": Word("an Event that stops the run between steps", ("threading.Event | None",), None),
    "mu_n": Word("LPR normal viscosity", ("float",), D.LPR_MU_N),
    "mu_t": Word("LPR tangential viscosity", ("float",), D.LPR_MU_T),
    "rate": Word("LPR sintering rate", ("float",), 1.0),
    "spin_drag": Word("LPR rotational drag", ("float",), 1e-8),
    "solver": Word(
        "LPR sparse solver",
        ("str",),
        D.LPR_SOLVER,
        frozenset({"auto", "direct", "pardiso", "superlu", "cg", "amg"}),
    ),
    "v0": Word(
        "LPR free sintering velocity",
        ("V0Function|str",),
        D.LPR_V0,
        frozenset({"size", "constant", "strain"}),
    ),
    "box": Word("container side (or corners)", ("float | ArrayLike",), D.PACKING_BOX),
    "skin": Word("extra distance of the contact search", ("float",), 0.0),
    # ---- long runs and workflow
    "checkpoint": Word("checkpoint file of a long run", PATH, None),
    "checkpoint_every": Word("seconds between checkpoints", ("float",), D.CHECKPOINT_SECONDS),
    "resume": Word("continue from the checkpoint or folder", ("bool",), False),
    "out": Word("results folder", ("PathLike|str",), "voxsinter-results"),
    "quick": Word("a smaller, faster scene", ("bool",), False),
    "realizations": Word("overrides scene.realizations", ("None|int",), None),
    "jobs": Word("realizations run at once in local processes", ("int",), 1),
    "scheduler": Word("dask scheduler address or file", ("None|str",), None),
    "by": Word(
        "grouping columns of the ensemble statistics", ("Sequence[str]",), ("variant", "label")
    ),
    "log": Word("callable for one-line status messages", ("Callable[[str],None]|None",), None),
    # ---- images and segmentation
    "invert": Word("solid is dark", ("bool",), False),
    "threshold": Word(
        "grey threshold: a method or a level",
        ("float|str",),
        "otsu",
        frozenset({"otsu", "midpoint"}),
    ),
    "denoise": Word(
        "denoising before the threshold",
        ("str",),
        "none",
        frozenset({"none", "gaussian", "median"}),
    ),
    "sigma": Word("denoising filter width, pixels", ("float",), 1.0),
    "kind": Word(
        "what an image holds", ("str",), "auto", frozenset({"auto", "binary", "label", "grey"})
    ),
    "name": Word("argument name used in error messages", ("str",), "image"),
}

#: (function, keyword): a word with a meaning of its own in that one function.
OWN: dict[tuple[str, str], tuple[Word, str]] = {
    ("Compact", "box"): (
        Word("container corners", ("float | ArrayLike",), ((0.0, 0.0, 0.0), (1.2, 1.2, 1.2))),
        "the same default container, written as its corners",
    ),
    ("sinter_lpr", "skin"): (
        Word("contact search skin", ("float | None",), None),
        "None: chosen from the step limit",
    ),
    ("paired_differences", "by"): (
        Word("grouping columns", ("Sequence[str]",), ("label",)),
        "the pairs are formed across variants, so within a label",
    ),
    ("pack", "method"): (
        Word("deposition method", ("str",), D.PACKING_METHOD, frozenset({"roll", "mc"})),
        "how the packing is built, not a measurement",
    ),
    ("coarsen", "method"): (
        Word("coarsening", ("str",), "auto", frozenset({"auto", "sample", "mean"})),
        "how an image is coarsened, not a measurement",
    ),
    ("section_measures", "directions"): (
        Word("2-D test-line directions", ("int",), 4, frozenset({2, 4})),
        "a section has 2-D directions",
    ),
    ("densification_curve", "shape"): (
        Word("voxels of the curve's images", ("int|tuple[int,int,int]",), 128),
        "a curve renders ~20 states: a coarser default grid than one image's",
    ),
    ("densification_curve", "model"): (
        Word(
            "isotropic models", ("str",), "isotropic", frozenset({"isotropic", "mass_conserving"})
        ),
        "a subset of sinter's models",
    ),
    ("sinter_isotropic", "model"): (
        Word(
            "isotropic models", ("str",), "isotropic", frozenset({"isotropic", "mass_conserving"})
        ),
        "a subset of sinter's models",
    ),
    ("lognormal_radii", "sigma"): (
        Word("log-normal shape parameter", ("None|float",), None),
        "sigma of the size distribution, not a filter width",
    ),
    ("lognormal_radii", "cv"): (
        Word("coefficient of variation", ("None|float",), None),
        "given instead of sigma: no default",
    ),
    ("pack", "cv"): (Word("coefficient of variation", ("float",), D.CV), "the packing's powder"),
    ("sinter_lpr", "n_points"): (
        Word("points of the LPR run's sampled V_V^S", ("int",), 2**16),
        "measured at every step: a smaller budget",
    ),
    ("sinter_lpr", "tol"): (
        Word("iterative solver tolerance", ("None|float",), None),
        "a linear-solver tolerance, not a V_V^S tolerance",
    ),
    ("lpr_velocities", "tol"): (
        Word("iterative solver tolerance", ("None|float",), None),
        "a linear-solver tolerance, not a V_V^S tolerance",
    ),
    ("voxel_measures", "labels"): (
        Word("render labels", ("bool",), True),
        "measuring S_V^SS needs labels; rendering defaults to a solid",
    ),
    ("parse_length", "name"): (Word("argument name", ("str",), "pixel_size"), "what it parses"),
    ("tessellate_sections", "backend"): (Word("backend", ("str",), "auto"), "passed to tessellate"),
    ("sphere_topology", "n_points"): (
        Word("Monte Carlo points of the closed-pore volumes", ("int",), 2**18),
        "only the closed pores' volumes are sampled (the porosity itself is exact)",
    ),
    ("pore_closure", "n_points"): (
        Word("Monte Carlo points per bisection state", ("int",), 2**16),
        "measured at every bisection step: a smaller budget",
    ),
    ("measure_file", "extrapolate"): (
        Word("report the resolved headline", ("bool",), True),
        "a lab image is reported with its resolution bias by default (issue 27)",
    ),
    ("compare_study", "extrapolate"): (
        Word("report the resolved headline", ("bool",), True),
        "measures the images as measure_file does",
    ),
    ("measure_file", "unit"): (
        Word("unit of pixel_size", ("None|str",), None),
        "None: the unit stored in the file; not the unit written with an image",
    ),
    ("read_image", "unit"): (
        Word("unit of pixel_size", ("None|str",), None),
        "None: the unit stored in the file; not the unit written with an image",
    ),
    ("read_micrograph", "pixel_size"): (
        Word("pixel side, one or per axis", ("ArrayLike|None|float",), None),
        "a micrograph may have a different pixel size per axis",
    ),
    ("resolved_measures", "directions"): (
        Word("test-line directions by dimension", ("None|int|str",), None),
        "None: 13 for a stack, 4 for a section (the image decides)",
    ),
}

#: Options that may also be given by position, with the reason.
POSITIONAL = {
    ("voxelize", "shape"): "the grid, the second argument of vs.voxelize(compact, 256)",
    ("image_kind", "name"): "a helper's name for its error messages",
    ("parse_length", "name"): "a helper's name for its error messages",
}

#: Uses that other work under way changes (the lead removes an entry once merged: strict xfail).
PENDING = {}

#: Names retired for the word that replaced them.
RETIRED = {
    "sphere_method": "vv_method (a solver's V_V^S source) or method (the measures')",
    "solver_method": "vv_method",
    "voxel_shape": "shape",
    "measure": "method",
    "measures_method": "method",
}


def _public():
    for name in sorted(vs.__all__):
        obj = getattr(vs, name)
        if inspect.isfunction(obj):
            yield name, obj
        elif inspect.isclass(obj) and not issubclass(obj, BaseException):
            if not dataclasses.is_dataclass(obj) and inspect.isfunction(
                obj.__dict__.get("__init__")
            ):
                yield name, obj


def _norm(annotation) -> str:
    """The annotation as a sorted union without module prefixes or spaces."""
    text = annotation if isinstance(annotation, str) else inspect.formatannotation(annotation)
    text = re.sub(r"\b(?:npt|np|os|numpy\.typing|numpy|typing)\.", "", text.replace(" ", ""))
    depth, parts, cur = 0, [], ""
    for ch in text:
        depth += ch in "[("
        depth -= ch in "])"
        if ch == "|" and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    parts.append(cur)
    return "|".join(sorted(parts))


def _documented(fn, keyword: str) -> frozenset | None:
    """The ``{...}`` set of ``keyword``'s numpydoc entry, or None."""
    doc = inspect.getdoc(fn.__init__ if inspect.isclass(fn) else fn) or inspect.getdoc(fn) or ""
    pat = rf"^\s*(?:[\w*]+,\s*)*{re.escape(keyword)}(?:,\s*\w+)*\s*:\s*(.*)$"
    m = re.search(pat, doc, re.M)
    s = re.search(r"\{[^}]*\}", m.group(1)) if m else None
    return frozenset(ast.literal_eval(s.group(0))) if s else None


def _uses():
    """(function, keyword, parameter) of every keyword option of the public API."""
    out = []
    for name, fn in _public():
        for p in inspect.signature(fn).parameters.values():
            if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD, p.POSITIONAL_ONLY):
                continue
            if p.default is _EMPTY or p.name == "self":
                continue
            out.append((name, fn, p))
    return out


USES = _uses()


def _param(fn_name, keyword):
    marks = ()
    if (fn_name, keyword) in PENDING:
        marks = pytest.mark.xfail(strict=True, reason=PENDING[(fn_name, keyword)])
    return pytest.param(fn_name, keyword, marks=marks, id=f"{fn_name}-{keyword}")


def _same(a, b) -> bool:
    return type(a) is type(b) and a == b


@pytest.mark.parametrize(
    ("fn_name", "keyword"),
    [_param(n, p.name) for n, _, p in USES if p.name in VOCABULARY or (n, p.name) in OWN],
)
def test_keyword_agrees(fn_name, keyword):
    fn = getattr(vs, fn_name)
    p = inspect.signature(fn).parameters[keyword]
    word = OWN[(fn_name, keyword)][0] if (fn_name, keyword) in OWN else VOCABULARY[keyword]
    problems = []
    if not _same(p.default, word.default):
        problems.append(f"default {p.default!r}, the vocabulary's is {word.default!r}")
    if p.kind is not p.KEYWORD_ONLY and (fn_name, keyword) not in POSITIONAL:
        problems.append("not keyword-only")
    typ = _norm(p.annotation) if p.annotation is not _EMPTY else "(none)"
    if typ not in {_norm(t) for t in word.types}:
        problems.append(f"type {typ}, the vocabulary's is {' or '.join(word.types)}")
    documented = _documented(fn, keyword)
    if word.allowed is not None and documented is not None:
        if not documented <= word.allowed:
            problems.append(f"allows {sorted(map(str, documented - word.allowed))} beyond the word")
        if word.default is not None and word.default not in documented:
            problems.append(f"its allowed values {sorted(map(str, documented))} omit the default")
    assert not problems, f"{fn_name}({keyword}=...): " + "; ".join(problems)


def test_every_shared_keyword_is_in_the_vocabulary():
    users = defaultdict(set)
    for name, _, p in USES:
        users[p.name].add(name)
    missing = {
        kw: sorted(names)
        for kw, names in users.items()
        if len(names) >= 2
        and kw not in VOCABULARY
        and kw not in RETIRED
        and not all((n, kw) in OWN for n in names)
        and kw not in ("rows", "columns", "scene", "measures")  # constructors' data, positional
    }
    assert missing == {}, f"shared keywords missing from VOCABULARY: {missing}"


@pytest.mark.parametrize(
    ("fn_name", "keyword"),
    [_param(n, p.name) for n, _, p in USES if p.name in RETIRED]
    or [pytest.param("-", "-", id="none")],
)
def test_retired_names_are_gone(fn_name, keyword):
    if fn_name == "-":
        return
    pytest.fail(f"{fn_name}({keyword}=...): use {RETIRED[keyword]}")


def test_the_table_is_not_stale():
    """Every word is still used, every OWN entry names a real use."""
    used = {p.name for _, _, p in USES}
    assert sorted(set(VOCABULARY) - used) == []
    real = {(n, p.name) for n, _, p in USES}
    assert sorted(set(OWN) - real) == []


def test_a_function_with_another_default_fails(monkeypatch):
    """The check itself: a known keyword with another default is caught."""

    def fake(x, /, *, every: int = 4) -> None:
        """Fake.

        Parameters
        ----------
        every : int
        """

    monkeypatch.setattr(vs, "sphere_measures", fake)
    with pytest.raises(AssertionError, match="default 4"):
        test_keyword_agrees("sphere_measures", "every")
