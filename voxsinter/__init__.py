"""voxsinter: virtual powder compacts, sintering, voxel stereology and exact sphere geometry.

Public names are imported lazily (PEP 562) so that ``import voxsinter`` is fast and has no side
effects; the first use of, say, ``vs.pack`` imports :mod:`voxsinter.packing` (and numba).

Examples
--------
>>> import voxsinter as vs
>>> r = vs.lognormal_radii(1000, median=1.0, cv=0.24, rng=0)
>>> r.shape
(1000,)
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

# public name -> module that defines it
_API = {
    "lognormal_radii": "voxsinter.sizes",
    "fit_lognormal": "voxsinter.sizes",
    "Compact": "voxsinter.compact",
    "agglomerate": "voxsinter.compact",
    "pack": "voxsinter.packing",
    "packing_stats": "voxsinter.packing",
    "PackingStats": "voxsinter.packing",
    "Contacts": "voxsinter.contacts",
    "find_contacts": "voxsinter.contacts",
    "Measures": "voxsinter.measures",
    "sphere_measures": "voxsinter.spheres",
    "voxelize": "voxsinter.render",
    "image_measures": "voxsinter.stereology",
    "section_measures": "voxsinter.stereology",
    "write_tiff": "voxsinter.io",
    "read_tiff": "voxsinter.io",
    "read_micrograph": "voxsinter.io",
    "to_porespy": "voxsinter.io",
    "from_porespy": "voxsinter.io",
    "sinter_isotropic": "voxsinter.sinter.isotropic",
    "densification_curve": "voxsinter.sinter.curve",
    "DensificationCurve": "voxsinter.sinter.curve",
    "sinter_lpr": "voxsinter.sinter.lpr",
    "LPRRun": "voxsinter.sinter.lpr",
    "LPRState": "voxsinter.sinter.lpr",
    "LPRSolveError": "voxsinter.sinter.lpr",
    "lpr_velocities": "voxsinter.sinter.lpr",
    "tessellate": "voxsinter.tessellation",
    "tessellate_sections": "voxsinter.tessellation",
    "saf_ca_map": "voxsinter.tessellation",
    "peak_path": "voxsinter.tessellation",
    "CellTable": "voxsinter.tessellation",
    "PeakPath": "voxsinter.tessellation",
    "UnderResolvedWarning": "voxsinter.stereology",
    "SafCaMap": "voxsinter.tessellation",
    "write_zarr": "voxsinter.chunked",
    "read_zarr": "voxsinter.chunked",
    "load_scene": "voxsinter.scene",
    "run_scene": "voxsinter.study",
}

__all__ = sorted(_API)


def __getattr__(name: str):
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'voxsinter' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__():
    return sorted(set(globals()) | set(_API))
