"""Every public function refuses bad input with a ValueError/TypeError that names the argument.

One table of bad calls (wrong dtype, wrong shape, NaN/inf, negative sizes, empty arrays, huge
sizes) over the whole public API, plus hypothesis fuzzing of scenes, compacts and images: no
exception other than the documented ones, and results inside physical bounds.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import voxsinter as vs
from voxsinter.measure.image.stereology import UnderResolvedWarning
from voxsinter.workflow.scene import SceneError


@pytest.fixture(scope="module")
def compact():
    g = np.random.default_rng(0)
    return vs.Compact(0.2 + 0.8 * g.random((40, 3)), 0.06 + 0.04 * g.random(40))


@pytest.fixture(scope="module")
def cells():
    g = np.random.default_rng(1)
    section = g.random((40, 40)) > 0.3
    return vs.tessellate(section)


NAN = float("nan")
IMG3 = np.zeros((6, 6, 6), bool)
IMG2 = np.zeros((6, 6), bool)

# (label, callable(compact, cells), exception, text the message must contain)
BAD_CALLS = [
    ("radii n<0", lambda c, t: vs.lognormal_radii(-1), ValueError, "n"),
    ("radii n float", lambda c, t: vs.lognormal_radii(2.5), TypeError, "n"),
    ("radii cv<0", lambda c, t: vs.lognormal_radii(5, cv=-0.1), ValueError, "cv"),
    ("radii cv nan", lambda c, t: vs.lognormal_radii(5, cv=NAN), ValueError, "cv"),
    ("radii median 0", lambda c, t: vs.lognormal_radii(5, median=0), ValueError, "median"),
    ("radii rng str", lambda c, t: vs.lognormal_radii(5, rng="seed"), TypeError, "rng"),
    ("fit empty", lambda c, t: vs.fit_lognormal([]), ValueError, "radii"),
    ("fit negative", lambda c, t: vs.fit_lognormal([1.0, -1.0]), ValueError, "radii"),
    ("fit nan", lambda c, t: vs.fit_lognormal([1.0, NAN]), ValueError, "radii"),
    ("fit 2-D", lambda c, t: vs.fit_lognormal([[1.0, 2.0]]), ValueError, "radii"),
    (
        "compact centers (n,2)",
        lambda c, t: vs.Compact(np.ones((3, 2)), np.ones(3) * 0.1),
        ValueError,
        "centers",
    ),
    (
        "compact radii<0",
        lambda c, t: vs.Compact(np.ones((2, 3)) * 0.5, [0.1, -0.1]),
        ValueError,
        "radii",
    ),
    (
        "compact radii nan",
        lambda c, t: vs.Compact(np.ones((2, 3)) * 0.5, [0.1, NAN]),
        ValueError,
        "radii",
    ),
    (
        "compact radii inf",
        lambda c, t: vs.Compact(np.ones((1, 3)) * 0.5, [math.inf]),
        ValueError,
        "radii",
    ),
    (
        "compact radii str",
        lambda c, t: vs.Compact(np.ones((1, 3)) * 0.5, ["a"]),
        TypeError,
        "radii",
    ),
    (
        "compact lengths",
        lambda c, t: vs.Compact(np.ones((2, 3)) * 0.5, [0.1]),
        ValueError,
        "same length",
    ),
    (
        "compact box too small",
        lambda c, t: vs.Compact([[0.5] * 3], [0.6], box=1.0),
        ValueError,
        "box",
    ),
    (
        "compact box lo>hi",
        lambda c, t: vs.Compact([[0.5] * 3], [0.1], box=((1, 1, 1), (0, 0, 0))),
        ValueError,
        "box",
    ),
    (
        "compact center outside",
        lambda c, t: vs.Compact([[1.5, 0.5, 0.5]], [0.1], box=1.0),
        ValueError,
        "centers",
    ),
    (
        "compact rve outside",
        lambda c, t: vs.Compact([[0.5] * 3], [0.1], box=1.0, rve=((0, 0, 0), (2, 1, 1))),
        ValueError,
        "rve",
    ),
    ("pack n=0", lambda c, t: vs.pack(0), ValueError, "n"),
    ("pack n float", lambda c, t: vs.pack(10.5), TypeError, "n"),
    ("pack cv<0", lambda c, t: vs.pack(10, cv=-1), ValueError, "cv"),
    ("pack overlap 0.7", lambda c, t: vs.pack(10, mean_overlap=0.7), ValueError, "mean_overlap"),
    ("pack overlap 0", lambda c, t: vs.pack(10, mean_overlap=0.0), ValueError, "mean_overlap"),
    ("pack overlap nan", lambda c, t: vs.pack(10, mean_overlap=NAN), ValueError, "mean_overlap"),
    ("pack box<0", lambda c, t: vs.pack(10, box=-1.0), ValueError, "box"),
    (
        "agglomerate not compact",
        lambda c, t: vs.agglomerate(np.ones((3, 3)), n_voids=1),
        TypeError,
        "compact",
    ),
    ("agglomerate n_voids<0", lambda c, t: vs.agglomerate(c, n_voids=-1), ValueError, "n_voids"),
    (
        "agglomerate radius<0",
        lambda c, t: vs.agglomerate(c, n_voids=1, void_radius=-0.1),
        ValueError,
        "void_radius",
    ),
    ("stats not compact", lambda c, t: vs.packing_stats("compact.npz"), TypeError, "compact"),
    (
        "contacts radii<0",
        lambda c, t: vs.find_contacts(np.zeros((2, 3)), [1.0, -1.0]),
        ValueError,
        "radii",
    ),
    (
        "contacts skin<0",
        lambda c, t: vs.find_contacts(np.zeros((2, 3)), [1.0, 1.0], skin=-1),
        ValueError,
        "skin",
    ),
    ("spheres method", lambda c, t: vs.sphere_measures(c, method="magic"), ValueError, "method"),
    ("spheres n_points 0", lambda c, t: vs.sphere_measures(c, n_points=0), ValueError, "n_points"),
    (
        "spheres window outside",
        lambda c, t: vs.sphere_measures(c, window=((2, 2, 2), (3, 3, 3))),
        ValueError,
        "window",
    ),
    (
        "spheres window nan",
        lambda c, t: vs.sphere_measures(c, window=((NAN, 0, 0), (1, 1, 1))),
        ValueError,
        "window",
    ),
    (
        "spheres not compact",
        lambda c, t: vs.sphere_measures(np.zeros((3, 4))),
        TypeError,
        "compact",
    ),
    ("voxelize shape 0", lambda c, t: vs.voxelize(c, 0), ValueError, "shape"),
    ("voxelize shape 2-D", lambda c, t: vs.voxelize(c, (4, 4)), ValueError, "shape"),
    ("voxelize huge", lambda c, t: vs.voxelize(c, 100_000), ValueError, "shape"),
    ("voxelize labels str", lambda c, t: vs.voxelize(c, 8, labels="yes"), TypeError, "labels"),
    ("voxelize not compact", lambda c, t: vs.voxelize(np.zeros((3, 4)), 8), TypeError, "compact"),
    ("image 2-D", lambda c, t: vs.image_measures(IMG2), ValueError, "image"),
    ("image float", lambda c, t: vs.image_measures(np.zeros((4, 4, 4))), TypeError, "image"),
    ("image empty", lambda c, t: vs.image_measures(np.zeros((0, 4, 4), bool)), ValueError, "image"),
    (
        "image directions",
        lambda c, t: vs.image_measures(IMG3, directions=7),
        ValueError,
        "directions",
    ),
    ("image spacing<0", lambda c, t: vs.image_measures(IMG3, spacing=-1.0), ValueError, "spacing"),
    (
        "image spacing len",
        lambda c, t: vs.image_measures(IMG3, spacing=(1.0, 1.0)),
        ValueError,
        "spacing",
    ),
    ("image spacing nan", lambda c, t: vs.image_measures(IMG3, spacing=NAN), ValueError, "spacing"),
    ("section 3-D", lambda c, t: vs.section_measures(IMG3), ValueError, "section"),
    ("tessellate 3-D", lambda c, t: vs.tessellate(IMG3), ValueError, "section"),
    ("tessellate float", lambda c, t: vs.tessellate(np.zeros((4, 4))), TypeError, "section"),
    (
        "tessellate connectivity",
        lambda c, t: vs.tessellate(IMG2, connectivity=3),
        ValueError,
        "connectivity",
    ),
    ("sections 2-D", lambda c, t: vs.tessellate_sections(IMG2), ValueError, "solid"),
    ("sections every 0", lambda c, t: vs.tessellate_sections(IMG3, every=0), ValueError, "every"),
    ("sections axes", lambda c, t: vs.tessellate_sections(IMG3, axes=(5,)), ValueError, "axes"),
    ("map not cells", lambda c, t: vs.saf_ca_map([1, 2, 3]), TypeError, "cells"),
    ("map bins 0", lambda c, t: vs.saf_ca_map(t, bins=0), ValueError, "bins"),
    ("isotropic vv>1", lambda c, t: vs.sinter_isotropic(c, vv=[1.2]), ValueError, "vv"),
    ("isotropic scale<1", lambda c, t: vs.sinter_isotropic(c, scale=[0.5]), ValueError, "scale"),
    (
        "isotropic both",
        lambda c, t: vs.sinter_isotropic(c, vv=[0.8], scale=[1.1]),
        ValueError,
        "vv",
    ),
    (
        "isotropic model",
        lambda c, t: vs.sinter_isotropic(c, scale=[1.1], model="x"),
        ValueError,
        "model",
    ),
    ("lpr mu_n<0", lambda c, t: vs.sinter_lpr(c, mu_n=-1.0), ValueError, "mu_n"),
    ("lpr v0", lambda c, t: vs.sinter_lpr(c, v0="fast"), ValueError, "v0"),
    ("lpr solver", lambda c, t: vs.sinter_lpr(c, solver="lu"), ValueError, "solver"),
    ("lpr until_vv", lambda c, t: vs.sinter_lpr(c, until_vv=1.5), ValueError, "until_vv"),
    (
        "curve measures",
        lambda c, t: vs.densification_curve(c, scale=[1.1], measures=("x",)),
        ValueError,
        "measures",
    ),
    (
        "tiff 1-D",
        lambda c, t: vs.write_tiff("/tmp/voxsinter-never.tif", np.zeros(4, bool)),
        ValueError,
        "image",
    ),
    (
        "tiff spacing nan",
        lambda c, t: vs.write_tiff("/tmp/voxsinter-never.tif", IMG3, spacing=NAN),
        ValueError,
        "spacing",
    ),
    (
        "scene unknown key",
        lambda c, t: vs.load_scene({"packing": {"radius": 1}}),
        SceneError,
        "packing.radius",
    ),
]


@pytest.mark.parametrize(("label", "call", "exc", "text"), BAD_CALLS, ids=[b[0] for b in BAD_CALLS])
def test_bad_input_is_refused_naming_the_argument(label, call, exc, text, compact, cells):
    with pytest.raises(exc) as info:
        call(compact, cells)
    assert text in str(info.value), f"{label}: message {info.value!s} does not name {text!r}"


def test_no_partial_tiff_left_behind(tmp_path):
    target = tmp_path / "x.tif"
    with pytest.raises((ValueError, TypeError)):
        vs.write_tiff(target, np.zeros(4, bool))
    assert list(tmp_path.iterdir()) == []


def test_corrupt_files_are_refused_with_their_name(tmp_path):
    bad = tmp_path / "bad.tif"
    bad.write_bytes(b"not a tiff at all")
    with pytest.raises(ValueError, match=r"bad\.tif"):
        vs.read_tiff(bad)
    npz = tmp_path / "bad.npz"
    npz.write_bytes(b"PK\x03\x04 broken zip")
    with pytest.raises(ValueError, match=r"bad\.npz"):
        vs.Compact.load(npz)


def test_compact_from_a_newer_format_is_refused_with_its_version(tmp_path, compact):
    path = compact.save(tmp_path / "c.npz")
    with np.load(path, allow_pickle=False) as data:
        arrays = dict(data)
    arrays["format_version"] = np.int64(99)
    np.savez(path, **arrays)
    with pytest.raises(ValueError, match="version 99"):
        vs.Compact.load(path)


def test_loading_never_unpickles(tmp_path):
    path = tmp_path / "evil.npz"
    np.savez(path, format=np.array(["voxsinter.compact"], dtype=object), format_version=1)
    with pytest.raises(ValueError):
        vs.Compact.load(path)


# ---- fuzzing -------------------------------------------------------------------------------
_FUZZ = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def small_compacts(draw):
    n = draw(st.integers(0, 25))
    seed = draw(st.integers(0, 2**31))
    g = np.random.default_rng(seed)
    r_max = draw(st.floats(0.02, 0.3))
    radii = r_max * (0.2 + 0.8 * g.random(n))
    centers = g.random((n, 3)) * 1.2
    if n >= 2 and draw(st.booleans()):
        centers[1] = centers[0]  # coincident centres
    return vs.Compact(centers, radii)


@_FUZZ
@given(small_compacts(), st.sampled_from(["mc", "qmc", "exact"]))
def test_fuzz_sphere_measures_within_physical_bounds(compact, method):
    m = vs.sphere_measures(compact, method=method, n_points=4000, rng=0)
    assert 0.0 <= m.vv <= 1.0
    assert m.sv_sv >= 0.0 and m.sv_ss >= 0.0
    for v in (m.vv, m.sv_sv, m.sv_ss, m.vv_err, m.sv_sv_err, m.sv_ss_err):
        assert math.isfinite(v)


@_FUZZ
@given(small_compacts(), st.integers(4, 20), st.sampled_from([3, 13, "iur"]))
def test_fuzz_voxels_and_image_measures_within_bounds(compact, n, directions):
    labels = vs.voxelize(compact, n, labels=True)
    with warnings.catch_warnings():
        # coarse images are the point here; the documented under-resolution warning is expected
        warnings.simplefilter("ignore", UnderResolvedWarning)
        m = vs.image_measures(labels, spacing=1.0 / n, directions=directions, rng=0, n_lines=200)
    assert 0.0 <= m.vv <= 1.0
    assert m.sv_sv >= 0.0 and m.sv_ss >= 0.0
    assert np.array_equal(labels > 0, vs.voxelize(compact, n))


@_FUZZ
@given(st.integers(0, 2**31), st.floats(0.05, 0.95), st.integers(3, 40))
def test_fuzz_tessellation_saf_in_unit_interval(seed, void_fraction, size):
    g = np.random.default_rng(seed)
    section = g.random((size, size)) > void_fraction
    cells = vs.tessellate(section)
    assert np.all((cells.saf >= 0) & (cells.saf <= 1))
    # with at least one pore the cells (edge cells included) tile the section; with none, no cells
    expected = cells.section_area if (~section).any() else 0.0
    assert math.isclose(cells.total_ca, expected, rel_tol=1e-12)
    vs.saf_ca_map(cells)


_scene_values = st.one_of(
    st.integers(-5, 10**6),
    st.floats(allow_nan=True),
    st.text(max_size=5),
    st.booleans(),
    st.lists(st.floats(-1, 2), max_size=4),
)


@_FUZZ
@given(
    st.dictionaries(
        st.sampled_from(["packing", "sintering", "measures", "outputs", "bogus"]),
        st.dictionaries(
            st.sampled_from(
                ["n", "cv", "vv", "voxels", "tiff", "mean_overlap", "spheres", "model", "x"]
            ),
            _scene_values,
            max_size=3,
        ),
        max_size=3,
    )
)
def test_fuzz_scene_files_fail_only_with_scene_errors(raw):
    try:
        scene = vs.load_scene(raw)
    except SceneError as exc:
        assert any(k in str(exc) for k in ("packing", "sintering", "measures", "outputs", "bogus"))
    else:
        assert 0 < scene["packing"]["n"]
        assert all(0 < v < 1 for v in scene["sintering"]["vv"])
