"""Reference structures with closed-form stereology (docs/model.md §10).

These are the yardsticks the tests and benchmarks measure every estimator against.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from voxsinter.core.compact import Compact
from voxsinter.core.measures import Measures
from voxsinter.core.validation import as_float

__all__ = ["SC_MAX_RADIUS", "simple_cubic", "simple_cubic_measures"]

#: Largest radius for which the simple-cubic closed forms hold (caps of perpendicular
#: neighbours start to intersect beyond it).
SC_MAX_RADIUS = 1.0 / math.sqrt(2.0)


def simple_cubic(radius: float) -> Compact:
    """Eight equal spheres centred on the corners of the unit cube; box and RVE = unit cube.

    Examples
    --------
    >>> simple_cubic(0.4).n
    8
    """
    radius = as_float(
        radius, "radius", min_value=0.0, max_value=0.5 * math.sqrt(3.0), min_inclusive=False
    )
    corners = np.array(list(itertools.product((0.0, 1.0), repeat=3)))
    # the box must hold the largest particle: use the smallest cube about the unit cell that does
    pad = max(0.0, radius - 0.5) * (1.0 + 1e-12)  # margin: 2R must not exceed the side by rounding
    box = np.array([[-pad] * 3, [1.0 + pad] * 3])
    return Compact(corners, np.full(8, radius), box=box, rve=((0, 0, 0), (1, 1, 1)))


def simple_cubic_measures(radius: float) -> Measures:
    """Exact V_V^S, S_V^SS and S_V^SV of :func:`simple_cubic` for R <= 1/sqrt(2).

    Notes
    -----
    The unit cell holds one sphere's worth of solid. For R <= 1/2 the spheres are apart:
    V_V = 4/3 pi R^3, S_V^SV = 4 pi R^2, S_V^SS = 0. For 1/2 < R <= 1/sqrt(2) each sphere meets
    its six face neighbours at the radical planes x, y, z = 1/2; with h = R - 1/2 the six caps
    are disjoint, so V_V = 4/3 pi R^3 - 6 pi h^2 (3R - h)/3, S_V^SV = 4 pi R^2 - 12 pi R h and
    S_V^SS = 3 pi (R^2 - 1/4) (three contact discs per cell).

    Examples
    --------
    >>> m = simple_cubic_measures(0.5)
    >>> round(m.vv, 6), round(m.sv_sv, 6), m.sv_ss
    (0.523599, 3.141593, 0.0)
    """
    r = as_float(radius, "radius", min_value=0.0, max_value=SC_MAX_RADIUS, min_inclusive=False)
    h = max(0.0, r - 0.5)
    vv = 4.0 / 3.0 * math.pi * r**3 - 6.0 * math.pi * h * h * (3.0 * r - h) / 3.0
    sv_sv = 4.0 * math.pi * r * r - 12.0 * math.pi * r * h
    sv_ss = 3.0 * math.pi * (r * r - 0.25) if r > 0.5 else 0.0
    return Measures(vv=vv, sv_ss=sv_ss, sv_sv=sv_sv, method="closed-form")
