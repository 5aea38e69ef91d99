"""Green compacts by sequential deposition with a potential-function Monte Carlo (MODEL.md 2).

``pack`` draws log-normal radii, sizes them so the n particles overfill the box, and deposits
them one at a time (numba kernels in :mod:`voxsinter.packing._kernels`); ``packing_stats`` reports
green density in the RVE, mean overlap, mean coordination and the particle count in the RVE.
"""

from __future__ import annotations

import json
import math
import numbers
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from voxsinter.core.compact import Compact
from voxsinter.core.npz import json_default, read_json, read_npz, write_npz
from voxsinter.core.progress import progress_bar
from voxsinter.core.sizes import lognormal_radii
from voxsinter.core.validation import as_float, as_int, as_rng, as_window
from voxsinter.packing import _kernels as _k

__all__ = ["PackingStats", "pack", "packing_stats"]

#: Default sum of ball volumes / box volume the drawn radii are sized for. Sequential deposition
#: reaches about 0.55-0.62 (more with more overlap), so 0.68 makes the heap reach the lid with a
#: margin; a heap that still stops short triggers a repack with larger radii (see ``pack``).
DEFAULT_FILL = 0.68

# Particles deposited per kernel call. numba's generator is reseeded at the start of every chunk
# (see _chunk_seed), so the packing depends on this number; a checkpoint records it.
_CHUNK = 2000
CHECKPOINT_FORMAT = "voxsinter.pack_checkpoint"
CHECKPOINT_VERSION = 1
# Pilot packings used to calibrate the penalty C for ``mean_overlap=``.
_PILOT_N = 1500
_CALIBRATION_TOL = 0.05
_CALIBRATION_ITER = 10
# Repacks of the real packing with C corrected when it misses mean_overlap by more than 10%.
_MAX_CORRECTIONS = 2
_CORRECTION_TOL = 0.10
# Repacks with radii grown by _GROW when the heap does not reach the lid everywhere.
_MAX_REFILLS = 4
_GROW = 1.04
# ... and by this much when the radii were sized from a pilot packing's density (already close)
_GROW_SIZED = 1.02
# Solid the n balls hold, relative to the density a pilot packing reached (overfill margin).
_FILL_MARGIN = 1.10


@dataclass(frozen=True, slots=True)
class PackingStats:
    """Statistics of a green compact.

    Attributes
    ----------
    density : float
        Green density: solid volume fraction of the union of the spheres inside the RVE.
    density_err : float
        Its standard error (0 when exact).
    density_method : str
        How it was obtained: "exact" or "qmc" (:func:`voxsinter.sphere_measures`) or "lattice"
        (the private fallback: a regular lattice of points in the RVE).
    mean_overlap : float
        Mean over overlapping pairs of (R_i + R_j - CDIST) / min(R_i, R_j), whole box; 0 when no
        pair overlaps.
    coordination : float
        Mean number of overlapping partners of the spheres whose centre lies in the RVE (the RVE
        keeps the walls' and the lid's low coordination out); 0 when no centre lies in it.
    n_in_rve : int
        Number of sphere centres inside the RVE.
    n : int
        Number of spheres in the compact.
    """

    density: float
    density_err: float
    density_method: str
    mean_overlap: float
    coordination: float
    n_in_rve: int
    n: int


def _mean_overlap(compact: Compact) -> float:
    """Mean over overlapping pairs of (R_i + R_j - CDIST) / min(R_i, R_j); 0 with no overlap.

    Examples
    --------
    >>> c = Compact([[0.5, 0.6, 0.6], [0.69, 0.6, 0.6]], [0.1, 0.1])
    >>> round(_mean_overlap(c), 12)
    0.1
    """
    from scipy.spatial import cKDTree

    if compact.n < 2:
        return 0.0
    x, r = compact.centers, compact.radii
    pairs = cKDTree(x).query_pairs(2.0 * r.max(), output_type="ndarray")
    if len(pairs) == 0:
        return 0.0
    i, j = pairs[:, 0], pairs[:, 1]
    gap = r[i] + r[j] - np.linalg.norm(x[j] - x[i], axis=1)
    ov = gap[gap > 0] / np.minimum(r[i], r[j])[gap > 0]
    return float(ov.mean()) if ov.size else 0.0


def _as_box(box) -> np.ndarray:
    if isinstance(box, numbers.Real) and not isinstance(box, bool):
        side = as_float(box, "box", min_value=0.0, min_inclusive=False)
        return np.array([[0.0, 0.0, 0.0], [side, side, side]])
    return as_window(box, "box")


def _chunk_seed(seed: int, k: int) -> int:
    """Seed of numba's generator for chunk k of a deposition seeded with ``seed``.

    Reseeding per chunk (rather than once) makes the generator's state at a chunk boundary a
    function of (seed, k) alone: numba cannot hand its Mersenne Twister state back to Python, so
    this is what lets a checkpoint taken between chunks resume bit for bit.
    """
    return int(np.random.SeedSequence([int(seed), int(k)]).generate_state(1, np.uint32)[0])


def _grid(radii, box):
    """(lo, hi, h, nc, rmax) of the deposition's cell grid (cells >= 2 R_max on every axis)."""
    lo, hi = box[0].copy(), box[1].copy()
    rmax = float(radii.max())
    nc = np.maximum(np.floor((hi - lo) / (2.0 * rmax)).astype(np.int64), 1)
    return lo, hi, (hi - lo) / nc, nc, rmax


def _deposit(
    radii,
    box,
    *,
    penalty,
    exponent,
    max_rejections,
    step0,
    shrink,
    min_step,
    seed,
    progress=False,
    trace_k=-1,
    trace_len=0,
    desc="packing",
    state=None,
    on_chunk=None,
):
    """Run the kernels on radii already in deposition order.

    ``state`` (the arrays an ``on_chunk`` call was given) continues a deposition from the chunk
    it had reached; ``on_chunk(state)`` is called after every chunk with the whole state.

    Returns (centers (n, 3), placed (n,) bool, full (bool: some particle was skipped at the lid
    and the heap reaches the lid everywhere, see _heap_reaches_lid), trace).
    """
    n = len(radii)
    lo, hi, h, nc, rmax = _grid(radii, box)
    if state is None:
        state = {
            "start": 0,
            "centers": np.zeros((n, 3)),
            "placed": np.zeros(n, dtype=np.bool_),
            "head": np.full(int(np.prod(nc)), -1, dtype=np.int64),
            "nxt": np.full(n, -1, dtype=np.int64),
            "colmax": np.full(int(nc[0] * nc[1]), -1, dtype=np.int64),
        }
    centers, placed = state["centers"], state["placed"]
    cand = np.empty(n, dtype=np.int64)  # a list of placed spheres can never be longer
    trace = np.full(trace_len, np.nan)
    first = int(state["start"])
    with progress_bar(total=n, desc=desc, enabled=progress, unit="particle") as bar:
        bar.update(first)
        for start in range(first, n, _CHUNK):
            stop = min(n, start + _CHUNK)
            _k.seed(_chunk_seed(seed, start // _CHUNK))
            status = _k.pack_chunk(
                start,
                stop,
                radii,
                centers,
                placed,
                lo,
                hi,
                float(penalty),
                float(exponent),
                int(max_rejections),
                float(step0),
                float(shrink),
                float(min_step),
                state["head"],
                state["nxt"],
                state["colmax"],
                h,
                nc,
                rmax,
                cand,
                int(trace_k),
                trace,
            )
            if status != 0:  # pragma: no cover - buffers are sized so this cannot happen
                raise RuntimeError(f"packing kernel failed with status {status}")
            bar.update(stop - start)
            state["start"] = stop
            if on_chunk is not None:
                on_chunk(state)
    full = bool(placed.sum() < n) and _heap_reaches_lid(
        centers[placed], radii[placed], lo, hi, h, nc, rmax
    )
    return centers, placed, full, trace


def _heap_reaches_lid(centers, radii, lo, hi, h, nc, rmax) -> bool:
    """True when every 3 x 3 block of grid columns holds a sphere whose top is within 2 R_max
    (one cell height) of the lid: no region of the heap stopped short of it."""
    if len(radii) == 0:
        return False
    ix = np.clip(((centers[:, 0] - lo[0]) / h[0]).astype(np.int64), 0, nc[0] - 1)
    iy = np.clip(((centers[:, 1] - lo[1]) / h[1]).astype(np.int64), 0, nc[1] - 1)
    top = np.full((nc[0] + 2, nc[1] + 2), -np.inf)
    np.maximum.at(top, (ix + 1, iy + 1), centers[:, 2] + radii)
    block = top[1:-1, 1:-1].copy()
    for dx in (0, 1, 2):
        for dy in (0, 1, 2):
            np.maximum(block, top[dx : dx + nc[0], dy : dy + nc[1]], out=block)
    return bool(np.all(block >= hi[2] - 2.0 * rmax))


def _initial_penalty(median, target, exponent):
    """Force balance of a sphere resting on ~3 neighbours: C P o^(P-1) / R ~ 1/2."""
    return median / (2.0 * exponent * target ** (exponent - 1.0))


def pack(
    n,
    *,
    cv=0.24,
    mean_overlap=None,
    penalty=None,
    exponent=2.0,
    box=1.2,
    max_rejections=20,
    step0=0.5,
    shrink=0.5,
    min_step=1e-3,
    fill=DEFAULT_FILL,
    rng=None,
    progress=False,
    checkpoint=None,
    checkpoint_every=300.0,
    resume=False,
    _stop=None,
) -> Compact:
    """Pack log-normal spheres into a box by sequential deposition (MODEL.md section 2).

    Parameters
    ----------
    n : int
        Number of particles requested, >= 1. The radii are sized so that they overfill the box;
        particles that no longer fit under the lid are skipped (``info["n_placed"]``).
    cv : float
        Coefficient of variation of the radii, >= 0 (0: monosized).
    mean_overlap : float, optional
        Wanted mean overlap of the finished packing, in (0, 0.5): the penalty C is calibrated
        on pilot packings to reach it. Default (neither this nor ``penalty``): 0.005.
    penalty : float, optional
        The penalty constant C (> 0, in box length units) used as is; excludes ``mean_overlap``.
    exponent : float
        The penalty exponent P, > 0.
    box : float or (2, 3) array_like
        Container: a side L (the cube [0, L]^3) or ((x0, y0, z0), (x1, y1, z1)).
    max_rejections : int
        M: consecutive rejected trial moves before the step is shrunk, >= 1.
    step0 : float
        Initial step d0 as a fraction of the particle's radius, > 0.
    shrink : float
        f in d <- f * d, in (0, 1).
    min_step : float
        d_min as a fraction of the particle's radius, in (0, step0].
    fill : float
        Upper bound of the sum of ball volumes / box volume the n radii are sized for, in (0, 2];
        must exceed the density the packing reaches so that the heap reaches the lid. With
        ``mean_overlap`` the pilot packings measure that density and the radii are sized for 10%
        more than it (so only a few per cent of the particles are skipped at the lid).
    rng : numpy.random.Generator, int or None
        Source of randomness; the same seed gives the same packing.
    progress : bool
        Show a tqdm progress bar.
    checkpoint : str or Path, optional
        File (``.npz``) the deposition's whole state is written to, atomically, after the first
        chunk of particles that ends ``checkpoint_every`` seconds after the last write (and, in
        a study, on its first Ctrl-C). An interrupted call loses at most the work since the last
        write. The file is removed once the compact is built.
    checkpoint_every : float
        Seconds of wall time between checkpoints, >= 0 (0: after every chunk of 2,000).
    resume : bool
        Continue from ``checkpoint`` when that file exists (else start afresh). The call must
        repeat every argument of the interrupted one (a ValueError names the one that differs);
        the result is bit-identical to that of an uninterrupted call.

    Returns
    -------
    Compact
        The placed spheres in deposition order; ``info`` records every knob, the penalty C used
        (calibrated or given), the calibration history, n_requested, n_placed, the median radius,
        whether the heap reached the lid and the run times (total, calibration, deposition).

    Notes
    -----
    Particles are taken one at a time in a random order of the drawn sizes. Each starts at a
    random (x, y) (inside the side walls), falls straight down to its first contact (or the
    floor), then descends the potential

        phi_i = z_i + sum_j C * OVERLAP_ij^P,  OVERLAP_ij = (R_i + R_j - CDIST) / R_i  (> 0 only)

    by trial moves uniform in a ball of radius d, accepted only if phi_i decreases and the sphere
    stays inside the side walls and above the floor. After M consecutive rejections d <- f d; the
    descent stops when d < d_min and the particle stays for good. The lid is not a wall during the
    descent; a particle that ends above it (or whose drop position lies entirely above it) is
    skipped.

    Sizing: MODEL.md 5 says to size the radii for a density "a little below" what the packing
    reaches; that would underfill. Instead the radii are scaled so that the n balls hold
    ``fill`` (default 0.68) times the box volume, more than deposition can fit, so the heap reaches
    the lid and the RVE lies in packed material. When C is calibrated, the last pilot packing
    tells the density deposition reaches, and the radii (and C with them) are shrunk to hold 10%
    more than that: 14,301 requested particles then place about 13,900 instead of about 12,300
    (``info["radius_rescale"]``). If no particle had to be skipped, or some 3 x 3
    block of cell-grid columns (cells are 2 R_max wide) has no sphere whose top comes within
    2 R_max of the lid, the packing is redone with radii 4% larger (2% when they were sized from
    the pilot; up to 4 times; then a ValueError naming fill), C growing with the radii; the
    repacks are listed in
    ``info["refills"]``.

    Calibration (``mean_overlap=``): the mean overlap scales like C^(-1/(P-1)). Pilot packings of
    min(n, 1500) particles in a box shrunk to hold them at the same radii (so the geometry per
    particle is the same) are run with secant steps on log C, starting from the force balance
    C = R_median / (2 P o^(P-1)), until the pilot is within 5% of the target; the real packing then
    uses that C. Should the real packing still miss by more than 10%, C is corrected by the force
    balance's slope, C <- C (achieved / target)^(P-1), and the packing redone (at most twice,
    listed in ``info["corrections"]``). The achieved value is ``info["mean_overlap"]``.

    Neighbour search is local: placed spheres sit in a cell grid of cells >= 2 R_max wide, each
    column of cells keeps its highest occupied layer, so both the drop (a column search from the
    local heap height down) and the descent's neighbour list cost the same per particle at any
    n. The whole deposition runs in numba (``voxsinter.packing._kernels``), in chunks of 2,000
    particles; numba's own Mersenne Twister is reseeded at the start of every chunk from a seed
    drawn from ``rng`` and the chunk's index (so a checkpoint between chunks resumes exactly):
    the same seed gives the same packing on any machine.

    Examples
    --------
    >>> c = pack(300, cv=0.24, mean_overlap=0.05, rng=0)
    >>> c.info["n_requested"], c.n == c.info["n_placed"], c.info["heap_full"]
    (300, True, True)
    >>> bool(np.all(c.centers - c.radii[:, None] >= c.box[0]))
    True
    """
    t_start = time.perf_counter()
    n = as_int(n, "n", min_value=1)
    cv = as_float(cv, "cv", min_value=0.0)
    if mean_overlap is not None and penalty is not None:
        raise ValueError("give either mean_overlap or penalty, not both")
    if penalty is not None:
        penalty = as_float(penalty, "penalty", min_value=0.0, min_inclusive=False)
    elif mean_overlap is None:
        mean_overlap = 0.005
    if mean_overlap is not None:
        mean_overlap = as_float(
            mean_overlap,
            "mean_overlap",
            min_value=0.0,
            max_value=0.5,
            min_inclusive=False,
            max_inclusive=False,
        )
    exponent = as_float(exponent, "exponent", min_value=0.0, min_inclusive=False)
    box = _as_box(box)
    max_rejections = as_int(max_rejections, "max_rejections", min_value=1)
    step0 = as_float(step0, "step0", min_value=0.0, min_inclusive=False)
    shrink = as_float(
        shrink, "shrink", min_value=0.0, max_value=1.0, min_inclusive=False, max_inclusive=False
    )
    min_step = as_float(min_step, "min_step", min_value=0.0, max_value=step0, min_inclusive=False)
    fill = as_float(fill, "fill", min_value=0.0, max_value=2.0, min_inclusive=False)
    gen = as_rng(rng)

    unit = lognormal_radii(n, median=1.0, cv=cv, rng=gen)
    order = gen.permutation(n)
    seeds = gen.integers(0, 2**31 - 1, size=2 + _CALIBRATION_ITER)
    size = box[1] - box[0]
    vbox = float(np.prod(size))
    scale = (fill * vbox / (4.0 / 3.0 * math.pi * np.sum(unit**3))) ** (1.0 / 3.0)
    radii = unit[order] * scale
    if 2.0 * radii.max() > size.min():
        raise ValueError(
            f"box is smaller than the largest particle: {n} particles sized to fill it give a "
            f"diameter {2 * radii.max():.4g} > box side {size.min():.4g}; ask for more "
            "particles or a larger box"
        )
    knobs = dict(
        exponent=exponent,
        max_rejections=max_rejections,
        step0=step0,
        shrink=shrink,
        min_step=min_step,
    )

    every = as_float(checkpoint_every, "checkpoint_every", min_value=0.0)
    ckpt = None
    if checkpoint is not None:
        request = dict(
            n=n, cv=cv, mean_overlap=mean_overlap, penalty=penalty, box=box, fill=fill,
            seeds=seeds, chunk=_CHUNK, **knobs,
        )  # fmt: skip
        ckpt = _PackCheckpoint(checkpoint, every, request, _stop)
    saved = ckpt.load() if ckpt is not None and resume else None

    t_cal = time.perf_counter()
    if saved is None:
        calibration = []
        rescale = 1.0
        if mean_overlap is not None:
            penalty = _calibrate(radii, box, mean_overlap, knobs, seeds[2:], calibration, progress)
            # The pilot shows what density deposition reaches: shrink the radii so that the n
            # balls hold only _FILL_MARGIN more than that, so few particles are skipped at the lid
            # (the refill loop below grows them again should the heap fall short).
            reached = fill * calibration[-1]["placed_volume"]
            if reached * _FILL_MARGIN < fill:
                rescale = (reached * _FILL_MARGIN / fill) ** (1.0 / 3.0)
                radii, scale, penalty = radii * rescale, scale * rescale, penalty * rescale
                fill = reached * _FILL_MARGIN
        outer = dict(
            penalty=penalty, fill=fill, scale=scale, rescale=rescale, calibration=calibration,
            refills=[], corrections=[], attempt=0,
        )  # fmt: skip
        state = None
    else:
        outer, radii, state = saved
    t_dep = time.perf_counter()

    def on_chunk(dep_state):
        if ckpt is not None:
            ckpt.after_chunk(outer, radii, dep_state)

    # refills: the heap fell short of the lid, repack with larger radii; corrections: the pilot's
    # C missed on the real packing, one force-balance step on log C and repack
    while True:
        centers, placed, full, _ = _deposit(
            radii, box, penalty=outer["penalty"], seed=int(seeds[0]), progress=progress,
            state=state, on_chunk=on_chunk, **knobs,
        )  # fmt: skip
        state = None
        if not full:
            outer["refills"].append(
                {"fill": outer["fill"], "penalty": outer["penalty"], "n_placed": int(placed.sum())}
            )
            if outer["attempt"] == _MAX_REFILLS:
                raise ValueError(
                    f"fill is too small: the heap did not reach the lid of the box after "
                    f"{_MAX_REFILLS} repacks with larger radii (last fill {outer['fill']:.3g}); "
                    "pass a larger fill="
                )
            outer["attempt"] += 1
            grow = _GROW_SIZED if outer["rescale"] != 1.0 else _GROW
            radii = radii * grow
            outer["fill"] *= grow**3
            outer["penalty"] *= grow  # C scales with the radius for the same overlap
            outer["scale"] *= grow
            if 2.0 * radii.max() > size.min():
                raise ValueError("box is smaller than the largest particle after growing the radii")
            continue
        achieved = _mean_overlap_arrays(centers[placed], radii[placed])
        if (
            mean_overlap is None
            or len(outer["corrections"]) == _MAX_CORRECTIONS
            or abs(achieved / mean_overlap - 1.0) <= _CORRECTION_TOL
            or not achieved > 0
        ):
            break
        outer["corrections"].append({"penalty": outer["penalty"], "mean_overlap": achieved})
        outer["penalty"] *= (achieved / mean_overlap) ** max(exponent - 1.0, 0.25)
        outer["attempt"] = 0
    penalty, fill, scale = outer["penalty"], outer["fill"], outer["scale"]
    rescale, calibration = outer["rescale"], outer["calibration"]
    refills, corrections = outer["refills"], outer["corrections"]
    compact = Compact(centers[placed], radii[placed], box=box)
    compact.info.update(
        method="sequential deposition, potential-function Monte Carlo (MODEL.md 2)",
        n_requested=n,
        n_placed=int(placed.sum()),
        n_skipped=int(n - placed.sum()),
        cv=cv,
        median_radius=float(scale),
        fill=fill,
        radius_rescale=rescale,
        heap_full=full,
        refills=refills,
        corrections=corrections,
        penalty=float(penalty),
        mean_overlap_target=mean_overlap,
        mean_overlap=achieved,
        calibration=calibration,
        kernel_seed=int(seeds[0]),
        seconds=time.perf_counter() - t_start,
        seconds_calibration=t_dep - t_cal,
        seconds_deposition=time.perf_counter() - t_dep,
        resumed=saved is not None,
        **knobs,
    )
    if ckpt is not None:
        ckpt.remove()
    return compact


class _PackCheckpoint:
    """The checkpoint file of one :func:`pack` call: what the call was, where it had got to."""

    def __init__(self, path, every, request, stop):
        self.path = Path(path)
        self.every = every
        self.request = json.loads(json.dumps(request, default=json_default))
        self.stop = stop  # an object with is_set() (a study's Ctrl-C flag) or None
        self.last_save = time.monotonic()

    def after_chunk(self, outer, radii, state):
        """Save when due; on a pending stop request save and raise KeyboardInterrupt."""
        stopping = self.stop is not None and self.stop.is_set()
        if stopping or time.monotonic() - self.last_save >= self.every:
            self.save(outer, radii, state)
        if stopping:
            raise KeyboardInterrupt

    def save(self, outer, radii, state):
        meta = {"request": self.request, "outer": outer, "start": int(state["start"])}
        arrays = {k: state[k] for k in ("centers", "placed", "head", "nxt", "colmax")}
        write_npz(
            self.path,
            CHECKPOINT_FORMAT,
            CHECKPOINT_VERSION,
            meta=json.dumps(meta, default=json_default),
            radii=radii,
            **arrays,
        )
        self.last_save = time.monotonic()

    def load(self):
        """(outer, radii, deposition state) saved in the file, or None when there is no file."""
        if not self.path.exists():
            return None
        arr = read_npz(self.path, CHECKPOINT_FORMAT, CHECKPOINT_VERSION, "packing checkpoint")
        try:
            meta = read_json(self.path, arr.pop("meta"), "packing checkpoint")
            theirs, outer, start = meta["request"], meta["outer"], int(meta["start"])
            radii = np.ascontiguousarray(arr["radii"], dtype=np.float64)
            state = {"centers": np.ascontiguousarray(arr["centers"], dtype=np.float64)}
            for k in ("head", "nxt", "colmax"):
                state[k] = np.ascontiguousarray(arr[k], dtype=np.int64)
            state["placed"] = np.ascontiguousarray(arr["placed"], dtype=np.bool_)
        except KeyError as exc:
            raise ValueError(
                f"{self.path} is not a readable voxsinter packing checkpoint file: {exc}"
            ) from None
        for k, mine in self.request.items():
            if theirs.get(k) != mine:
                said = (
                    "rng (another random stream)"
                    if k == "seeds"
                    else (f"{k} ({theirs.get(k)!r}; this call: {mine!r})")
                )
                raise ValueError(
                    f"checkpoint {self.path} was written by a pack() call with another {said}; "
                    "give the same arguments to resume"
                )
        # the kernels index these arrays unchecked: their sizes must be the grid's
        n, box = int(theirs["n"]), np.asarray(theirs["box"], dtype=np.float64)
        ok = radii.shape == (n,) and bool(np.all(radii > 0)) and 0 <= start <= n
        if ok:
            nc = _grid(radii, box)[3]
            ok = (
                state["centers"].shape == (n, 3)
                and state["placed"].shape == (n,)
                and state["nxt"].shape == (n,)
                and state["head"].shape == (int(np.prod(nc)),)
                and state["colmax"].shape == (int(nc[0] * nc[1]),)
                and (start % int(theirs["chunk"]) == 0 or start == n)
            )
        if not ok:
            raise ValueError(
                f"{self.path} is not a readable voxsinter packing checkpoint file (its arrays do "
                "not fit the packing it names)"
            )
        state["start"] = start
        return outer, radii, state

    def remove(self):
        self.path.unlink(missing_ok=True)


def _mean_overlap_arrays(centers, radii) -> float:
    if len(radii) < 2:
        return 0.0
    return _mean_overlap(Compact(centers, radii, box=_bounding(centers, radii)))


def _bounding(centers, radii):
    lo = (centers - radii[:, None]).min(axis=0)
    hi = (centers + radii[:, None]).max(axis=0)
    return np.array([lo, hi])


def _calibrate(radii, box, target, knobs, seeds, history, progress) -> float:
    """Secant iteration on log C until a pilot packing's mean overlap is within 5% of target."""
    n = len(radii)
    p = knobs["exponent"]
    if n > _PILOT_N:
        pilot = radii[:_PILOT_N]  # radii are in random order: a fair sample
        shrinkage = (np.sum(pilot**3) / np.sum(radii**3)) ** (1.0 / 3.0)
        lo = box[0]
        pbox = np.array([lo, lo + (box[1] - box[0]) * shrinkage])
        if 2.0 * pilot.max() > (pbox[1] - pbox[0]).min():
            pilot, pbox = radii, box
    else:
        pilot, pbox = radii, box
    median = float(np.median(radii))
    logc = math.log(_initial_penalty(median, target, p))
    slope = -1.0 / max(p - 1.0, 0.25)  # d log(overlap) / d log C of the force balance
    prev = None
    best = None
    for it in range(_CALIBRATION_ITER):
        c = math.exp(logc)
        centers, placed, _, _ = _deposit(
            pilot,
            pbox,
            penalty=c,
            seed=int(seeds[it]),
            progress=progress,
            desc=f"calibrating C ({it + 1})",
            **knobs,
        )
        mo = _mean_overlap_arrays(centers[placed], pilot[placed])
        history.append(
            {
                "penalty": c,
                "mean_overlap": mo,
                "n": int(placed.sum()),
                "placed_volume": float(np.sum(pilot[placed] ** 3) / np.sum(pilot**3)),
            }
        )
        if not mo > 0:
            logc -= 2.0  # no overlap at all: much softer
            continue
        err = math.log(mo / target)
        if best is None or abs(err) < abs(best[1]):
            best = (logc, err)
        if abs(mo / target - 1.0) <= _CALIBRATION_TOL:
            return c
        if prev is not None and prev[0] != logc and prev[1] != err:
            s = (err - prev[1]) / (logc - prev[0])
            # keep the measured slope within a sane band around the force balance's
            if slope * 3.0 <= s <= slope / 3.0:
                slope = s
        prev = (logc, err)
        logc -= err / slope
    return math.exp(best[0])


def _lattice_density(compact: Compact, points_per_axis: int = 100):
    """Fraction of a regular lattice of points in the RVE inside at least one sphere."""
    rve = compact.rve
    size = rve[1] - rve[0]
    m = points_per_axis
    hx = size / m
    inside = np.zeros((m, m, m), dtype=bool)  # axes (x, y, z): only a count is returned
    ax = [rve[0][a] + (np.arange(m) + 0.5) * hx[a] for a in range(3)]
    near = compact.meets(rve)
    for c, r in zip(compact.centers[near], compact.radii[near]):
        sl, coords = [], []
        for a in range(3):
            i0 = max(0, int(np.ceil((c[a] - r - rve[0][a]) / hx[a] - 0.5)))
            i1 = min(m, int(np.floor((c[a] + r - rve[0][a]) / hx[a] - 0.5)) + 1)
            sl.append(slice(i0, i1))
            coords.append(ax[a][i0:i1] - c[a])
        if any(s.start >= s.stop for s in sl):
            continue
        d2 = (
            coords[0][:, None, None] ** 2
            + coords[1][None, :, None] ** 2
            + coords[2][None, None, :] ** 2
        )
        inside[sl[0], sl[1], sl[2]] |= d2 < r * r
    npts = m**3
    p = float(inside.sum()) / npts
    err = math.sqrt(max(p * (1.0 - p), 0.0) / npts)
    return p, err


def _density(compact: Compact):
    """(density, err, method): exact or qmc sphere measures when available, else a lattice."""
    try:
        from voxsinter.measure.spheres.sampling import sphere_measures
    except ImportError:
        sphere_measures = None
    if sphere_measures is not None:
        for method in ("exact", "qmc"):
            try:
                m = sphere_measures(compact, method=method)
            except (ValueError, NotImplementedError):
                continue
            if np.isfinite(m.vv) and np.isfinite(m.vv_err):
                return float(m.vv), float(m.vv_err), method
    p, err = _lattice_density(compact)
    return p, err, "lattice"


def packing_stats(compact: Compact) -> PackingStats:
    """Green density in the RVE, mean overlap, mean coordination and particles in the RVE.

    Parameters
    ----------
    compact : Compact

    Returns
    -------
    PackingStats

    Notes
    -----
    density = |RVE ∩ union of balls| / |RVE|, from :func:`voxsinter.sphere_measures` with
    method "exact" when available, else "qmc", else the fraction of a regular 100^3 lattice of
    points (cell centres) in the RVE that lie inside some sphere ("lattice"; its reported error
    is the binomial sqrt(p (1 - p) / 10^6), a conservative figure for a lattice).
    mean overlap = mean over pairs with CDIST < R_i + R_j of (R_i + R_j - CDIST) / min(R_i, R_j).
    coordination = mean over spheres with centre in the RVE of their number of overlapping
    partners.

    Examples
    --------
    >>> from voxsinter.core.reference import simple_cubic
    >>> s = packing_stats(simple_cubic(0.55))
    >>> s.n_in_rve, round(s.mean_overlap, 6), s.coordination
    (1, 0.181818, 3.0)
    """
    if not isinstance(compact, Compact):
        raise TypeError(f"compact must be a Compact, got {type(compact).__name__}")
    density, err, method = _density(compact)
    mo = _mean_overlap(compact)
    x, r = compact.centers, compact.radii
    rve = compact.rve
    in_rve = np.all((x >= rve[0]) & (x < rve[1]), axis=1) if compact.n else np.zeros(0, bool)
    coordination = 0.0
    if in_rve.any() and compact.n > 1:
        from scipy.spatial import cKDTree

        pairs = cKDTree(x).query_pairs(2.0 * r.max(), output_type="ndarray")
        if len(pairs):
            i, j = pairs[:, 0], pairs[:, 1]
            touch = np.linalg.norm(x[j] - x[i], axis=1) < r[i] + r[j]
            deg = np.bincount(i[touch], minlength=compact.n) + np.bincount(
                j[touch], minlength=compact.n
            )
            coordination = float(deg[in_rve].mean())
    return PackingStats(
        density=float(density),
        density_err=float(err),
        density_method=method,
        mean_overlap=mo,
        coordination=coordination,
        n_in_rve=int(in_rve.sum()),
        n=compact.n,
    )
