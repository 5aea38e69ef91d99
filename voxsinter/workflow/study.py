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

The run is a loop over stages: the green compact (:mod:`~voxsinter.workflow.stages`), then for
each state of :func:`voxsinter.sintering.run.sinter` the measures, row and figures of that step
(:mod:`~voxsinter.workflow.measure_step`), then the final figures and views
(:mod:`~voxsinter.workflow.outputs`); :mod:`~voxsinter.workflow.results_folder` keeps the CSV,
the manifest and what a resumed run reads back.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import closing, contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from voxsinter.core.defaults import CHECKPOINT_SECONDS
from voxsinter.core.results import ResultsTable
from voxsinter.workflow.measure_step import MapSeries, measure_step, reload_step
from voxsinter.workflow.outputs import write_final_outputs
from voxsinter.workflow.results_folder import MANIFEST_VERSION, ResultsFolder
from voxsinter.workflow.scene import load_scene, quick_scene
from voxsinter.workflow.stages import make_green, plan_steps, step_states

__all__ = ["MANIFEST_VERSION", "StudyResult", "run_scene"]

#: Seconds of wall time between the checkpoints of an LPR run inside a study.
LPR_CHECKPOINT_SECONDS = CHECKPOINT_SECONDS
#: ... and between those of the packing (compacts/pack_checkpoint.npz, gone once packed).
PACK_CHECKPOINT_SECONDS = CHECKPOINT_SECONDS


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
        """Whether the run finished every step and output."""
        return self.manifest.get("status") == "complete"

    @property
    def table(self) -> ResultsTable:
        """The rows as a :class:`~voxsinter.core.results.ResultsTable` (columns, CSV)."""
        return ResultsTable(self.rows)


def run_scene(
    scene: str | Path | dict | None = None,
    *,
    out: str | Path = "voxsinter-results",
    quick: bool = False,
    resume: bool = False,
    progress: bool = False,
    log: Callable[[str], None] | None = None,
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

    Raises
    ------
    SceneError
        A bad scene, before any work starts.
    KeyboardInterrupt
        Ctrl-C: the first one stops after the step under way (an LPR run and a packing after
        their step or chunk, with a checkpoint), a second one at once; the folder is marked
        ``interrupted`` and ``resume=True`` continues.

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
    folder = ResultsFolder(out, scene)
    say = log or (lambda msg: None)
    with _stop_on_first_ctrl_c(say) as stop:
        return _run(folder, resume=resume, progress=progress, stop=stop, say=say)


@contextmanager
def _stop_on_first_ctrl_c(say) -> Iterator[threading.Event]:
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


def _run(folder: ResultsFolder, *, resume: bool, progress: bool, stop, say) -> StudyResult:
    """green -> for each sintered state: measure, row, figures -> final outputs."""
    done = folder.start(resume=resume, say=say)
    steps = plan_steps(folder.scene)
    labels = [s.label for s in steps]
    maps = MapSeries()
    try:
        green = make_green(
            folder,
            resuming=resume,
            progress=progress,
            stop=stop,
            say=say,
            checkpoint_every=PACK_CHECKPOINT_SECONDS,
        )
        folder.write_manifest("running", steps=labels)
        for row in folder.table.rows:
            reload_step(folder, row, maps)
        todo = step_states(
            folder,
            green,
            steps[done:],
            resuming=resume,
            progress=progress,
            stop=stop,
            checkpoint_every=LPR_CHECKPOINT_SECONDS,
        )
        with closing(todo):
            for step, state in todo:
                if stop.is_set():
                    raise KeyboardInterrupt
                measure_step(folder, step, state, maps, say=say)
                folder.write_csv()
                folder.write_manifest("running", steps=labels)
        if stop.is_set():
            raise KeyboardInterrupt
        write_final_outputs(folder, green, maps)
    except KeyboardInterrupt:
        folder.write_csv()
        folder.write_manifest("interrupted")
        say(
            f"interrupted: {len(folder.table)} completed step(s) kept in {folder.out}; "
            "rerun with --resume to continue"
        )
        raise
    except BaseException as exc:
        folder.write_csv()
        folder.write_manifest("failed", error=f"{type(exc).__name__}: {exc}")
        raise
    folder.write_manifest("complete")
    return StudyResult(folder.out, list(folder.table.rows), dict(folder.manifest))
