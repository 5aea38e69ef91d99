"""numba kernel of the LPR assembly: the three 6 x 6 blocks of every contact in one pass.

Private helper of :mod:`voxsinter.sintering._lpr_assembly` (whose docstring derives the blocks).
The numpy version built them from some twenty (m, 3, 3) temporaries and then scaled them in
three more passes; at 290,000 contacts (98,351 particles) that was 2.8 s of a 7.6 s assembly on
the shared machine (benchmarks/bench_lpr_neck.py's compact, profiled), this kernel 0.1-0.2 s.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def contact_blocks_kernel(e, dij, dji, w, mu_n, mu_t, ct, cr, si, sj):  # pragma: no cover
    """(kii, kjj, kij), each (m, 6, 6): the blocks of contact k with unknown scales si[k], sj[k].

    ``ct``, ``cr``: the neck law's twisting and rolling coefficients (zeros: point contacts);
    ``si``, ``sj``: (m, 6) scales of the unknowns of i and j (block <- s_a block s_b).
    """
    m = e.shape[0]
    kii = np.empty((m, 6, 6))
    kjj = np.empty((m, 6, 6))
    kij = np.empty((m, 6, 6))
    for k in range(m):
        a = w[k]
        n0, n1, n2 = e[k, 0], e[k, 1], e[k, 2]
        nn = ((n0 * n0, n0 * n1, n0 * n2), (n1 * n0, n1 * n1, n1 * n2), (n2 * n0, n2 * n1, n2 * n2))
        # [e]_x, the cross-product matrix
        ex = ((0.0, -n2, n1), (n2, 0.0, -n0), (-n1, n0, 0.0))
        p, q = dij[k], dji[k]
        for r in range(3):
            for c in range(3):
                ee = nn[r][c]
                pp = (1.0 if r == c else 0.0) - ee
                M = a * (mu_n * ee + mu_t * pp)
                E = a * mu_t * ex[r][c]
                P = a * mu_t * pp
                C = ct[k] * ee + cr[k] * pp
                kii[k, r, c] = M
                kii[k, r, 3 + c] = -p * E
                kii[k, 3 + r, c] = p * E
                kii[k, 3 + r, 3 + c] = p * p * P + C
                kjj[k, r, c] = M
                kjj[k, r, 3 + c] = q * E
                kjj[k, 3 + r, c] = -q * E
                kjj[k, 3 + r, 3 + c] = q * q * P + C
                kij[k, r, c] = -M
                kij[k, r, 3 + c] = -q * E
                kij[k, 3 + r, c] = -p * E
                kij[k, 3 + r, 3 + c] = p * q * P - C
        for r in range(6):
            for c in range(6):
                kii[k, r, c] *= si[k, r] * si[k, c]
                kjj[k, r, c] *= sj[k, r] * sj[k, c]
                kij[k, r, c] *= si[k, r] * sj[k, c]
    return kii, kjj, kij
