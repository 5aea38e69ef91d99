"""The pore-closure point of a study (measures.pore_closure): read off a path, by bisection,
in single studies of every kind (isotropic, agglomerated, LPR) and in the ensemble summary."""

from __future__ import annotations

import csv
import math
import statistics

import numpy as np
import pytest

import voxsinter as vs
from voxsinter.workflow.ensemble import run_ensemble
from voxsinter.workflow.study import run_scene


def _row(p, c, s):
    return dict(
        topology_porosity=p,
        topology_closed_porosity=c,
        topology_spans_x=float(s[0]),
        topology_spans_y=float(s[1]),
        topology_spans_z=float(s[2]),
    )


# ---- reading a path -------------------------------------------------------------------------
def test_path_interpolates_the_closed_fraction_and_brackets_the_spanning():
    # closed fractions 0, 0.25, 0.75 at porosities 0.3, 0.2, 0.1: f = 1/2 halfway between the
    # last two states in f, i.e. at V_V^S 0.85; the void spans along y only at the second
    # state and along no axis at the third
    rows = [
        _row(0.3, 0.0, (1, 1, 1)),
        _row(0.2, 0.05, (0, 1, 0)),
        {"topology_porosity": math.nan},  # a row without topology is skipped
        _row(0.1, 0.075, (0, 0, 0)),
    ]
    pc = vs.pore_closure_path(rows)
    assert pc.method == "path"
    assert pc.vv_closed_half == pytest.approx(0.85, abs=1e-12)
    assert pc.closed_half_bracket == pytest.approx((0.8, 0.9))
    assert pc.vv_stop_spanning == pytest.approx(0.85) and pc.stop_spanning_bracket == (
        pytest.approx(0.8),
        pytest.approx(0.9),
    )
    assert pc.evaluations == 3
    row = pc.as_row()
    assert row["vv_closed_half_low"] == pytest.approx(0.8)
    assert row["vv_stop_spanning_high"] == pytest.approx(0.9)


def test_path_events_not_reached_are_nan_and_a_closed_start_is_its_own_bracket():
    pc = vs.pore_closure_path([_row(0.3, 0.0, (1, 0, 0)), _row(0.2, 0.01, (0, 0, 1))])
    assert pc.vv_closed_half is None and pc.vv_stop_spanning is None
    assert math.isnan(pc.as_row()["vv_closed_half"]) and math.isnan(pc.vv_tol)
    pc = vs.pore_closure_path([_row(0.05, 0.04, (0, 0, 0)), _row(0.02, 0.02, (0, 0, 0))])
    assert (
        pc.vv_closed_half == pytest.approx(0.95)
        and pc.closed_half_bracket[0] == pc.closed_half_bracket[1]
    )
    assert pc.vv_stop_spanning == pytest.approx(0.95)


def test_path_without_topology_columns_is_refused():
    with pytest.raises(ValueError, match="topology_porosity"):
        vs.pore_closure_path([{"spheres_exact_vv": 0.8}])


# ---- studies ----------------------------------------------------------------------------------
# exact sphere measures and topology only: no voxels, cells, TIFFs, figures or views
_QUIET = """
[measures]
spheres = ["exact"]
voxels = 0
tessellation = false
[outputs]
tiff = false
figures = false
views = false
"""
_ISO = """
[scene]
seed = 3
[packing]
n = 500
[sintering]
vv = [0.9, 0.95, 0.965, 0.975, 0.985, 0.99]
""" + _QUIET.replace("figures = false", "figures = true")


def _csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def iso_study(tmp_path_factory):
    root = tmp_path_factory.mktemp("pc")
    scene = root / "iso.toml"
    scene.write_text(_ISO)
    return run_scene(scene, out=root / "iso", progress=False)


def test_isotropic_study_bisects_and_its_own_steps_bracket_the_same_events(iso_study):
    res = iso_study
    (row,) = _csv(res.out / "pore_closure.csv")
    assert row["method"] == "bisection"
    assert res.manifest["pore_closure"]["method"] == "bisection"
    # the two routes are independent: bisection on the grown green compact, and the crossings
    # between the study's own steps; the bisected V_V^S lies in the steps' bracket (give or
    # take the bisection's own bracket)
    path = vs.pore_closure_path(res.rows)
    checked = 0
    for name in ("closed_half", "stop_spanning"):
        v = float(row[f"vv_{name}"])
        br = getattr(path, f"{name}_bracket")
        if math.isnan(v):
            # not reached up to V_V^S 0.995 (at 458 spheres the RVE's pores reach the outer
            # surface through the looser margin: closed stays ~10% of the porosity), so not
            # along the steps either
            assert br is None
            continue
        lo, hi = float(row[f"vv_{name}_low"]), float(row[f"vv_{name}_high"])
        assert lo <= v <= hi and hi - lo <= 2 * 2e-3 + 1e-9
        if br is None:  # not reached along the steps: then the bisection is beyond them
            assert v >= max(1 - r["topology_porosity"] for r in res.rows) - 2e-3
            continue
        assert br[0] - 2e-3 <= v <= br[1] + 2e-3
        checked += 1
    assert checked >= 1
    assert (res.out / "figures" / "porosity_open_closed.png").is_file()


_LPR = (
    """
[scene]
seed = 5
[packing]
n = 250
box = 1.4
[sintering]
model = "lpr"
contact_law = "neck"
vv = [0.64, 0.68]
max_move = 0.05
"""
    + _QUIET
)

_AGGLOMERATED = (
    """
[scene]
seed = 9
[packing]
n = 400
[agglomeration]
n_voids = 3
void_radius = 0.12
[sintering]
model = "mass_conserving"
vv = [0.8, 0.9]
"""
    + _QUIET
)


@pytest.mark.parametrize("text", [_LPR, _AGGLOMERATED], ids=["lpr", "agglomerated"])
def test_lpr_and_agglomerated_studies_carry_the_topology_and_a_path_closure(text, tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(text)
    res = run_scene(scene, out=tmp_path / "out", progress=False)
    assert res.complete
    rows = res.rows.rows
    for r in rows:
        # the Euler characteristic from the simplex counts equals b0 - b1 + b2 (b1 is counted
        # independently of chi only through the pores; the identity fails on a wrong count)
        assert r["topology_b0"] - r["topology_b1"] + r["topology_b2"] == r["topology_euler"]
        assert 0.0 <= r["topology_closed_porosity"] <= r["topology_porosity"]
        # the exact porosity is the complement of the exact V_V^S of the same RVE
        assert r["topology_porosity"] == pytest.approx(1 - r["spheres_exact_vv"], abs=1e-12)
    (pc,) = _csv(res.out / "pore_closure.csv")
    assert pc["method"] == "path"
    # far from closure at V_V^S <= 0.9: both events not reached, and said so
    assert math.isnan(float(pc["vv_closed_half"]))
    assert math.isnan(float(pc["vv_stop_spanning"]))
    assert all(r["topology_spans_x"] == 1.0 for r in rows)


def test_pore_closure_none_and_without_topology(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(_ISO.replace('spheres = ["exact"]', 'spheres = ["exact"]\ntopology = false'))
    res = run_scene(scene, out=tmp_path / "a", progress=False)
    assert not (res.out / "pore_closure.csv").exists() and "pore_closure" not in res.manifest


# ---- ensembles --------------------------------------------------------------------------------
_ENSEMBLE = (
    """
[scene]
seed = 13
realizations = 3
[packing]
n = 300
[sintering]
vv = [0.8]
"""
    + _QUIET
)


def test_ensemble_summary_gives_the_pore_closure_with_its_seed_spread(tmp_path):
    scene = tmp_path / "e.toml"
    scene.write_text(_ENSEMBLE)
    res = run_ensemble(scene, out=tmp_path / "e")
    per = _csv(res.out / "pore_closure.csv")
    assert [int(r["realization"]) for r in per] == [0, 1, 2]
    (summary,) = _csv(res.out / "pore_closure_summary.csv")
    assert int(summary["n"]) == 3
    x = [float(r["vv_stop_spanning"]) for r in per]
    assert all(np.isfinite(x))
    assert float(summary["vv_stop_spanning_mean"]) == pytest.approx(statistics.fmean(x), rel=1e-12)
    assert float(summary["vv_stop_spanning_std"]) == pytest.approx(statistics.stdev(x), rel=1e-9)
    # each realization's point is the bisection of its own green compact
    for r in per:
        green = vs.Compact.load(
            res.out
            / "realizations"
            / f"r{int(r['realization']):02d}"
            / "base"
            / "compacts"
            / "green.npz"
        )
        assert vs.sphere_topology(
            vs.sinter_isotropic(green, vv=[float(r["vv_stop_spanning_low"]) - 5e-4])[0]
        ).spans != (False, False, False)
        assert vs.sphere_topology(
            vs.sinter_isotropic(green, vv=[float(r["vv_stop_spanning_high"]) + 5e-4])[0]
        ).spans == (False, False, False)


def test_voxel_steps_carry_the_image_topology_beside_the_exact(tmp_path):
    scene = tmp_path / "v.toml"
    text = "[scene]\nseed = 2\n[packing]\nn = 300\n[sintering]\nvv = [0.75]\n" + _QUIET
    scene.write_text(text.replace("voxels = 0", "voxels = 48"))
    res = run_scene(scene, out=tmp_path / "v", progress=False)
    for r in res.rows.rows:
        assert r["voxels_r_over_h"] > 0  # the resolution the image counts were taken at
        # the void of these open compacts spans the RVE along every axis, exactly and in the
        # image with either void connectivity
        assert (r["topology_spans_x"], r["topology_spans_y"], r["topology_spans_z"]) == (1,) * 3
        assert r["voxels_topology_spans_6"] == r["voxels_topology_spans_26"] == 3.0
        for c in (6, 26):
            assert 0.0 <= r[f"voxels_topology_closed_porosity_{c}"] <= 1 - r["voxels_vv"]
        # 26-connected void merges what 6-connected void keeps apart: never more closed void
        assert r["voxels_topology_closed_porosity_26"] <= r["voxels_topology_closed_porosity_6"]
