r"""The iLQG backward pass with box control limits and the iLQG noise model, as a pure function.

Around a nominal trajectory ``(\bar x_t, \bar u_t)`` with dynamics linearized as
``dx_{t+1} = A_t dx_t + B_t du_t`` and the cost expanded as in
:class:`~ocskills.control.costs.trajectory_cost.QuadraticModel`, the local Q-function of step ``t``
has the derivatives (Tassa, Erez & Todorov 2012, eqs. (5); primes denote step ``t + 1``)

.. math::

    Q_x &= l_x + A^T V_x', \qquad Q_u = l_u + B^T V_x', \\
    Q_{xx} &= l_{xx} + A^T V_{xx}' A, \quad Q_{uu} = l_{uu} + B^T V_{xx}' B, \quad
    Q_{ux} = l_{ux} + B^T V_{xx}' A .

Levenberg-Marquardt regularization with ``mu >= 0`` uses, for the gains only,
``\tilde Q_{uu} = Q_{uu} + mu I`` (``reg_type="control"``) or ``V_{xx}' + mu I`` in place of
``V_{xx}'`` inside ``\tilde Q_{uu}`` and ``\tilde Q_{ux}`` (``reg_type="state"``, Tassa 2012
eq. (10)). Without limits ``k = -\tilde Q_{uu}^{-1} Q_u`` and ``K = -\tilde Q_{uu}^{-1}
\tilde Q_{ux}``. With limits ``lo <= \bar u + k <= hi`` the feed-forward step is the box QP
(Tassa, Mansard & Todorov 2014, eq. (9))

.. math:: k = \arg\min_{lo - \bar u \le \delta u \le hi - \bar u}
          \tfrac12 \delta u^T \tilde Q_{uu} \delta u + Q_u^T \delta u,

and the gains act on the free dimensions only: ``K_f = -\tilde Q_{uu,ff}^{-1}
\tilde Q_{ux,f}``, ``K_c = 0``. The value function follows (Tassa 2012 eq. (11))

.. math::

    V_x &= Q_x + K^T Q_{uu} k + K^T Q_u + Q_{ux}^T k, \\
    V_{xx} &= Q_{xx} + K^T Q_{uu} K + K^T Q_{ux} + Q_{ux}^T K,

with the expected cost change ``dJ(alpha) = alpha sum_t k^T Q_u + alpha^2 sum_t
\tfrac12 k^T Q_{uu} k``.

Noise (Todorov & Li 2005): ``x_{t+1} = f(x_t, u_t) + w_t + B_t (sigma_m * u_t * e_t)
+ B_t (sigma_a * e'_t)`` with ``w_t ~ N(0, W)`` and ``e, e' ~ N(0, I)``. The
control-multiplicative part adds ``E[\tfrac12 (C du + c)^T V_{xx}' (C du + c)]`` to the
Q-function, i.e. with ``w_j = sigma_{m,j}^2 (B^T V_{xx}' B)_{jj}``

.. math:: Q_u \mathrel{+}= w \odot \bar u, \qquad Q_{uu} \mathrel{+}= \operatorname{diag}(w),

while the additive parts only raise the expected cost by
``\tfrac12 tr((W + B diag(sigma_a^2) B^T) V_{xx}')`` per step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.control.ilqg.recursion import BackwardPass, backward_recursion
from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.shapes import check_array, check_bounds
from ocskills.core.types import FloatArray

REG_TYPES = ("control", "state")

__all__ = ["REG_TYPES", "BackwardPass", "NoiseModel", "backward_pass", "checked_model",
           "noise_terms"]


@dataclass(frozen=True)
class NoiseModel:
    """Process noise of iLQG (Todorov & Li 2005) in ``x_{t+1} = f(x_t, u_t) + noise``.

    Attributes
    ----------
    state_cov : ndarray, shape (n_x, n_x), optional
        Covariance ``W`` of additive state noise ``w_t``.
    control_std : ndarray, shape (n_u,), optional
        Standard deviations ``sigma_a`` [control units] of additive actuator noise
        (enters through ``B_t``).
    control_multiplicative_std : ndarray, shape (n_u,), optional
        Relative standard deviations ``sigma_m`` [-] of control-multiplicative noise
        ``u_j (1 + sigma_{m,j} e_j)``; this part changes the optimal controls and gains.
    """

    state_cov: FloatArray | None = None
    control_std: FloatArray | None = None
    control_multiplicative_std: FloatArray | None = None

    def checked(self, n_x: int, n_u: int) -> NoiseModel:
        """Validated copy for the given dimensions (raises ShapeError/ConfigError)."""
        W = None if self.state_cov is None else check_array(
            "state_cov", self.state_cov, (n_x, n_x))
        if W is not None and (
            not np.allclose(W, W.T) or np.linalg.eigvalsh(0.5 * (W + W.T)).min() < -1e-12
        ):
            raise ConfigError("state_cov must be symmetric positive semi-definite")
        sa = None if self.control_std is None else check_array(
            "control_std", self.control_std, (n_u,))
        sm = None if self.control_multiplicative_std is None else check_array(
            "control_multiplicative_std", self.control_multiplicative_std, (n_u,))
        for name, s in (("control_std", sa), ("control_multiplicative_std", sm)):
            if s is not None and np.any(s < 0):
                raise ConfigError(f"{name} must be non-negative")
        return NoiseModel(W, sa, sm)


def checked_model(model: QuadraticModel, T: int, n_x: int, n_u: int) -> QuadraticModel:
    """Float arrays of the expected shapes (ShapeError / NonFiniteError otherwise)."""
    return QuadraticModel(
        value=check_array("cost value", model.value, (T + 1,)),
        lx=check_array("cost l_x", model.lx, (T + 1, n_x)),
        lu=check_array("cost l_u", model.lu, (T, n_u)),
        lxx=check_array("cost l_xx", model.lxx, (T + 1, n_x, n_x)),
        luu=check_array("cost l_uu", model.luu, (T, n_u, n_u)),
        lux=check_array("cost l_ux", model.lux, (T, n_u, n_x)),
    )


def noise_terms(
    noise: NoiseModel | None,
) -> tuple[FloatArray | None, FloatArray | None, FloatArray | None]:
    """``(sigma_m^2, sigma_a^2, W)`` of a validated noise model (``None`` for absent parts)."""
    if noise is None:
        return None, None, None
    sig_m2 = None if noise.control_multiplicative_std is None else (
        noise.control_multiplicative_std ** 2)
    sig_a2 = None if noise.control_std is None else noise.control_std ** 2
    return sig_m2, sig_a2, noise.state_cov


def backward_pass(
    A: ArrayLike,
    B: ArrayLike,
    model: QuadraticModel,
    U: ArrayLike,
    u_low: ArrayLike | None = None,
    u_high: ArrayLike | None = None,
    mu: float = 0.0,
    reg_type: str = "control",
    k_warm: ArrayLike | None = None,
    noise: NoiseModel | None = None,
    compiled: bool = True,
) -> BackwardPass:
    """Box-constrained, regularized iLQG backward pass (equations in the module docstring).

    Parameters
    ----------
    A : array_like, shape (T, n_x, n_x)
    B : array_like, shape (T, n_x, n_u)
        Dynamics Jacobians along the nominal trajectory.
    model : QuadraticModel
        Cost derivatives along the nominal trajectory.
    U : array_like, shape (T, n_u)
        Nominal controls (for the limits and the multiplicative noise).
    u_low, u_high : array_like, shape (n_u,), optional
        Control limits (default unbounded); must contain ``U``.
    mu : float
        Regularization ``>= 0``.
    reg_type : {"control", "state"}
        Regularize ``Q_uu`` or ``V_xx'``.
    k_warm : array_like, shape (T, n_u), optional
        Warm start of the box QPs (the previous iteration's ``k``).
    noise : NoiseModel, optional
        Noise model (validated for the dimensions here).
    compiled : bool
        Run the compiled kernel (default) or the numpy reference loop (see
        :func:`~ocskills.control.ilqg.recursion.backward_recursion`).

    Returns
    -------
    BackwardPass
        On failure (``failed_step`` set), the arrays hold the steps done so far.

    Raises
    ------
    ShapeError, NonFiniteError
        An array of the wrong shape (also an ``A_t`` that is not square) or not finite.
    ConfigError
        An unknown ``reg_type``, ``mu`` negative or not finite, or a bad noise model.
    BoundsError
        ``u_low > u_high`` somewhere.

    Notes
    -----
    This function validates its inputs and calls
    :func:`~ocskills.control.ilqg.recursion.backward_recursion`, which evaluates the
    equations with preallocated buffers (the same floating-point operations as the formulas
    above; :func:`~ocskills.control.ilqg.driver.ilqg` calls it directly on arrays it has checked).
    """
    if reg_type not in REG_TYPES:
        raise ConfigError(f"reg_type must be one of {REG_TYPES}, got {reg_type!r}")
    if not (np.isfinite(mu) and mu >= 0):
        raise ConfigError(f"regularization mu must be finite and >= 0, got {mu}")
    Aa = check_array("A", A, ndim=3)
    T, n_x = Aa.shape[0], Aa.shape[1]
    if Aa.shape[2] != n_x:  # A_t maps the state to the next state: square
        raise ShapeError("A", (T, n_x, n_x), Aa.shape)
    Ba = check_array("B", B, (T, n_x, None))
    n_u = Ba.shape[2]
    Ua = check_array("U", U, (T, n_u))
    lo, hi = check_bounds(
        "control",
        np.full(n_u, -np.inf) if u_low is None else u_low,
        np.full(n_u, np.inf) if u_high is None else u_high,
    )
    if lo.shape != (n_u,):
        raise ShapeError("u_low", (n_u,), lo.shape)
    model = checked_model(model, T, n_x, n_u)
    kw = None if k_warm is None else check_array("k_warm", k_warm, (T, n_u))
    nz = None if noise is None else noise.checked(n_x, n_u)
    return backward_recursion(Aa, Ba, model, Ua, lo, hi, float(mu), reg_type, kw,
                              *noise_terms(nz), compiled=compiled)
