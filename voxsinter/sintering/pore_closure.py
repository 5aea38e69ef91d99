"""Where the pores close under isotropic sintering, by bisection on exact topology (model.md §13).

Isotropic sintering (:func:`voxsinter.sinter_isotropic`, centres fixed, radii times s) makes the
void shrink monotonically, so each topological event is crossed once. Two are located by
bisection on the scale s, each step measured exactly (:func:`voxsinter.sphere_topology`):

* pore closure: the V_V^S at which the closed porosity in the RVE reaches half the porosity;
* void spanning: the V_V^S at which the void inside the RVE stops connecting opposite faces
  along every axis.

:func:`pore_closure_path` reads the same two events off any path of measured states (a
study's rows with the ``topology_*`` columns: LPR, agglomerated, isotropic), bracketed by the
steps either side of each crossing.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from itertools import pairwise
from typing import Any

import numpy as np

from voxsinter.core.compact import Compact
from voxsinter.core.validation import as_float, as_int
from voxsinter.measure.spheres.exact import exact_measures
from voxsinter.measure.spheres.topology import sphere_topology
from voxsinter.sintering.isotropic import sinter_isotropic

__all__ = ["PoreClosure", "pore_closure", "pore_closure_path"]


@dataclass(frozen=True, slots=True)
class PoreClosure:
    """The V_V^S of two pore events under isotropic sintering.

    Attributes
    ----------
    vv_closed_half : float or None
        V_V^S (RVE, exact) at which the closed porosity reaches half the porosity; None if it
        is not reached below ``vv_max``.
    porosity_closed_half : float or None
        The porosity 1 - V_V^S there.
    vv_stop_spanning : float or None
        V_V^S at which the void in the RVE stops spanning it along every axis; None if it
        still spans at ``vv_max``.
    porosity_stop_spanning : float or None
        The porosity there.
    vv_tol : float
        Half-width of the final bracket in V_V^S of both events (bisection); for a path, the
        larger of the two brackets' half-widths (NaN if neither event is bracketed).
    evaluations : int
        Exact topologies computed (bisection) or states read (path).
    closed_half_bracket, stop_spanning_bracket : (float, float) or None
        The V_V^S of the states either side of each event (the event lies between them); None
        if the event is not reached.
    method : {"bisection", "path"}
        How the events were located.
    """

    vv_closed_half: float | None
    porosity_closed_half: float | None
    vv_stop_spanning: float | None
    porosity_stop_spanning: float | None
    vv_tol: float
    evaluations: int
    closed_half_bracket: tuple[float, float] | None = None
    stop_spanning_bracket: tuple[float, float] | None = None
    method: str = "bisection"

    def as_row(self) -> dict[str, float | str]:
        """The events as one flat row (NaN where an event is not reached)."""
        row: dict[str, float | str] = {"method": self.method}
        for name, vv, br in (
            ("closed_half", self.vv_closed_half, self.closed_half_bracket),
            ("stop_spanning", self.vv_stop_spanning, self.stop_spanning_bracket),
        ):
            row[f"vv_{name}"] = math.nan if vv is None else vv
            row[f"vv_{name}_low"] = math.nan if br is None else br[0]
            row[f"vv_{name}_high"] = math.nan if br is None else br[1]
        row["evaluations"] = float(self.evaluations)
        return row


def pore_closure(
    compact: Compact,
    /,
    *,
    vv_max: float = 0.995,
    vv_tol: float = 1e-3,
    n_points: int = 2**16,
    max_iter: int = 40,
    rng: int | np.random.Generator | None = None,
) -> PoreClosure:
    """V_V^S at pore closure (closed porosity = porosity / 2) and at the end of void spanning.

    Parameters
    ----------
    compact : Compact
        The green compact; it is sintered isotropically (radii times s, centres fixed).
    vv_max : float
        Densest state searched (in (green V_V^S, 1)).
    vv_tol : float
        Bisection stops when the bracket is narrower than 2 vv_tol in V_V^S.
    n_points : int
        Monte Carlo points for the closed porosity of each state.
    max_iter : int
        Bisection steps at most per event.
    rng : int, Generator or None
        Seed of the closed-pore Monte Carlo points (one seed for every bisection state).

    Returns
    -------
    PoreClosure

    Notes
    -----
    The closed-porosity criterion uses the Monte Carlo closed porosity (its standard error is
    ~1e-4 of the porosity with the default points), so the located V_V^S carries that noise
    besides the bracket half-width.

    Examples
    --------
    >>> import voxsinter as vs
    >>> sc = vs.simple_cubic(0.55)  # one cell; a box with room for the growing spheres
    >>> c = vs.Compact(sc.centers, sc.radii, box=((-1, -1, -1), (2, 2, 2)), rve=sc.rve)
    >>> pc = vs.pore_closure(c, vv_tol=2e-3)  # the channels close at R = sqrt(2) / 2
    >>> abs(pc.vv_stop_spanning - vs.simple_cubic_measures(0.5**0.5 - 1e-16).vv) < 2e-3
    True
    """
    if not isinstance(compact, Compact):
        raise TypeError(f"compact must be a voxsinter.Compact, got {type(compact).__name__}")
    vv_max = as_float(vv_max, "vv_max", min_value=0.0, max_value=1.0, max_inclusive=False)
    vv_tol = as_float(vv_tol, "vv_tol", min_value=0.0, min_inclusive=False)
    n_points = as_int(n_points, "n_points", min_value=1)
    max_iter = as_int(max_iter, "max_iter", min_value=1)
    vv0 = float(exact_measures(compact).vv)
    if vv_max <= vv0:
        raise ValueError(f"vv_max must exceed the green V_V^S {vv0:.6g}, got {vv_max}")
    s_hi = float(sinter_isotropic(compact, vv=[vv_max])[0].info["sintering"]["scale"])
    cache: dict[float, tuple[float, bool, bool]] = {}
    # one seed for every state: the bisection compares states, not point sets
    seed = int(np.random.default_rng(rng).integers(2**63))

    def state(s: float) -> tuple[float, bool, bool]:
        if s not in cache:
            c = compact if s == 1.0 else sinter_isotropic(compact, scale=[s])[0]
            t = sphere_topology(c, n_points=n_points, rng=seed)
            vv = 1.0 - t.porosity
            half = t.porosity <= 0.0 or t.closed_porosity >= 0.5 * t.porosity
            cache[s] = (vv, half, any(t.spans or ()))
        return cache[s]

    def bisect(flag) -> tuple[float | None, tuple[float, float] | None]:
        lo, hi = 1.0, s_hi
        if flag(state(lo)):
            return state(lo)[0], (state(lo)[0], state(lo)[0])
        if not flag(state(hi)):
            return None, None
        for _ in range(max_iter):
            if state(hi)[0] - state(lo)[0] <= 2.0 * vv_tol:
                break
            mid = 0.5 * (lo + hi)
            if flag(state(mid)):
                hi = mid
            else:
                lo = mid
        return 0.5 * (state(lo)[0] + state(hi)[0]), (state(lo)[0], state(hi)[0])

    vv_half, br_half = bisect(lambda st: st[1])
    vv_span, br_span = bisect(lambda st: not st[2])
    for v in (vv_half, vv_span):
        if v is not None and not math.isfinite(v):  # pragma: no cover
            raise RuntimeError("pore closure bisection produced a non-finite V_V^S")
    return PoreClosure(
        vv_closed_half=vv_half,
        porosity_closed_half=None if vv_half is None else 1.0 - vv_half,
        vv_stop_spanning=vv_span,
        porosity_stop_spanning=None if vv_span is None else 1.0 - vv_span,
        vv_tol=vv_tol,
        evaluations=len(cache),
        closed_half_bracket=br_half,
        stop_spanning_bracket=br_span,
    )


_PATH_COLUMNS = ("topology_porosity", "topology_closed_porosity")


def pore_closure_path(rows: Iterable[Mapping[str, Any]]) -> PoreClosure:
    """The two pore events of :func:`pore_closure` read off a path of measured states.

    Parameters
    ----------
    rows : ResultsTable or sequence of dict
        The states in the order of the path (a study's rows, green first), with the columns
        ``topology_porosity``, ``topology_closed_porosity`` and ``topology_spans_x/y/z``
        (``measures.topology``). Rows without them (NaN) are skipped.

    Returns
    -------
    PoreClosure
        ``method="path"``. Pore closure: the first pair of states with the closed fraction
        f = closed porosity / porosity below and at or above 1/2; its V_V^S is interpolated
        linearly in f between them. Void spanning: the first state whose void spans the RVE
        along no axis, after one that spans along some; its V_V^S is the midpoint of the two.
        The brackets are the two states' V_V^S (1 - porosity, exact): the event lies between
        them when f and the spanning change once between the steps; the steps' spacing is the
        resolution of the estimate.

    Raises
    ------
    ValueError
        No row carries the topology columns.

    Examples
    --------
    >>> rows = [dict(topology_porosity=p, topology_closed_porosity=c, topology_spans_x=s,
    ...              topology_spans_y=s, topology_spans_z=s)
    ...         for p, c, s in ((0.2, 0.0, 1), (0.1, 0.02, 1), (0.04, 0.03, 0))]
    >>> pc = pore_closure_path(rows)
    >>> round(pc.vv_closed_half, 6), pc.closed_half_bracket, pc.stop_spanning_bracket
    (0.932727, (0.9, 0.96), (0.9, 0.96))
    """
    states = []
    for r in rows:
        vals = [float(r.get(c, math.nan)) for c in _PATH_COLUMNS]
        spans = [float(r.get(f"topology_spans_{ax}", math.nan)) for ax in "xyz"]
        if all(math.isfinite(v) for v in vals + spans):
            p, closed = vals
            f = 1.0 if p <= 0.0 else closed / p
            states.append((1.0 - p, f, any(v > 0.5 for v in spans)))
    if not states:
        raise ValueError(
            "rows must carry topology_porosity, topology_closed_porosity and topology_spans_x/y/z"
            " (a study with measures.topology = true)"
        )
    vv_half = br_half = vv_span = br_span = None
    for (v0, f0, s0), (v1, f1, s1) in pairwise(states):
        if vv_half is None and f0 < 0.5 <= f1:
            vv_half, br_half = v0 + (0.5 - f0) / (f1 - f0) * (v1 - v0), (v0, v1)
        if vv_span is None and s0 and not s1:
            vv_span, br_span = 0.5 * (v0 + v1), (v0, v1)
    if states[0][1] >= 0.5:
        vv_half, br_half = states[0][0], (states[0][0], states[0][0])
    if not states[0][2]:
        vv_span, br_span = states[0][0], (states[0][0], states[0][0])
    widths = [0.5 * (b[1] - b[0]) for b in (br_half, br_span) if b is not None]
    return PoreClosure(
        vv_closed_half=vv_half,
        porosity_closed_half=None if vv_half is None else 1.0 - vv_half,
        vv_stop_spanning=vv_span,
        porosity_stop_spanning=None if vv_span is None else 1.0 - vv_span,
        vv_tol=max(widths) if widths else math.nan,
        evaluations=len(states),
        closed_half_bracket=br_half,
        stop_spanning_bracket=br_span,
        method="path",
    )
