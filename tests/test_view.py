"""3-D views: PNGs written and not blank, with pyvista (when it can render here) and matplotlib."""

import numpy as np
import pytest

from voxsinter.core.compact import Compact
from voxsinter.viz import view


def _not_blank(path):
    import matplotlib.image as mpimg

    img = mpimg.imread(path)[..., :3]
    background = img[0, 0]
    differs = np.any(np.abs(img - background) > 0.05, axis=-1)
    return img.std() > 0.02 and differs.mean() > 0.02


@pytest.fixture
def small_compact():
    g = np.random.default_rng(3)
    centers = 0.15 + 0.9 * g.random((60, 3))
    return Compact(centers, 0.05 + 0.05 * g.random(60))


def _ball_image(n=40):
    z, y, x = np.mgrid[:n, :n, :n]
    return (x - n / 2) ** 2 + (y - n / 2) ** 2 + (z - n / 2) ** 2 < (0.4 * n) ** 2


@pytest.mark.parametrize("color_by", ["radius", "cluster"])
def test_matplotlib_compact_view(tmp_path, small_compact, color_by):
    out = tmp_path / "c.png"
    assert (
        view.write_compact_view(small_compact, out, color_by=color_by, backend="matplotlib")
        == "matplotlib"
    )
    assert _not_blank(out)


def test_matplotlib_voxel_view(tmp_path):
    out = tmp_path / "v.png"
    view.write_voxel_view(_ball_image(), out, backend="matplotlib")
    assert _not_blank(out)
    view.write_slices_view(
        _ball_image().astype(np.int32) * 3, tmp_path / "s.png", backend="matplotlib"
    )
    assert _not_blank(tmp_path / "s.png")


def test_pyvista_views_when_rendering_works(tmp_path, small_compact):
    ok, reason = view.pyvista_available()
    if not ok:
        pytest.skip(reason)
    a, b = tmp_path / "c.png", tmp_path / "v.png"
    assert view.write_compact_view(small_compact, a, size=(300, 300)) == "pyvista"
    assert view.write_voxel_view(_ball_image(), b, size=(300, 300)) == "pyvista"
    c = tmp_path / "s.png"
    assert view.write_slices_view(_ball_image().astype(np.int32), c, size=(300, 300)) == "pyvista"
    assert _not_blank(a) and _not_blank(b) and _not_blank(c)


def test_bad_arguments(tmp_path, small_compact):
    with pytest.raises(ValueError, match="color_by"):
        view.write_compact_view(small_compact, tmp_path / "x.png", color_by="age")
    with pytest.raises(ValueError, match="backend"):
        view.write_compact_view(small_compact, tmp_path / "x.png", backend="povray")
    with pytest.raises(ValueError, match="solid"):
        view.write_voxel_view(np.zeros((4, 4)), tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()


def test_matplotlib_views_leave_no_pyplot_state(tmp_path, small_compact):
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    view.write_compact_view(small_compact, tmp_path / "c.png", backend="matplotlib")
    view.write_voxel_view(_ball_image(), tmp_path / "v.png", backend="matplotlib")
    assert plt.get_fignums() == before
