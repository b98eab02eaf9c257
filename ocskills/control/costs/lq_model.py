r"""Quadratic models in absolute coordinates: building them from weights, evaluating them.

A :class:`~ocskills.control.costs.trajectory_cost.QuadraticModel` expanded around ``(\bar x_t, \bar
u_t)``
is the quadratic ``l_t = v_t + l_x^T dx + l_u^T du + 1/2 dx^T l_xx dx + 1/2 du^T l_uu du
+ du^T l_ux dx`` with ``dx = x - \bar x``, ``du = u - \bar u``. These helpers build one from
weights (:func:`lq_model`), evaluate it anywhere (:func:`model_values`) and rewrite it in
absolute coordinates (:func:`absolute_terms`); :mod:`ocskills.control.lq.riccati` uses them.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray


def nominal_or_zero(name: str, value: ArrayLike | None, shape: tuple[int, int]) -> FloatArray:
    """A checked nominal trajectory of ``shape``, or zeros for ``None``."""
    return np.zeros(shape) if value is None else check_array(name, value, shape)


def absolute_terms(
    model: QuadraticModel, X_nom: FloatArray, U_nom: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""Linear and constant terms of the model in absolute coordinates.

    ``g_x = l_x - l_{xx} \bar x - l_{ux}^T \bar u``, ``g_u = l_u - l_{uu} \bar u - l_{ux} \bar x``
    and ``g_0 = v - l_x^T \bar x - l_u^T \bar u + \tfrac12 \bar x^T l_{xx} \bar x
    + \tfrac12 \bar u^T l_{uu} \bar u + \bar u^T l_{ux} \bar x``.

    Returns
    -------
    gx : ndarray, shape (T + 1, n_x)
    gu : ndarray, shape (T, n_u)
    g0 : ndarray, shape (T + 1,)
    """
    Xs = X_nom[:-1]
    gx = model.lx - np.einsum("tij,tj->ti", model.lxx, X_nom)
    gx[:-1] -= np.einsum("tux,tu->tx", model.lux, U_nom)
    gu = model.lu - np.einsum("tij,tj->ti", model.luu, U_nom)
    gu -= np.einsum("tux,tx->tu", model.lux, Xs)
    g0 = (
        model.value
        - np.einsum("ti,ti->t", model.lx, X_nom)
        + 0.5 * np.einsum("ti,tij,tj->t", X_nom, model.lxx, X_nom)
    )
    g0[:-1] += (
        -np.einsum("ti,ti->t", model.lu, U_nom)
        + 0.5 * np.einsum("ti,tij,tj->t", U_nom, model.luu, U_nom)
        + np.einsum("tu,tux,tx->t", U_nom, model.lux, Xs)
    )
    return gx, gu, g0


def model_values(
    model: QuadraticModel,
    X: ArrayLike,
    U: ArrayLike,
    X_nom: ArrayLike | None = None,
    U_nom: ArrayLike | None = None,
) -> FloatArray:
    """Per-step values of the quadratic model at ``(X, U)``, shape (T + 1,).

    ``X_nom`` / ``U_nom`` are the expansion point (default zero).
    """
    T, n_u = model.lu.shape
    n_x = model.lx.shape[1]
    dX = check_array("X", X, (T + 1, n_x)) - nominal_or_zero("X_nom", X_nom, (T + 1, n_x))
    dU = check_array("U", U, (T, n_u)) - nominal_or_zero("U_nom", U_nom, (T, n_u))
    out = (
        np.asarray(model.value, dtype=np.float64)
        + np.einsum("ti,ti->t", model.lx, dX)
        + 0.5 * np.einsum("ti,tij,tj->t", dX, model.lxx, dX)
    )
    out[:-1] += (
        np.einsum("ti,ti->t", model.lu, dU)
        + 0.5 * np.einsum("ti,tij,tj->t", dU, model.luu, dU)
        + np.einsum("tu,tux,tx->t", dU, model.lux, dX[:-1])
    )
    return out


def lq_model(
    Q: ArrayLike,
    R: ArrayLike,
    horizon: int,
    N: ArrayLike | None = None,
    q: ArrayLike | None = None,
    r: ArrayLike | None = None,
    const: ArrayLike | None = None,
) -> QuadraticModel:
    """Quadratic model of ``l_t = x^T Q_t x + u^T R_t u + 2 u^T N_t x + q_t^T x + r_t^T u + e_t``.

    The thesis' convention (no factor 1/2), expanded around zero: ``lxx = 2 Q``,
    ``luu = 2 R``, ``lux = 2 N``, ``lx = q``, ``lu = r``, ``value = e``.

    Parameters
    ----------
    Q : array_like, shape (n_x, n_x) or (T + 1, n_x, n_x)
        State weights; entry ``T`` is the final weight.
    R : array_like, shape (n_u, n_u) or (T, n_u, n_u)
    horizon : int
        ``T``.
    N : array_like, shape (n_u, n_x) or (T, n_u, n_x), optional
        Cross weights.
    q : array_like, shape (n_x,) or (T + 1, n_x), optional
    r : array_like, shape (n_u,) or (T, n_u), optional
    const : array_like, shape (T + 1,), optional
        Constants ``e_t``.
    """
    if isinstance(horizon, bool) or not isinstance(horizon, int | np.integer) or horizon < 1:
        raise ConfigError(f"horizon must be a positive integer, got {horizon!r}")
    T = int(horizon)
    Qa = np.asarray(Q, dtype=np.float64)
    Ra = np.asarray(R, dtype=np.float64)
    for name, arr in (("Q", Qa), ("R", Ra)):
        if arr.ndim not in (2, 3):
            raise ShapeError(name, (None, None), arr.shape)
    n_x, n_u = Qa.shape[-1], Ra.shape[-1]

    def per_step(name: str, v: ArrayLike | None, steps: int, shape: tuple[int, ...]) -> FloatArray:
        if v is None:
            return np.zeros((steps, *shape))
        a = np.asarray(v, dtype=np.float64)
        if a.ndim == len(shape):
            a = np.broadcast_to(check_array(name, a, shape), (steps, *shape))
        return check_array(name, a, (steps, *shape)).copy()

    return QuadraticModel(
        value=per_step("const", const, T + 1, ()),
        lx=per_step("q", q, T + 1, (n_x,)),
        lu=per_step("r", r, T, (n_u,)),
        lxx=2.0 * per_step("Q", Qa, T + 1, (n_x, n_x)),
        luu=2.0 * per_step("R", Ra, T, (n_u, n_u)),
        lux=2.0 * per_step("N", N, T, (n_u, n_x)),
    )
