"""Tests of voxsinter.core.compact: the Compact type, save/load, crop, validation."""

from __future__ import annotations

import numpy as np
import pytest

from voxsinter.core.compact import FORMAT_VERSION, Compact


def random_compact(n=200, seed=0, box=1.2):
    gen = np.random.default_rng(seed)
    r = 0.02 + 0.05 * gen.random(n)
    x = gen.random((n, 3)) * box
    return Compact(x, r, box=box, info={"made": "random", "seed": seed})


# ----------------------------------------------------------------------------------------------
# construction


def test_basic_fields_and_defaults():
    c = Compact([[0.6, 0.6, 0.6], [0.2, 0.3, 0.4]], [0.1, 0.2])
    assert c.n == 2 and len(c) == 2
    assert c.centers.shape == (2, 3) and c.centers.dtype == np.float64
    assert c.radii.shape == (2,) and c.radii.dtype == np.float64
    np.testing.assert_array_equal(c.box, [[0, 0, 0], [1.2, 1.2, 1.2]])
    np.testing.assert_allclose(c.rve, [[0.1] * 3, [1.1] * 3], rtol=0, atol=1e-15)
    assert "n=2" in repr(c)


def test_default_rve_is_unit_cube_centred_in_any_box():
    c = Compact([[1.0, 1.0, 1.0]], [0.1], box=((-1, 0, 0.5), (3, 2.2, 2.5)))
    np.testing.assert_allclose(c.rve, [[0.5, 0.6, 1.0], [1.5, 1.6, 2.0]])
    small = Compact([[0.3, 0.3, 0.3]], [0.1], box=0.6)  # shorter than 1: the whole box
    np.testing.assert_allclose(small.rve, [[0, 0, 0], [0.6, 0.6, 0.6]])


def test_arrays_are_read_only_copies():
    x = np.array([[0.6, 0.6, 0.6]])
    r = np.array([0.1])
    c = Compact(x, r)
    x[0, 0] = 0.0
    r[0] = 0.5
    assert c.centers[0, 0] == 0.6 and c.radii[0] == 0.1
    with pytest.raises(ValueError):
        c.centers[0, 0] = 1.0
    with pytest.raises(ValueError):
        c.radii[0] = 1.0


def test_equality_and_replace():
    a = random_compact()
    b = Compact(a.centers, a.radii, box=a.box)
    assert a == b
    c = a.replace(radii=a.radii * 0.5)
    assert c != a and np.array_equal(c.centers, a.centers) and c.info == a.info
    assert np.array_equal(c.radii, a.radii * 0.5)


@pytest.mark.parametrize(
    "centers, radii, kwargs, name",
    [
        ([[0.5, 0.5]], [0.1], {}, "centers"),  # wrong shape
        ([0.5, 0.5, 0.5], [0.1], {}, "centers"),  # 1-D
        ([[0.5, 0.5, float("nan")]], [0.1], {}, "centers"),
        ([[0.5, 0.5, 0.5]], [0.1, 0.2], {}, "same length"),
        ([[0.5, 0.5, 0.5]], [float("nan")], {}, "radii"),
        ([[0.5, 0.5, 0.5]], [0.0], {}, "radii"),
        ([[0.5, 0.5, 0.5]], [-0.1], {}, "radii"),
        ([[0.5, 0.5, 0.5]], [[0.1]], {}, "radii"),
        ([[1.5, 0.5, 0.5]], [0.1], {}, "centers"),  # outside the box
        ([[0.5, 0.5, 0.5]], [0.7], {}, "box"),  # wider than the box
        ([[0.5, 0.5, 0.5]], [0.1], dict(box=((0, 0, 0), (1, 1, 0))), "box"),
        ([[0.5, 0.5, 0.5]], [0.1], dict(rve=((0, 0, 0), (2, 1, 1))), "rve"),
        ([[0.5, 0.5, 0.5]], [0.1], dict(rve=((0.5, 0, 0), (0.2, 1, 1))), "rve"),
    ],
)
def test_validation(centers, radii, kwargs, name):
    with pytest.raises(ValueError, match=name):
        Compact(centers, radii, **kwargs)


def test_validation_types():
    with pytest.raises(TypeError, match="radii"):
        Compact([[0.5, 0.5, 0.5]], ["a"])


def test_empty_compact():
    c = Compact(np.zeros((0, 3)), [])
    assert c.n == 0 and "n=0" in repr(c)


# ----------------------------------------------------------------------------------------------
# save / load


def test_save_load_round_trip(tmp_path):
    c = random_compact()
    c.info["nested"] = {"a": [1, 2], "b": np.float64(0.5)}
    path = c.save(tmp_path / "green")
    assert path.name == "green.npz" and path.exists()
    back = Compact.load(path)
    assert back == c
    np.testing.assert_array_equal(back.rve, c.rve)
    assert back.info == {"made": "random", "seed": 0, "nested": {"a": [1, 2], "b": 0.5}}
    assert not [p for p in tmp_path.iterdir() if p.name != "green.npz"]  # no temporary left
    # no pickle inside: numpy refuses object arrays without allow_pickle
    with np.load(path, allow_pickle=False) as data:
        assert int(data["format_version"]) == FORMAT_VERSION
        assert str(data["format"]) == "voxsinter.compact"


def test_save_overwrites_atomically(tmp_path):
    a, b = random_compact(seed=1), random_compact(seed=2)
    p = a.save(tmp_path / "c.npz")
    b.save(p)
    assert Compact.load(p) == b


def test_load_refuses_bad_files(tmp_path):
    other = tmp_path / "other.npz"
    np.savez(other, x=np.arange(3))
    with pytest.raises(ValueError, match="not a voxsinter compact"):
        Compact.load(other)
    newer = tmp_path / "newer.npz"
    c = random_compact()
    np.savez(
        newer,
        format="voxsinter.compact",
        format_version=np.int64(FORMAT_VERSION + 1),
        centers=c.centers,
        radii=c.radii,
        box=c.box,
        rve=c.rve,
        info=np.str_("{}"),
    )
    with pytest.raises(ValueError, match="version"):
        Compact.load(newer)
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(b"PK\x03\x04 definitely not a zip file")
    with pytest.raises(ValueError, match="readable"):
        Compact.load(corrupt)
    # neither a zip nor an .npy header: numpy takes it for a pickle; the message names the file
    text = tmp_path / "text.npz"
    text.write_bytes(b"not a zip, not an npy")
    with pytest.raises(ValueError, match=r"text\.npz is not a readable voxsinter compact file"):
        Compact.load(text)
    bad_info = tmp_path / "badinfo.npz"
    np.savez(
        bad_info,
        format="voxsinter.compact",
        format_version=np.int64(1),
        centers=c.centers,
        radii=c.radii,
        box=c.box,
        rve=c.rve,
        info=np.str_("{not json"),
    )
    with pytest.raises(ValueError):
        Compact.load(bad_info)
    bad_data = tmp_path / "baddata.npz"
    np.savez(
        bad_data,
        format="voxsinter.compact",
        format_version=np.int64(1),
        centers=c.centers,
        radii=-c.radii,
        box=c.box,
        rve=c.rve,
        info=np.str_("{}"),
    )
    with pytest.raises(ValueError, match="radii"):
        Compact.load(bad_data)
    npy = tmp_path / "array.npy"
    np.save(npy, np.arange(4.0))
    with pytest.raises(ValueError, match="not a voxsinter compact"):
        Compact.load(npy)
    with pytest.raises(FileNotFoundError):
        Compact.load(tmp_path / "missing.npz")


def test_save_refuses_unserialisable_info(tmp_path):
    c = random_compact()
    c.info["obj"] = object()
    with pytest.raises(TypeError, match="info"):
        c.save(tmp_path / "x.npz")
    assert not list(tmp_path.iterdir())


# ----------------------------------------------------------------------------------------------
# meets / crop


def brute_meets(centers, radii, window):
    """Distance from each centre to the box, per axis (independent of np.clip)."""
    lo, hi = window
    d2 = np.zeros(len(radii))
    for a in range(3):
        below = np.maximum(lo[a] - centers[:, a], 0.0)
        above = np.maximum(centers[:, a] - hi[a], 0.0)
        d2 += (below + above) ** 2
    return d2 < radii**2


def test_meets_and_crop_against_brute_force():
    c = random_compact(500, seed=3)
    for window in (None, ((0.3, 0.2, 0.4), (0.7, 0.9, 0.5)), ((0, 0, 0), (0.05, 1.2, 1.2))):
        w = c.rve if window is None else np.array(window, dtype=float)
        expect = brute_meets(np.asarray(c.centers), np.asarray(c.radii), w)
        np.testing.assert_array_equal(c.meets(window), expect)
        cropped = c.crop(window)
        assert cropped.n == expect.sum()
        np.testing.assert_array_equal(cropped.centers, c.centers[expect])
        np.testing.assert_array_equal(cropped.radii, c.radii[expect])
        np.testing.assert_array_equal(cropped.rve, w)
        np.testing.assert_array_equal(cropped.box, c.box)
    assert 0 < c.crop(((0.3, 0.2, 0.4), (0.7, 0.9, 0.5))).n < c.n


def test_crop_keeps_sphere_poking_in_through_a_face_only():
    # a sphere outside the window near a corner: meets the window through its corner or not
    w = ((0, 0, 0), (1, 1, 1))
    box = ((-1, -1, -1), (2, 2, 2))
    c = Compact([[1.1, 1.1, 1.1], [1.1, 0.5, 0.5]], [0.15, 0.05], box=box)
    # corner distance sqrt(3) * 0.1 = 0.173 > 0.15; face distance 0.1 > 0.05
    assert c.meets(w).tolist() == [False, False]
    c = Compact([[1.1, 1.1, 1.1], [1.1, 0.5, 0.5]], [0.18, 0.11], box=box)
    assert c.meets(w).tolist() == [True, True]
