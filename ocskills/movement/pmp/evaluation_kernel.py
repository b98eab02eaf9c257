r"""Compiled (numba) evaluation of a time-varying affine law on an affine system.

The per-candidate hot path of a policy search on a linear task (ch. 8.3.1): for one law
``u_t = k_t + K_t x_t`` on ``x_{t+1} = A_t x_t + B_t u_t + c_t`` and a diagonal quadratic cost
``sum_t (x_t - g_t)^T W_t (x_t - g_t) + u_t^T H_t u_t``,

- :func:`affine_rollouts`: ``n`` roll-outs with additive control noise ``eps`` (applied control
  ``u_t + eps_t``), and :func:`rollout_quadratic_costs`: the cost of each;
- :func:`expected_quadratic_cost`: the exact expected cost by moment propagation,
  ``mu_{t+1} = F_t mu_t + B_t k_t + c_t``, ``Sigma_{t+1} = F_t Sigma_t F_t^T + B_t diag(sigma^2)
  B_t^T`` with ``F_t = A_t + B_t K_t``, and
  ``E[C] = sum_t (mu_t - g_t)^T W_t (mu_t - g_t) + tr(W_t Sigma_t)
  + sum_t ubar_t^T H_t ubar_t + tr(H_t (K_t Sigma_t K_t^T + diag(sigma^2)))``.

They compute what :func:`~ocskills.movement.pmp.evaluation.simulate_affine_policy` and
:func:`~ocskills.movement.pmp.evaluation.expected_affine_policy_cost` compute (the reference
path, kept and compared in the tests) with the products and sums as plain loops in index order,
so the results agree with numpy's BLAS products and pairwise sums to round-off, not bit for
bit. Inputs are checked float64 arrays (the callers check shapes once).
"""

from __future__ import annotations

import numpy as np

from ocskills.core.numba_cache import njit
from ocskills.core.types import FloatArray


@njit(cache=True, nogil=True)
def affine_rollouts(A: FloatArray, B: FloatArray, c: FloatArray, K: FloatArray, k: FloatArray,
                    x0: FloatArray, eps: FloatArray, X: FloatArray, U: FloatArray) -> None:
    """States ``X`` (n, T + 1, n_x) and applied controls ``U`` (n, T, n_u) of ``n`` roll-outs.

    Parameters
    ----------
    A, B, c : ndarray, shapes (T, n_x, n_x), (T, n_x, n_u), (T, n_x)
        The affine system.
    K, k : ndarray, shapes (T, n_u, n_x), (T, n_u)
        The law; the applied control is ``u_t = (k_t + K_t x_t) + eps_t``.
    x0 : ndarray, shape (n_x,)
        Initial state of every roll-out.
    eps : ndarray, shape (n, T, n_u)
        Additive control noise of each roll-out.
    X, U : ndarray
        Outputs.
    """
    n, T, n_u = eps.shape
    n_x = x0.shape[0]
    for r in range(n):
        for i in range(n_x):
            X[r, 0, i] = x0[i]
        for t in range(T):
            for j in range(n_u):
                s = 0.0
                for i in range(n_x):
                    s += X[r, t, i] * K[t, j, i]
                U[r, t, j] = (k[t, j] + s) + eps[r, t, j]
            for i in range(n_x):
                sa = 0.0
                for m in range(n_x):
                    sa += X[r, t, m] * A[t, i, m]
                sb = 0.0
                for j in range(n_u):
                    sb += U[r, t, j] * B[t, i, j]
                X[r, t + 1, i] = (sa + sb) + c[t, i]


@njit(cache=True, nogil=True)
def rollout_quadratic_costs(X: FloatArray, U: FloatArray, W: FloatArray, G: FloatArray,
                            H: FloatArray) -> FloatArray:
    """Costs (n,) of roll-outs ``X`` (n, T + 1, n_x), ``U`` (n, T, n_u).

    ``W``, ``G`` (T + 1, n_x) are the diagonal state weights and references, ``H`` (T, n_u) the
    diagonal control weights: ``sum_t (x_t - g_t)^T W_t (x_t - g_t) + sum_t u_t^T H_t u_t``.
    """
    n = X.shape[0]
    costs = np.empty(n)
    for r in range(n):
        state = 0.0
        for t in range(X.shape[1]):
            for i in range(X.shape[2]):
                state += W[t, i] * (X[r, t, i] - G[t, i]) ** 2
        control = 0.0
        for t in range(U.shape[1]):
            for j in range(U.shape[2]):
                control += H[t, j] * U[r, t, j] ** 2
        costs[r] = state + control
    return costs


@njit(cache=True, nogil=True)
def expected_quadratic_cost(A: FloatArray, B: FloatArray, c: FloatArray, K: FloatArray,
                            k: FloatArray, x0: FloatArray, W: FloatArray, G: FloatArray,
                            H: FloatArray, var_u: FloatArray) -> float:
    """Exact ``E[C]`` of the law under control noise of variances ``var_u`` (n_u,).

    Arrays as in :func:`affine_rollouts` and :func:`rollout_quadratic_costs`; ``x0`` is
    deterministic.
    """
    T, n_x, n_u = B.shape
    mu = x0.copy()
    S = np.zeros((n_x, n_x))
    F = np.empty((n_x, n_x))
    FS = np.empty((n_x, n_x))
    S_next = np.empty((n_x, n_x))
    mu_next = np.empty(n_x)
    state = 0.0
    control = 0.0
    for t in range(T + 1):
        for i in range(n_x):
            state += W[t, i] * ((mu[i] - G[t, i]) ** 2 + S[i, i])
        if t == T:
            break
        for j in range(n_u):  # ubar_t and the variance of the applied control
            s = 0.0
            for i in range(n_x):
                s += K[t, j, i] * mu[i]
            var = 0.0
            for i in range(n_x):
                ks = 0.0
                for m in range(n_x):
                    ks += K[t, j, m] * S[m, i]
                var += ks * K[t, j, i]
            control += H[t, j] * ((k[t, j] + s) ** 2 + (var + var_u[j]))
        for i in range(n_x):  # F_t = A_t + B_t K_t
            for m in range(n_x):
                s = 0.0
                for j in range(n_u):
                    s += B[t, i, j] * K[t, j, m]
                F[i, m] = A[t, i, m] + s
        for i in range(n_x):
            s = 0.0
            for m in range(n_x):
                s += F[i, m] * mu[m]
            bk = 0.0
            for j in range(n_u):
                bk += B[t, i, j] * k[t, j]
            mu_next[i] = (s + bk) + c[t, i]
            for m in range(n_x):
                s = 0.0
                for p in range(n_x):
                    s += F[i, p] * S[p, m]
                FS[i, m] = s
        for i in range(n_x):
            for m in range(n_x):
                s = 0.0
                for p in range(n_x):
                    s += FS[i, p] * F[m, p]
                bsb = 0.0
                for j in range(n_u):
                    bsb += B[t, i, j] * var_u[j] * B[t, m, j]
                S_next[i, m] = s + bsb
        mu[:] = mu_next
        S[:, :] = S_next
    return state + control
