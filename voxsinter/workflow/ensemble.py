"""Ensembles: a scene run on several realizations (packings from spawned seeds) and variants
(sintering models or parameters applied to the same green compacts), serially, in local
processes or on a dask.distributed cluster, with the summary over realizations and the paired
differences between variants.

A scene is an ensemble when ``scene.realizations > 1`` or when it lists ``variants``
(:mod:`voxsinter.workflow.scene`). Realization ``r`` runs the whole study of every variant with
``scene.seed = realization_seeds(master, k)[r]`` (the master seed being the scene's
``scene.seed``), so a single study of a scene with that seed gives the same rows bit for bit;
the seeds of the first realizations do not depend on ``k`` (a resumed ensemble may ask for more
realizations than the interrupted one).

Within a realization the first variant runs a normal study. A later variant whose packing and
agglomeration sections equal the first variant's reuses that realization's green compact
(``packing.compact`` = the first variant's ``compacts/green.npz``, ``agglomeration.n_voids = 0``
so that it is not agglomerated twice); a variant that changes them packs its own green compact
from the same realization seed (paired by seed).

The results folder ``out`` holds:

* ``realizations/r00/<variant>/``  an ordinary study folder (results.csv, manifest.json,
  scene.toml, compacts/green.npz, ...) for every realization and variant (``base`` when the scene
  lists no variants). Its scene.toml is a single-study scene that gives its rows again.
  TIFFs, compacts other than green.npz (an LPR study keeps its own, for its resume), views and
  figures of a realization are written only with ``outputs.realization_outputs = true``;
* ``results.csv``   every row of every complete study, with the leading columns
  ``realization``, ``variant`` and ``seed`` (the same float format as a study's table);
* ``summary.csv``   :func:`voxsinter.core.statistics.summarize_realizations` of those rows:
  per variant and step, mean, standard deviation and standard error over realizations, and
  ``n``, the realizations each used;
* ``paired.csv``    :func:`voxsinter.core.statistics.paired_differences` against the first
  variant (with two variants or more);
* ``pore_closure.csv`` every study's pore-closure point (``measures.pore_closure``: the V_V^S
  where the closed porosity reaches half the porosity and where the void stops spanning the
  RVE, with their brackets), and ``pore_closure_summary.csv`` their mean, seed-to-seed
  standard deviation and standard error per variant;
* ``figures/ensemble_sss_vs_vv.png``  the mean Sbar_SS path with its seed-to-seed spread
  (``outputs.figures``);
* ``manifest.json`` the scene, the seeds, every realization's status (``complete``, ``failed``
  with the error of each failed variant, ``not run``), how many realizations the summary used,
  timings, and the status of the whole: ``complete``, ``partial`` (some studies failed),
  ``failed`` (every study failed) or ``interrupted``;
* ``scene.toml``    the ensemble scene as run.

A failed study (an exception in it, e.g. an LPR run that stops short) does not stop the
ensemble: it is recorded and the summary uses the studies that completed. Ctrl-C stops a serial
ensemble after the step under way (as a study does) and marks it ``interrupted``;
``resume=True`` keeps every complete realization, resumes incomplete studies with the study's
own resume and runs the missing ones, and gives the same results.csv as an uninterrupted run.

In parallel (``jobs > 1``, ``scheduler`` or ``client``) every realization is one task,
:func:`run_realization`, writing its studies into the shared results folder; the parent reads
their rows back from the studies' results.csv, so the tables are the same, byte for byte,
whatever ran them. A worker process of ``jobs > 1`` that outlives a killed parent finishes the
realization under way (every file is written atomically) before it exits: let it finish before
resuming. Dask workers should have one thread each (``threads_per_worker=1``): the studies use
numba's threads.
"""

from __future__ import annotations

import copy
import json
import multiprocessing
import numbers
import os
import re
import time
import uuid
from collections.abc import Callable, Generator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from voxsinter.core.atomic import write_text
from voxsinter.core.results import ResultsTable
from voxsinter.core.statistics import paired_differences, summarize_realizations
from voxsinter.workflow.results_folder import json_row, write_manifest
from voxsinter.workflow.scene import (
    apply_variant,
    curve_sources,
    load_scene,
    quick_scene,
    scene_hash,
    scene_to_toml,
)
from voxsinter.workflow.study_loop import run_study

__all__ = [
    "BASE_VARIANT",
    "LEADING_COLUMNS",
    "EnsembleResult",
    "check_execution",
    "prepare_scene",
    "realization_seeds",
    "run_ensemble",
    "run_prepared",
    "run_realization",
    "variant_names",
    "variant_scenes",
    "with_realizations",
]

#: Name of the one variant of a scene that lists no variants.
BASE_VARIANT = "base"
#: The columns an ensemble's results.csv puts before the study's own.
LEADING_COLUMNS = ("realization", "variant", "seed")
#: Name of the ensemble's figure in figures/.
FIGURE = "ensemble_sss_vs_vv.png"
_OFF_UNLESS_ASKED = ("tiff", "figures", "views", "save_compacts")


@dataclass(frozen=True, slots=True)
class EnsembleResult:
    """What :func:`run_ensemble` produced.

    Attributes
    ----------
    out : Path
        The results folder.
    rows : ResultsTable
        The rows of results.csv: every step of every complete study, with ``realization``,
        ``variant`` and ``seed`` first.
    summary : ResultsTable
        The rows of summary.csv (empty when no study completed).
    paired : ResultsTable or None
        The rows of paired.csv (None with fewer than two variants).
    manifest : dict
        The content of manifest.json.
    """

    out: Path
    rows: ResultsTable = field(repr=False)
    summary: ResultsTable = field(repr=False)
    paired: ResultsTable | None = field(repr=False)
    manifest: dict = field(repr=False)

    @property
    def complete(self) -> bool:
        """Whether every study of every realization completed."""
        return self.manifest.get("status") == "complete"

    @property
    def status(self) -> str:
        """``complete``, ``partial``, ``failed`` or ``interrupted`` (see the module)."""
        return str(self.manifest.get("status"))


# ---- seeds, arguments and the scenes of one realization -------------------------------------
def realization_seeds(master: int, k: int) -> list[int]:
    """The seeds of ``k`` realizations, spawned from the master seed.

    Realization ``r`` runs its studies with ``scene.seed`` = the ``r``-th seed; the first seeds
    do not depend on ``k``.

    Parameters
    ----------
    master : int
        The master seed (the scene's ``scene.seed``), >= 0.
    k : int
        Number of realizations, >= 1.

    Returns
    -------
    list of int
        ``[int(s.generate_state(1)[0]) for s in np.random.SeedSequence(master).spawn(k)]``.

    Examples
    --------
    >>> seeds = realization_seeds(2005, 3)
    >>> len(seeds), len(set(seeds)), seeds[:2] == realization_seeds(2005, 2)
    (3, 3, True)
    """
    for name, value, low in (("master", master, 0), ("k", k, 1)):
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
            raise TypeError(f"{name} must be an integer, got {value!r}")
        if value < low:
            raise ValueError(f"{name} must be >= {low}, got {value}")
    children = np.random.SeedSequence(int(master)).spawn(int(k))
    return [int(s.generate_state(1)[0]) for s in children]


def with_realizations(scene: dict, realizations: int) -> dict:
    """A copy of a validated scene with ``scene.realizations`` set (the ``--realizations``
    override).

    Raises
    ------
    TypeError
        ``realizations`` is not an integer.
    ValueError
        ``realizations`` < 1.
    """
    if isinstance(realizations, (bool, np.bool_)) or not isinstance(realizations, numbers.Integral):
        raise TypeError(f"realizations must be an integer, got {realizations!r}")
    if realizations < 1:
        raise ValueError(f"realizations must be at least 1, got {realizations}")
    out = copy.deepcopy(scene)
    out["scene"]["realizations"] = int(realizations)
    return out


def check_execution(jobs: int, scheduler: str | os.PathLike | None, client: Any) -> str:
    """Check where the realizations run; returns the mode (``serial``, ``processes``,
    ``dask``).

    Raises
    ------
    TypeError
        ``jobs`` is not an integer, ``scheduler`` not a string or path.
    ValueError
        ``jobs`` < 1; more than one of ``jobs > 1``, ``scheduler`` and ``client``; a
        ``scheduler`` that is neither an address nor an existing file.
    """
    if isinstance(jobs, (bool, np.bool_)) or not isinstance(jobs, numbers.Integral):
        raise TypeError(f"jobs must be an integer, got {jobs!r}")
    if jobs < 1:
        raise ValueError(f"jobs must be at least 1, got {jobs}")
    if scheduler is not None and not isinstance(scheduler, (str, os.PathLike)):
        raise TypeError(f"scheduler must be an address or a file path, got {scheduler!r}")
    asked = [n for n, v in (("jobs", jobs > 1), ("scheduler", scheduler), ("client", client)) if v]
    if len(asked) > 1:
        raise ValueError(f"give one of jobs > 1, scheduler and client, not {' and '.join(asked)}")
    if scheduler is not None:
        _scheduler_kind(scheduler)
    if scheduler is not None or client is not None:
        return "dask"
    return "processes" if jobs > 1 else "serial"


def _scheduler_kind(scheduler: str | os.PathLike) -> str:
    """ "address" (``tcp://host:port``, ``host:port``) or "file" (an existing scheduler file)."""
    text = os.fspath(scheduler)
    if "://" in text or re.fullmatch(r"[\w.\-]+:\d+", text):
        return "address"
    if Path(text).is_file():
        return "file"
    raise ValueError(
        f"scheduler must be a scheduler address (tcp://host:port) or an existing scheduler "
        f"file, got {text!r}"
    )


def variant_names(scene: dict) -> list[str]:
    """The names of a scene's variants, in order (``["base"]`` without variants).

    Examples
    --------
    >>> from voxsinter.workflow.scene import load_scene
    >>> variant_names(load_scene(None))
    ['base']
    """
    return [v["name"] for v in scene.get("variants") or [{"name": BASE_VARIANT}]]


def variant_scenes(scene: dict, out: str | os.PathLike, r: int) -> list[tuple[str, dict, bool]]:
    """The single-study scene of every variant of realization ``r``.

    Parameters
    ----------
    scene : dict
        The validated ensemble scene.
    out : path
        The ensemble's results folder (the green compact a variant reuses is found in it).
    r : int
        The realization, 0 <= r < ``scene.realizations``.

    Returns
    -------
    list of (name, scene, reuses_green)
        In variant order; ``reuses_green`` when the variant loads the first variant's green
        compact of this realization instead of packing its own.
    """
    k = scene["scene"]["realizations"]
    if isinstance(r, bool) or not isinstance(r, numbers.Integral) or not 0 <= r < k:
        raise ValueError(f"r must be a realization in [0, {k - 1}], got {r!r}")
    seed = realization_seeds(scene["scene"]["seed"], k)[r]
    variants = scene.get("variants") or [{"name": BASE_VARIANT}]
    first = apply_variant(scene, variants[0])
    green = _study_dir(out, r, variants[0]["name"]) / "compacts" / "green.npz"
    outs = scene["outputs"]
    result = []
    for i, variant in enumerate(variants):
        sub = apply_variant(scene, variant)
        reuse = i > 0 and all(sub[s] == first[s] for s in ("packing", "agglomeration"))
        if reuse:
            sub["packing"]["compact"] = str(Path(green).resolve())
            sub["agglomeration"]["n_voids"] = 0  # the green compact is agglomerated already
        sub["scene"]["seed"] = seed
        sub["scene"]["realizations"] = 1
        for key in _OFF_UNLESS_ASKED:
            sub["outputs"][key] = outs[key] and outs["realization_outputs"]
        sub["outputs"]["realization_outputs"] = False
        result.append((variant["name"], sub, reuse))
    return result


def _study_dir(out, r: int, name: str) -> Path:
    return Path(out) / "realizations" / f"r{r:02d}" / name


def _read_json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def _study_complete(folder: Path, scene: dict) -> bool:
    old = _read_json(folder / "manifest.json")
    return bool(
        old
        and old.get("status") == "complete"
        and old.get("scene_hash") == scene_hash(scene)
        and (folder / "results.csv").exists()
    )


# ---- one realization: the task of a worker ---------------------------------------------------
def run_realization(
    scene: dict,
    out: str,
    r: int,
    resume: bool,
    *,
    progress: bool = False,
    log: Callable[[str], None] | None = None,
) -> dict:
    """Run every variant's study of realization ``r`` into ``out/realizations/rNN/``.

    This is the task a worker runs (a module-level function, so that processes and dask
    workers can import it). A study that raises is recorded as failed (the next variants
    still run); KeyboardInterrupt is not caught.

    Parameters
    ----------
    scene : dict
        The validated ensemble scene.
    out : str
        The ensemble's results folder (shared by every worker).
    r : int
        The realization.
    resume : bool
        Keep complete studies, resume incomplete ones (the study's own resume), run the rest.
    progress : bool
        Show the studies' progress bars.
    log : callable, optional
        Called with one-line status messages, prefixed ``rNN/<variant>:``.

    Returns
    -------
    dict
        ``realization``, ``seed``, ``status`` (``complete`` when every study completed, else
        ``failed``), ``error`` (the failed studies' errors, or None), ``variants`` (per
        variant: ``status``, ``error``, ``green`` ("own", or "from <first variant>"),
        ``reused`` (complete before, kept) or ``resumed`` (continued with the study's resume),
        ``seconds``) and ``seconds``.
    """
    t0 = time.perf_counter()
    say = log or (lambda msg: None)
    scenes = variant_scenes(scene, out, r)
    seed = scenes[0][1]["scene"]["seed"]
    studies: dict[str, dict] = {}
    for name, sub, reuse in scenes:
        folder = _study_dir(out, r, name)
        t1 = time.perf_counter()
        info: dict = {"status": "complete", "error": None}
        info["green"] = f"from {scenes[0][0]}" if reuse else "own"
        if resume and _study_complete(folder, sub):
            info["reused"] = True
        else:
            again = resume and (folder / "manifest.json").exists()
            info["resumed"] = again
            try:
                if reuse and not Path(sub["packing"]["compact"]).exists():
                    first = scenes[0][0]
                    raise RuntimeError(
                        f"variant {name!r} reuses the green compact of variant {first!r}, "
                        f"which has none ({studies[first].get('error') or 'not made'})"
                    )
                run_study(
                    sub,
                    folder,
                    resume=again,
                    progress=progress,
                    log=_prefixed(say, f"r{r:02d}/{name}: "),
                )
            except Exception as exc:  # a failed study is a finding of the ensemble: go on
                info.update(status="failed", error=f"{type(exc).__name__}: {exc}")
                say(f"r{r:02d}/{name}: failed: {info['error']}")
        info["seconds"] = round(time.perf_counter() - t1, 4)
        studies[name] = info
    errors = [f"{n}: {v['error']}" for n, v in studies.items() if v["status"] != "complete"]
    return {
        "realization": int(r),
        "seed": seed,
        "status": "failed" if errors else "complete",
        "error": "; ".join(errors) or None,
        "variants": studies,
        "seconds": round(time.perf_counter() - t0, 4),
    }


def _completed_record(scene: dict, out: Path, r: int, old: dict | None) -> dict | None:
    """The record of realization ``r`` when every one of its studies is complete on disk."""
    scenes = variant_scenes(scene, out, r)
    if not all(_study_complete(_study_dir(out, r, n), s) for n, s, _ in scenes):
        return None
    record = copy.deepcopy(old) if old and old.get("status") == "complete" else None
    if record is None or record.get("seed") != scenes[0][1]["scene"]["seed"]:
        record = {
            "realization": r,
            "seed": scenes[0][1]["scene"]["seed"],
            "status": "complete",
            "error": None,
            "variants": {n: {"status": "complete", "error": None} for n, _, _ in scenes},
        }
    record["reused"] = True
    return record


# ---- where the realizations run ---------------------------------------------------------------
def _prefixed(say: Callable[[str], None], prefix: str) -> Callable[[str], None]:
    """``say`` with ``prefix`` before every message."""
    return lambda msg: say(prefix + msg)


def _serial(scene, out, todo, resume, progress, say, starting) -> Generator[dict, None, None]:
    for r in todo:
        starting(r)
        yield run_realization(scene, str(out), r, resume, progress=progress, log=say)


def _processes(scene, out, todo, resume, jobs) -> Generator[dict, None, None]:
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(jobs, len(todo)), mp_context=context) as pool:
        futures = {pool.submit(run_realization, scene, str(out), r, resume): r for r in todo}
        try:
            for future in as_completed(futures):
                yield _outcome(future, futures[future])
        finally:
            for future in futures:
                future.cancel()


def _dask(scene, out, todo, resume, scheduler, client) -> Generator[dict, None, None]:
    distributed = _distributed()
    own = None
    if client is None:
        own = client = _connect(distributed, scheduler)
    try:
        token = uuid.uuid4().hex[:8]
        futures = {
            client.submit(
                run_realization, scene, str(out), r, resume, key=f"voxsinter-r{r:02d}-{token}"
            ): r
            for r in todo
        }
        try:
            for future in distributed.as_completed(list(futures)):
                yield _outcome(future, futures[future])
        finally:
            client.cancel(list(futures))
    finally:
        if own is not None:
            own.close()


def _distributed():
    try:
        import distributed
    except ImportError:
        raise ImportError(
            "running realizations on a dask cluster needs dask.distributed: "
            "pip install 'voxsinter[dask]'"
        ) from None
    return distributed


def _connect(distributed, scheduler):
    """A client of the scheduler at an address or in a scheduler file."""
    text = os.fspath(scheduler)
    if _scheduler_kind(text) == "address":
        return distributed.Client(text)
    return distributed.Client(scheduler_file=text)


def _outcome(future, r: int) -> dict:
    """A finished task's record; a task that raised (a worker lost, ...) is a failed one."""
    try:
        return future.result()
    except Exception as exc:
        return {
            "realization": r,
            "status": "failed",
            "error": f"{type(exc).__name__}: {exc}",
            "variants": {},
        }


# ---- the ensemble -----------------------------------------------------------------------------
def run_ensemble(
    scene: str | Path | dict | None = None,
    *,
    out: str | os.PathLike = "voxsinter-results",
    realizations: int | None = None,
    jobs: int = 1,
    scheduler: str | None = None,
    client: Any = None,
    quick: bool = False,
    resume: bool = False,
    progress: bool = False,
    log: Callable[[str], None] | None = None,
) -> EnsembleResult:
    """Run every realization and variant of a scene; write the combined table, the summary
    over realizations, the paired differences and the ensemble figure.

    Parameters
    ----------
    scene : path, TOML string, dict or None
        The scene (see :mod:`voxsinter.workflow.scene`); None is the built-in default scene.
    out : path
        Results folder (see the module for its content).
    realizations : int, optional
        Overrides ``scene.realizations``.
    jobs : int
        Realizations run at once in local processes ("spawn" start method); 1 runs them one
        after the other in this process.
    scheduler : str, optional
        A dask.distributed scheduler address (``tcp://host:port``) or a scheduler file: run
        the realizations on that cluster, whose workers must see ``out``.
    client : dask.distributed.Client, optional
        Run the realizations on this client's cluster (it stays open).
    quick : bool
        Shrink the scene and its variants (fewer particles, coarser voxels).
    resume : bool
        Continue an ensemble in ``out`` (the same scene; the number of realizations may
        differ): complete realizations are kept, incomplete studies resumed, missing ones run.
    progress : bool
        Show progress bars (serial runs: the studies' own).
    log : callable, optional
        Called with one-line status messages (default: silent).

    Returns
    -------
    EnsembleResult
        Failed studies do not raise: see ``result.status`` and the manifest.

    Raises
    ------
    SceneError
        A bad scene, before any work starts.
    ValueError, TypeError
        Bad arguments; ``resume`` without an ensemble manifest in ``out`` or with another scene.
    KeyboardInterrupt
        Ctrl-C: the folder is marked ``interrupted`` and ``resume=True`` continues.
    """
    check_execution(jobs, scheduler, client)
    scene = prepare_scene(scene, realizations=realizations, quick=quick)
    return run_prepared(
        scene,
        out=out,
        jobs=jobs,
        scheduler=scheduler,
        client=client,
        resume=resume,
        progress=progress,
        log=log,
    )


def prepare_scene(
    scene: str | Path | dict | None, *, realizations: int | None = None, quick: bool = False
) -> dict:
    """The scene as a run uses it: loaded and validated, ``realizations`` set when given, shrunk
    when ``quick``. :func:`voxsinter.workflow.study.run_scene` and :func:`run_ensemble` prepare
    it once here and pass the result down (:func:`run_prepared`, the study loop).

    Examples
    --------
    >>> s = prepare_scene(None, realizations=3, quick=True)
    >>> s["scene"]["realizations"], s["packing"]["n"] < 14301
    (3, True)
    """
    scene = load_scene(scene)
    if realizations is not None:
        scene = with_realizations(scene, realizations)
    return quick_scene(scene) if quick else scene


def run_prepared(
    scene: dict,
    *,
    out: str | os.PathLike,
    jobs: int,
    scheduler: str | None,
    client: Any,
    resume: bool,
    progress: bool,
    log: Callable[[str], None] | None,
) -> EnsembleResult:
    """:func:`run_ensemble` of a scene from :func:`prepare_scene` (not loaded again)."""
    mode = check_execution(jobs, scheduler, client)
    if mode == "dask":
        _distributed()  # before any work
    scene = _absolute_compacts(scene)
    say = log or (lambda msg: None)
    root = Path(out).resolve()
    k = scene["scene"]["realizations"]
    names = variant_names(scene)
    seeds = realization_seeds(scene["scene"]["seed"], k)
    old = _read_previous(root, scene) if resume else {}
    records: dict[int, dict] = {}
    for r, seed in enumerate(seeds):
        done = _completed_record(scene, root, r, old.get(r)) if resume else None
        records[r] = done or {"realization": r, "seed": seed, "status": "not run"}
    todo = [r for r in range(k) if records[r]["status"] != "complete"]
    manifest = {
        "kind": "ensemble",
        "scene": scene,
        "scene_hash": scene_hash(scene),
        "resume_hash": _resume_hash(scene),
        "master_seed": scene["scene"]["seed"],
        "seeds": seeds,
        "variants": names,
        "execution": {
            "mode": mode,
            "jobs": jobs,
            "scheduler": (
                os.fspath(scheduler)
                if scheduler is not None
                else getattr(getattr(client, "scheduler", None), "address", None)
            ),
        },
        "realizations": [records[r] for r in range(k)],
        "notes": [],
    }
    root.mkdir(parents=True, exist_ok=True)
    write_text(root / "scene.toml", scene_to_toml(scene))
    t0 = time.perf_counter()
    timings: dict[str, float] = {}

    def write(status: str) -> ResultsTable:
        rows = _gather(root, names, records)
        if len(rows):
            rows.to_csv(root / "results.csv")
        manifest.update(realizations=[records[r] for r in range(k)])
        total = {"total": time.perf_counter() - t0, **timings}
        write_manifest(root, manifest, status=status, timings_s=total)
        return rows

    def starting(r: int) -> None:
        records[r]["status"] = "running"
        write("running")

    if mode != "serial":
        for r in todo:
            records[r]["status"] = "submitted"
    write("running")
    say(
        f"ensemble: {k} realization(s) x {len(names)} variant(s) in {root} ({mode}); "
        f"{k - len(todo)} already complete"
    )
    if mode == "serial":
        tasks = _serial(scene, root, todo, resume, progress, say, starting)
    elif mode == "processes":
        tasks = _processes(scene, root, todo, resume, jobs)
    else:
        tasks = _dask(scene, root, todo, resume, scheduler, client)
    try:
        if todo:
            for record in tasks:
                r = record["realization"]
                record.setdefault("seed", seeds[r])
                records[r] = record
                write("running")
                say(
                    f"realization r{r:02d} {record['status']}"
                    + (f": {record['error']}" if record.get("error") else "")
                )
    except KeyboardInterrupt:
        for r in todo:
            if records[r]["status"] in ("running", "submitted"):
                started = (root / "realizations" / f"r{r:02d}").exists()
                records[r]["status"] = "interrupted" if started else "not run"
        write("interrupted")
        say(f"interrupted: complete realizations kept in {root}; rerun with --resume to continue")
        raise
    finally:
        tasks.close()
    rows = write("running")
    t1 = time.perf_counter()
    summary, paired = _statistics(rows, names)
    if len(summary):
        summary.to_csv(root / "summary.csv")
    if paired is not None and len(paired):
        paired.to_csv(root / "paired.csv")
    closure = _gather_pore_closure(root, names, records)
    if len(closure):
        closure.to_csv(root / "pore_closure.csv")
        closure_summary = summarize_realizations(closure, by=("variant",))
        closure_summary.to_csv(root / "pore_closure_summary.csv")
        manifest["pore_closure"] = [json_row(r) for r in closure_summary.rows]
    timings["summary"] = round(time.perf_counter() - t1, 4)
    if scene["outputs"]["figures"] and len(summary):
        t1 = time.perf_counter()
        _figure(scene, summary, rows, root, manifest["notes"])
        timings["figures"] = round(time.perf_counter() - t1, 4)
    used = {n: len({row["realization"] for row in rows.rows if row["variant"] == n}) for n in names}
    manifest["summary_realizations"] = used
    manifest["realizations_used"] = len({row["realization"] for row in rows.rows})
    status = _status(records, names)
    write(status)
    say(
        f"ensemble {status}: {manifest['realizations_used']} of {k} realization(s) in the "
        f"summary ({', '.join(f'{n}: {c}' for n, c in used.items())})"
    )
    return EnsembleResult(Path(out), rows, summary, paired, copy.deepcopy(manifest))


def _status(records: dict[int, dict], names: list[str]) -> str:
    """complete (every study), failed (none), partial (some)."""
    studies = [
        (rec.get("variants") or {}).get(n, {}).get("status") == "complete"
        for rec in records.values()
        for n in names
    ]
    return "complete" if all(studies) else "partial" if any(studies) else "failed"


def _absolute_compacts(scene: dict) -> dict:
    """``packing.compact`` paths (of the scene and its variants) made absolute, so that every
    worker finds them whatever its working directory."""
    out = copy.deepcopy(scene)
    for sec in [out["packing"], *(v["packing"] for v in out["variants"] if "packing" in v)]:
        if sec.get("compact"):
            sec["compact"] = str(Path(sec["compact"]).resolve())
    return out


def _resume_hash(scene: dict) -> str:
    """The hash a resume compares: the scene's, whatever its number of realizations."""
    return scene_hash(with_realizations(scene, 1))


def _read_previous(root: Path, scene: dict) -> dict[int, dict]:
    """The realization records of the ensemble to resume in ``root`` (by realization)."""
    path = root / "manifest.json"
    if not path.exists():
        raise ValueError(f"resume: {root} holds no manifest.json to resume from")
    try:
        old = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"resume: {path} is corrupt: {exc}") from None
    if old.get("kind") != "ensemble" or old.get("resume_hash") != _resume_hash(scene):
        raise ValueError(f"resume: the scene differs from the one of the ensemble in {root}")
    return {int(rec["realization"]): rec for rec in old.get("realizations", [])}


def _complete_studies(root: Path, names: list[str], records: dict[int, dict]):
    """(leading columns, study folder) of every complete study, realization by realization,
    variants in order."""
    for r in sorted(records):
        rec = records[r]
        for name in names:
            if (rec.get("variants") or {}).get(name, {}).get("status") == "complete":
                lead = {"realization": r, "variant": name, "seed": rec["seed"]}
                yield lead, _study_dir(root, r, name)


def _gather(root: Path, names: list[str], records: dict[int, dict]) -> ResultsTable:
    """Every row of every complete study, realization by realization, variants in order."""
    rows: list[dict] = []
    for lead, study in _complete_studies(root, names, records):
        rows.extend({**lead, **row} for row in ResultsTable.read_csv(study / "results.csv").rows)
    return ResultsTable(rows, columns=LEADING_COLUMNS)


def _gather_pore_closure(root: Path, names: list[str], records: dict[int, dict]) -> ResultsTable:
    """Every complete study's pore-closure point (its pore_closure.csv), one row each."""
    rows: list[dict] = []
    for lead, study in _complete_studies(root, names, records):
        if (study / "pore_closure.csv").is_file():
            table = ResultsTable.read_csv(study / "pore_closure.csv")
            rows.extend({**lead, **row} for row in table.rows)
    return ResultsTable(rows, columns=LEADING_COLUMNS)


def _statistics(rows: ResultsTable, names: list[str]):
    """(summary, paired) of the combined rows; paired is None with one variant."""
    if not len(rows):
        return ResultsTable(), (None if len(names) < 2 else ResultsTable())
    summary = summarize_realizations(rows)
    paired = paired_differences(rows, reference=names[0]) if len(names) >= 2 else None
    return summary, paired


def _figure(scene: dict, summary: ResultsTable, rows: ResultsTable, root: Path, notes) -> None:
    """figures/ensemble_sss_vs_vv.png: the mean Sbar_SS path with its spread."""
    from voxsinter.viz.plot import plot_ensemble, save_figure

    columns = set(summary.columns)
    sources = [s for s in curve_sources(scene) if f"{s}_sss_mean" in columns]
    if not sources:
        notes.append(f"figures/{FIGURE} not drawn: the summary has no Sbar_SS column")
        return
    fig = plot_ensemble(
        summary,
        rows=rows,
        source=sources[0],
        title=f"{scene['scene']['name']}: grain-boundary fraction vs density",
    )
    save_figure(fig, root / "figures" / FIGURE)
