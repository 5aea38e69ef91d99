"""Measuring one step of a study: its row of results.csv, its TIFF and its cells (its figures
are drawn by :mod:`~voxsinter.workflow.outputs`).

Only what the scene asks for is computed: no label image without grain boundaries, no voxels
without a voxel measure, no tessellation without maps; sections are cut from the spheres, so the
voxel RVE is rendered only for the voxel measures, the TIFF and the section figure.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from voxsinter.core.compact import Compact
from voxsinter.core.defaults import SAF_RANGE
from voxsinter.core.errors import UnderResolvedWarning
from voxsinter.core.results import ResultsTable
from voxsinter.measure.image.io import write_tiff
from voxsinter.measure.image.maps import SafCaMap, saf_ca_maps
from voxsinter.measure.image.render import voxel_spacing, voxelize
from voxsinter.measure.image.sections import grid_shape, pixels_per_radius
from voxsinter.measure.image.stereology import extrapolate_rendered, image_measures
from voxsinter.measure.image.tessellation import CellTable
from voxsinter.measure.image.tessellation_sections import tessellate_sections
from voxsinter.measure.image.topology import image_topology
from voxsinter.measure.spheres.sampling import sphere_measures
from voxsinter.measure.spheres.topology import sphere_topology
from voxsinter.sintering.pore_closure import PoreClosure, pore_closure, pore_closure_path
from voxsinter.sintering.run import SinterState
from voxsinter.workflow.results_folder import ResultsFolder, json_row
from voxsinter.workflow.stages import Step

__all__ = ["MapSeries", "MeasuredStep", "measure_pore_closure", "measure_step", "reload_step"]


@dataclass
class MapSeries:
    """The cell tables of the tessellated steps, with their V_V^S; the SAF-CA maps are drawn from
    them together, on common bins (:func:`~voxsinter.measure.image.maps.saf_ca_maps`),
    once the series is complete."""

    cells: list[CellTable] = field(default_factory=list)
    vv: list[float] = field(default_factory=list)
    steps: list[int] = field(default_factory=list)

    def add(self, cells: CellTable, vv: float, step: int) -> None:
        """Append one step's cells."""
        self.cells.append(cells)
        self.vv.append(vv)
        self.steps.append(step)

    def maps(self, scene: dict) -> list[SafCaMap]:
        """The maps of every step on common bins, weighted as ``measures.map_weight`` says."""
        if not self.cells:
            return []
        return saf_ca_maps(
            self.cells, vv=self.vv, saf_range=SAF_RANGE, weight=scene["measures"]["map_weight"]
        )

    def __len__(self) -> int:
        return len(self.cells)


@dataclass(frozen=True, slots=True)
class MeasuredStep:
    """What :func:`measure_step` made of one step.

    Attributes
    ----------
    row : dict
        The step's row (also in the folder's table).
    section : (ny, nx) ndarray or None
        The mid-z plane of the voxel RVE (bool solid), for the step's section figure; None
        without voxel measures.
    """

    row: dict
    section: np.ndarray | None


def measure_step(
    folder: ResultsFolder,
    step: Step,
    state: SinterState,
    maps: MapSeries,
    *,
    say: Callable[[str], None],
) -> MeasuredStep:
    """Measure one step's compact, add its row to ``folder.table`` and write its files.

    Sphere measures for every ``measures.spheres`` method; with ``measures.voxels`` the voxel
    RVE, its image measures (and, with ``measures.extrapolate``, their extrapolation to zero
    voxel size) and its TIFF; at or above ``measures.tessellation_min_vv`` the tessellation of
    sections cut from the spheres at ``measures.section_pixels_per_radius`` (or of the voxel
    RVE's planes when that is 0), whose cells go to ``maps``. The row records the resolution of
    each image measure as R/h (``voxels_r_over_h``, ``sections_r_over_h``).

    Returns
    -------
    MeasuredStep
        The row (also in ``folder.table``) and the mid-z voxel section for the figures.
    """
    scene, timer = folder.scene, folder.timer
    ms, outs = scene["measures"], scene["outputs"]
    compact, k = state.compact, step.number
    say(f"step {k} ({step.label}): measuring {compact.n} particles")
    row: dict[str, Any] = {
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
    if ms.get("topology"):
        with timer("topology"):
            topo = sphere_topology(compact, rng=folder.seeds["spheres"] + k)
        row.update({f"topology_{name}": v for name, v in topo.as_row().items()})
    solid = None
    if ms["voxels"]:
        solid = _voxel_measures(folder, step, compact, row, say)
        if math.isnan(reference):
            reference = float(row["voxels_vv"])
    row["vv_reference"] = reference
    if wants_tessellation(scene, row):
        cells = _tessellate(folder, compact, solid, row)
        maps.add(cells, reference, k)
    section = None if solid is None else solid[solid.shape[0] // 2]
    return MeasuredStep(folder.table.append(row), section)


def voxel_grid(scene: dict, compact: Compact) -> tuple[int, int, int]:
    """The voxel RVE's grid: ``measures.voxels_per_radius`` when set, else ``measures.voxels``
    per side."""
    ms = scene["measures"]
    if ms["voxels_per_radius"]:
        return grid_shape(compact, pixels_per_radius=ms["voxels_per_radius"])
    return (ms["voxels"],) * 3


def _voxel_measures(folder: ResultsFolder, step: Step, compact: Compact, row: dict, say):
    """The step's voxel RVE: its measures (and their extrapolation) into ``row``, its TIFF when
    asked for; returns the solid image (for the section figure, and for tessellation of voxel
    planes)."""
    ms, timer, k = folder.scene["measures"], folder.timer, step.number
    labels = ms["grain_boundaries"]
    grid = voxel_grid(folder.scene, compact)
    with timer("voxelize"):
        image = voxelize(compact, grid, labels=labels)
    solid = image > 0 if labels else image
    spacing = voxel_spacing(compact.rve, grid)
    rng = folder.seeds["voxels"] + k
    with timer("image_measures"), warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UnderResolvedWarning)
        m = image_measures(image, spacing=spacing, directions=ms["directions"], rng=rng)
    _keep_resolution_notes(folder, step, caught, say)
    folder.table.add_measures(row, "voxels", m)
    row["voxels_r_over_h"] = pixels_per_radius(compact, spacing)
    if ms["topology"]:
        with timer("image_topology"):
            _image_topology_row(row, solid, spacing)
    if ms["extrapolate"]:
        with timer("image_measures_extrapolated"), warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", UnderResolvedWarning)
            ext = extrapolate_rendered(
                compact, m, grid, labels=labels, directions=ms["directions"], rng=rng
            )
        _keep_resolution_notes(folder, step, caught, say)
        folder.table.add_measures(row, "voxels_extrapolated", ext)
    if folder.scene["outputs"]["tiff"]:
        with timer("tiff"):
            write_tiff(folder.out / "tiff" / f"step_{k:02d}.tif", image, spacing=spacing)
    return solid


def _image_topology_row(row: dict, solid: np.ndarray, spacing) -> None:
    """The voxel RVE's topology beside the exact one (docs/model.md §13), at the image's own
    R/h (``voxels_r_over_h``; the counts do not converge as a power of h, so they are not
    extrapolated): Euler characteristic per unit volume with both connectivity pairs (compare
    ``topology_euler_density``), closed porosity as void not touching the image border with
    6- and 26-connected void (the RVE's border counts as open, which the exact
    ``topology_closed_porosity`` does not), and the number of axes the void spans."""
    t = image_topology(solid, spacing=spacing)
    row.update(
        voxels_topology_euler_density_26_6=t.euler_density_26_6,
        voxels_topology_euler_density_6_26=t.euler_density_6_26,
        voxels_topology_closed_porosity_6=t.closed_porosity_6,
        voxels_topology_closed_porosity_26=t.closed_porosity_26,
        voxels_topology_spans_6=float(sum(t.spans_6)),
        voxels_topology_spans_26=float(sum(t.spans_26)),
    )


def _keep_resolution_notes(folder: ResultsFolder, step: Step, caught, say) -> None:
    """Under-resolution is a finding about this step: keep it in the manifest, go on."""
    for w in caught:
        if not issubclass(w.category, UnderResolvedWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
            continue
        note = f"step {step.number} ({step.label}): {w.message}"
        folder.note(note)
        say(note)


def wants_tessellation(scene: dict, row: dict) -> bool:
    """Whether the step of ``row`` is tessellated: maps asked for, sections to cut, and V_V^S at
    or above ``measures.tessellation_min_vv`` (unknown V_V^S counts as above)."""
    ms = scene["measures"]
    vv = row.get("vv_reference", math.nan)
    has_sections = ms["section_pixels_per_radius"] or ms["voxels"]
    return bool(ms["tessellation"] and has_sections and not (vv < ms["tessellation_min_vv"]))


def _tessellate(folder: ResultsFolder, compact: Compact, solid, row: dict) -> CellTable:
    """The step's cells: sections cut from the spheres at ``section_pixels_per_radius`` (no
    volume needed), or the voxel RVE's planes when that is 0."""
    ms = folder.scene["measures"]
    if ms["section_pixels_per_radius"]:
        grid = grid_shape(compact, pixels_per_radius=ms["section_pixels_per_radius"])
    else:
        grid = voxel_grid(folder.scene, compact)
    spacing = voxel_spacing(compact.rve, grid)
    options = dict(
        every=ms["tessellation_every"],
        axes=tuple(ms["tessellation_axes"]),
        min_pore_area=min_pore_pixels(ms, pixels_per_radius(compact, spacing)),
        include_edge=ms["include_edge_cells"],
    )
    with folder.timer("tessellation"):
        if ms["section_pixels_per_radius"]:
            cells = tessellate_sections(compact, shape=grid, **options)
        else:
            solid = voxelize(compact, grid) if solid is None else solid
            cells = tessellate_sections(solid, spacing=spacing, **options)
    row["n_cells"] = len(cells.ca)
    row["sections_r_over_h"] = pixels_per_radius(compact, cells.spacing)
    return cells


def min_pore_pixels(measures: dict, r_over_h: float) -> int:
    """The pixels below which a section's pores are filled: ``measures.min_pore_area``, or the
    area pi (f R)^2 of ``measures.min_pore_radius`` = f at ``r_over_h`` pixels per radius,
    whichever is larger.

    Examples
    --------
    >>> min_pore_pixels({"min_pore_area": 0, "min_pore_radius": 0.25}, 6.0)  # ceil(7.07)
    8
    """
    phys = math.pi * (measures["min_pore_radius"] * r_over_h) ** 2
    return max(int(measures["min_pore_area"]), math.ceil(phys) if phys > 0 else 0)


def reload_step(folder: ResultsFolder, row: dict, maps: MapSeries) -> None:
    """A step completed before an interruption: remake its cells for the maps and peak path."""
    path = folder.compacts / f"step_{row['step']:02d}.npz"
    if wants_tessellation(folder.scene, row) and path.exists():
        compact = Compact.load(path)
        maps.add(_tessellate(folder, compact, None, dict(row)), row["vv_reference"], row["step"])


# bisection bracket of the study's pore-closure point (in V_V^S): about 8 exact topologies
PORE_CLOSURE_VV_TOL = 2e-3


def measure_pore_closure(folder: ResultsFolder, green: Compact) -> PoreClosure | None:
    """The study's pore-closure point, written to pore_closure.csv and the manifest.

    ``measures.pore_closure``: "bisection" locates both events by bisection on exact topology
    of the isotropically grown green compact (:func:`~voxsinter.pore_closure`, V_V^S bracket
    2 x :data:`PORE_CLOSURE_VV_TOL`); "path" reads them off the study's own steps
    (:func:`~voxsinter.pore_closure_path`, bracketed by the steps); "auto" is "bisection" for
    the isotropic model (the same states the study walks through) and "path" otherwise (LPR,
    mass-conserving shrinkage) and "none" without ``measures.topology``; "none" skips it.
    "path" needs ``measures.topology``.
    """
    scene = folder.scene
    how = scene["measures"]["pore_closure"]
    if how == "auto":
        how = "bisection" if scene["sintering"]["model"] == "isotropic" else "path"
        if not scene["measures"]["topology"]:
            how = "none"
    if how == "none" or (how == "path" and not scene["measures"]["topology"]):
        return None
    with folder.timer("pore_closure"):
        if how == "bisection":
            pc = pore_closure(
                green,
                vv_tol=PORE_CLOSURE_VV_TOL,
                rng=folder.seeds["spheres"],
            )
        else:
            pc = pore_closure_path(folder.table.rows)
    ResultsTable([pc.as_row()]).to_csv(folder.out / "pore_closure.csv")
    folder.manifest["pore_closure"] = json_row(pc.as_row())
    return pc
