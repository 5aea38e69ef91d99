"""Figures of viz.plot: each is written as a PNG that is not blank, on given or new axes."""

from __future__ import annotations

import numpy as np
import pytest

import voxsinter as vs
from voxsinter.viz import plot


def png_pixels(fig, path):
    from PIL import Image

    fig.savefig(path, dpi=60)
    assert path.stat().st_size > 1000
    return np.asarray(Image.open(path).convert("RGB"), dtype=float)


def not_blank(px):
    # more than a handful of distinct colours, and a real share of non-white pixels
    flat = px.reshape(-1, 3)
    assert len(np.unique(flat, axis=0)) > 10
    assert np.mean(flat.min(axis=1) < 250) > 0.02


@pytest.fixture
def section():
    rng = np.random.default_rng(1)
    yy, xx = np.indices((80, 100))
    solid = np.ones((80, 100), bool)
    for cy, cx, r in zip(rng.uniform(0, 80, 25), rng.uniform(0, 100, 25), rng.uniform(1, 4, 25)):
        solid &= (yy - cy) ** 2 + (xx - cx) ** 2 > r * r
    return solid


@pytest.fixture
def maps(section):
    out = []
    for k, vv in enumerate([0.8, 0.9, 0.95]):
        s = section.copy()
        if k:
            from scipy import ndimage as ndi

            s = ~ndi.binary_erosion(~s, iterations=k)
        out.append(vs.saf_ca_map(vs.tessellate(s), bins=(10, 10), ca_range=(1e-4, 1e-1), vv=vv))
    return out


def test_section_cells_png(section, tmp_path):
    fig = plot.plot_section_cells(section)
    px = png_pixels(fig, tmp_path / "cells.png")
    not_blank(px)
    # cell boundaries are drawn in red
    red = (px[..., 0] > 150) & (px[..., 1] < 80) & (px[..., 2] < 80)
    assert red.sum() > 50


def test_saf_ca_map_png(maps, tmp_path):
    fig = plot.plot_saf_ca_map(maps[0], isopores=[1e-3, 1e-2])
    not_blank(png_pixels(fig, tmp_path / "map.png"))
    ax = fig.axes[0]
    assert ax.get_xlabel() == "log10(CA/SA)" and ax.get_ylabel() == "SAF"
    # the two isopore lines follow SAF = 1 - c / (CA/SA)
    dashed = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]
    assert len(dashed) == 2
    x, y = dashed[0].get_data()
    np.testing.assert_allclose(y, 1 - 1e-3 / 10.0**x, rtol=1e-12)
    peak = next(ln for ln in ax.get_lines() if ln.get_label() == "peak")
    assert tuple(np.ravel(peak.get_data())) == pytest.approx(maps[0].peak)


def test_saf_ca_map_3d_png(maps, tmp_path):
    fig = plot.plot_saf_ca_map_3d(maps[1])
    not_blank(png_pixels(fig, tmp_path / "map3d.png"))
    assert fig.axes[0].name == "3d"


def test_peak_path_png(maps, tmp_path):
    path = vs.peak_path(maps)
    fig = plot.plot_peak_path(path, maps)
    not_blank(png_pixels(fig, tmp_path / "path.png"))
    texts = [t.get_text() for t in fig.axes[0].texts]
    for mv in path.moves:
        assert f"({mv})" in texts
    fig2 = plot.plot_peak_path(path)  # without the maps underneath
    not_blank(png_pixels(fig2, tmp_path / "path2.png"))


def test_given_axes_and_no_pyplot_state(section, maps):
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    fig = plot.plot_saf_ca_map(maps[0])
    assert plt.get_fignums() == before  # no pyplot figure was made
    from matplotlib.figure import Figure

    f = Figure()
    ax1, ax2 = f.subplots(1, 2)
    assert plot.plot_section_cells(section, ax=ax1) is f
    assert plot.plot_peak_path(vs.peak_path(maps), ax=ax2) is f
    with pytest.raises(ValueError, match="3-D"):
        plot.plot_saf_ca_map_3d(maps[0], ax=ax1)
    assert fig is not f


def test_empty_map_and_bad_inputs(tmp_path):
    empty = vs.saf_ca_map(vs.tessellate(np.ones((10, 10), bool)))
    png_pixels(plot.plot_saf_ca_map(empty), tmp_path / "e.png")
    png_pixels(plot.plot_saf_ca_map_3d(empty), tmp_path / "e3.png")
    with pytest.raises(TypeError, match="SafCaMap"):
        plot.plot_saf_ca_map(np.zeros((3, 3)))
    with pytest.raises(TypeError, match="PeakPath"):
        plot.plot_peak_path([1, 2])
    with pytest.raises(ValueError, match="this very section"):
        plot.plot_section_cells(np.ones((5, 5), bool), vs.tessellate(np.ones((6, 6), bool)))


def _study_table():
    """A study-like results table: two sphere methods and voxels, NaN errors where exact."""
    from voxsinter.core.results import ResultsTable

    table = ResultsTable()
    for k, vv in enumerate([0.6, 0.75, 0.9]):
        row = table.append({"step": k, "label": f"vv={vv:g}", "scale": np.nan})
        for prefix, err in (("spheres_exact", 0.0), ("spheres_mc", 0.01), ("voxels", np.nan)):
            m = vs.Measures(vv=vv, sv_ss=10 * k, sv_sv=60 - 10 * k, vv_err=err, sv_ss_err=err)
            table.add_measures(row, prefix, m)
    return table


def test_densification_of_a_results_table(tmp_path):
    table = _study_table()
    fig = plot.plot_densification(table, measure=["spheres_exact", "voxels"], title="study")
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["spheres_exact", "voxels"]
    np.testing.assert_allclose(ax.lines[0].get_ydata(), table.column("spheres_exact_sss"))
    assert ax.get_title() == "study"
    not_blank(png_pixels(fig, tmp_path / "curve.png"))
    every = plot.plot_densification(table)  # every source of a single table
    assert len(every.axes[0].get_legend().get_texts()) == 3
    with pytest.raises(ValueError, match="measure must be one of"):
        plot.plot_densification(table, measure="spheres_qmc")


def test_size_distribution_png(tmp_path):
    r = vs.lognormal_radii(2000, median=0.03, cv=0.24, rng=2)
    fig = plot.plot_size_distribution(r, title="sizes")
    ax = fig.axes[0]
    assert ax.get_xlabel() == "radius (RVE units)" and ax.get_title() == "sizes"
    fit = ax.get_lines()[0]
    assert "log-normal fit" in fit.get_label()
    not_blank(png_pixels(fig, tmp_path / "sizes.png"))
    one = plot.plot_size_distribution(np.full(10, 0.5))  # sigma 0: no fitted curve
    assert one.axes[0].get_lines() == []
    with pytest.raises(ValueError, match="radii"):
        plot.plot_size_distribution([])


def test_save_figure_is_atomic_and_pyplot_free(tmp_path, section):
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    path = plot.save_figure(plot.plot_section_cells(section), tmp_path / "sub" / "cells.png")
    assert path == tmp_path / "sub" / "cells.png"
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in path.parent.iterdir()] == ["cells.png"]  # no temporary left
    plot.save_figure(plot.plot_saf_ca_map(vs.saf_ca_map(vs.tessellate(section))), path)
    assert plt.get_fignums() == before


# ---- ensembles ------------------------------------------------------------------------------


def _ensemble_tables(n_real=4):
    """Hand-made ensemble rows (2 variants x ``n_real`` realizations x 3 steps) and their summary
    computed here with numpy (mean, std ddof=1, se), in the layout of summarize_realizations."""
    from voxsinter.core.results import ResultsTable

    rng = np.random.default_rng(3)
    rows = ResultsTable()
    for variant, shift in (("iso", 0.0), ("lpr", -0.02)):
        for r in range(n_real):
            g = 0.6 + 0.004 * rng.standard_normal()
            for step, (label, vv) in enumerate([("green", g), ("vv=0.8", 0.8), ("vv=0.9", 0.9)]):
                sss = 2.5 * (vv - 0.6) + shift + 0.01 * rng.standard_normal()
                rows.append(
                    {"realization": r, "variant": variant, "seed": 100 + r, "step": step,
                     "label": label, "target_vv": np.nan if step == 0 else vv,
                     "spheres_exact_vv": vv, "spheres_exact_sss": sss}
                )  # fmt: skip
    summary = ResultsTable()
    for variant in ("iso", "lpr"):
        for label in ("green", "vv=0.8", "vv=0.9"):
            sel = [r for r in rows if r["variant"] == variant and r["label"] == label]
            row = {"variant": variant, "label": label, "target_vv": sel[0]["target_vv"],
                   "n": len(sel)}  # fmt: skip
            for c in ("spheres_exact_vv", "spheres_exact_sss"):
                x = np.array([r[c] for r in sel])
                sd = x.std(ddof=1) if len(x) > 1 else np.nan
                row.update({f"{c}_mean": x.mean(), f"{c}_std": sd, f"{c}_se": sd / np.sqrt(len(x))})
            summary.append(row)
    return rows, summary


def _by_gid(ax, gid):
    found = [a for a in [*ax.lines, *ax.collections] if a.get_gid() == gid]
    assert len(found) == 1, gid
    return found[0]


def _assert_band(coll, x, lo, hi):
    verts = np.concatenate([p.vertices for p in coll.get_paths()])
    for xi, a, b in zip(x, lo, hi):
        at = verts[np.isclose(verts[:, 0], xi, rtol=0, atol=1e-12), 1]
        assert np.isclose(at, a, rtol=0, atol=1e-12).any() and np.isclose(at, b, atol=1e-12).any()
        assert at.min() == pytest.approx(min(a, b), abs=1e-12)
        assert at.max() == pytest.approx(max(a, b), abs=1e-12)


@pytest.mark.parametrize("band", ["std", "se"])
def test_ensemble_lines_and_bands_match_the_summary(band, tmp_path):
    _, summary = _ensemble_tables()
    fig = plot.plot_ensemble(summary, band=band)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "V_V^S" and ax.get_ylabel() == "Sbar_SS"
    for variant in ("iso", "lpr"):
        sel = [k for k, r in enumerate(summary.rows) if r["variant"] == variant]
        x = summary.column("spheres_exact_vv_mean")[sel]
        y = summary.column("spheres_exact_sss_mean")[sel]
        w = summary.column(f"spheres_exact_sss_{band}")[sel]
        line = _by_gid(ax, f"mean {variant}")
        np.testing.assert_array_equal(line.get_xdata(), x)
        np.testing.assert_array_equal(line.get_ydata(), y)
        _assert_band(_by_gid(ax, f"band {variant}"), x, y - w, y + w)
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == ["iso (n = 4)", "lpr (n = 4)"]
    assert not [a for a in ax.lines if (a.get_gid() or "").startswith("realization")]
    not_blank(png_pixels(fig, tmp_path / "ensemble.png"))


def test_ensemble_draws_every_realization_faintly(tmp_path):
    rows, summary = _ensemble_tables()
    fig = plot.plot_ensemble(summary, rows=rows, title="six")
    ax = fig.axes[0]
    assert ax.get_title() == "six"
    faint = [a for a in ax.lines if (a.get_gid() or "").startswith("realization")]
    assert len(faint) == 8
    for r in range(4):
        for variant in ("iso", "lpr"):
            line = _by_gid(ax, f"realization {r} ({variant})")
            sel = [x for x in rows if x["realization"] == r and x["variant"] == variant]
            np.testing.assert_array_equal(line.get_xdata(), [x["spheres_exact_vv"] for x in sel])
            np.testing.assert_array_equal(line.get_ydata(), [x["spheres_exact_sss"] for x in sel])
            assert line.get_alpha() < 0.5
            assert line.get_color() == _by_gid(ax, f"mean {variant}").get_color()
    assert len(ax.get_legend().get_texts()) == 2  # the realizations are not in the legend
    not_blank(png_pixels(fig, tmp_path / "ensemble_rows.png"))


def test_ensemble_through_csv_given_axes_and_short_groups(tmp_path):
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    from voxsinter.core.results import ResultsTable

    rows, summary = _ensemble_tables()
    summary.rows[2]["n"] = 3  # one realization of "iso" missed the last target
    summary.rows[3]["spheres_exact_sss_std"] = np.nan  # fewer than 2: no width
    back = ResultsTable.read_csv(summary.to_csv(tmp_path / "summary.csv"))
    before = plt.get_fignums()
    f = Figure()
    _, ax2 = f.subplots(1, 2)
    assert plot.plot_ensemble(back, rows=rows, ax=ax2) is f
    assert plt.get_fignums() == before
    legend = [t.get_text() for t in ax2.get_legend().get_texts()]
    assert legend == ["iso (n = 3-4)", "lpr (n = 4)"]
    band = _by_gid(ax2, "band lpr")
    y = summary.column("spheres_exact_sss_mean")[3:]
    w = np.r_[0.0, summary.column("spheres_exact_sss_std")[4:]]  # the NaN std drew no width
    _assert_band(band, summary.column("spheres_exact_vv_mean")[3:], y - w, y + w)
    # without a variant column: one path named "ensemble"
    one = ResultsTable([{k: v for k, v in r.items() if k != "variant"} for r in summary.rows[:3]])
    ax = plot.plot_ensemble(one, source="spheres_exact").axes[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["ensemble (n = 3-4)"]


def test_ensemble_bad_inputs():
    rows, summary = _ensemble_tables()
    with pytest.raises(ValueError, match="band must be 'std' or 'se'"):
        plot.plot_ensemble(summary, band="ci")
    with pytest.raises(ValueError, match=r"source 'voxels'.*voxels_vv_mean.*spheres_exact"):
        plot.plot_ensemble(summary, source="voxels")
    for r in summary.rows:  # the summary has the source, the rows do not
        r.update(voxels_vv_mean=0.5, voxels_sss_mean=0.2, voxels_sss_std=0.01)
    with pytest.raises(ValueError, match="rows has no column voxels_vv, voxels_sss"):
        plot.plot_ensemble(summary, rows=rows, source="voxels")
    with pytest.raises(TypeError, match="summary must be a ResultsTable"):
        plot.plot_ensemble(summary.rows)
    with pytest.raises(TypeError, match="rows must be a ResultsTable"):
        plot.plot_ensemble(summary, rows=rows.rows)
