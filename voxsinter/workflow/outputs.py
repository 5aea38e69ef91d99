"""The figures and views of a study: after each measured step its section figure, and once every
step is measured the Sbar_SS vs V_V^S figure, the size distribution, the SAF-CA maps with their
peak path, and the 3-D views. The measure step draws nothing; every figure is drawn here."""

from __future__ import annotations

import numpy as np

from voxsinter.core.compact import Compact
from voxsinter.measure.image.peak_path import peak_path
from voxsinter.viz import plot
from voxsinter.workflow.measure_step import MapSeries
from voxsinter.workflow.results_folder import ResultsFolder
from voxsinter.workflow.scene import curve_sources
from voxsinter.workflow.stages import Step

__all__ = ["write_final_outputs", "write_step_figures"]


def _r_over_h_range(folder: ResultsFolder, column: str) -> str | None:
    """The R/h of ``column`` as the results table recorded it: one value, or a range when the
    compact's mean radius changed; None when no row has it."""
    values = [r[column] for r in folder.table.rows if column in r]
    if not values:
        return None
    lo, hi = min(values), max(values)
    return f"{lo:.1f}" if hi - lo < 0.05 else f"{lo:.1f}-{hi:.1f}"


def write_step_figures(folder: ResultsFolder, step: Step, section: np.ndarray | None) -> None:
    """figures/section_step_NN.png: the step's mid-z voxel section with its cells
    (``outputs.figures``; nothing without a voxel section)."""
    if section is None or not folder.scene["outputs"]["figures"]:
        return
    with folder.timer("figures"):
        title = f"mid-z section, step {step.number} ({step.label})"
        fig = plot.plot_section_cells(section, title=title)
        plot.save_figure(fig, folder.out / "figures" / f"section_step_{step.number:02d}.png")


def write_final_outputs(folder: ResultsFolder, green: Compact, maps: MapSeries) -> None:
    """figures/sss_vs_vv.png, size_distribution.png, the SAF-CA map of each tessellated step
    (common bins) and peak_path.png (two maps or more), and views/ (``outputs.figures``,
    ``outputs.views``); the peak path's moves and the views' backend go to the manifest."""
    scene, timer = folder.scene, folder.timer
    outs = scene["outputs"]
    figures = folder.out / "figures"
    if outs["figures"]:
        voxels = _r_over_h_range(folder, "voxels_r_over_h")
        with timer("figures"):
            fig = plot.plot_densification(
                folder.table,
                measure=curve_sources(scene),
                title=f"{scene['scene']['name']}: grain-boundary fraction vs density"
                + (f"\n(voxels at R/h {voxels})" if voxels else ""),
            )
            plot.save_figure(fig, figures / "sss_vs_vv.png")
            plot.save_figure(
                plot.plot_size_distribution(green.radii), figures / "size_distribution.png"
            )
            if "topology_porosity" in folder.table.columns:
                plot.save_figure(
                    plot.plot_open_closed_porosity(
                        folder.table, closure=folder.manifest.get("pore_closure")
                    ),
                    figures / "porosity_open_closed.png",
                )
                plot.save_figure(
                    plot.plot_betti_numbers(folder.table), figures / "betti_numbers.png"
                )
    series = maps.maps(scene)  # on common bins
    resolution = _r_over_h_range(folder, "sections_r_over_h") or "?"
    if len(series) >= 2:
        path = peak_path(series, vv=maps.vv)
        folder.manifest["peak_path"] = [str(m) for m in path.moves]
    if outs["figures"] and series:
        with timer("figures"):
            for step, m in zip(maps.steps, series):
                title = f"SAF-CA map, step {step}, V_V {m.vv:.3f} (sections at R/h {resolution})"
                plot.save_figure(
                    plot.plot_saf_ca_map(m, title=title),
                    figures / f"saf_ca_map_step_{step:02d}.png",
                )
            if len(series) >= 2:
                title = f"peak path (sections at R/h {resolution})"
                fig = plot.plot_peak_path(path, series, title=title)
                plot.save_figure(fig, figures / "peak_path.png")
    if outs["views"]:
        from voxsinter.viz import view

        with timer("views"):
            last = folder.compacts / f"step_{folder.table.rows[-1]['step']:02d}.npz"
            final = Compact.load(last) if last.exists() else green
            notes = view.write_views(
                green,
                final,
                folder.out / "views",
                voxels=min(scene["measures"]["voxels"] or 96, 128),
            )
        folder.manifest["views"] = notes
