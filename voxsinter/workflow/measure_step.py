"""Measuring one step of a study: its row of results.csv, its TIFF, its SAF-CA map and figures.

Only what the scene asks for is computed: no label image without grain boundaries, no voxels
without a voxel measure, no tessellation without maps.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from voxsinter.core.compact import Compact
from voxsinter.core.defaults import SAF_RANGE
from voxsinter.core.errors import UnderResolvedWarning
from voxsinter.measure.image.io import write_tiff
from voxsinter.measure.image.render import voxelize
from voxsinter.measure.image.stereology import image_measures
from voxsinter.measure.image.tessellation import SafCaMap, saf_ca_map, tessellate_sections
from voxsinter.measure.spheres.sampling import sphere_measures
from voxsinter.sintering.run import SinterState
from voxsinter.viz import plot
from voxsinter.workflow.results_folder import ResultsFolder
from voxsinter.workflow.stages import Step

__all__ = ["MapSeries", "measure_step", "reload_step"]


@dataclass
class MapSeries:
    """The SAF-CA maps of the tessellated steps, with their V_V^S (for the peak path)."""

    maps: list[SafCaMap] = field(default_factory=list)
    vv: list[float] = field(default_factory=list)

    def add(self, cmap: SafCaMap, vv: float) -> None:
        """Append one step's map."""
        self.maps.append(cmap)
        self.vv.append(vv)

    def __len__(self) -> int:
        return len(self.maps)


def measure_step(
    folder: ResultsFolder,
    step: Step,
    state: SinterState,
    maps: MapSeries,
    *,
    say: Callable[[str], None],
) -> dict:
    """Measure one step's compact, add its row to ``folder.table`` and write its files.

    Sphere measures for every ``measures.spheres`` method, then (with ``measures.voxels``) the
    voxel RVE, its image measures, its TIFF and, at or above ``measures.tessellation_min_vv``,
    its tessellation (the map goes to ``maps``); figures when ``outputs.figures``.

    Returns
    -------
    dict
        The row (also in ``folder.table``).
    """
    scene, timer = folder.scene, folder.timer
    ms, outs = scene["measures"], scene["outputs"]
    compact, k = state.compact, step.number
    say(f"step {k} ({step.label}): measuring {compact.n} particles")
    row = {
        "step": k,
        "label": step.label,
        "target_vv": step.target_vv,
        "n_particles": compact.n,
        "scale": state.scale,
        "shrinkage": state.shrinkage,
        "time": state.time,
    }
    if outs["save_compacts"] or scene["sintering"]["model"] == "lpr":
        compact.save(folder.compacts / f"step_{k:02d}.npz")
    reference = math.nan
    for method in ms["spheres"]:
        with timer(f"spheres_{method}"):
            m = sphere_measures(
                compact, method=method, n_points=ms["n_points"], rng=folder.seeds["spheres"] + k
            )
        folder.table.add_measures(row, f"spheres_{method}", m)
        if math.isnan(reference):
            reference = m.vv
    solid = None
    if ms["voxels"]:
        solid, m = _voxel_measures(folder, step, compact, say)
        folder.table.add_measures(row, "voxels", m)
        if math.isnan(reference):
            reference = m.vv
    row["vv_reference"] = reference
    if solid is not None and wants_tessellation(scene, row):
        cmap = _tessellate(folder, solid, row)
        maps.add(cmap, row["vv_reference"])
        if outs["figures"]:
            with timer("figures"):
                title = f"SAF-CA map, step {k} ({step.label})"
                fig = plot.plot_saf_ca_map(cmap, title=title)
                plot.save_figure(fig, folder.out / "figures" / f"saf_ca_map_step_{k:02d}.png")
                _section_figure(folder, step, solid)
    elif solid is not None and outs["figures"]:
        with timer("figures"):
            _section_figure(folder, step, solid)
    return folder.table.append(row)


def _voxel_measures(folder: ResultsFolder, step: Step, compact: Compact, say):
    """(solid image, image measures) of the step's voxel RVE; its TIFF when asked for."""
    ms, timer, k = folder.scene["measures"], folder.timer, step.number
    labels = ms["grain_boundaries"]
    with timer("voxelize"):
        image = voxelize(compact, ms["voxels"], labels=labels)
    solid = image > 0 if labels else image
    spacing = (compact.rve[1] - compact.rve[0])[::-1] / np.array(image.shape)
    with timer("image_measures"), warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UnderResolvedWarning)
        m = image_measures(
            image, spacing=spacing, directions=ms["directions"], rng=folder.seeds["voxels"] + k
        )
    for w in caught:  # under-resolution is a finding about this step: keep it, go on
        if not issubclass(w.category, UnderResolvedWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
            continue
        note = f"step {k} ({step.label}): {w.message}"
        folder.note(note)
        say(note)
    if folder.scene["outputs"]["tiff"]:
        with timer("tiff"):
            write_tiff(folder.out / "tiff" / f"step_{k:02d}.tif", image, spacing=spacing)
    return solid, m


def wants_tessellation(scene: dict, row: dict) -> bool:
    """Whether the step of ``row`` is tessellated: maps asked for, voxels made, and V_V^S at or
    above ``measures.tessellation_min_vv`` (unknown V_V^S counts as above)."""
    ms = scene["measures"]
    vv = row.get("vv_reference", math.nan)
    return bool(ms["tessellation"] and ms["voxels"] and not (vv < ms["tessellation_min_vv"]))


def _tessellate(folder: ResultsFolder, solid: np.ndarray, row: dict) -> SafCaMap:
    ms = folder.scene["measures"]
    with folder.timer("tessellation"):
        cells = tessellate_sections(
            solid, every=ms["tessellation_every"], axes=tuple(ms["tessellation_axes"])
        )
        cmap = saf_ca_map(cells, saf_range=SAF_RANGE)
    row["n_cells"] = len(cells.ca)
    return cmap


def _section_figure(folder: ResultsFolder, step: Step, solid: np.ndarray) -> None:
    section = solid[solid.shape[0] // 2]
    title = f"mid-z section, step {step.number} ({step.label})"
    fig = plot.plot_section_cells(section, title=title)
    plot.save_figure(fig, folder.out / "figures" / f"section_step_{step.number:02d}.png")


def reload_step(folder: ResultsFolder, row: dict, maps: MapSeries) -> None:
    """A step completed before an interruption: remake its map (no figures) for the peak path."""
    path = folder.compacts / f"step_{row['step']:02d}.npz"
    if wants_tessellation(folder.scene, row) and path.exists():
        compact = Compact.load(path)
        with folder.timer("voxelize"):
            solid = voxelize(compact, folder.scene["measures"]["voxels"], labels=False)
        maps.add(_tessellate(folder, solid, dict(row)), row["vv_reference"])
