"""The public names of voxsinter, each with the module that defines it: the one list.

``voxsinter/__init__.py`` hands this file to ``lazy_loader.attach_stub``, which builds the lazy
namespace (``__all__``, ``__getattr__``, ``__dir__``) from these imports, and IDEs and type
checkers read it as the package's stub. A new public name is one new line here.
"""

__version__: str
__all__: list[str]

from .core.compact import (
    Compact as Compact,
)
from .core.contacts import Contacts as Contacts
from .core.contacts import find_contacts as find_contacts
from .core.errors import LPRBoundaryWarning as LPRBoundaryWarning
from .core.errors import LPRSolveError as LPRSolveError
from .core.errors import LPRSolverWarning as LPRSolverWarning
from .core.errors import SceneError as SceneError
from .core.errors import TargetNotReached as TargetNotReached
from .core.errors import TripleOverlapWarning as TripleOverlapWarning
from .core.errors import UnderResolvedWarning as UnderResolvedWarning
from .core.geometry import PairGeometry as PairGeometry
from .core.geometry import own_volumes as own_volumes
from .core.geometry import pair_geometry as pair_geometry
from .core.measures import (
    Measures as Measures,
)
from .core.reference import simple_cubic as simple_cubic
from .core.reference import simple_cubic_measures as simple_cubic_measures
from .core.results import (
    ResultsTable as ResultsTable,
)
from .core.sizes import fit_lognormal as fit_lognormal
from .core.sizes import lognormal_radii as lognormal_radii
from .core.statistics import paired_differences as paired_differences
from .core.statistics import summarize_realizations as summarize_realizations
from .measure.image.chunked import read_zarr as read_zarr
from .measure.image.chunked import write_zarr as write_zarr
from .measure.image.io import ImageData as ImageData
from .measure.image.io import from_porespy as from_porespy
from .measure.image.io import read_image as read_image
from .measure.image.io import read_micrograph as read_micrograph
from .measure.image.io import read_tiff as read_tiff
from .measure.image.io import to_porespy as to_porespy
from .measure.image.io import write_tiff as write_tiff
from .measure.image.maps import SafCaMap as SafCaMap
from .measure.image.maps import saf_ca_map as saf_ca_map
from .measure.image.maps import saf_ca_maps as saf_ca_maps
from .measure.image.peak_path import PeakPath as PeakPath
from .measure.image.peak_path import peak_path as peak_path
from .measure.image.render import voxel_spacing as voxel_spacing
from .measure.image.render import voxelize as voxelize
from .measure.image.resolution import ResolvedMeasures as ResolvedMeasures
from .measure.image.resolution import coarsen as coarsen
from .measure.image.resolution import extrapolate_measures as extrapolate_measures
from .measure.image.resolution import resolve_levels as resolve_levels
from .measure.image.sections import grid_shape as grid_shape
from .measure.image.sections import pixels_per_radius as pixels_per_radius
from .measure.image.sections import render_section as render_section
from .measure.image.segment import Segmentation as Segmentation
from .measure.image.segment import image_kind as image_kind
from .measure.image.segment import segment as segment
from .measure.image.stereology import image_measures as image_measures
from .measure.image.stereology import resolved_measures as resolved_measures
from .measure.image.stereology import section_measures as section_measures
from .measure.image.stereology import voxel_measures as voxel_measures
from .measure.image.tessellation import CellTable as CellTable
from .measure.image.tessellation import tessellate as tessellate
from .measure.image.tessellation_sections import tessellate_sections as tessellate_sections
from .measure.image.topology import DisectorEstimate as DisectorEstimate
from .measure.image.topology import ImageTopology as ImageTopology
from .measure.image.topology import SectionTopology as SectionTopology
from .measure.image.topology import disector_connectivity as disector_connectivity
from .measure.image.topology import image_topology as image_topology
from .measure.image.topology import section_topology as section_topology
from .measure.image.units import (
    parse_length as parse_length,
)
from .measure.spheres.sampling import (
    sphere_measures as sphere_measures,
)
from .measure.spheres.topology import SphereTopology as SphereTopology
from .measure.spheres.topology import sphere_topology as sphere_topology
from .measure.spheres.topology import void_spanning as void_spanning
from .packing.agglomerate import (
    agglomerate as agglomerate,
)
from .packing.deposition import (
    pack as pack,
)
from .packing.stats import PackingStats as PackingStats
from .packing.stats import packing_stats as packing_stats
from .sintering.curve import DensificationCurve as DensificationCurve
from .sintering.curve import densification_curve as densification_curve
from .sintering.isotropic import (
    sinter_isotropic as sinter_isotropic,
)
from .sintering.lpr import LPRRun as LPRRun
from .sintering.lpr import LPRState as LPRState
from .sintering.lpr import lpr_velocities as lpr_velocities
from .sintering.lpr import sinter_lpr as sinter_lpr
from .sintering.pore_closure import PoreClosure as PoreClosure
from .sintering.pore_closure import pore_closure as pore_closure
from .sintering.pore_closure import pore_closure_path as pore_closure_path
from .sintering.run import SinterState as SinterState
from .sintering.run import sinter as sinter
from .workflow.ensemble import EnsembleResult as EnsembleResult
from .workflow.ensemble import realization_seeds as realization_seeds
from .workflow.ensemble import run_ensemble as run_ensemble
from .workflow.image_study import ImageResult as ImageResult
from .workflow.image_study import SeriesResult as SeriesResult
from .workflow.image_study import compare_study as compare_study
from .workflow.image_study import measure_file as measure_file
from .workflow.image_study import measure_series as measure_series
from .workflow.scene import (
    load_scene as load_scene,
)
from .workflow.study import StudyResult as StudyResult
from .workflow.study import run_scene as run_scene
