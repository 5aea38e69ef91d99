"""Statistics over realizations against independent computations (scipy.stats, numpy by hand)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from voxsinter.core.results import ResultsTable
from voxsinter.core.statistics import measure_columns, paired_differences, summarize_realizations


def _ensemble(rng, n_real=5, variants=("iso", "lpr"), labels=("green", "vv=0.8", "vv=0.9")):
    """Rows shaped like an ensemble study's: a shared realization effect plus noise."""
    rows = []
    for r in range(n_real):
        shared = rng.normal(0.0, 0.05)
        for v, offset in zip(variants, (0.0, -0.02)):
            for k, label in enumerate(labels):
                target = math.nan if label == "green" else float(label[3:])
                sss = 0.1 * k + shared + (0.0 if label == "green" else offset)
                rows.append(
                    {
                        "realization": r,
                        "variant": v,
                        "seed": 1000 + r,
                        "step": k,
                        "label": label,
                        "target_vv": target,
                        "spheres_exact_vv": 0.6 + 0.1 * k + rng.normal(0, 1e-3),
                        "spheres_exact_vv_err": 0.0,
                        "spheres_exact_sss": sss + rng.normal(0, 0.003),
                        "spheres_exact_sss_err": 0.0,
                        "voxels_sss": sss + 0.05 + rng.normal(0, 0.01),
                    }
                )
    return ResultsTable(rows)


def test_measure_columns_leave_out_keys_errors_and_text():
    t = _ensemble(np.random.default_rng(0), n_real=2)
    assert measure_columns(t) == ("spheres_exact_vv", "spheres_exact_sss", "voxels_sss")


def test_summary_equals_numpy_and_scipy():
    t = _ensemble(np.random.default_rng(1))
    s = summarize_realizations(t)
    assert len(s) == 2 * 3
    for row in s:
        x = np.array(
            [
                r["voxels_sss"]
                for r in t
                if r["variant"] == row["variant"] and r["label"] == row["label"]
            ]
        )
        assert row["n"] == x.size == 5
        assert row["voxels_sss_mean"] == pytest.approx(x.sum() / x.size, rel=1e-14)
        by_hand = math.sqrt(((x - x.mean()) ** 2).sum() / (x.size - 1))
        assert row["voxels_sss_std"] == pytest.approx(by_hand, rel=1e-12)
        assert row["voxels_sss_se"] == pytest.approx(stats.sem(x), rel=1e-12)
    green = [r for r in s if r["label"] == "green"]
    assert all(math.isnan(r["target_vv"]) for r in green)
    assert [r["target_vv"] for r in s if r["label"] == "vv=0.9"] == [0.9, 0.9]


def test_paired_difference_and_t_equal_scipy_ttest_rel():
    t = _ensemble(np.random.default_rng(2), n_real=6)
    d = paired_differences(t, reference="iso")
    assert [r["variant"] for r in d] == ["lpr"] * 3
    for row in d:
        a = np.array(
            [
                r["spheres_exact_sss"]
                for r in t
                if r["variant"] == "lpr" and r["label"] == row["label"]
            ]
        )
        b = np.array(
            [
                r["spheres_exact_sss"]
                for r in t
                if r["variant"] == "iso" and r["label"] == row["label"]
            ]
        )
        diff = a - b
        assert row["n"] == 6
        assert row["spheres_exact_sss_diff"] == pytest.approx(diff.mean(), rel=1e-12, abs=1e-15)
        assert row["spheres_exact_sss_diff_se"] == pytest.approx(stats.sem(diff), rel=1e-12)
        assert row["spheres_exact_sss_t"] == pytest.approx(
            stats.ttest_rel(a, b).statistic, rel=1e-10
        )
    # the pairing sees the -0.02 offset that the shared realization effect hides
    sintered = [r for r in d if r["label"] != "green"]
    assert all(r["spheres_exact_sss_t"] < -3 for r in sintered)


def test_pairs_are_matched_by_realization_and_missing_pairs_dropped():
    t = _ensemble(np.random.default_rng(3), n_real=4)
    kept = ResultsTable([r for r in t if not (r["variant"] == "iso" and r["realization"] == 1)])
    d = paired_differences(kept, reference="iso")
    assert {r["n"] for r in d} == {3}
    s = summarize_realizations(kept)
    assert {r["n"] for r in s if r["variant"] == "iso"} == {3}
    assert {r["n"] for r in s if r["variant"] == "lpr"} == {4}


def test_no_spread_gives_nan_t_not_inf():
    rows = [
        {"realization": r, "variant": v, "label": "green", "x": 1.0}
        for r in range(3)
        for v in ("a", "b")
    ]
    d = paired_differences(ResultsTable(rows), reference="a").rows[0]
    assert d["x_diff"] == 0.0 and d["x_diff_std"] == 0.0 and math.isnan(d["x_t"])
    one = summarize_realizations(ResultsTable(rows[:1])).rows[0]
    assert one["x_mean"] == 1.0 and math.isnan(one["x_std"]) and math.isnan(one["x_se"])


def test_missing_values_are_left_out():
    rows = [
        {"realization": r, "variant": "a", "label": "s", "x": x}
        for r, x in enumerate([1.0, math.nan, 3.0])
    ]
    s = summarize_realizations(ResultsTable(rows)).rows[0]
    assert s["n"] == 3 and s["x_mean"] == 2.0


def test_bad_input():
    t = _ensemble(np.random.default_rng(4), n_real=2)
    with pytest.raises(TypeError, match="rows must be a ResultsTable"):
        summarize_realizations(t.rows)
    with pytest.raises(ValueError, match="reference must be one of"):
        paired_differences(t, reference="nope")
    with pytest.raises(ValueError, match="no column 'phase'"):
        summarize_realizations(t, by=("phase",))
