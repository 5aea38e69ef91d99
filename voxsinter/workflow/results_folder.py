"""The results folder of a study: results.csv, manifest.json and scene.toml, the stage timings,
the seeds, and what a resumed run reads back.

Every file is written atomically, and :meth:`ResultsFolder.write_csv` and
:meth:`ResultsFolder.write_manifest` rewrite the whole file, so a run stopped at any point leaves
complete files describing its completed steps.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from voxsinter.core.atomic import write_text
from voxsinter.core.results import ResultsTable
from voxsinter.workflow.scene import scene_hash, scene_to_toml

__all__ = [
    "MANIFEST_VERSION",
    "ResultsFolder",
    "Timer",
    "package_versions",
    "stage_seeds",
    "write_manifest",
]

#: Format version of manifest.json.
MANIFEST_VERSION = 1
#: Random stages of a study, each with its own seed derived from the scene's master seed.
STAGES = ("packing", "agglomeration", "spheres", "voxels", "lpr")
_VERSIONED = (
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
)
# manifest entries a resumed run carries over from the interrupted one
_KEPT_ON_RESUME = ("packing", "views", "warnings")


class Timer:
    """Wall time per stage, summed over every ``with timer(stage):`` block.

    Examples
    --------
    >>> t = Timer()
    >>> with t("packing"):
    ...     pass
    >>> list(t.seconds)
    ['packing']
    """

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    @contextmanager
    def __call__(self, stage: str) -> Iterator[None]:
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[stage] = self.seconds.get(stage, 0.0) + time.perf_counter() - t0


def package_versions() -> dict[str, str | None]:
    """Versions of Python and of the packages a study's numbers depend on (None: absent)."""
    import importlib.metadata as md

    out: dict[str, str | None] = {"python": sys.version.split()[0]}
    for pkg in _VERSIONED:
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = None
    return out


def write_manifest(
    out: str | os.PathLike, manifest: dict, *, status: str, timings_s: dict[str, float]
) -> None:
    """Rewrite ``out/manifest.json``: the one writer of the manifests of studies and ensembles.

    ``manifest`` (updated in place) gets the entries every manifest has, ``manifest_version``,
    ``status``, the package ``versions``, the ``machine``, the ``command`` and the ``timings_s``
    (rounded to 0.1 ms), and is written atomically.
    """
    manifest.update(
        manifest_version=MANIFEST_VERSION,
        status=status,
        versions=package_versions(),
        machine={"platform": platform.platform(), "cpus": os.cpu_count()},
        command=sys.argv,
        timings_s={k: round(v, 4) for k, v in timings_s.items()},
    )
    write_text(Path(out) / "manifest.json", json.dumps(manifest, indent=2, default=str))


def json_row(row: dict) -> dict:
    """A row for the manifest: NaN (an event not reached, a spread of one value) as None, since
    JSON has no NaN."""
    return {k: None if isinstance(v, float) and v != v else v for k, v in row.items()}


def stage_seeds(master: int) -> dict[str, int]:
    """Independent child seeds for every random stage, derived from the master seed.

    Examples
    --------
    >>> s = stage_seeds(2005)
    >>> list(s) == list(STAGES), s == stage_seeds(2005)
    (True, True)
    """
    children = np.random.SeedSequence(master).spawn(len(STAGES))
    return {n: int(c.generate_state(1)[0]) for n, c in zip(STAGES, children)}


class ResultsFolder:
    """One study run's results folder and bookkeeping.

    Parameters
    ----------
    out : path
        The folder (created by :meth:`start`).
    scene : dict
        The validated scene.

    Attributes
    ----------
    out : Path
    scene : dict
    seeds : dict
        Seed of every random stage (:func:`stage_seeds` of the scene's seed).
    timer : Timer
        Seconds per stage (the manifest's ``timings_s``).
    manifest : dict
        Content of manifest.json (the entries added by the stages; :meth:`write_manifest` adds
        the rest).
    table : ResultsTable
        The rows of results.csv.
    """

    def __init__(self, out: str | os.PathLike, scene: dict) -> None:
        self.out = Path(out)
        self.scene = scene
        self.seeds = stage_seeds(scene["scene"]["seed"])
        self.timer = Timer()
        self.manifest: dict = {}
        self.table = ResultsTable()

    @property
    def compacts(self) -> Path:
        """The compacts/ folder (green, steps, packing and LPR checkpoints)."""
        return self.out / "compacts"

    def start(self, *, resume: bool, say: Callable[[str], None]) -> int:
        """Create the folder, read back an interrupted run when ``resume``, write scene.toml.

        Returns
        -------
        int
            Completed steps read back (0 unless resuming).

        Raises
        ------
        ValueError
            ``resume`` without a manifest.json, with a corrupt one, or with another scene.
        """
        self.out.mkdir(parents=True, exist_ok=True)
        done = self._read_previous(say) if resume else 0
        write_text(self.out / "scene.toml", scene_to_toml(self.scene))
        return done

    def _read_previous(self, say) -> int:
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
            self.table = ResultsTable.read_csv(csv_path)
        steps = [r["step"] for r in self.table.rows]
        if steps != sorted(set(steps)):
            raise ValueError(f"resume: the steps of {csv_path} are not in order: {steps}")
        self.manifest.update({k: v for k, v in old.items() if k in _KEPT_ON_RESUME})
        self.timer.seconds.update(old.get("timings_s", {}))
        say(f"resuming: {len(steps)} completed step(s) in {self.out}")
        return len(steps)

    def note(self, message: str) -> None:
        """Record a finding (e.g. an under-resolved step) in the manifest's ``warnings``."""
        self.manifest.setdefault("warnings", []).append(message)

    def write_csv(self) -> None:
        """Rewrite results.csv from :attr:`table` (nothing while it has no rows)."""
        if len(self.table):
            self.table.to_csv(self.out / "results.csv")

    def write_manifest(self, status: str, **extra) -> None:
        """Rewrite manifest.json (:func:`write_manifest`) with ``status`` ("running",
        "complete", "interrupted", "failed"), the scene, seeds, timings, completed steps and
        ``extra``."""
        self.manifest.update(
            scene=self.scene,
            scene_hash=scene_hash(self.scene),
            seeds=self.seeds,
            completed_steps=[r["step"] for r in self.table.rows],
            **extra,
        )
        write_manifest(self.out, self.manifest, status=status, timings_s=self.timer.seconds)
