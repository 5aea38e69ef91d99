"""core.results.ResultsTable: the measure columns, columns and arrays, one byte-stable CSV format
(the one of a study's results.csv before the table type existed), reading it back."""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest

from voxsinter.core.measures import Measures
from voxsinter.core.results import MEASURE_COLUMNS, ResultsTable

# header and the first two rows of the default study's results.csv as written before
# ResultsTable existed (csv.DictWriter, floats by repr): the format to keep byte for byte
STUDY_CSV = (
    "step,label,target_vv,n_particles,scale,shrinkage,time,spheres_exact_vv,spheres_exact_vv_err,"
    "spheres_exact_sv_ss,spheres_exact_sv_ss_err,spheres_exact_sv_sv,spheres_exact_sv_sv_err,"
    "spheres_exact_sss,spheres_exact_sss_err,voxels_vv,voxels_vv_err,voxels_sv_ss,"
    "voxels_sv_ss_err,voxels_sv_sv,voxels_sv_sv_err,voxels_sss,voxels_sss_err,vv_reference,"
    "n_cells\n"
    "0,green,nan,13853,nan,nan,nan,0.6010188629958786,0.0,0.22511202985099346,0.0,"
    "65.79785179704677,0.0,0.0034096020051629793,0.0,0.6010457277297974,0.00042553029838386533,"
    "3.563465908304079,0.004242164610879204,58.85710840459439,0.017789746698989972,"
    "0.057088002594165986,6.6114427907295e-05,0.6010188629958786,\n"
    "1,vv=0.75,0.75,13853,1.0893652513337124,nan,nan,0.7499997452775887,0.0,10.973424669318005,"
    "0.0,55.67498680488191,0.0,0.1646464548305986,0.0,0.7500249147415161,0.00041263990013446487,"
    "14.395326009097921,0.009865406397681131,48.30378664079971,0.017188810290170786,"
    "0.22959377574415202,0.00013658695038833466,0.7499997452775887,27920\n"
)


def _old_study_writer(rows) -> str:
    """The CSV writer of workflow/study.py before ResultsTable (the reference format)."""

    def fmt(v):
        if isinstance(v, (float, np.floating)):
            return repr(float(v))
        return "" if v is None else v

    columns = list(rows[0])
    for r in rows[1:]:
        columns += [c for c in r if c not in columns]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: fmt(r.get(k)) for k in columns})
    return buf.getvalue()


M = Measures(vv=0.6, sv_ss=1.0, sv_sv=3.0, vv_err=0.01, sv_ss_err=0.1, sv_sv_err=0.2, method="mc")


def test_add_measures_builds_the_measure_columns():
    row = ResultsTable.add_measures({"step": 0}, "spheres_mc", M)
    assert list(row) == ["step"] + [f"spheres_mc_{c}" for c in MEASURE_COLUMNS]
    assert row["spheres_mc_vv"] == 0.6 and row["spheres_mc_sv_sv_err"] == 0.2
    assert row["spheres_mc_sss"] == M.sss == 0.25
    assert row["spheres_mc_sss_err"] == M.sss_err
    with_method = ResultsTable.add_measures({}, "voxels", M, method=True)
    assert with_method["voxels_method"] == "mc"
    numpy_values = Measures(vv=np.float64(0.5), sv_ss=np.float64(0.0), sv_sv=np.float64(2.0))
    row = ResultsTable.add_measures({}, "x", numpy_values)
    assert type(row["x_vv"]) is float  # plain Python numbers in memory, the same cell on disk
    with pytest.raises(TypeError, match="Measures"):
        ResultsTable.add_measures({}, "x", {"vv": 0.5})


def test_columns_in_order_of_appearance_and_declared_first():
    t = ResultsTable()
    t.append({"step": 0, "b": 1})
    t.append({"step": 1, "b": 2, "n_cells": 5})
    assert t.columns == ("step", "b", "n_cells")
    assert ResultsTable([{"b": 1}], columns=("a", "b")).columns == ("a", "b")
    r = t.append({"step": 2})
    r["late"] = "x"  # append returns the stored row
    assert t.columns[-1] == "late" and len(t) == 3


def test_column_arrays():
    t = ResultsTable([{"a": 1, "s": "x"}, {"a": 2.5, "s": "y"}, {"s": "z"}])
    a = t.column("a")
    assert a.dtype == np.float64
    np.testing.assert_array_equal(a[:2], [1.0, 2.5])
    assert math.isnan(a[2])  # a row without the value
    assert t.column("s").tolist() == ["x", "y", "z"]
    assert t.column("s").dtype == object
    with pytest.raises(ValueError, match="name must be one of a, s"):
        t.column("nope")


def test_csv_format_is_that_of_the_study():
    rows = [
        {"step": 0, "label": "green", "target_vv": math.nan, "n": np.int64(7), "x": 0.1},
        {"step": 1, "label": "vv=0.8", "target_vv": 0.8, "n": 7, "x": np.float64(1 / 3)},
        {"step": 2, "label": "a, b", "target_vv": 0.9, "n": 7, "x": None, "n_cells": 12},
        {"step": 3, "label": 'say "hi"', "target_vv": 1e-300, "n": 7, "x": 1e16, "flag": True},
    ]
    text = ResultsTable(rows).to_text()
    assert text == _old_study_writer(rows)
    lines = text.splitlines()
    assert lines[0] == "step,label,target_vv,n,x,n_cells,flag"
    assert lines[1] == "0,green,nan,7,0.1,,"
    assert lines[2] == "1,vv=0.8,0.8,7,0.3333333333333333,,"
    assert lines[3] == '2,"a, b",0.9,7,,12,'


def test_read_csv_round_trips_bytes_and_values(tmp_path):
    path = tmp_path / "results.csv"
    path.write_text(STUDY_CSV)
    table = ResultsTable.read_csv(path)
    assert len(table) == 2
    green, first = table.rows
    assert green["step"] == 0 and green["label"] == "green" and green["n_particles"] == 13853
    assert math.isnan(green["target_vv"]) and green["n_cells"] == ""
    assert first["scale"] == 1.0893652513337124 and first["n_cells"] == 27920
    assert table.to_text() == STUDY_CSV  # what a resumed study rewrites: the same bytes
    assert table.sources == ("spheres_exact", "voxels")
    out = table.to_csv(tmp_path / "again.csv")
    assert out.read_bytes() == path.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["again.csv", "results.csv"]  # no temp


def test_equality_and_repr():
    a = ResultsTable([{"x": 1.0}])
    assert a == ResultsTable([{"x": 1.0}])
    assert a != ResultsTable([{"x": 2.0}])
    assert repr(a) == "ResultsTable(1 rows, 1 columns)"
    assert list(a) == [{"x": 1.0}]
