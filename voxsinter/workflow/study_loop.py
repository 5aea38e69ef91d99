"""The loop of one study over its stages, in a results folder: the green compact, then for each
sintered state the measures, row and figures of that step, then the final figures and views.

:func:`voxsinter.workflow.study.run_scene` runs a single study with it, and
:mod:`voxsinter.workflow.ensemble` runs one per realization and variant (this module sits below
both, so that neither imports the other's caller).
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import closing, contextmanager

from voxsinter.core.defaults import CHECKPOINT_SECONDS
from voxsinter.workflow.measure_step import (
    MapSeries,
    measure_pore_closure,
    measure_step,
    reload_step,
)
from voxsinter.workflow.outputs import write_final_outputs, write_step_figures
from voxsinter.workflow.results_folder import ResultsFolder
from voxsinter.workflow.stages import make_green, plan_steps, step_states

__all__ = ["run_folder", "run_study", "stop_on_first_ctrl_c"]

#: Seconds of wall time between the checkpoints of an LPR run inside a study.
LPR_CHECKPOINT_SECONDS = CHECKPOINT_SECONDS
#: ... and between those of the packing (compacts/pack_checkpoint.npz, gone once packed).
PACK_CHECKPOINT_SECONDS = CHECKPOINT_SECONDS


@contextmanager
def stop_on_first_ctrl_c(say: Callable[[str], None]) -> Iterator[threading.Event]:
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


def run_study(
    scene: dict,
    out: str | os.PathLike,
    *,
    resume: bool = False,
    progress: bool = False,
    log: Callable[[str], None] | None = None,
) -> ResultsFolder:
    """Run one study of a validated scene (no quick shrinking, no ensemble) in ``out``.

    Returns
    -------
    ResultsFolder
        The folder, with its table and manifest as written.
    """
    folder = ResultsFolder(out, scene)
    say = log or (lambda msg: None)
    with stop_on_first_ctrl_c(say) as stop:
        run_folder(folder, resume=resume, progress=progress, stop=stop, say=say)
    return folder


def run_folder(
    folder: ResultsFolder,
    *,
    resume: bool,
    progress: bool,
    stop: threading.Event,
    say: Callable[[str], None],
) -> None:
    """green -> for each sintered state: measure, row, figures -> final outputs.

    The folder's CSV and manifest are rewritten after every step; the manifest's status is
    ``complete`` at the end, ``interrupted`` after a KeyboardInterrupt and ``failed`` after any
    other exception (re-raised).
    """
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
                measured = measure_step(folder, step, state, maps, say=say)
                write_step_figures(folder, step, measured.section)
                folder.write_csv()
                folder.write_manifest("running", steps=labels)
        if stop.is_set():
            raise KeyboardInterrupt
        measure_pore_closure(folder, green)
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
