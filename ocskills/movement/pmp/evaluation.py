r"""Exact and batched evaluation of time-varying affine policies on affine systems.

Both movement primitives of the via-point task are time-varying affine state feedback laws on
a linear system: the PMP's ``u_t = k_t + K_t x_t`` (eq. (8.5)) and a DMP tracked by the PD law,
``u_t = k_pos (y_t - q_t) + k_vel (yd_t - qd_t)``, i.e. ``K_t = -[k_pos, k_vel]``,
``k_t = k_pos y_t + k_vel yd_t``. With additive Gaussian control noise (the applied control is
``u_t + eps_t``, ``eps_t ~ N(0, diag(sigma^2))``) the state stays Gaussian,

.. math:: \mu_{t+1} = (A_t + B_t K_t) \mu_t + B_t k_t + c_t, \qquad
          \Sigma_{t+1} = (A_t + B_t K_t) \Sigma_t (A_t + B_t K_t)^T
          + B_t \operatorname{diag}(\sigma^2) B_t^T,

and the expected value of a diagonal quadratic cost ``sum_t (x_t - g_t)^T W_t (x_t - g_t) +
u_t^T H_t u_t`` (charged on the applied control; e.g. a
:class:`~ocskills.movement.pmp.viapoint_cost.ViaPointCost`) is exact:

.. math:: E[C] = \sum_t \big[(\mu_t - g_t)^T W_t (\mu_t - g_t) + tr(W_t \Sigma_t)\big]
          + \sum_t \big[\bar u_t^T H_t \bar u_t + tr(H_t (K_t \Sigma_t K_t^T
          + \operatorname{diag}(\sigma^2)))\big], \quad \bar u_t = k_t + K_t \mu_t .

:func:`simulate_affine_policy` runs many noisy roll-outs of the same law side by side (one
vectorized step per time step, the arithmetic of :func:`~ocskills.core.rollout.simulate` with
the law, without its per-step checks), without control limits.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.shapes import FloatArray, broadcast_vector, check_array
from ocskills.movement.pmp.evaluation_kernel import (
    affine_rollouts,
    expected_quadratic_cost,
    rollout_quadratic_costs,
)


def _check_dynamics(
    A: ArrayLike, B: ArrayLike, c: ArrayLike | None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    Aa = check_array("A", A, ndim=3)
    T, n_x = Aa.shape[0], Aa.shape[1]
    Aa = check_array("A", Aa, (T, n_x, n_x))
    Ba = check_array("B", B, (T, n_x, None))
    ca = np.zeros((T, n_x)) if c is None else check_array("c", c, (T, n_x))
    return Aa, Ba, ca


def _check_law(K: ArrayLike, k: ArrayLike, B: FloatArray) -> tuple[FloatArray, FloatArray]:
    T, n_x, n_u = B.shape
    return check_array("K", K, (T, n_u, n_x)), check_array("k", k, (T, n_u))


def _check_noise(noise: ArrayLike, B: FloatArray) -> FloatArray:
    T, n_u = B.shape[0], B.shape[2]
    eps = check_array("noise", noise, ndim=3)
    if eps.shape[1:] != (T, n_u):
        raise ShapeError("noise", (None, T, n_u), eps.shape)
    return eps


def _check_std(control_std: ArrayLike, n_u: int) -> FloatArray:
    """``control_std`` as a checked (n_u,) array: finite, ``>= 0``, a scalar or one per control."""
    std = broadcast_vector("control_std", control_std, n_u)
    if np.any(std < 0):
        raise ConfigError(f"control_std must be >= 0, got {control_std!r}")
    return std


def _check_system(
    A: ArrayLike, B: ArrayLike, c: ArrayLike | None, K: ArrayLike, k: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    Aa, Ba, ca = _check_dynamics(A, B, c)
    return (Aa, Ba, ca, *_check_law(K, k, Ba))


def _check_weights(
    state_weights: ArrayLike, x_ref: ArrayLike, control_weights: ArrayLike, T: int, n_x: int,
    n_u: int,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``W``, ``G`` (T + 1, n_x) and ``H`` (T, n_u) of a diagonal quadratic cost, checked."""
    return (check_array("state_weights", state_weights, (T + 1, n_x)),
            check_array("x_ref", x_ref, (T + 1, n_x)),
            check_array("control_weights", control_weights, (T, n_u)))


def _contiguous(*arrays: FloatArray) -> list[FloatArray]:
    """C-contiguous float64 views (copies only where needed) for the kernels."""
    return [np.ascontiguousarray(a, dtype=np.float64) for a in arrays]


def affine_policy_moments(
    A: ArrayLike,
    B: ArrayLike,
    c: ArrayLike | None,
    K: ArrayLike,
    k: ArrayLike,
    x0: ArrayLike,
    control_std: ArrayLike = 0.0,
) -> tuple[FloatArray, FloatArray]:
    """State means (T + 1, n_x) and covariances (T + 1, n_x, n_x) of the law under noise.

    Parameters
    ----------
    A, B, c : array_like, shapes (T, n_x, n_x), (T, n_x, n_u), (T, n_x) or None
        ``x_{t+1} = A_t x_t + B_t u_t + c_t``.
    K, k : array_like, shapes (T, n_u, n_x), (T, n_u)
        The law ``u_t = k_t + K_t x_t``.
    x0 : array_like, shape (n_x,)
        Deterministic initial state.
    control_std : float or array_like, shape (n_u,)
        Standard deviation of the additive control noise.
    """
    Aa, Ba, ca, Ka, ka = _check_system(A, B, c, K, k)
    n_u = Ba.shape[2]
    std = _check_std(control_std, n_u)
    return _moments(Aa, Ba, ca, Ka, ka, check_array("x0", x0, (ca.shape[1],)), std)


def _moments(Aa: FloatArray, Ba: FloatArray, ca: FloatArray, Ka: FloatArray, ka: FloatArray,
             x0: FloatArray, std: FloatArray) -> tuple[FloatArray, FloatArray]:
    """:func:`affine_policy_moments` of checked arrays, ``std`` (n_u,)."""
    T, n_x = ca.shape
    Su = np.diag(std**2)
    mu = np.zeros((T + 1, n_x))
    S = np.zeros((T + 1, n_x, n_x))
    mu[0] = x0
    # the per-step products that do not depend on the state, for all steps at once (the same
    # BLAS calls per step as inside the loop)
    F = Aa + Ba @ Ka
    Bk = (Ba @ ka[:, :, None])[:, :, 0]
    BSB = Ba @ Su @ np.swapaxes(Ba, 1, 2)
    for t in range(T):
        mu[t + 1] = F[t] @ mu[t] + Bk[t] + ca[t]
        S[t + 1] = F[t] @ S[t] @ F[t].T + BSB[t]
    return mu, S


def expected_affine_policy_cost(
    A: ArrayLike,
    B: ArrayLike,
    c: ArrayLike | None,
    K: ArrayLike,
    k: ArrayLike,
    x0: ArrayLike,
    state_weights: ArrayLike,
    x_ref: ArrayLike,
    control_weights: ArrayLike, control_std: ArrayLike = 0.0, compiled: bool = True,
) -> float:
    """Exact expected cost of the law (module docstring) for diagonal quadratic weights.

    Parameters
    ----------
    A, B, c, K, k, x0, control_std
        As in :func:`affine_policy_moments`.
    state_weights, x_ref : array_like, shape (T + 1, n_x)
        Diagonals of ``W_t`` and references ``g_t`` (e.g. ``ViaPointCost.state_weights``,
        ``ViaPointCost.x_ref``).
    control_weights : array_like, shape (T, n_u)
        Diagonals of ``H_t``.
    compiled : bool
        Evaluate with the numba kernel
        (:func:`~ocskills.movement.pmp.evaluation_kernel.expected_quadratic_cost`, the default;
        equal to round-off) or with the numpy reference path.
    """
    Aa, Ba, ca, Ka, ka = _check_system(A, B, c, K, k)
    T, n_x = ca.shape
    n_u = Ba.shape[2]
    W, G, H = _check_weights(state_weights, x_ref, control_weights, T, n_x, n_u)
    std = _check_std(control_std, n_u)
    x0a = check_array("x0", x0, (n_x,))
    if compiled:
        return float(expected_quadratic_cost(*_contiguous(Aa, Ba, ca, Ka, ka, x0a, W, G, H),
                                             np.ascontiguousarray(std**2)))
    mu, S = _moments(Aa, Ba, ca, Ka, ka, x0a, std)
    var_x = np.einsum("tii->ti", S)
    state = np.sum(W * ((mu - G) ** 2 + var_x))
    u_mean = ka + np.einsum("tux,tx->tu", Ka, mu[:-1])
    var_u = np.einsum("tux,txy,tuy->tu", Ka, S[:-1], Ka) + std**2
    return float(state + np.sum(H * (u_mean**2 + var_u)))


def simulate_affine_policy(
    A: ArrayLike,
    B: ArrayLike,
    c: ArrayLike | None,
    K: ArrayLike,
    k: ArrayLike,
    x0: ArrayLike,
    noise: ArrayLike,
    compiled: bool = True,
) -> tuple[FloatArray, FloatArray]:
    """Batched noisy roll-outs: ``u_t = k_t + K_t x_t + eps_t`` applied, no limits.

    Parameters
    ----------
    A, B, c, K, k, x0
        As in :func:`affine_policy_moments`.
    noise : array_like, shape (n, T, n_u)
        Control noise ``eps`` of each roll-out (zeros for noise-free roll-outs).
    compiled : bool
        Run the numba kernel (:func:`~ocskills.movement.pmp.evaluation_kernel.affine_rollouts`,
        the default; equal to round-off) or the numpy reference loop.

    Returns
    -------
    X : ndarray, shape (n, T + 1, n_x)
    U : ndarray, shape (n, T, n_u)
        Applied controls (including the noise).
    """
    Aa, Ba, ca, Ka, ka = _check_system(A, B, c, K, k)
    T, n_x = ca.shape
    n_u = Ba.shape[2]
    eps = _check_noise(noise, Ba)
    n = eps.shape[0]
    X = np.empty((n, T + 1, n_x))
    U = np.empty((n, T, n_u))
    x0a = check_array("x0", x0, (n_x,))
    if compiled:
        affine_rollouts(*_contiguous(Aa, Ba, ca, Ka, ka, x0a, eps), X, U)
        return X, U
    X[:, 0] = x0a
    # the operations of core.rollout.simulate with the affine law, in its order (no clipping)
    for t in range(T):
        U[:, t] = (ka[t] + X[:, t] @ Ka[t].T) + eps[:, t]
        X[:, t + 1] = X[:, t] @ Aa[t].T + U[:, t] @ Ba[t].T + ca[t]
    return X, U


def affine_policy_rollout_costs(
    A: ArrayLike,
    B: ArrayLike,
    c: ArrayLike | None,
    K: ArrayLike,
    k: ArrayLike,
    x0: ArrayLike,
    noise: ArrayLike,
    state_weights: ArrayLike,
    x_ref: ArrayLike,
    control_weights: ArrayLike,
    compiled: bool = True,
) -> tuple[FloatArray, FloatArray]:
    """Costs (n,) and states (n, T + 1, n_x) of noisy roll-outs of the law.

    The cost of each roll-out of :func:`simulate_affine_policy` is
    ``sum_t (x_t - g_t)^T W_t (x_t - g_t) + sum_t u_t^T H_t u_t`` with the applied controls;
    arguments as in :func:`simulate_affine_policy` and :func:`expected_affine_policy_cost`.
    ``compiled`` runs both the roll-outs and the sums as numba kernels (default), else numpy.
    """
    X, U = simulate_affine_policy(A, B, c, K, k, x0, noise, compiled)
    W, G, H = _check_weights(state_weights, x_ref, control_weights, U.shape[1], X.shape[2],
                             U.shape[2])
    if compiled:
        return rollout_quadratic_costs(X, U, *_contiguous(W, G, H)), X
    costs = np.sum(W * (X - G) ** 2, axis=(1, 2)) + np.sum(H * U**2, axis=(1, 2))
    return np.asarray(costs), X


class AffineLawEvaluator:
    """One affine system and diagonal quadratic cost, checked once, to evaluate many laws.

    The compiled paths of :func:`simulate_affine_policy`, :func:`affine_policy_rollout_costs`
    and :func:`expected_affine_policy_cost` (the same kernels, the same results), with the
    system, ``x0`` and the weights validated and made contiguous here; each call checks only
    the law ``K`` (T, n_u, n_x), ``k`` (T, n_u) and the noise. Arguments as in
    :func:`expected_affine_policy_cost`.
    """

    def __init__(self, A: ArrayLike, B: ArrayLike, c: ArrayLike | None, x0: ArrayLike,
                 state_weights: ArrayLike, x_ref: ArrayLike, control_weights: ArrayLike) -> None:
        Aa, Ba, ca = _check_dynamics(A, B, c)
        T, n_x, n_u = Ba.shape
        W, G, H = _check_weights(state_weights, x_ref, control_weights, T, n_x, n_u)
        self.A, self.B, self.c, self.x0, self.W, self.G, self.H = _contiguous(
            Aa, Ba, ca, check_array("x0", x0, (n_x,)), W, G, H)

    def rollouts(self, K: ArrayLike, k: ArrayLike,
                 noise: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``X`` (n, T + 1, n_x) and applied ``U`` (n, T, n_u) of roll-outs with ``noise``."""
        Ka, ka = _contiguous(*_check_law(K, k, self.B))
        eps = np.ascontiguousarray(_check_noise(noise, self.B))
        n, (T, n_x, n_u) = eps.shape[0], self.B.shape
        X, U = np.empty((n, T + 1, n_x)), np.empty((n, T, n_u))
        affine_rollouts(self.A, self.B, self.c, Ka, ka, self.x0, eps, X, U)
        return X, U

    def rollout_costs(self, K: ArrayLike, k: ArrayLike,
                      noise: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Costs (n,) and states (n, T + 1, n_x) of roll-outs with ``noise`` (n, T, n_u)."""
        X, U = self.rollouts(K, k, noise)
        return rollout_quadratic_costs(X, U, self.W, self.G, self.H), X

    def expected_cost(self, K: ArrayLike, k: ArrayLike, control_std: ArrayLike = 0.0) -> float:
        """Exact ``E[C]`` of the law under control noise of standard deviation ``control_std``."""
        Ka, ka = _contiguous(*_check_law(K, k, self.B))
        std = _check_std(control_std, self.B.shape[2])
        return float(expected_quadratic_cost(self.A, self.B, self.c, Ka, ka, self.x0, self.W,
                                             self.G, self.H, np.ascontiguousarray(std**2)))
