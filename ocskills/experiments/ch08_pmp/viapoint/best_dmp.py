r"""The globally best DMP of the via-point task (ch. 8.3.1) within the Table 8.3 box, exactly.

The DMP (Table 8.2, any :class:`~ocskills.experiments.ch08_pmp.viapoint.core.DmpReading`) is linear
in its weights, the tracking law ``u_t = k_t + K x_t`` with ``K = -[k_pos, k_vel]`` is affine in
the desired trajectory and the point mass is linear, so the expected cost splits into

.. math:: E[C](w, k_{pos}, k_{vel}) = \underbrace{\|r_0 + R\, w\|^2}_{C_{mean}:\ \text{cost of
          the mean trajectory}} + \underbrace{C_{noise}(k_{pos}, k_{vel})}_{\sum_t tr(W_t
          \Sigma_t) + tr(H_t (K \Sigma_t K^T + \sigma^2))},

where ``r_0, R`` (residuals ``sqrt(W_t) (mu_t - g_t)``, ``sqrt(H_t) u_bar_t``) depend on the gains
only, and the covariances ``Sigma_t`` (the moment propagation of
:mod:`~ocskills.movement.pmp.evaluation`) depend on ``K`` only, not on the weights. For fixed
gains the best weights in ``[-100, 100]^10`` are a bounded linear least-squares problem (convex,
solved exactly by BVLS); the remaining two-dimensional problem over the gains box
``[0, 100]^2`` is searched on a grid and polished by L-BFGS-B. ``C_mean`` is at least the
noise-free optimum of the task (the mean of any policy is a deterministic trajectory of the same
linear system), so ``deterministic optimum + min C_noise`` bounds every DMP with constant gains
from below.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from scipy.optimize import lsq_linear, minimize

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import FloatArray
from ocskills.experiments.ch08_pmp.viapoint import core
from ocskills.movement import dmp_parameter_bounds
from ocskills.movement.dmp.affine_law import pd_affine_law

N_BASIS = core.N_BASIS


class WeightResponse(NamedTuple):
    """The DMP's desired trajectory as an affine function of the weights.

    ``y(w) = y[:, 0] + y[:, 1:] @ w`` (likewise ``yd``, ``ydd``); each array (T + 1, K + 1).
    """

    y: FloatArray
    yd: FloatArray
    ydd: FloatArray


class GlobalBestDmp(NamedTuple):
    """Result of :func:`best_dmp_global`.

    Attributes
    ----------
    theta : ndarray, shape (12,)
        ``[w_1..w_10, k_pos, k_vel]`` inside the Table 8.3 box.
    cost : float
        Its exact expected cost ``E[C]`` (moment propagation of the full law).
    mean_cost, noise_cost : float
        The two parts of ``cost`` (module docstring).
    noise_floor : float
        ``min C_noise`` over the gains box: no DMP with constant gains has less noise cost.
    floor_gains : ndarray, shape (2,)
        The gains of ``noise_floor``.
    """

    theta: FloatArray
    cost: float
    mean_cost: float
    noise_cost: float
    noise_floor: float
    floor_gains: FloatArray


def _gain_bounds() -> tuple[FloatArray, FloatArray]:
    lo, hi = dmp_parameter_bounds(1, N_BASIS)
    return lo[N_BASIS:], hi[N_BASIS:]


def weight_response(setup: core.ViaPointSetup) -> WeightResponse:
    """Desired ``y, yd, ydd`` at ``w = 0`` (column 0) and per unit weight (columns 1..K)."""
    rows = np.vstack([np.zeros(N_BASIS), np.eye(N_BASIS)])
    y, yd, ydd = (np.stack(parts, axis=1) for parts in
                  zip(*(core.dmp_desired(w, setup) for w in rows), strict=True))
    for arr in (y, yd, ydd):
        arr[:, 1:] -= arr[:, :1]
    return WeightResponse(y, yd, ydd)


def mean_cost_residual(setup: core.ViaPointSetup, response: WeightResponse, k_pos: float,
                       k_vel: float) -> tuple[FloatArray, FloatArray]:
    """``r_0`` (m,) and ``R`` (m, K): the mean trajectory's cost is ``||r_0 + R w||^2``.

    The closed loop ``mu_{t+1} = A_t mu_t + B_t u_bar_t + c_t``, ``u_bar_t = k_t - [k_pos, k_vel]
    mu_t`` is propagated for the base (``w = 0``, with ``x_0`` and ``c_t``) and for every unit
    weight (zero initial state, no ``c_t``) side by side.
    """
    T = setup.task.horizon
    ff = k_pos * response.y[:T] + k_vel * response.yd[:T]  # (T, K + 1)
    if setup.dmp.feedforward:
        ff = ff + response.ydd[:T]
    gain = -np.array([k_pos, k_vel])
    X = np.zeros((T + 1, 2, N_BASIS + 1))
    U = np.zeros((T, N_BASIS + 1))
    X[0, :, 0] = setup.x0
    for t in range(T):
        U[t] = ff[t] + gain @ X[t]
        X[t + 1] = setup.A[t] @ X[t] + setup.B[t] @ U[t][None]
        X[t + 1, :, 0] += setup.c[t]
    X[:, :, 0] -= setup.cost.x_ref
    res = np.concatenate([
        (np.sqrt(setup.cost.state_weights)[:, :, None] * X).reshape(-1, N_BASIS + 1),
        np.sqrt(setup.cost.control_weights[:, :1]) * U])
    return res[:, 0], res[:, 1:]


def noise_cost(setup: core.ViaPointSetup, k_pos: float, k_vel: float) -> float:
    """``C_noise``: expected cost under noise minus the noise-free cost of the same law."""
    zero = np.zeros(setup.task.horizon + 1)
    K, k = pd_affine_law(zero, zero, k_pos, k_vel, setup.task.horizon)
    return core.expected_cost(setup, K, k, True) - core.expected_cost(setup, K, k, False)


def best_weights(setup: core.ViaPointSetup, response: WeightResponse, k_pos: float,
                 k_vel: float) -> tuple[FloatArray, float]:
    """Weights (10,) in ``[-100, 100]`` (Table 8.3) of least ``C_mean`` for fixed gains, and it."""
    r0, R = mean_cost_residual(setup, response, k_pos, k_vel)
    lo, hi = dmp_parameter_bounds(1, N_BASIS)
    w = np.asarray(lsq_linear(R, -r0, bounds=(lo[:N_BASIS], hi[:N_BASIS]), method="bvls").x)
    return w, float(np.sum((r0 + R @ w) ** 2))


def _grid_then_polish(f: Callable[[FloatArray], float],
                      n_grid: int) -> tuple[FloatArray, float]:
    """Minimum of ``f(gains)`` over the gains box: grid search, then L-BFGS-B from the best."""
    lo, hi = _gain_bounds()
    axes = [np.linspace(lo[i], hi[i], n_grid) for i in range(2)]
    values = np.array([[f(np.array([a, b])) for b in axes[1]] for a in axes[0]])
    i, j = np.unravel_index(int(np.argmin(values)), values.shape)
    start = np.array([axes[0][i], axes[1][j]])

    def clipped(g: FloatArray) -> float:
        return float(f(np.clip(g, lo, hi)))

    res = minimize(clipped, start, method="L-BFGS-B", bounds=list(zip(lo, hi, strict=True)))
    if float(res.fun) < float(values[i, j]):
        return np.clip(np.asarray(res.x, dtype=float), lo, hi), float(res.fun)
    return start, float(values[i, j])


def best_dmp_global(setup: core.ViaPointSetup, n_grid: int = 26) -> GlobalBestDmp:
    """The lowest exact expected cost of any DMP in the Table 8.3 box (module docstring).

    Parameters
    ----------
    setup : ViaPointSetup
        The task and the DMP reading (``setup.dmp``).
    n_grid : int
        Grid points per gain (26: steps of 4 [1/s^2], [1/s]) before the L-BFGS-B polish.
    """
    if isinstance(n_grid, bool) or not isinstance(n_grid, int) or n_grid < 2:
        raise ConfigError(f"n_grid must be an integer >= 2, got {n_grid!r}")
    response = weight_response(setup)

    def profile(g: FloatArray) -> float:
        return best_weights(setup, response, float(g[0]), float(g[1]))[1] \
            + noise_cost(setup, float(g[0]), float(g[1]))

    gains, _ = _grid_then_polish(profile, n_grid)
    w, mean = best_weights(setup, response, float(gains[0]), float(gains[1]))
    theta = np.concatenate([w, gains])
    cost = core.expected_cost(setup, *core.dmp_law(setup, theta), True)
    floor_gains, floor = _grid_then_polish(
        lambda g: noise_cost(setup, float(g[0]), float(g[1])), n_grid)
    return GlobalBestDmp(theta, cost, mean, cost - mean, floor, floor_gains)
