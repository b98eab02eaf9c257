r"""The gradient ascent of eqs. (7.8)-(7.9) between two refreshes as a numba kernel.

Each step is :func:`~ocskills.learn.value.activations.activation_step` applied to
:func:`~ocskills.learn.value.activations.activation_gradient`,

.. math:: e_i = \frac{\sum_j w_{ij} u_j - \eta}{\sum_j w_{ij}}, \qquad
          g_k = \frac{A_k}{Z} - 2\lambda \sum_i w_{ik} e_i, \qquad
          u \leftarrow \operatorname{clip}\Big(u + \frac{\Delta}{\max_k |g'_k|}\, g', 0, 1\Big),

on the kernel's CSR arrays. The sums run in the order of scipy's ``csr_matvec`` (``W u``)
and ``csc_matvec`` on the transposed arrays (``W^T e``), and the scalar operations are those of
the numpy code, in its order and without contraction, so the activations are the same bit for
bit (the hot path of the activation optimization: about ``N_opt`` small sparse products per
fit, each otherwise a dozen numpy and scipy calls).
"""

from __future__ import annotations

import numpy as np

from ocskills.core.numba_cache import njit
from ocskills.core.types import FloatArray


@njit(cache=True, nogil=True)
def ascent_steps(u: FloatArray, indptr: np.ndarray, indices: np.ndarray, data: FloatArray,
                 advantages: FloatArray, z: float, rowsum: FloatArray, eta: float,
                 two_lam: float, max_step: float, projected: bool, n_steps: int) -> FloatArray:
    """``n_steps`` ascent steps from ``u`` (N,) on the kernel ``W`` given by its CSR arrays.

    ``two_lam`` is ``2 lambda``; ``projected`` selects the step rule ``"projected"`` (else
    ``"raw"``). Returns the new activations (``u`` is not changed).
    """
    n = u.shape[0]
    cur = u.copy()
    err = np.empty(n)
    back = np.empty(n)
    g = np.empty(n)
    for _ in range(n_steps):
        for i in range(n):
            s = 0.0
            for jj in range(indptr[i], indptr[i + 1]):
                s += data[jj] * cur[indices[jj]]
            err[i] = (s - eta) / rowsum[i]
        back[:] = 0.0
        for j in range(n):
            for jj in range(indptr[j], indptr[j + 1]):
                back[indices[jj]] += data[jj] * err[j]
        g_max = 0.0
        for k in range(n):
            gk = advantages[k] / z - two_lam * back[k]
            if projected and ((cur[k] <= 0.0 and gk < 0.0) or (cur[k] >= 1.0 and gk > 0.0)):
                gk = 0.0
            g[k] = gk
            g_max = max(g_max, abs(gk))
        scale = max_step / g_max if g_max != 0.0 else 0.0
        for k in range(n):
            v = cur[k] + scale * g[k] if g_max != 0.0 else cur[k]
            cur[k] = min(max(v, 0.0), 1.0)
    return cur
