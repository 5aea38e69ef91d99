"""Densification curves: a compact sintered step by step and measured at every step.

One row per step holds how far the compact was sintered (scale factor s or linear shrinkage e),
the target and reached V_V^S, and for every requested measure source V_V^S, S_V^SS, S_V^SV and
Sbar_SS with their standard errors. The standard plot is Sbar_SS against V_V^S
(:func:`voxsinter.viz.plot.plot_densification`).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from voxsinter.core.atomic import write_text
from voxsinter.core.compact import Compact
from voxsinter.core.progress import progress_bar
from voxsinter.core.validation import as_int, as_rng, choice

__all__ = ["MEASURE_FIELDS", "DensificationCurve", "densification_curve"]

#: Per-measure columns, each prefixed with the measure name ("spheres_vv", "voxels_sss_err", ...).
MEASURE_FIELDS = (
    "vv",
    "vv_err",
    "sv_ss",
    "sv_ss_err",
    "sv_sv",
    "sv_sv_err",
    "sss",
    "sss_err",
    "method",
)

_MEASURES = ("spheres", "voxels")
_SPHERE_METHODS = ("exact", "qmc", "mc")
_DEFAULT_TOP = 0.97


@dataclass(frozen=True, slots=True)
class DensificationCurve:
    """A densification path: one row (a dict) per sintering step.

    Attributes
    ----------
    rows : list of dict
        One dict per step with the keys in ``columns``: ``step``, ``scale`` (radius growth) or
        ``shrinkage`` (mass conserving), ``target_vv`` (NaN where the step was given by scale or
        shrinkage), ``solver_vv`` (V_V^S reached by the sintering solver), ``solver_method``, and
        per measure source m: ``m_vv, m_vv_err, m_sv_ss, m_sv_ss_err, m_sv_sv, m_sv_sv_err,
        m_sss, m_sss_err, m_method``.
    columns : tuple of str
        Column names in table order.
    measures : tuple of str
        Measure sources ("spheres", "voxels").
    method : str
        Sintering model ("radius_growth" or "mass_conserving").
    compacts : tuple of Compact
        The sintered compact of every step (not compared, not shown in the repr).

    Examples
    --------
    >>> c = DensificationCurve(rows=[{"step": 0, "x": 1.5}], columns=("step", "x"),
    ...                        measures=(), method="radius_growth")
    >>> c.column("x").tolist(), len(c)
    ([1.5], 1)
    """

    rows: list
    columns: tuple
    measures: tuple
    method: str
    compacts: tuple = field(default=(), repr=False, compare=False)

    def __len__(self) -> int:
        return len(self.rows)

    def column(self, name: str) -> np.ndarray:
        """One column as an array (float64 for numbers, object for text)."""
        if name not in self.columns:
            raise ValueError(f"name must be one of {', '.join(self.columns)}; got {name!r}")
        values = [row[name] for row in self.rows]
        if all(isinstance(v, numbers.Real) and not isinstance(v, bool) for v in values):
            return np.array(values, dtype=np.float64)
        return np.array(values, dtype=object)

    def to_csv(self, path) -> Path:
        """Write the table as CSV (header line, one line per step), atomically.

        Numbers are written with full precision (``repr``); NaN as ``nan``.
        """
        path = Path(path)
        lines = [",".join(self.columns)]
        for row in self.rows:
            lines.append(",".join(_cell(row[c]) for c in self.columns))
        write_text(path, "\n".join(lines) + "\n")
        return path


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    text = str(v)
    if any(ch in text for ch in ',"\n'):
        text = '"' + text.replace('"', '""') + '"'
    return text


def _measure_spheres(c: Compact, sphere_method, n_points, rng):
    from voxsinter.measure.spheres.sampling import sphere_measures

    return sphere_measures(c, window=c.rve, method=sphere_method, n_points=n_points, rng=rng)


def _measure_voxels(c: Compact, voxel_shape, directions):
    from voxsinter.measure.image.render import voxel_spacing, voxelize
    from voxsinter.measure.image.stereology import image_measures

    labels = voxelize(c, voxel_shape, window=c.rve, labels=True)
    spacing = voxel_spacing(c.rve, labels.shape)
    return image_measures(labels, spacing=spacing, directions=directions)


def _check_available(measures) -> None:
    import importlib.util

    need = {
        "spheres": ("voxsinter.measure.spheres.sampling",),
        "voxels": ("voxsinter.measure.image.render", "voxsinter.measure.image.stereology"),
    }
    for m in measures:
        missing = [mod for mod in need[m] if importlib.util.find_spec(mod) is None]
        if missing:
            raise ValueError(
                f"measures={m!r} needs {', '.join(missing)}, which is not available in this "
                "installation; leave it out of measures"
            )


def densification_curve(
    compact,
    *,
    vv=None,
    scale=None,
    shrinkage=None,
    measures=("spheres",),
    sphere_method: str = "exact",
    voxel_shape=128,
    directions=13,
    method: str = "radius_growth",
    n_points: int = 10**6,
    tol: float = 1e-4,
    vv_method: str = "auto",
    steps: int = 20,
    rng=None,
    progress: bool = False,
) -> DensificationCurve:
    """Sinter a compact isotropically to a sequence of states and measure every one.

    Parameters
    ----------
    compact : Compact
        The green compact.
    vv, scale, shrinkage : float or (k,) array_like, optional
        Targets, as for :func:`voxsinter.sinter_isotropic` (give at most one). With none given the
        curve has ``steps`` steps: the green compact (s = 1 or e = 0) and ``steps - 1`` targets
        evenly spaced in V_V^S from the green density up to 0.97.
    measures : sequence of {"spheres", "voxels"}
        Measure sources. "spheres": :func:`voxsinter.sphere_measures` on the spheres;
        "voxels": :func:`voxsinter.voxelize` (labels) of the RVE then
        :func:`voxsinter.image_measures`.
    sphere_method : {"exact", "qmc", "mc"}
        Method of the sphere measures.
    voxel_shape : int or (nz, ny, nx)
        Voxels of the RVE image for "voxels".
    directions : {3, 13, "iur"}
        Test-line directions of the image measures.
    method : {"radius_growth", "mass_conserving"}
        Sintering model.
    n_points : int
        Point budget of the "qmc"/"mc" sphere measures.
    tol, vv_method
        Passed to :func:`voxsinter.sinter_isotropic`.
    steps : int
        Number of steps (>= 2) of the default targets (ignored when targets are given).
    rng : numpy.random.Generator, int or None
        Randomness of the "mc"/"qmc" sphere measures (one independent stream per step, spawned
        from ``rng``); the curve is deterministic given ``rng``.
    progress : bool
        Show progress bars.

    Returns
    -------
    DensificationCurve
        Rows in the order of the targets given.

    Notes
    -----
    Sbar_SS = S_V^SS / (S_V^SS + S_V^SV) with the first-order error propagated from the errors
    of S_V^SS and S_V^SV (:attr:`voxsinter.Measures.sss_err`).

    Examples
    --------
    >>> from voxsinter.core.reference import simple_cubic
    >>> curve = densification_curve(simple_cubic(0.5), scale=[1.0, 1.2])
    >>> [round(float(x), 4) for x in curve.column("spheres_sss")]
    [0.0, 0.3143]
    """
    from voxsinter.sintering.isotropic import sinter_isotropic

    if not isinstance(compact, Compact):
        raise TypeError(f"compact must be a Compact, got {type(compact).__name__}")
    if isinstance(measures, str):
        measures = (measures,)
    measures = tuple(measures)
    if not measures:
        raise ValueError("measures must name at least one of 'spheres', 'voxels'")
    for m in measures:
        choice(m, "measures", _MEASURES)
    if len(set(measures)) != len(measures):
        raise ValueError(f"measures has repeated entries: {measures}")
    sphere_method = choice(sphere_method, "sphere_method", _SPHERE_METHODS)
    method = choice(method, "method", ("radius_growth", "mass_conserving"))
    if directions not in (3, 13, "iur"):
        raise ValueError(f"directions must be one of 3, 13, 'iur'; got {directions!r}")
    n_points = as_int(n_points, "n_points", min_value=1000)
    steps = as_int(steps, "steps", min_value=2)
    _check_available(measures)
    gen = as_rng(rng)

    named = {"vv": vv, "scale": scale, "shrinkage": shrinkage}
    given = [k for k, v in named.items() if v is not None]
    if len(given) > 1:
        raise ValueError(f"give at most one of vv, scale, shrinkage; got {given}")
    if not given:
        states = _default_states(compact, method, tol, vv_method, steps, progress)
    else:
        states = sinter_isotropic(
            compact,
            **{given[0]: named[given[0]]},
            method=method,
            tol=tol,
            vv_method=vv_method,
            progress=progress,
        )

    amount = "scale" if method == "radius_growth" else "shrinkage"
    columns = ["step", amount, "target_vv", "solver_vv", "solver_method"]
    for m in measures:
        columns += [f"{m}_{f}" for f in MEASURE_FIELDS]
    streams = gen.spawn(len(states))
    rows = []
    bar = progress_bar(range(len(states)), desc="measures", enabled=progress, unit="step")
    for k in bar:
        c = states[k]
        rec = c.info["sintering"]
        target = rec.get("target_vv")
        row = {
            "step": k,
            amount: float(rec[amount]),
            "target_vv": math.nan if target is None else float(target),
            "solver_vv": float(rec["vv"]),
            "solver_method": str(rec["vv_method"]),
        }
        for m in measures:
            if m == "spheres":
                res = _measure_spheres(c, sphere_method, n_points, streams[k])
            else:
                res = _measure_voxels(c, voxel_shape, directions)
            d = res.as_dict()
            for f in MEASURE_FIELDS:
                row[f"{m}_{f}"] = d[f] if f == "method" else float(d[f])
        rows.append(row)
    return DensificationCurve(
        rows=rows,
        columns=tuple(columns),
        measures=measures,
        method=method,
        compacts=tuple(states),
    )


def _default_states(compact, method, tol, vv_method, steps, progress):
    """The green compact plus ``steps - 1`` targets evenly spaced in V_V^S up to 0.97."""
    from voxsinter.sintering.isotropic import sinter_isotropic

    key = "scale" if method == "radius_growth" else "shrinkage"
    (green,) = sinter_isotropic(
        compact, **{key: [1.0 if key == "scale" else 0.0]}, method=method, vv_method=vv_method
    )
    g = green.info["sintering"]["vv"]
    if not g < _DEFAULT_TOP - 0.01:
        raise ValueError(
            f"the compact's density {g:.4f} is already at or above {_DEFAULT_TOP}; pass vv= targets"
        )
    targets = np.linspace(g, _DEFAULT_TOP, steps)[1:]
    rest = sinter_isotropic(
        compact, vv=targets, method=method, tol=tol, vv_method=vv_method, progress=progress
    )
    return [green, *rest]
