"""Smoke test of the benchmark suite (tiny sizes) and unit tests of its helpers."""

from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.__main__ import discover, from_results, summarise  # noqa: E402
from benchmarks.bench_error_vs_time import pareto  # noqa: E402
from benchmarks.bench_scaling import exponent  # noqa: E402


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _num(x: str) -> float:
    return float(x) if x not in ("", None) else math.nan


@pytest.fixture(scope="module")
def suite(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("bench_results")
    env = dict(
        os.environ, VOXSINTER_BENCH_TINY="1", VOXSINTER_BENCH_RESULTS=str(out), MPLBACKEND="Agg"
    )
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "benchmarks",
            "--quick",
            "--only",
            "error_vs_time",
            "scaling",
            "stress",
        ],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return out


def test_suite_writes_summary(suite):
    text = (suite / "summary_quick.md").read_text()
    assert "quick mode" in text
    for name in ("error_vs_time", "scaling", "stress"):
        assert f"| {name} |" in text
    assert "(failed to run)" not in text
    # the simple cubic closed form is met by exact geometry: a pass mark that can fail
    line = next(ln for ln in text.splitlines() if "exact vs closed form" in ln)
    assert line.rstrip().endswith("| pass |")
    assert suite.resolve() != (ROOT / "benchmarks" / "results").resolve()


def test_error_vs_time_csv(suite):
    rows = [r for r in _rows(suite / "error_vs_time.csv") if r["estimator"]]
    fams = {r["family"] for r in rows}
    assert {"voxels d=3", "voxels d=13", "mc", "qmc", "exact"} <= fams
    assert {r["scene"] for r in rows} == {"sc", "green"}
    for r in rows:
        err, sec = _num(r["value"]), _num(r["seconds"])
        assert math.isfinite(err) and err >= 0, r["name"]
        assert math.isfinite(sec) and sec > 0, r["name"]
    # every (scene, quantity) has a non-empty Pareto front containing its fastest estimator
    for scene in ("sc", "green"):
        for q in ("vv", "sv_sv", "sv_ss", "sss"):
            sel = [r for r in rows if r["scene"] == scene and r["quantity"] == q]
            fastest = min(sel, key=lambda r: _num(r["seconds"]))
            assert fastest["pareto"] == "True"
    sc_exact = [r for r in rows if r["scene"] == "sc" and r["family"] == "exact"]
    assert max(_num(r["value"]) for r in sc_exact) < 1e-12
    assert (suite / "error_vs_time_sc.png").stat().st_size > 0
    assert (suite / "error_vs_time_green.png").stat().st_size > 0


def test_scaling_csv(suite):
    rows = _rows(suite / "scaling.csv")
    times = [r for r in rows if r["unit"] == "s"]
    assert times
    for r in times:
        v = _num(r["value"])
        assert math.isfinite(v) and v > 0, r["name"]
    fits = [r for r in rows if r["name"].startswith("fitted exponent")]
    assert len(fits) >= 5
    assert all(math.isfinite(_num(r["value"])) for r in fits)
    mem = [r for r in rows if r["unit"] == "MiB"]
    assert mem and all(_num(r["value"]) > 10 for r in mem)  # a Python process is > 10 MiB
    assert (suite / "scaling.png").stat().st_size > 0


def test_stress_csv(suite):
    rows = _rows(suite / "stress.csv")
    groups = {r["group"] for r in rows}
    assert {"lpr sweep", "degenerate", "geometry", "translation"} <= groups
    for r in rows:
        if r["group"] in ("degenerate", "geometry", "translation"):
            v = _num(r["value"])
            assert math.isfinite(v) and v >= 0, r["name"]
    # the exact measures keep at least 6 digits under a 10^6 translation
    tr = [r for r in rows if r["group"] == "translation" and r["method"] == "exact"]
    assert tr and all(_num(r["value"]) < 1e-6 for r in tr)
    assert (suite / "stress.md").read_text().count("| pass |") >= 5


def test_summarise_marks():
    results = {
        "alpha": [
            dict(name="fast", value=1.5, unit="s", target="< 2 s", passed=True),
            dict(name="slow", value=3.0, unit="s", target="< 2 s", passed=False),
            dict(name="plain figure", value=0.25, unit="MiB"),
            dict(name="detail only", value=7.0, unit="s", summary=False),
        ],
        "beta": "RuntimeError: boom",
    }
    text = summarise(results, True, {"alpha": 1.0, "beta": 2.0})
    lines = text.splitlines()
    assert "| alpha | fast | 1.5 | s | < 2 s | pass |" in lines
    assert "| alpha | slow | 3 | s | < 2 s | FAIL |" in lines
    assert "| beta | (failed to run) | RuntimeError: boom | | | FAIL |" in lines
    assert "| alpha | plain figure | 0.25 | MiB |" in lines
    assert "detail only" not in text
    assert "quick mode" in lines[0]
    assert "alpha 1 s, beta 2 s" in text


def test_pareto_front():
    pts = [(1.0, 1.0), (2.0, 0.5), (3.0, 0.7), (0.5, 2.0), (2.0, 0.5), (4.0, 0.1)]
    # (3, 0.7) is beaten by (2, 0.5); the duplicate (2, 0.5) points do not dominate each other
    assert pareto(pts) == [True, True, False, True, True, True]


def test_exponent_of_power_law():
    sizes = [10.0, 100.0, 1000.0]
    assert exponent(sizes, [3e-3 * n**1.5 for n in sizes]) == pytest.approx(1.5, rel=1e-12)
    assert math.isnan(exponent([10.0], [1.0]))


def test_every_script_has_committed_results_with_targets():
    """The committed CSVs (summarised by ``python -m benchmarks --from-results``) cover every
    script, and the rows that name a target carry a boolean pass mark."""
    results, modes = from_results()
    assert set(results) == set(discover())
    for name, rows in results.items():
        assert modes[name] in ("full", "quick"), f"{name}: no committed results"
        assert rows, name
        for r in rows:
            if "target" in r:
                assert isinstance(r.get("passed"), bool), (name, r.get("name"))
