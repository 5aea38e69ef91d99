"""``voxsinter measure`` and ``compare`` on a generated corpus of odd files and arguments.

Every run must end in exit 0 with a sane measures.csv, or in exit 2 with a one-line message
(``error: ...``) naming the file or the option, and a refused run must leave nothing in --out.
The corpus is deterministic: dtypes, shapes, TIFF tag combinations (photometric, planar
configuration, palettes, resolution units, ImageJ and voxsinter metadata), truncated and
header-only files, PNGs that declare more pixels than they hold, bad option values, series
mixing dimensions, and study folders with garbled tables.
"""

from __future__ import annotations

import collections
import contextlib
import csv
import io
import math
import struct
import time
import warnings
import zlib
from pathlib import Path

import numpy as np
import pytest

import voxsinter as vs
from voxsinter.workflow.cli import main as cli_main


def _png_header(path: Path, width: int, height: int) -> None:
    """A PNG whose IHDR declares width x height 8-bit grey pixels and whose data is one row."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        )

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    idat = zlib.compress(b"\x00" + b"\x80" * min(width, 64))
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")
    )


def _two_phase(shape, dtype, rng, lo=40, hi=200):
    """Discs (balls) of the bright phase in a dark one, with a little noise: a measurable image."""
    grid = np.meshgrid(*[np.arange(s) for s in shape], indexing="ij")
    centre = [s / 2 for s in shape]
    r2 = sum((g - c) ** 2 for g, c in zip(grid, centre))
    solid = ((grid[-1] // 6 + grid[-2] // 6) % 2 == 0) | (r2 < (min(shape) / 4) ** 2)
    grey = np.where(solid, hi, lo) + rng.normal(0, 3, shape)
    if dtype == np.bool_:
        return solid
    if np.issubdtype(dtype, np.integer):
        info = np.iinfo(dtype)
        return np.clip(grey, max(info.min, 0), info.max).astype(dtype)
    return grey.astype(dtype)


def _corpus(d: Path) -> list[tuple[str, list[str]]]:
    """(label, argv without --out) of every case."""
    import tifffile
    from PIL import Image

    rng = np.random.default_rng(27)
    cases: list[tuple[str, list[str]]] = []

    def add(label, *argv, figures=False):
        # the SAF-CA figure costs most of a small image's run: drawn for some cases only
        extra = [] if figures else ["--no-tessellation"]
        cases.append((label, ["measure", *map(str, argv), *extra]))

    # ---- dtypes and shapes written as plain TIFFs (tifffile's defaults: it guesses colour)
    k = 0
    for dtype in (np.uint8, np.uint16, np.int16, np.int32, np.float32, np.float64, np.bool_):
        for shape in ((16, 16), (1, 16), (5, 7), (3, 16, 16), (2, 1, 16, 16)):
            p = d / f"dt{k}.tif"
            im = _two_phase(shape, dtype, rng)
            tifffile.imwrite(
                p, im.astype(np.uint8) * 255 if dtype == np.bool_ else im, photometric="minisblack"
            )
            add(f"dtype {np.dtype(dtype).name} {shape}", p)
            k += 1
    for shape, dtype in [
        ((3, 4, 32, 32), np.uint8),
        ((3, 4, 32, 32), np.float32),
        ((1, 2, 3, 4, 16), np.uint8),
        ((2, 3, 4, 16, 16), np.uint16),
    ]:
        for photometric in (None, "minisblack"):
            p = d / f"nd{k}.tif"
            im = _two_phase(shape, dtype, rng)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                tifffile.imwrite(p, im, photometric=photometric)
            add(f"{len(shape)}-D {np.dtype(dtype).name} photometric {photometric}", p)
            k += 1
    # ---- TIFF tag combinations: colour planar / contiguous, palettes, min-is-white, CMYK
    rgb = _two_phase((32, 32), np.uint8, rng)
    colour = np.stack([rgb, rgb // 2, 255 - rgb], axis=-1)
    tifffile.imwrite(d / "rgb_contig.tif", colour, photometric="rgb")
    tifffile.imwrite(
        d / "rgb_planar.tif", np.moveaxis(colour, -1, 0), photometric="rgb", planarconfig="separate"
    )
    tifffile.imwrite(
        d / "rgb_stack_planar.tif",
        np.stack([np.moveaxis(colour, -1, 0)] * 3),
        photometric="rgb",
        planarconfig="separate",
    )
    tifffile.imwrite(
        d / "rgba.tif",
        np.concatenate([colour, colour[..., :1]], -1),
        photometric="rgb",
        extrasamples=["unassalpha"],
    )
    tifffile.imwrite(
        d / "grey_alpha.tif",
        np.stack([rgb, rgb], -1),
        photometric="minisblack",
        extrasamples=["unassalpha"],
        planarconfig="contig",
    )
    tifffile.imwrite(
        d / "two_channel.tif",
        np.stack([rgb, rgb[::-1]]),
        photometric="minisblack",
        planarconfig="separate",
    )
    tifffile.imwrite(d / "miniswhite.tif", 255 - rgb, photometric="miniswhite")
    tifffile.imwrite(
        d / "cmyk.tif", np.concatenate([colour, colour[..., :1] // 4], -1), photometric="separated"
    )
    ramp8 = np.tile(np.arange(256, dtype=np.uint16) * 257, (3, 1))
    tifffile.imwrite(d / "palette8.tif", rgb, photometric="palette", colormap=ramp8)
    idx16 = (rgb.astype(np.uint16) * 200).astype(np.uint16)
    ramp16 = np.tile(np.arange(65536, dtype=np.uint16), (3, 1))
    tifffile.imwrite(d / "palette16.tif", idx16, photometric="palette", colormap=ramp16)
    for name in (
        "rgb_contig",
        "rgb_planar",
        "rgb_stack_planar",
        "rgba",
        "grey_alpha",
        "two_channel",
        "miniswhite",
        "cmyk",
        "palette8",
        "palette16",
    ):
        add(f"tags {name}", d / f"{name}.tif", figures=name.startswith("rgb"))
    # ---- resolution tags and metadata: units, absurd sizes, broken voxsinter/ImageJ entries
    base = _two_phase((32, 32), np.uint8, rng)
    big, tiny = (4294967295, 1), (1, 4294967295)  # extreme rationals: 2e-10 cm, 4e9 inch
    for k2, (res, unit) in enumerate(
        [
            ((1e4, 1e4), "CENTIMETER"),
            ((tiny, tiny), "INCH"),
            ((big, big), "CENTIMETER"),
            ((300, 300), "NONE"),
            ((1, 3), "INCH"),
        ]
    ):
        p = d / f"res{k2}.tif"
        tifffile.imwrite(p, base, resolution=res, resolutionunit=unit)
        add(f"resolution {res} {unit}", p)
    for k2, meta in enumerate(
        [
            {"unit": "parsec"},
            {"unit": "um", "spacing": "x"},
            {"unit": "nm", "spacing": -3.0},
            {"unit": "\\u00B5m"},
        ]
    ):
        p = d / f"ij{k2}.tif"
        stack = _two_phase((3, 32, 32), np.uint8, rng)
        tifffile.imwrite(
            p, stack, imagej=True, metadata={"axes": "ZYX", **meta}, resolution=(20.0, 20.0)
        )
        add(f"imagej {meta}", p)
    p = d / "vx_bad.tif"
    tifffile.imwrite(
        p,
        base,
        imagej=True,
        metadata={"axes": "YX", "voxsinter": "grey", "voxsinter_spacing": "[oops"},
    )
    add("voxsinter marker with a broken spacing", p)
    p = d / "flat.tif"
    tifffile.imwrite(p, np.full((32, 32), 7, np.uint8))
    add("a single grey level", p)
    p = d / "noise.tif"
    tifffile.imwrite(p, rng.normal(120, 15, (48, 48)).astype(np.float32))
    add("one phase and noise", p)
    p = d / "nan.tif"
    im = _two_phase((32, 32), np.float32, rng)
    im[3, 3] = np.nan
    tifffile.imwrite(p, im)
    add("NaN grey level", p)
    p = d / "inf.tif"
    im[3, 3] = np.inf
    tifffile.imwrite(p, im)
    add("inf grey level", p)
    p = d / "empty_dims.tif"
    tifffile.imwrite(p, np.zeros((0, 16), np.uint8))
    add("zero-size image", p)
    # ---- truncations and headers
    good = d / "good.tif"
    vs.write_tiff(good, _two_phase((4, 32, 32), np.uint8, rng), spacing=0.1, unit="um")
    data = good.read_bytes()
    for cut in (8, 16, len(data) // 2, len(data) - 7):
        p = d / f"cut{cut}.tif"
        p.write_bytes(data[:cut])
        add(f"TIFF truncated at {cut} of {len(data)} bytes", p)
    (d / "empty.tif").write_bytes(b"")
    add("empty file", d / "empty.tif")
    (d / "junk.tif").write_bytes(rng.integers(0, 256, 300, dtype=np.uint8).tobytes())
    add("random bytes .tif", d / "junk.tif")
    (d / "junk.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\x00" * 40)
    add("PNG signature, garbage after", d / "junk.png")
    _png_header(d / "bomb.png", 100_000, 100_000)
    add("PNG declaring 100000^2 pixels", d / "bomb.png")
    _png_header(d / "wide.png", 3_000_000, 1)
    add("PNG declaring 3e6 x 1 pixels", d / "wide.png")
    # ---- Pillow modes
    pil = _two_phase((40, 40), np.uint8, rng)
    modes = {
        "L": pil,
        "1": pil > 128,
        "I;16": pil.astype(np.uint16) * 200,
        "RGB": colour,
        "RGBA": np.concatenate([colour, colour[..., :1]], -1),
    }
    for mode, arr in modes.items():
        p = d / f"pil_{mode.replace(';', '')}.png"
        Image.fromarray(arr).save(p)
        add(f"PNG mode {mode}", p)
    Image.fromarray(pil).convert("P").save(d / "pil_P.png")
    add("PNG mode P", d / "pil_P.png")
    Image.fromarray(pil).save(d / "pil.jpg", quality=90)
    add("JPEG", d / "pil.jpg")
    # ---- folders and series
    (d / "slices").mkdir()
    for z in range(3):
        Image.fromarray(_two_phase((24, 24), np.uint8, rng)).save(d / "slices" / f"z{z}.png")
    add("folder of slices", d / "slices", figures=True)
    (d / "badslices").mkdir()
    Image.fromarray(pil).save(d / "badslices" / "a1.png")
    Image.fromarray(pil[:20]).save(d / "badslices" / "a2.png")
    add("slices of two shapes", d / "badslices")
    (d / "nofiles").mkdir()
    add("folder without images", d / "nofiles")
    add("missing file", d / "missing.tif")
    add("series mixing 2-D and 3-D", d / "dt0.tif", d / "dt3.tif", figures=True)
    add("series of two micrographs", d / "dt0.tif", d / "pil_L.png", figures=True)
    (d / "series.csv").write_text("path,vv\ndt0.tif,0.6\ndt7.tif,zz\n")
    add("series CSV with a bad V_V", d / "series.csv", figures=True)
    (d / "series2.csv").write_text("only-one-column\n")
    add("series CSV of one column", d / "series2.csv", figures=True)
    # ---- option values
    img = d / "dt0.tif"
    for opt in (
        ["--pixel-size", "-0.5um"],
        ["--pixel-size=-0.5um"],
        ["--pixel-size", "1e-300um"],
        ["--pixel-size", "2e300m"],
        ["--pixel-size", "0um"],
        ["--pixel-size", "5"],
        ["--pixel-size", "1 parsec"],
        ["--pixel-size", "nanum"],
        ["--pixel-size", "0.05um"],
        ["--threshold", "nan"],
        ["--threshold", "inf"],
        ["--threshold", "-1e9"],
        ["--threshold", "abc"],
        ["--sigma", "-1", "--denoise", "gaussian"],
        ["--sigma", "nan", "--denoise", "median"],
        ["--every", "0"],
        ["--bins", "0", "0"],
        ["--saf-range", "1", "0"],
        ["--saf-range", "nan", "1"],
        ["--ca-range", "1", "1"],
        ["--directions", "iur"],
        ["--kind", "label"],
        ["--no-extrapolate"],
        ["--invert"],
    ):
        tess = {"--bins", "--saf-range", "--ca-range", "--every"}
        add(f"option {' '.join(opt)}", img, *opt, figures=opt[0] in tess)
    add("option --every 0 on a stack", d / "dt3.tif", "--every", "0")
    # ---- compare: a study folder (a hand-made results table and TIFF stacks)
    study = d / "study"
    (study / "tiff").mkdir(parents=True)
    rows = [{"step": k, "label": f"s{k}", "vv_reference": v} for k, v in enumerate((0.6, 0.8))]
    for k, v in enumerate((0.6, 0.8)):
        z, y, x = np.mgrid[:16, :16, :16]
        solid = ((z // 4 + y // 4 + x // 4) % 2 == 0) | (rng.random((16, 16, 16)) < v - 0.5)
        vs.write_tiff(study / "tiff" / f"step_{k:02d}.tif", solid, spacing=1 / 16)
    vs.ResultsTable(rows).to_csv(study / "results.csv")
    garbled = d / "garbled"
    (garbled / "tiff").mkdir(parents=True)
    for f in (study / "tiff").iterdir():
        (garbled / "tiff" / f.name).write_bytes(f.read_bytes())
    (garbled / "results.csv").write_text("st\x00ep;vv\n1;2;3\n\n\xff\n", encoding="latin-1")
    wrongcols = d / "wrongcols"
    (wrongcols / "tiff").mkdir(parents=True)
    (wrongcols / "results.csv").write_text("step,vv_reference\nx,y\n")
    notiff = d / "notiff"
    notiff.mkdir()
    vs.ResultsTable(rows).to_csv(notiff / "results.csv")
    images = [str(d / "pil_L.png"), str(d / "dt0.tif")]
    for label, folder, imgs in [
        ("compare ok", study, images),
        ("compare garbled results.csv", garbled, images),
        ("compare non-numeric steps", wrongcols, images),
        ("compare without tiff/", notiff, images),
        ("compare a folder that is no study", d / "slices", images),
        ("compare with a broken image", study, [str(d / "junk.tif")]),
    ]:
        cases.append((label, ["compare", str(folder), *imgs, "--every", "4"]))
    return cases


def _sane(out: Path) -> str:
    """'' when ``out`` holds a sane measures.csv (or compare.csv), else what is wrong."""
    table = out / "compare.csv" if (out / "compare.csv").exists() else out / "measures.csv"
    if not table.exists():
        return f"no table in {out}"
    with open(table, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return "an empty table"
    for r in rows:
        vv, sv = float(r["vv"]), float(r["sv"])
        if not (0.0 <= vv <= 1.0) or not (math.isfinite(sv) and sv >= 0):
            return f"V_V {vv} S_V {sv}"
        if "sv_err" in r and not float(r["sv_err"]) >= 0:
            if "error not estimable" not in r.get("notes", ""):
                return f"S_V error {r['sv_err']} without a note"
    return ""


def _run(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            rc = cli_main(argv)
        except SystemExit as exc:  # argparse: a bad option value
            rc = exc.code if isinstance(exc.code, int) else 2
    return rc, err.getvalue()


def test_every_odd_input_ends_in_a_measurement_or_a_clear_refusal(tmp_path):
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # tifffile warns of the odd files it is asked to write
        cases = _corpus(corpus)
    outcomes: collections.Counter = collections.Counter()
    t0 = time.perf_counter()
    failures = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # findings (colour, under-resolution) are logged lines
        for k, (label, argv) in enumerate(cases):
            out = tmp_path / f"out{k}"
            rc, err = _run([*argv, "--out", str(out)])
            if rc == 0:
                problem = _sane(out)
                outcomes["exit 0, sane result"] += 1
            elif rc == 2:
                lines = [ln for ln in err.splitlines() if ln.strip()]
                said = lines[-1] if lines else ""
                problem = ""
                if "Traceback" in err or not said:
                    problem = f"exit 2 without a clear message: {err!r}"
                elif out.exists() and any(out.iterdir()):
                    problem = f"refused, but left {sorted(p.name for p in out.rglob('*'))}"
                elif "error:" in said and argv[0] == "measure" and argv[1].startswith("/"):
                    named = [Path(a).name for a in argv[1:] if a.startswith("/")]
                    flags = [a.split("=")[0] for a in argv if a.startswith("--")]
                    option = any(f in said or f[2:].replace("-", "_") in said for f in flags)
                    if not option and not any(n in said for n in named):
                        problem = f"the message names neither the file nor the option: {said}"
                kind = "argparse usage" if "usage:" in err else "error message"
                outcomes[f"exit 2, {kind}"] += 1
            else:
                problem = f"exit {rc}: {err.strip()[-400:]}"
                outcomes[f"exit {rc}"] += 1
            if problem:
                failures.append(f"{label}: {problem}")
    seconds = time.perf_counter() - t0
    print(f"\n{len(cases)} cases in {seconds:.0f} s: {dict(outcomes)}")
    assert not failures, "\n".join(failures)
    assert len(cases) >= 100
    assert outcomes["exit 0, sane result"] >= 20 and outcomes["exit 2, error message"] >= 30


@pytest.mark.parametrize(
    ("argv", "said"),
    [
        (["--pixel-size", "-0.5um"], "--pixel-size must be positive, got '-0.5um'"),
        (["--pixel-size=-0.5um"], "--pixel-size must be positive"),
        (["--pixel-size", "1e-300um"], "outside the physical range 1e-06 nm to 1 m"),
    ],
)
def test_pixel_sizes_outside_the_physical_range_are_refused_before_any_work(tmp_path, argv, said):
    p = vs.write_tiff(tmp_path / "a.tif", np.eye(16, dtype=bool))
    rc, err = _run(["measure", str(p), *argv, "--out", str(tmp_path / "o")])
    assert rc == 2 and said in err and not (tmp_path / "o").exists()


def test_the_listed_bad_files_end_as_the_issue_asks(tmp_path):
    import tifffile

    rng = np.random.default_rng(0)
    # a 4-D grey TIFF: refused with its stored shape
    tifffile.imwrite(
        tmp_path / "q.tif",
        rng.integers(0, 255, (3, 4, 32, 32), dtype=np.uint8),
        photometric="minisblack",
    )
    rc, err = _run(["measure", str(tmp_path / "q.tif"), "--out", str(tmp_path / "o")])
    assert rc == 2 and "q.tif holds a 4-D array of shape (3, 4, 32, 32)" in err
    # a planar colour TIFF is one colour image, not a 3-slice stack
    grey = _two_phase((32, 32), np.uint8, rng)
    tifffile.imwrite(
        tmp_path / "c.tif", np.stack([grey] * 3), photometric="rgb", planarconfig="separate"
    )
    data = vs.read_image(tmp_path / "c.tif")
    assert data.image.shape == (32, 32) and np.array_equal(data.image, grey)
    # a PNG declaring 100000^2 pixels: refused before decoding, with the declared size
    _png_header(tmp_path / "b.png", 100_000, 100_000)
    rc, err = _run(["measure", str(tmp_path / "b.png"), "--out", str(tmp_path / "o")])
    assert rc == 2 and "b.png declares an image of 100000 x 100000 = 10,000,000,000 pixels" in err
    # a header-only TIFF
    (tmp_path / "h.tif").write_bytes(b"II*\x00\x08\x00\x00\x00")
    rc, err = _run(["measure", str(tmp_path / "h.tif"), "--out", str(tmp_path / "o")])
    assert rc == 2 and "h.tif" in err and "list index" not in err
    # a 16-bit palette TIFF: its colours, not its indices
    idx = (grey.astype(np.uint16) * 100).astype(np.uint16)
    cmap = np.tile((65535 - np.arange(65536)).astype(np.uint16), (3, 1))  # an inverted ramp
    tifffile.imwrite(tmp_path / "p.tif", idx, photometric="palette", colormap=cmap)
    data = vs.read_image(tmp_path / "p.tif")
    assert np.array_equal(data.image, 65535 - idx)
    # the contrast message says how far apart the classes are, below 3 by its digits
    tifffile.imwrite(tmp_path / "n.tif", rng.normal(120, 15, (64, 64)).astype(np.float32))
    rc, err = _run(["measure", str(tmp_path / "n.tif"), "--out", str(tmp_path / "o")])
    assert rc == 2 and "standard deviations apart, fewer than 3" in err
    assert " 3.00 standard" not in err and not (tmp_path / "o").exists()


def test_the_generated_cli_help_fits_the_documentation_column():
    # the theme's text column holds about 70 monospace characters (622 px)
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "docs" / "_ext"))
    import voxsinter_docs

    text = voxsinter_docs.cli_rst()
    block = [ln[3:] for ln in text.splitlines() if ln.startswith("   ")]
    assert any("usage: voxsinter measure" in ln for ln in block)
    assert max(len(ln) for ln in block) <= 70


def test_view_of_a_broken_compact_file_names_it_and_writes_nothing(tmp_path):
    good = tmp_path / "good.npz"
    vs.pack(60, rng=0).save(good)
    data = good.read_bytes()
    cases = {
        "text.npz": b"not a zip, not an npy",  # numpy would call this a pickle
        "empty.npz": b"",
        "half.npz": data[: len(data) // 2],
        "zipjunk.npz": b"PK\x03\x04" + bytes(range(200)),
    }
    other = tmp_path / "other.npz"
    np.savez(other, centers=np.zeros((3, 3)))  # an .npz, but not a compact
    for name, content in cases.items():
        (tmp_path / name).write_bytes(content)
    for name in [*cases, "other.npz", "missing.npz"]:
        png = tmp_path / f"{name}.png"
        rc, err = _run(["view", str(tmp_path / name), "-o", str(png)])
        assert rc == 2, (name, err)
        said = [ln for ln in err.splitlines() if ln.strip()][-1]
        assert "Traceback" not in err and name in said and "pickle" not in said, (name, said)
        assert not png.exists()
    rc, err = _run(["view", str(good), "-o", str(tmp_path / "good.png")])
    assert rc == 0 and (tmp_path / "good.png").stat().st_size > 1000
