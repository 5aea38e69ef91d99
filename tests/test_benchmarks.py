"""The benchmark suite as a package: its command line, its scripts' entry points, the summary
of targets, the names of the result files, and (marked slow) tiny smoke runs of three scripts.

Run from the repository root (``python -m pytest``), where ``benchmarks`` is importable.
"""

from __future__ import annotations

import ast
import csv
import importlib
import inspect
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from benchmarks._common import Run, default_out
from benchmarks.bench_error_vs_time import pareto
from benchmarks.bench_scaling import exponent
from benchmarks.suite import discover, from_results, summarise

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"
SCRIPTS = sorted(p.stem[len("bench_") :] for p in BENCH.glob("bench_*.py"))


def _cli(*args, timeout=120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout
    )


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _num(x: str) -> float:
    return float(x) if x not in ("", None) else math.nan


# ---- the package and its command line -------------------------------------------------------


def test_discover_finds_every_script():
    assert len(SCRIPTS) >= 13
    assert discover() == SCRIPTS


def test_suite_help_lists_every_script():
    proc = _cli("-m", "benchmarks", "--help")
    assert proc.returncode == 0, proc.stderr
    listed = proc.stdout.split("scripts (NAME for --only", 1)[1]
    names = re.findall(r"^  (\w+)  ", listed, flags=re.M)
    assert names == SCRIPTS
    for option in ("--quick", "--tiny", "--only", "--from-results", "--out", "--list"):
        assert option in proc.stdout


def test_suite_rejects_an_unknown_name():
    proc = _cli("-m", "benchmarks", "--only", "no_such_bench", "--list")
    assert proc.returncode == 2
    assert "unknown benchmark(s) no_such_bench" in proc.stderr


@pytest.mark.parametrize("name", SCRIPTS)
def test_script_exposes_run_and_main(name, capsys):
    mod = importlib.import_module(f"benchmarks.bench_{name}")
    params = list(inspect.signature(mod.run).parameters.values())
    assert params[0].name == "ctx"
    assert all(p.default is not inspect.Parameter.empty for p in params[1:])
    main = inspect.signature(mod.main).parameters
    assert list(main) == ["argv"] and main["argv"].default is None
    with pytest.raises(SystemExit) as exc:  # main parses its argv, not the test runner's
        mod.main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert f"python -m benchmarks.bench_{name}" in out
    assert "--quick" in out and "--tiny" in out and "--out" in out


def _top_level_work(path: Path) -> list[str]:
    """Top-level statements of a module that do something when it is imported."""
    tree = ast.parse(path.read_text())
    bad = []
    for k, node in enumerate(tree.body):
        if isinstance(node, (ast.Import, ast.ImportFrom, ast.FunctionDef, ast.ClassDef)):
            continue
        if isinstance(node, (ast.Assign, ast.AnnAssign)):
            continue  # constants (the calls in them build values: dict(), np.array())
        if k == 0 and isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant):
            continue  # the docstring
        if isinstance(node, ast.If) and "__name__" in ast.unparse(node.test):
            continue
        bad.append(f"{path.name}:{node.lineno}: {ast.unparse(node)[:60]}")
    return bad


def test_modules_do_no_work_at_import():
    bad = [b for p in sorted(BENCH.glob("*.py")) for b in _top_level_work(p)]
    assert not bad
    # and importing every script loads none of the heavy machinery and writes nothing
    code = (
        "import sys, benchmarks.suite as s\n"
        "for n in s.discover(): __import__('benchmarks.bench_' + n)\n"
        "heavy = [m for m in ('numba', 'matplotlib.pyplot', 'voxsinter.packing.deposition',"
        " 'voxsinter.sintering.lpr', 'scipy.sparse') if m in sys.modules]\n"
        "print(heavy)"
    )
    before = set(BENCH.rglob("*"))
    proc = _cli("-c", code)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"
    new = [p for p in set(BENCH.rglob("*")) - before if "__pycache__" not in p.parts]
    assert not new


def _environment_and_path_uses(path: Path) -> list[str]:
    """sys.path / sys.argv, environment reads (os.environ[...], os.environ.get, os.getenv) and
    VOXSINTER_BENCH_* names in a module's code (code that a child process runs from a string is
    not the module's own)."""

    def dotted(node) -> str:
        return ast.unparse(node) if isinstance(node, (ast.Attribute, ast.Name)) else ""

    hits = []
    for node in ast.walk(ast.parse(path.read_text())):
        what = ""
        if isinstance(node, ast.Attribute) and dotted(node) in (
            "sys.path",
            "sys.argv",
            "os.getenv",
            "os.environ.get",
            "os.environ.pop",
        ):
            what = dotted(node)
        elif isinstance(node, ast.Subscript) and dotted(node.value) == "os.environ":
            what = ast.unparse(node)
        elif isinstance(node, ast.ImportFrom) and node.module == "os":
            what = "from os import " + ", ".join(a.name for a in node.names)
        elif isinstance(node, ast.Constant) and "VOXSINTER_BENCH" in str(node.value):
            what = "VOXSINTER_BENCH_*"
        if what:
            hits.append(f"{path.name}:{node.lineno}: {what}")
    return hits


def test_no_sys_path_edits_or_environment_modes(tmp_path):
    """Modes are arguments: no module edits sys.path, reads argv itself or reads the
    environment (setting thread-count defaults and a child's environment is allowed)."""
    hits = [h for p in sorted(BENCH.glob("*.py")) for h in _environment_and_path_uses(p)]
    assert not hits
    probe = tmp_path / "probe.py"  # the check catches what it is for
    probe.write_text("import os, sys\nsys.path.insert(0, '.')\nQ = os.environ['VOXSINTER_BENCH']\n")
    assert len(_environment_and_path_uses(probe)) == 3


def _public_api_misuse(path: Path) -> list[str]:
    """``vs.<name>(...)`` calls of a module that name no public function or a keyword the
    function does not take."""
    import voxsinter as vs

    bad = []
    for node in ast.walk(ast.parse(path.read_text())):
        if not (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and isinstance(node.func.value, ast.Name)
            and node.func.value.id == "vs"
        ):
            continue
        where = f"{path.name}:{node.lineno}: vs.{node.func.attr}"
        if node.func.attr not in vs.__all__:
            bad.append(f"{where} is not public")
            continue
        params = inspect.signature(getattr(vs, node.func.attr)).parameters
        if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
            continue
        bad += [f"{where}({k.arg}=)" for k in node.keywords if k.arg and k.arg not in params]
    return bad


def test_calls_of_the_public_api_use_its_keywords(tmp_path):
    """The scripts call public functions with keywords they take (the package renames
    keywords: this fails in a second, not after an hour of benchmarks)."""
    assert not [b for p in sorted(BENCH.glob("*.py")) for b in _public_api_misuse(p)]
    probe = tmp_path / "probe.py"  # the check catches what it is for
    probe.write_text("import voxsinter as vs\nvs.sinter_lpr(c, no_such_keyword=1)\nvs.nope()\n")
    assert len(_public_api_misuse(probe)) == 2


# ---- modes and result files -----------------------------------------------------------------


def test_run_names_files_by_script_and_mode(tmp_path):
    assert Run("exact").out == BENCH / "results"
    assert Run("exact", "quick").out == default_out("quick") == BENCH / "results" / "quick"
    assert Run("exact", "tiny").quick and Run("exact", "tiny").tiny
    assert not Run("exact", "quick").tiny and not Run("exact").quick
    ctx = Run("exact", "quick", tmp_path / "out")
    assert ctx.file("png", "mc_error") == tmp_path / "out" / "exact_mc_error.png"
    assert (tmp_path / "out").is_dir()
    path = ctx.write_csv([dict(name="a", value=1.0), dict(name="b", value=2.0, unit="s")])
    assert path == tmp_path / "out" / "exact.csv"
    assert path.read_text().splitlines() == ["name,value,unit", "a,1.0,", "b,2.0,s"]
    with pytest.raises(ValueError, match="mode"):
        Run("exact", "fast")


@pytest.mark.parametrize("folder", ["results", "results/quick"])
def test_committed_result_files_follow_the_naming_scheme(folder):
    """Every committed result file is <script>[_<what>].csv|png|md|log (or summary.md; a .log
    is a benchmark's own step log), with the same names in full and quick mode (the folder tells
    the mode)."""
    d = BENCH / folder
    files = sorted(p.name for p in d.iterdir() if p.is_file() and not p.name.startswith("."))
    assert "summary.md" in files
    pattern = re.compile(
        rf"^({'|'.join(sorted(SCRIPTS, key=len, reverse=True))})(_[a-z0-9_]+)?\.(csv|png|md|log)$"
    )
    bad = [f for f in files if f != "summary.md" and not pattern.match(f)]
    assert not bad
    assert not [f for f in files if "_quick" in f]


def test_every_script_has_committed_results_with_targets():
    """The committed CSVs (summarised by ``python -m benchmarks --from-results``) cover every
    script, and the rows that name a target carry a boolean pass mark."""
    results, modes = from_results()
    assert set(results) == set(SCRIPTS)
    for name, rows in results.items():
        assert modes[name] in ("full", "quick"), f"{name}: no committed results"
        assert rows, name
        for r in rows:
            if "target" in r:
                assert isinstance(r.get("passed"), bool), (name, r.get("name"))


# ---- the summary ----------------------------------------------------------------------------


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
    text = summarise(results, "quick", {"alpha": 1.0, "beta": 2.0})
    lines = text.splitlines()
    assert "| alpha | fast | 1.5 | s | < 2 s | pass |" in lines
    assert "| alpha | slow | 3 | s | < 2 s | FAIL |" in lines
    assert "| beta | (failed to run) | RuntimeError: boom | | | FAIL |" in lines
    assert "| alpha | plain figure | 0.25 | MiB |" in lines
    assert "detail only" not in text
    assert lines[0] == "# Benchmark summary (quick mode)"
    assert "Wall time per script: alpha 1 s, beta 2 s" in lines


def test_from_results_summarises_a_fabricated_folder(tmp_path):
    """``--from-results --out DIR`` reads DIR/<name>.csv, else DIR/quick/<name>.csv, and marks
    each target by its ``passed`` cell."""
    (tmp_path / "quick").mkdir()
    (tmp_path / "packing.csv").write_text(
        "name,value,unit,target,passed,n\n"
        "pack_time_n14301,1.9,s,20.0,True,14301\n"
        "pack_time_n100000,200.0,s,180.0,False,100000\n"
        "density_cv0,0.59,,,,14301\n"
    )
    (tmp_path / "voxels.csv").write_text("name,value,unit\nexact_vv,0.6,1\n")  # full mode wins
    (tmp_path / "quick" / "voxels.csv").write_text(
        "name,value,unit,target,passed\nvoxelize_128_bool_seconds,0.1,s,< 3 s,True\n"
    )
    (tmp_path / "quick" / "exact.csv").write_text(
        "name,value,unit,target,passed\nexact time,9.5,s,< 5 s,False\n"
    )
    proc = _cli(
        "-m", "benchmarks", "--from-results", "--out", str(tmp_path),
        "--only", "packing", "voxels", "exact", "stress",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    lines = (tmp_path / "summary.md").read_text().splitlines()
    assert lines[0] == "# Benchmark summary (committed results)"
    assert "| packing | pack_time_n14301 | 1.9 | s | 20.0 | pass |" in lines
    assert "| packing | pack_time_n100000 | 200 | s | 180.0 | FAIL |" in lines
    assert "| packing | density_cv0 | 0.59 |  |" in lines
    assert "| voxels | exact_vv | 0.6 | 1 |" in lines
    assert not any("voxelize_128" in ln for ln in lines)
    assert "| exact | exact time | 9.5 | s | < 5 s | FAIL |" in lines
    assert "| stress | (failed to run) | no results committed | | | FAIL |" in lines
    assert (
        "Mode of each script's committed CSV: packing full, voxels full, exact quick, stress none."
        in lines
    )


# ---- helpers of single scripts --------------------------------------------------------------


def test_pareto_front():
    pts = [(1.0, 1.0), (2.0, 0.5), (3.0, 0.7), (0.5, 2.0), (2.0, 0.5), (4.0, 0.1)]
    # (3, 0.7) is beaten by (2, 0.5); the duplicate (2, 0.5) points do not dominate each other
    assert pareto(pts) == [True, True, False, True, True, True]


def test_exponent_of_power_law():
    sizes = [10.0, 100.0, 1000.0]
    assert exponent(sizes, [3e-3 * n**1.5 for n in sizes]) == pytest.approx(1.5, rel=1e-12)
    assert math.isnan(exponent([10.0], [1.0]))


def test_ensemble_scenes_load_in_every_mode():
    """bench_ensemble runs the ensemble scenes shipped in data/: they load (variants and
    realizations included) in every mode, ensemble_default is the default scene on 6
    realizations, and the quick and tiny sizes only shrink them."""
    import voxsinter as vs
    from benchmarks.bench_ensemble import SCENES, scene_dict

    default = vs.load_scene(ROOT / "data" / "default.toml")
    for mode in ("full", "quick", "tiny"):
        scenes = {name: scene_dict(name, mode) for name in SCENES}
        for name, scene in scenes.items():
            assert scene == vs.load_scene(scene), (mode, name)
            k = scene["scene"]["realizations"]
            assert k == 6 if mode == "full" else 2 <= k < 6, (mode, name)
        assert [v["name"] for v in scenes["overlap"]["variants"]] == ["overlap_0.5", "overlap_5.7"]
        assert [v["packing"]["mean_overlap"] for v in scenes["overlap"]["variants"]] == [
            0.005, 0.057,
        ]  # fmt: skip
        assert [v["name"] for v in scenes["lpr"]["variants"]] == ["isotropic", "lpr"]
        assert scenes["lpr"]["variants"][1]["sintering"] == {"model": "lpr", "mu_t": 0.01}
        assert "packing" not in scenes["lpr"]["variants"][1]  # paired on the same green compacts
    full = scene_dict("default")
    assert {k: v for k, v in full.items() if k != "scene"} == {
        k: v for k, v in default.items() if k != "scene"
    }
    assert full["scene"] == {**default["scene"], "name": full["scene"]["name"], "realizations": 6}


# ---- tiny smoke runs (slow: python -m pytest -m slow tests/test_benchmarks.py) ---------------


@pytest.fixture(scope="module")
def suite(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("bench_results")
    proc = _cli(
        "-m", "benchmarks", "--tiny", "--out", str(out),
        "--only", "error_vs_time", "scaling", "stress",
        timeout=900,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return out


@pytest.mark.slow
def test_suite_writes_summary(suite):
    text = (suite / "summary.md").read_text()
    assert "tiny mode" in text
    for name in ("error_vs_time", "scaling", "stress"):
        assert f"| {name} |" in text
    assert "(failed to run)" not in text
    # the simple cubic closed form is met by exact geometry: a pass mark that can fail
    line = next(ln for ln in text.splitlines() if "exact vs closed form" in ln)
    assert line.rstrip().endswith("| pass |")


@pytest.mark.slow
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


@pytest.mark.slow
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


@pytest.mark.slow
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


# ---- tiny runs of the resolution and tessellation-path benchmarks (issue 17; slow) ----------


@pytest.fixture(scope="module")
def resolution_tiny(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("resolution")
    proc = _cli("-m", "benchmarks.bench_resolution", "--tiny", "--out", str(out), timeout=900)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return out


@pytest.mark.slow
def test_resolution_table_against_exact_geometry(resolution_tiny):
    import voxsinter as vs
    from benchmarks import bench_resolution as br

    rows = _rows(resolution_tiny / "resolution.csv")
    sizes = br._sizes(Run("resolution", "tiny"))
    # the same compacts, built here: their exact measures are the table's reference values
    green = vs.pack(sizes["n"], cv=0.24, mean_overlap=0.005, rng=br.SEED)
    states = dict(
        zip(("green", "vv0.75", "vv0.90"), [green, *vs.sinter_isotropic(green, vv=[0.75, 0.90])])
    )
    window = br._centred_window(green, br.WINDOW_SIDE)
    est = [r for r in rows if r.get("estimate") in ("voxels", "sections")]
    for state, c in states.items():
        exact = {
            "rve": vs.sphere_measures(c, method="exact"),
            "window": vs.sphere_measures(c, method="exact", window=window),
        }
        for estimate, kinds_shapes in (
            (
                "voxels",
                [("rve", n) for n in sizes["full"]] + [("window", n) for n in sizes["window"]],
            ),
            ("sections", [("rve", None)] * len(sizes["sections"])),
        ):
            sel = [r for r in est if r["state"] == state and r["estimate"] == estimate]
            quantities = br.QUANTITIES if estimate == "voxels" else br.SECTION_QUANTITIES
            singles = [r for r in sel if r["kind"] == "single" and r["quantity"] == "vv"]
            assert len(singles) == len(kinds_shapes), (state, estimate)
            assert {r["kind"] for r in sel} == {"single", "extrapolated"}
            assert {r["quantity"] for r in sel} >= set(quantities)
            for r in sel:
                q = r["quantity"].removesuffix("_abs")
                e = getattr(exact[r["region"]], q)
                assert _num(r["value_exact"]) == pytest.approx(e, rel=1e-12, abs=1e-15), r["name"]
                err = abs(_num(r["value_measured"]) - e)
                want = err if r["quantity"] == "sss_abs" else err / abs(e)
                assert _num(r["value"]) == pytest.approx(want, rel=1e-9, abs=1e-15), r["name"]
    # an extrapolated row exists exactly where the grids N/2 and N/4 were measured
    x = {
        int(_num(r["shape"]))
        for r in est
        if r["estimate"] == "voxels" and r["kind"] == "extrapolated" and r["region"] == "rve"
    }
    assert x == {n for n in sizes["full"] if n // 2 in sizes["full"] and n // 4 in sizes["full"]}
    # voxel_measures(extrapolate=True) is the extrapolation of the single levels, bit for bit
    direct = [r for r in rows if "extrapolate=True) minus" in r["name"]]
    assert len(direct) == 3 * len(sizes["direct"])
    assert all(_num(r["value"]) == 0.0 for r in direct)
    peaks = [r for r in rows if r.get("estimate") == "tessellation"]
    assert {r["state"] for r in peaks} == {"vv0.75", "vv0.90"}
    assert all(0.6 <= _num(r["peak_saf"]) <= 1.0 for r in peaks)
    for name in ("error_rh", "time_sv_sv", "time_section_sv_sv", "time_sss"):
        assert (resolution_tiny / f"resolution_{name}.png").stat().st_size > 0


@pytest.fixture(scope="module")
def tessellation_paths_tiny(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("tessellation_paths")
    proc = _cli(
        "-m", "benchmarks.bench_tessellation_paths", "--tiny", "--out", str(out), timeout=900
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return out


@pytest.mark.slow
def test_tessellation_paths_table(tessellation_paths_tiny):
    import voxsinter as vs
    from benchmarks import bench_tessellation_paths as bt

    rows = _rows(tessellation_paths_tiny / "tessellation_paths.csv")
    sizes = bt._sizes(Run("tessellation_paths", "tiny"))
    table = [r for r in rows if r.get("reproduces_reference") and not r.get("model")]
    # the whole table: every setting of both series
    per_series = len(sizes["rh"]) * len(bt.MIN_PORE) * 2 * len(bt.WEIGHTS) * len(sizes["bins"])
    for series in ("plain", "agglomerated"):
        assert sum(r["series"] == series for r in table) == per_series
    for r in table:
        moves = r["value"].split()
        assert len(moves) == len(sizes["vv"]) - 1
        assert r["reproduces_reference"] == str(moves[0] == "e" and moves[-1] == "b")
        rh = int(_num(r["pixels_per_radius"]))
        if r["min_pore"] == "phys":  # pores below pi (R/4)^2, in pixels of side R/rh
            assert int(_num(r["min_pore_pixels"])) == math.ceil(math.pi * rh**2 / 16)
    assert next(r for r in rows if r["name"].startswith("edge cells dropped"))["value"] == "True"
    # the cell count of one setting, tessellated here with include_edge=False
    green = vs.pack(sizes["n"], cv=0.24, mean_overlap=0.005, rng=bt.SEED)
    c = vs.sinter_isotropic(green, vv=[sizes["vv"][0]])[0]
    rh = sizes["rh"][-1]
    h = vs.pixels_per_radius(green, 1.0) / rh
    n = vs.grid_shape(c, pixel_size=h)[0]
    cells = vs.tessellate_sections(c, pixel_size=h, every=n // bt.PLANES).n
    r = next(
        r
        for r in table
        if r["series"] == "plain" and r["pixels_per_radius"] == str(rh) and r["min_pore"] == "0"
        and r["include_edge"] == "False"
    )  # fmt: skip
    assert int(_num(r[f"cells_{sizes['vv'][0]:.2f}"])) == cells
    lpr = [r for r in rows if r["name"].startswith("LPR obs. (1)")]
    assert len(lpr) == 2 * len(bt.MU_TS) * len(sizes["lpr_rh"]) * 2
    assert all(_num(r["value"]) > 0 for r in lpr)
    for name in ("maps_plain", "maps_agglomerated", "peaks", "lpr"):
        assert (tessellation_paths_tiny / f"tessellation_paths_{name}.png").stat().st_size > 0


def test_summary_marks_numpy_and_csv_truths_as_pass():
    import numpy as np

    rows = [
        {"name": "a", "value": 1.0, "target": "< 2", "passed": np.True_},
        {"name": "b", "value": 1.0, "target": "< 2", "passed": "True"},
        {"name": "c", "value": 3.0, "target": "< 2", "passed": np.False_},
        {"name": "d", "value": float("nan"), "target": "< 2", "passed": float("nan")},
    ]
    text = summarise({"x": rows})
    marks = {
        line.split("|")[2].strip(): line.split("|")[-2].strip()
        for line in text.splitlines()
        if line.startswith("| x |")
    }
    assert marks == {"a": "pass", "b": "pass", "c": "FAIL", "d": "FAIL"}


def test_summary_names_commit_machine_and_date():
    text = summarise({"x": [{"name": "a", "value": 1.0}]}, "quick", {"x": 3.0}, started=0.0)
    lines = text.splitlines()
    head = lines[2]
    assert head.startswith("Run at commit ") and head.endswith("started 1970-01-01 00:00 UTC.")
    sha = head.removeprefix("Run at commit ").split(",")[0].removesuffix("+dirty")
    assert re.fullmatch(r"[0-9a-f]{40}", sha) or sha.startswith("unknown"), head
    machine = next(ln for ln in lines if ln.startswith("Machine: "))
    assert "cores" in machine and "GiB" in machine
    assert "Total: 3 s." in lines
    given = summarise({}, "full", {}, revision="abc+dirty", started=86400.0)
    assert "Run at commit abc+dirty, started 1970-01-02 00:00 UTC." in given


def test_commit_says_dirty_when_tracked_files_changed(tmp_path):
    from benchmarks._common import commit

    def git(*args):
        subprocess.run(["git", "-C", str(tmp_path), *args], check=True, capture_output=True)

    assert commit(tmp_path).startswith("unknown")
    git("init", "-q")
    (tmp_path / "f.txt").write_text("one")
    git("add", "f.txt")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "one")
    head = subprocess.run(
        ["git", "-C", str(tmp_path), "rev-parse", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    assert commit(tmp_path) == head
    (tmp_path / "new.txt").write_text("untracked files do not count")
    assert commit(tmp_path) == head
    (tmp_path / "f.txt").write_text("two")
    assert commit(tmp_path) == head + "+dirty"


def test_a_failed_row_does_not_show_a_passing_looking_value():
    """stress.csv's iterative solvers: the worst residual of the ratios that answered is tiny,
    but two ratios gave no answer; the summary says so beside the figure."""
    rows = [
        {
            "name": "LPR solver cg: worst equilibrium residual",
            "value": 9.2e-11,
            "target": "finite, <= 1e-06 at every ratio",
            "passed": "False",
            "failures": "1e-06: no answer within 30 s (stopped); ",
        },
        {"name": "ok", "value": 1e-12, "target": "<= 1e-06", "passed": "True", "failures": ""},
    ]
    lines = summarise({"stress": rows}).splitlines()
    fail = next(ln for ln in lines if "solver cg" in ln)
    assert "9.2e-11 where it answered; failed: 1e-06: no answer within 30 s (stopped) |" in fail
    assert fail.endswith("| FAIL |")
    assert "| stress | ok | 1e-12 |  | <= 1e-06 | pass |" in lines


def test_isotropic_path_interpolation_follows_a_convex_path():
    # an isotropic path has ~25 nodes 0.015 apart on a convex Sbar_SS(V_V^S); the closed form
    # here, exp(8 (v - 0.95)), has about the curvature of the real ones near 0.90 (40 per unit^2)
    import numpy as np

    from benchmarks.bench_lpr_paths import _iso_at

    nodes = np.linspace(0.58, 0.95, 25)
    f = lambda v: np.exp(8.0 * (v - 0.95))  # noqa: E731
    grid = np.array([0.70, 0.75, 0.80, 0.85, 0.90, 0.95])
    lin_err = np.abs(np.interp(grid, nodes, f(nodes)) - f(grid))
    err = np.abs(_iso_at(nodes, f(nodes), grid) - f(grid))
    assert lin_err.max() > 1e-4  # the chord's bias that this interpolation removes
    assert err.max() < 0.05 * lin_err.max()
    # repeated nodes (a plateau) are dropped; grid values outside the nodes take the end values
    v2 = np.r_[nodes[:3], nodes[2], nodes[3:]]
    np.testing.assert_allclose(_iso_at(v2, f(v2), grid), _iso_at(nodes, f(nodes), grid))
    assert _iso_at(nodes, f(nodes), np.array([0.5, 1.0])).tolist() == [f(0.58), f(0.95)]


def test_lpr_paths_reanalyse_refuses_paths_of_another_compact():
    # --reanalyse pairs stored LPR paths with isotropic paths computed anew: a stored path whose
    # green state is not the new compact's (another packer, another version) must be refused
    import numpy as np
    import pytest

    from benchmarks.bench_lpr_paths import _same_green

    iso = (np.array([0.5994495514610295, 0.62]), np.array([0.0035, 0.02]))
    same = {"LPR plain": np.array([[0.5994495514610295, 0.61], [0.0035, 0.01]])}
    _same_green(same, "LPR plain", iso)  # the same green state: accepted
    other = {"LPR plain": np.array([[0.5989841947972045, 0.61], [0.0033, 0.01]])}
    with pytest.raises(SystemExit, match=r"LPR plain.*other compacts"):
        _same_green(other, "LPR plain", iso)


def test_lpr_neck_step_log_of_a_run_past_095_is_read_to_its_first_step_there(tmp_path):
    # a long run that went on past V_V^S 0.95 is summarised as until_vv would have stopped it:
    # its steps and seconds are those up to the first step that measured 0.95 or more
    import json

    from benchmarks.bench_lpr_neck import _from_log

    vv = [0.60, 0.80, 0.949, 0.951, 0.948, 0.953]
    walls = [5.0, 4.0, 6.0, 7.0, 8.0, 9.0]
    log = tmp_path / "lpr_neck.log"
    lines = ["# python -m benchmarks.bench_lpr_neck --one 100000,neck,amg,3000,0.05,0.1"]
    for i, (v, w) in enumerate(zip(vv, walls), start=1):
        step = dict(step=i, vv=v, wall=w, contacts=0.1, assembly=0.2, solve=w - 0.5, setup=0.1,
                    iterations=10 + i, solver="amg", backend="amg", residual=1e-9)  # fmt: skip
        lines.append(json.dumps(step))
    log.write_text("\n".join(lines) + "\n")
    r = _from_log(log)[(100000, "neck", "amg", 3000)]
    assert r["steps"] == 4 and r["vv"] == 0.951
    assert r["seconds"] == 5.0 + 4.0 + 6.0 + 7.0
    assert r["inset"] == 0.1 and r["max_move"] == 0.05
