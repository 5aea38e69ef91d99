"""A scene run end to end: pack, agglomerate, sinter, measure; tables, figures, TIFFs, views.

The results folder (``out``) holds:

* ``results.csv``    one row per step (green first): V_V^S, S_V^SS, S_V^SV, Sbar_SS with standard
  errors for every measure method, plus scale, shrinkage or time where they apply;
* ``manifest.json``  the full scene, seeds, package versions, per-stage timings, the run's status
  (``complete`` / ``interrupted`` / ``failed``) and the completed steps;
* ``compacts/``      the green compact and every step's compact (.npz);
* ``figures/``       Sbar_SS vs V_V^S, SAF-CA maps with the peak path, sections with cells,
  the size distribution against the fitted log-normal;
* ``tiff/``          the voxel RVE of every step (ImageJ TIFF, voxel size in RVE units);
* ``views/``         3-D pictures of the compact and of the voxel RVE with a cut-away.

Only what the scene asks for is computed: no label image without grain boundaries, no voxels
without a voxel measure, no tessellation without maps. Every file is written atomically, and the
CSV and manifest are rewritten after each step, so an interrupted run keeps its completed steps and
``resume=True`` continues from the last one.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import platform
import signal
import sys
import threading
import time
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from voxsinter.core.atomic import atomic_path, write_text
from voxsinter.core.compact import Compact
from voxsinter.workflow.scene import load_scene, quick_scene, scene_hash, scene_to_toml

__all__ = ["StudyResult", "run_scene"]

MANIFEST_VERSION = 1
#: Seconds of wall time between the checkpoints of an LPR run inside a study.
LPR_CHECKPOINT_SECONDS = 120.0
#: ... and between those of the packing (compacts/pack_checkpoint.npz, gone once packed).
PACK_CHECKPOINT_SECONDS = 120.0
# SAF range of the maps: above V_V ~ 0.75 nearly every cell has SAF > 0.6, and over the full
# (0, 1) range the peak would sit in the top bins with no visible SAF moves.
_SAF_RANGE = (0.6, 1.0)


@dataclass(frozen=True, slots=True)
class StudyResult:
    """What :func:`run_scene` produced.

    Attributes
    ----------
    out : Path
        The results folder.
    rows : list of dict
        The rows of results.csv.
    manifest : dict
        The content of manifest.json.
    """

    out: Path
    rows: list = field(repr=False)
    manifest: dict = field(repr=False)

    @property
    def complete(self) -> bool:
        return self.manifest.get("status") == "complete"


class _Timer:
    def __init__(self):
        self.seconds: dict[str, float] = {}

    @contextmanager
    def __call__(self, stage: str):
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[stage] = self.seconds.get(stage, 0.0) + time.perf_counter() - t0


def _versions() -> dict:
    import importlib.metadata as md

    out = {"python": sys.version.split()[0]}
    for pkg in (
        "voxsinter",
        "numpy",
        "scipy",
        "numba",
        "scikit-image",
        "tifffile",
        "matplotlib",
        "pyamg",
        "pyvista",
        "vtk",
    ):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = None
    return out


def _seeds(master: int) -> dict:
    """Independent child seeds for every random stage, derived from the master seed."""
    names = ("packing", "agglomeration", "spheres", "voxels", "lpr")
    children = np.random.SeedSequence(master).spawn(len(names))
    return {n: int(c.generate_state(1)[0]) for n, c in zip(names, children)}


def run_scene(
    scene=None, *, out="voxsinter-results", quick=False, resume=False, progress=False, log=None
) -> StudyResult:
    """Run a study described by a scene and write its results folder.

    Parameters
    ----------
    scene : path, TOML string, dict or None
        The scene (see :mod:`voxsinter.workflow.scene`); None is the built-in default scene.
    out : path
        Results folder (created; an existing complete run in it is overwritten unless ``resume``).
    quick : bool
        Shrink the scene (fewer particles, coarser voxels) for a fast look.
    resume : bool
        Continue an interrupted run in ``out`` from its last completed step (the scene must be the
        same one).
    progress : bool
        Show progress bars.
    log : callable, optional
        Called with one-line status messages (default: silent).

    Returns
    -------
    StudyResult

    Examples
    --------
    >>> import tempfile
    >>> s = {"packing": {"n": 150}, "sintering": {"vv": [0.8]},
    ...      "measures": {"spheres": ["mc"], "n_points": 20000, "voxels": 0,
    ...                   "tessellation": False},
    ...      "outputs": {"tiff": False, "figures": False, "views": False}}
    >>> res = run_scene(s, out=tempfile.mkdtemp())  # doctest: +SKIP
    """
    scene = load_scene(scene)
    if quick:
        scene = quick_scene(scene)
    out = Path(out)
    say = log or (lambda msg: None)
    run = _Run(scene, out, progress=progress, say=say)
    with _stop_on_first_ctrl_c(say) as stop:
        run.stop = stop
        return run.execute(resume=resume)


@contextmanager
def _stop_on_first_ctrl_c(say):
    """The first Ctrl-C (SIGINT) asks the run to stop after the step under way; a second one
    interrupts at once.

    Stopping between steps, rather than raising KeyboardInterrupt wherever the signal lands,
    never interrupts numba's compiler or thread pool mid-way (which can crash the interpreter).
    Signal handlers can only be set from the main thread; elsewhere Ctrl-C keeps its default.
    """
    stop = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def handler(signum, frame):
        if stop.is_set():
            raise KeyboardInterrupt
        stop.set()
        say("Ctrl-C: stopping after the step under way (press Ctrl-C again to abort now)")

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield stop
    finally:
        signal.signal(signal.SIGINT, previous)


class _Run:
    """One execution of a scene (the only evolving state of a study)."""

    def __init__(self, scene, out: Path, *, progress: bool, say):
        self.scene = scene
        self.out = out
        self.progress = progress
        self.say = say
        self.timer = _Timer()
        self.seeds = _seeds(scene["scene"]["seed"])
        self.rows: list[dict] = []
        self.maps: list = []
        self.map_vv: list[float] = []
        self.manifest: dict = {}
        self.stop = threading.Event()  # set by Ctrl-C: stop after the step under way
        self.resuming = False
        self._lpr_stop = ""  # why an LPR run ended before its last target

    # ---- bookkeeping ------------------------------------------------------------------
    def _write_manifest(self, status: str, **extra):
        self.manifest.update(
            manifest_version=MANIFEST_VERSION,
            status=status,
            scene=self.scene,
            scene_hash=scene_hash(self.scene),
            seeds=self.seeds,
            versions=_versions(),
            machine={"platform": platform.platform(), "cpus": os.cpu_count()},
            command=sys.argv,
            timings_s={k: round(v, 4) for k, v in self.timer.seconds.items()},
            completed_steps=[r["step"] for r in self.rows],
            **extra,
        )
        write_text(self.out / "manifest.json", json.dumps(self.manifest, indent=2, default=str))

    def _write_csv(self):
        if not self.rows:
            return
        columns = list(self.rows[0])
        for r in self.rows[1:]:
            columns += [c for c in r if c not in columns]
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
        writer.writeheader()
        for r in self.rows:
            writer.writerow({k: _fmt(r.get(k)) for k in columns})
        write_text(self.out / "results.csv", buf.getvalue())

    # ---- the pipeline -----------------------------------------------------------------
    def execute(self, *, resume: bool) -> StudyResult:
        self.resuming = resume
        self.out.mkdir(parents=True, exist_ok=True)
        done_steps = self._load_previous() if resume else set()
        write_text(self.out / "scene.toml", scene_to_toml(self.scene))
        try:
            green = self._green()
            steps = self._plan(green)
            self._write_manifest("running", steps=[s["label"] for s in steps])
            for spec in steps:
                if spec["step"] in done_steps:
                    self._reload_step(spec)
                    continue
                if self.stop.is_set():
                    raise KeyboardInterrupt
                compact, extra = spec["make"]()
                self._measure_step(spec, compact, extra)
                self._write_csv()
                self._write_manifest("running", steps=[s["label"] for s in steps])
            if self.stop.is_set():
                raise KeyboardInterrupt
            self._final_outputs(green)
        except KeyboardInterrupt:
            self._write_csv()
            self._write_manifest("interrupted")
            self.say(
                f"interrupted: {len(self.rows)} completed step(s) kept in {self.out}; "
                "rerun with --resume to continue"
            )
            raise
        except BaseException as exc:
            self._write_csv()
            self._write_manifest("failed", error=f"{type(exc).__name__}: {exc}")
            raise
        self._write_manifest("complete")
        return StudyResult(self.out, list(self.rows), dict(self.manifest))

    def _load_previous(self) -> set:
        path = self.out / "manifest.json"
        if not path.exists():
            raise ValueError(f"resume: {self.out} holds no manifest.json to resume from")
        try:
            old = json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"resume: {path} is corrupt: {exc}") from None
        if old.get("scene_hash") != scene_hash(self.scene):
            raise ValueError(f"resume: the scene differs from the one of the run in {self.out}")
        csv_path = self.out / "results.csv"
        if csv_path.exists():
            with open(csv_path, newline="") as fh:
                self.rows = [{k: _parse(v) for k, v in r.items()} for r in csv.DictReader(fh)]
        done = {r["step"] for r in self.rows}
        kept = ("packing", "views", "warnings")
        self.manifest.update({k: v for k, v in old.items() if k in kept})
        self.timer.seconds.update(old.get("timings_s", {}))
        self.say(f"resuming: {len(done)} completed step(s) in {self.out}")
        return done

    def _green(self) -> Compact:
        import voxsinter as vs

        pk, ag = self.scene["packing"], self.scene["agglomeration"]
        path = self.out / "compacts" / "green.npz"
        if path.exists() and self.rows:  # resuming: the green compact is already made
            return Compact.load(path)
        with self.timer("packing"):
            if pk["compact"]:
                compact = Compact.load(pk["compact"])
            else:
                self.say(
                    f"packing {pk['n']} particles (cv {pk['cv']}, overlap {pk['mean_overlap']})"
                )
                ckpt = path.parent / "pack_checkpoint.npz"
                if self.resuming and ckpt.exists():
                    self.say(f"resuming the packing from {ckpt}")
                path.parent.mkdir(parents=True, exist_ok=True)
                compact = vs.pack(
                    pk["n"],
                    cv=pk["cv"],
                    mean_overlap=pk["mean_overlap"],
                    box=pk["box"],
                    rng=self.seeds["packing"],
                    progress=self.progress,
                    checkpoint=ckpt,
                    checkpoint_every=PACK_CHECKPOINT_SECONDS,
                    resume=self.resuming,
                    _stop=self.stop,  # the first Ctrl-C: checkpoint after the chunk under way
                )
        if ag["n_voids"]:
            with self.timer("agglomeration"):
                compact = vs.agglomerate(
                    compact,
                    n_voids=ag["n_voids"],
                    void_radius=ag["void_radius"],
                    rng=self.seeds["agglomeration"],
                )
        with self.timer("packing_stats"):
            stats = vs.packing_stats(compact)
        self.manifest["packing"] = {
            k: _plain(getattr(stats, k)) for k in stats.__dataclass_fields__
        }
        self.say(f"green compact: {compact.n} particles, density {stats.density:.4f}")
        compact.save(path)
        return compact

    def _plan(self, green: Compact) -> list[dict]:
        """The steps to record, each with a thunk that makes its compact."""
        import voxsinter as vs

        sn = self.scene["sintering"]
        targets = list(sn["vv"])
        steps = []
        if sn["include_green"]:
            steps.append(
                {"step": 0, "label": "green", "target_vv": math.nan, "make": lambda: (green, {})}
            )
        first = len(steps)
        if sn["model"] in ("isotropic", "mass_conserving"):
            method = "radius_growth" if sn["model"] == "isotropic" else "mass_conserving"

            def make(k, target):
                def thunk():
                    with self.timer("sintering"):
                        (c,) = vs.sinter_isotropic(green, vv=[target], method=method)
                    record = c.info.get("sintering", {})
                    extra = {key: record[key] for key in ("scale", "shrinkage") if key in record}
                    return c, extra

                return thunk

            for k, t in enumerate(targets):
                steps.append(
                    {"step": first + k, "label": f"vv={t:g}", "target_vv": t, "make": make(k, t)}
                )
        else:
            lpr_states: dict[int, tuple] = {}

            def make_lpr(k):
                def thunk():
                    if not lpr_states:
                        self._run_lpr(green, targets, lpr_states)
                    if k not in lpr_states:
                        raise RuntimeError(
                            f"LPR stopped before reaching V_V^S = {targets[k]}: {self._lpr_stop}"
                        )
                    return lpr_states[k]

                return thunk

            for k, t in enumerate(targets):
                steps.append(
                    {"step": first + k, "label": f"vv={t:g}", "target_vv": t, "make": make_lpr(k)}
                )
        return steps

    def _run_lpr(self, green, targets, states):
        """Step LPR until every target is reached, checkpointing on the way.

        The run's whole state goes to compacts/lpr_checkpoint.npz every
        ``LPR_CHECKPOINT_SECONDS`` and on Ctrl-C, and the compact at each target to
        compacts/lpr_target_<k>.npz as soon as it is reached, so ``--resume`` continues the
        LPR run where it stopped (bit-identically) instead of from green.
        """
        import voxsinter as vs

        sn = self.scene["sintering"]
        folder = self.out / "compacts"
        ckpt = folder / "lpr_checkpoint.npz"
        k = 0
        while self.resuming and k < len(targets):
            path = folder / f"lpr_target_{k:02d}.npz"
            if not path.exists():
                break
            c = Compact.load(path)
            states[k] = (c, c.info.get("study_extra", {}))
            k += 1
        if k == len(targets):
            return
        with self.timer("sintering"):
            run = vs.sinter_lpr(
                green,
                mu_n=sn["mu_n"],
                mu_t=sn["mu_t"],
                v0=sn["v0"],
                until_vv=targets[-1],
                max_steps=sn["max_steps"],
                solver=sn["solver"],
                max_move=sn["max_move"],
                progress=self.progress,
                lazy=True,
                checkpoint=ckpt,
                checkpoint_every=LPR_CHECKPOINT_SECONDS,
                resume=self.resuming,
            )
            for state in run:
                while k < len(targets) and state.vv >= targets[k]:
                    extra = {"time": state.time, "lpr_step": state.step}
                    if getattr(state, "shrinkage", None) is not None:
                        extra["shrinkage"] = state.shrinkage
                    c = state.compact
                    c = c.replace(info={**c.info, "study_extra": extra})
                    c.save(folder / f"lpr_target_{k:02d}.npz")
                    states[k] = (state.compact, extra)
                    k += 1
                if k == len(targets):
                    break
                if self.stop.is_set():  # Ctrl-C: keep the run for --resume
                    run.save_checkpoint(ckpt)
                    raise KeyboardInterrupt
        self._lpr_stop = {
            "boundary": "the compact's outer surface came within a particle radius of the RVE "
            "(give packing.box a wider margin around the RVE, or lower the targets)",
            "max_steps": f"sintering.max_steps = {sn['max_steps']} steps were not enough",
            "stalled": "nothing moves any more",
        }.get(run.status, f"status {run.status!r}")

    def _reload_step(self, spec):
        """A step completed before an interruption: reuse its maps for the peak path."""
        path = self.out / "compacts" / f"step_{spec['step']:02d}.npz"
        row = next(r for r in self.rows if r["step"] == spec["step"])
        if self._wants_tessellation(row) and path.exists():
            compact = Compact.load(path)
            solid = self._voxelize(compact, labels=False)
            self._tessellate(spec, solid, row, figures=False)

    def _wants_tessellation(self, row) -> bool:
        ms = self.scene["measures"]
        vv = row.get("vv_reference", math.nan)
        return bool(ms["tessellation"] and ms["voxels"] and not (vv < ms["tessellation_min_vv"]))

    def _voxelize(self, compact, *, labels):
        import voxsinter as vs

        with self.timer("voxelize"):
            return vs.voxelize(compact, self.scene["measures"]["voxels"], labels=labels)

    def _measure_step(self, spec, compact: Compact, extra: dict):
        import voxsinter as vs

        ms, outs = self.scene["measures"], self.scene["outputs"]
        k = spec["step"]
        self.say(f"step {k} ({spec['label']}): measuring {compact.n} particles")
        row = {
            "step": k,
            "label": spec["label"],
            "target_vv": spec["target_vv"],
            "n_particles": compact.n,
        }
        row.update(
            scale=extra.get("scale", math.nan),
            shrinkage=extra.get("shrinkage", math.nan),
            time=extra.get("time", math.nan),
        )
        if outs["save_compacts"] or self.scene["sintering"]["model"] == "lpr":
            compact.save(self.out / "compacts" / f"step_{k:02d}.npz")
        reference = math.nan
        for method in ms["spheres"]:
            with self.timer(f"spheres_{method}"):
                m = vs.sphere_measures(
                    compact, method=method, n_points=ms["n_points"], rng=self.seeds["spheres"] + k
                )
            _put(row, f"spheres_{method}", m)
            if math.isnan(reference):
                reference = m.vv
        image = solid = None
        if ms["voxels"]:
            labels = ms["grain_boundaries"]
            image = self._voxelize(compact, labels=labels)
            solid = image > 0 if labels else image
            spacing = (compact.rve[1] - compact.rve[0])[::-1] / np.array(image.shape)
            with self.timer("image_measures"), warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", vs.UnderResolvedWarning)
                m = vs.image_measures(
                    image,
                    spacing=spacing,
                    directions=ms["directions"],
                    rng=self.seeds["voxels"] + k,
                )
            for w in caught:  # under-resolution is a finding about this step: keep it, go on
                if not issubclass(w.category, vs.UnderResolvedWarning):
                    warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
                    continue
                note = f"step {k} ({spec['label']}): {w.message}"
                self.manifest.setdefault("warnings", []).append(note)
                self.say(note)
            _put(row, "voxels", m)
            if math.isnan(reference):
                reference = m.vv
            if outs["tiff"]:
                with self.timer("tiff"):
                    vs.write_tiff(self.out / "tiff" / f"step_{k:02d}.tif", image, spacing=spacing)
        row["vv_reference"] = reference
        if solid is not None and self._wants_tessellation(row):
            self._tessellate(spec, solid, row, figures=outs["figures"])
        elif solid is not None and outs["figures"]:
            with self.timer("figures"):
                self._section_figure(spec, solid, None)
        self.rows.append(row)

    def _tessellate(self, spec, solid, row, *, figures):
        import voxsinter as vs

        ms = self.scene["measures"]
        with self.timer("tessellation"):
            cells = vs.tessellate_sections(
                solid, every=ms["tessellation_every"], axes=tuple(ms["tessellation_axes"])
            )
            cmap = vs.saf_ca_map(cells, saf_range=_SAF_RANGE)
        self.maps.append(cmap)
        self.map_vv.append(row["vv_reference"])
        row["n_cells"] = len(cells.ca)
        if figures:
            with self.timer("figures"):
                self._map_figure(spec, cmap)
                self._section_figure(spec, solid, cells)

    # ---- figures ----------------------------------------------------------------------
    def _savefig(self, fig, name):
        import matplotlib.pyplot as plt

        with atomic_path(self.out / "figures" / name, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=110, bbox_inches="tight")
        plt.close(fig)

    def _map_figure(self, spec, cmap):
        from voxsinter.viz import plot

        fig = plot.plot_saf_ca_map(cmap)
        fig.axes[0].set_title(f"SAF-CA map, step {spec['step']} ({spec['label']})")
        self._savefig(fig, f"saf_ca_map_step_{spec['step']:02d}.png")

    def _section_figure(self, spec, solid, cells):
        import voxsinter as vs
        from voxsinter.viz import plot

        section = solid[solid.shape[0] // 2]
        table = vs.tessellate(section) if cells is not None and (~section).any() else None
        fig = plot.plot_section_cells(section, table)
        fig.axes[0].set_title(f"mid-z section, step {spec['step']} ({spec['label']})")
        self._savefig(fig, f"section_step_{spec['step']:02d}.png")

    def _final_outputs(self, green):
        outs = self.scene["outputs"]
        if outs["figures"]:
            with self.timer("figures"):
                self._curve_figure()
                self._size_figure(green)
                if len(self.maps) >= 2:
                    self._peak_figure()
        if outs["views"]:
            from voxsinter.viz import view

            with self.timer("views"):
                last = self.rows[-1]["step"]
                compact = (
                    Compact.load(self.out / "compacts" / f"step_{last:02d}.npz")
                    if (self.out / "compacts" / f"step_{last:02d}.npz").exists()
                    else green
                )
                notes = view.write_views(
                    green,
                    compact,
                    self.out / "views",
                    voxels=min(self.scene["measures"]["voxels"] or 96, 128),
                )
            self.manifest["views"] = notes

    def _curve_figure(self):
        import matplotlib.pyplot as plt

        methods = [f"spheres_{m}" for m in self.scene["measures"]["spheres"]]
        if self.scene["measures"]["voxels"] and self.scene["measures"]["grain_boundaries"]:
            methods.append("voxels")
        fig, ax = plt.subplots(figsize=(5.5, 4.2))
        for prefix in methods:
            vv = np.array([r[f"{prefix}_vv"] for r in self.rows], dtype=float)
            sss = np.array([r[f"{prefix}_sss"] for r in self.rows], dtype=float)
            err = np.array([r[f"{prefix}_sss_err"] for r in self.rows], dtype=float)
            ax.errorbar(vv, sss, yerr=np.nan_to_num(err), marker="o", capsize=3, label=prefix)
        ax.set_xlabel(r"$V_V^S$")
        ax.set_ylabel(r"$\bar S_{SS}$")
        ax.set_title(f"{self.scene['scene']['name']}: grain-boundary fraction vs density")
        ax.grid(alpha=0.3)
        ax.legend()
        self._savefig(fig, "sss_vs_vv.png")

    def _size_figure(self, green):
        import matplotlib.pyplot as plt

        from voxsinter.core.sizes import fit_lognormal

        r = green.radii
        median, sigma = fit_lognormal(r)
        fig, ax = plt.subplots(figsize=(5.5, 4.0))
        ax.hist(r, bins=50, density=True, alpha=0.6, label=f"{len(r)} radii")
        if sigma > 0:
            x = np.linspace(r.min() * 0.9, r.max() * 1.1, 300)
            pdf = np.exp(-((np.log(x / median)) ** 2) / (2 * sigma**2)) / (
                x * sigma * np.sqrt(2 * np.pi)
            )
            ax.plot(x, pdf, "k-", label=f"log-normal fit: median {median:.4g}, sigma {sigma:.3f}")
        ax.set_xlabel("radius (RVE units)")
        ax.set_ylabel("probability density")
        ax.legend()
        self._savefig(fig, "size_distribution.png")

    def _peak_figure(self):
        import voxsinter as vs
        from voxsinter.viz import plot

        path = vs.peak_path(self.maps, vv=self.map_vv)
        self.manifest["peak_path"] = [str(m) for m in getattr(path, "moves", [])]
        fig = plot.plot_peak_path(path, self.maps)
        self._savefig(fig, "peak_path.png")


def _put(row: dict, prefix: str, m) -> None:
    for key in ("vv", "vv_err", "sv_ss", "sv_ss_err", "sv_sv", "sv_sv_err"):
        row[f"{prefix}_{key}"] = getattr(m, key)
    row[f"{prefix}_sss"] = m.sss
    row[f"{prefix}_sss_err"] = m.sss_err


def _fmt(v):
    if isinstance(v, (float, np.floating)):
        return repr(float(v))  # round-trip exact: bit-identical CSVs for identical runs
    return "" if v is None else v


def _parse(v: str):
    for cast in (int, float):
        try:
            return cast(v)
        except ValueError:
            pass
    return v


def _plain(v):
    if isinstance(v, np.generic):
        return v.item()
    return v
