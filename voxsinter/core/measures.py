"""The Measures result shared by sphere geometry and image stereology (docs/model.md §8)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

__all__ = ["Measures"]


@dataclass(frozen=True, slots=True)
class Measures:
    """Stereological parameters of a microstructure in a window, with standard errors.

    Attributes
    ----------
    vv : float
        Solid volume fraction V_V^S.
    sv_ss : float
        Grain-boundary (solid-solid) area per unit volume S_V^SS; NaN when the source cannot
        see grain boundaries (a bool solid image).
    sv_sv : float
        Solid-void surface area per unit volume S_V^SV.
    vv_err, sv_ss_err, sv_sv_err : float
        Standard errors (0 for exact values).
    method : str
        How the values were obtained ("mc", "qmc", "exact", "voxels-3", "voxels-13", ...).
    n_points : int
        Test points or line samples used (0 when not applicable).

    Notes
    -----
    Sbar_SS = S_V^SS / (S_V^SS + S_V^SV) and Sbar_SV = 1 - Sbar_SS; both are NaN when the solid
    has no surface at all (0/0) or S_V^SS is unknown.

    Examples
    --------
    >>> m = Measures(vv=0.6, sv_ss=1.0, sv_sv=3.0)
    >>> m.sss, m.ssv
    (0.25, 0.75)
    """

    vv: float
    sv_ss: float
    sv_sv: float
    vv_err: float = 0.0
    sv_ss_err: float = 0.0
    sv_sv_err: float = 0.0
    method: str = ""
    n_points: int = 0

    @property
    def sss(self) -> float:
        """Fractional grain-boundary area Sbar_SS = S_V^SS / (S_V^SS + S_V^SV)."""
        total = self.sv_ss + self.sv_sv
        if not total > 0:
            return math.nan
        return self.sv_ss / total

    @property
    def ssv(self) -> float:
        """Fractional free-surface area Sbar_SV = 1 - Sbar_SS."""
        return 1.0 - self.sss

    @property
    def sss_err(self) -> float:
        """Standard error of Sbar_SS by first-order propagation (errors taken independent)."""
        total = self.sv_ss + self.sv_sv
        if not total > 0:
            return math.nan
        d_ss = self.sv_sv / total**2
        d_sv = -self.sv_ss / total**2
        return math.hypot(d_ss * self.sv_ss_err, d_sv * self.sv_sv_err)

    def as_dict(self) -> dict:
        """Fields plus sss, ssv and sss_err as a plain dict (for tables)."""
        out = asdict(self)
        out.update(sss=self.sss, ssv=self.ssv, sss_err=self.sss_err)
        return out
