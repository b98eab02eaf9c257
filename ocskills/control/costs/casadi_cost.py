r"""Arbitrary user costs in CasADi with exact derivatives, evaluated over the whole horizon at once.

.. math:: J(X, U) = \sum_{t=0}^{T-1} l(x_t, u_t, p_t) + l_T(x_T, p_T)

``l`` and ``l_T`` are ``casadi.Function`` objects (or SX expressions, see
:meth:`CasadiCost.from_expressions`) returning a scalar; ``p_t`` are optional time-indexed
parameters, shape (T + 1, n_p) (references, weights, ...). The gradient and Hessian of
``l`` with respect to ``z = [x; u]`` come from CasADi's automatic differentiation
(``casadi.hessian``) on the expanded SX graph, and each derivative function is mapped over the
horizon (``Function.map(T)``), so a whole :meth:`CasadiCost.quadratize` is one CasADi call for
the stages and one for the final step. Costs follow the package convention (no implied 1/2:
the model is ``l + l_x^T dx + ... + 1/2 dx^T l_xx dx``, with ``l_xx`` the true Hessian).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.costs.base import CostBase
from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray


def _column_sizes(fn: ca.Function, what: str, n_inputs: tuple[int, ...]) -> list[int]:
    if not isinstance(fn, ca.Function):
        raise ConfigError(f"{what} cost must be a casadi.Function, got {type(fn).__name__}")
    if fn.n_in() not in n_inputs:
        valid = "(x, u) or (x, u, p)" if what == "stage" else "(x) or (x, p)"
        raise ConfigError(f"{what} cost {fn.name()!r} takes {fn.n_in()} inputs; valid: {valid}")
    if fn.has_free():  # CasADi would evaluate its free variables as NaN
        free = ", ".join(str(v) for v in fn.get_free())
        raise ConfigError(f"{what} cost {fn.name()!r} has free variables ({free}); valid: "
                          "functions of their inputs only")
    if fn.n_out() < 1:
        raise ShapeError(f"{what} cost output", (1, 1), (), received="a function without outputs")
    if fn.size_out(0) != (1, 1):
        raise ShapeError(f"{what} cost output", (1, 1), tuple(fn.size_out(0)))
    sizes = []
    for i in range(fn.n_in()):
        rows, cols = fn.size_in(i)
        if cols != 1:
            raise ShapeError(f"{what} cost input {fn.name_in(i)}", (None, 1), (rows, cols))
        sizes.append(int(rows))
    return sizes


def _vec_to_batch(out: ca.DM, T: int, rows: int, cols: int) -> FloatArray:
    """Mapped ``vec`` outputs (rows*cols, T) (column-major) -> (T, rows, cols)."""
    arr = np.asarray(ca.DM(out).full(), dtype=np.float64)
    return arr.T.reshape(T, cols, rows).transpose(0, 2, 1)


class CasadiCost(CostBase):
    """User CasADi cost with exact gradients and Hessians (a TrajectoryCost).

    Parameters
    ----------
    stage : casadi.Function
        ``l(x, u)`` or ``l(x, u, p)`` with column inputs ``x`` (n_x, 1), ``u`` (n_u, 1),
        ``p`` (n_p, 1) and a scalar first output. MX functions are expanded to SX.
    final : casadi.Function or None
        ``l_T(x)`` or ``l_T(x, p)``; ``None`` for no final cost.
    horizon : int
        ``T``.
    params : array_like, shape (T + 1, n_p) or (n_p,), optional
        Time-indexed parameters (row ``t`` is ``p_t``; row ``T`` goes to ``l_T``); required iff
        a function takes ``p``.

    Raises
    ------
    ConfigError
        Wrong number of inputs, parameters missing or unexpected, a function with free
        variables, a function CasADi cannot expand or differentiate twice (e.g. a callback
        without derivatives), non-positive horizon.
    ShapeError
        Non-scalar output, non-column inputs, mismatched sizes between ``stage`` and ``final``.
    """

    def __init__(
        self,
        stage: ca.Function,
        final: ca.Function | None,
        horizon: int,
        params: ArrayLike | None = None,
    ) -> None:
        if isinstance(horizon, bool) or not isinstance(horizon, int | np.integer) or horizon < 1:
            raise ConfigError(f"horizon must be a positive integer, got {horizon!r}")
        T = int(horizon)
        s_sizes = _column_sizes(stage, "stage", (2, 3))
        n_x, n_u = s_sizes[0], s_sizes[1]
        f_sizes = [n_x] if final is None else _column_sizes(final, "final", (1, 2))
        if f_sizes[0] != n_x:
            raise ShapeError("final cost input x", (n_x, 1), (f_sizes[0], 1))
        p_sizes = set(s_sizes[2:] + f_sizes[1:])
        if len(p_sizes) > 1:
            raise ShapeError("final cost input p", (s_sizes[2], 1), (f_sizes[1], 1))
        n_p = p_sizes.pop() if p_sizes else 0
        uses_p = len(s_sizes) == 3 or len(f_sizes) == 2
        if uses_p and params is None:
            raise ConfigError(f"the cost functions take parameters p (n_p = {n_p}): pass params")
        if not uses_p and params is not None:
            raise ConfigError("params given, but neither cost function takes a parameter input p")
        if uses_p:
            P = np.asarray(params, dtype=np.float64)
            if P.ndim == 1:
                P = np.broadcast_to(check_array("params", P, (n_p,)), (T + 1, n_p))
            self.params: FloatArray = check_array("params", P, (T + 1, n_p)).copy()
        else:
            self.params = np.zeros((T + 1, 0))
        self._T, self.n_x, self.n_u, self.n_p = T, n_x, n_u, n_p

        x, u, p = ca.SX.sym("x", n_x), ca.SX.sym("u", n_u), ca.SX.sym("p", n_p)
        z = ca.vertcat(x, u)
        try:
            ls = stage(x, u, p) if len(s_sizes) == 3 else stage(x, u)
            lf = ca.SX(0.0) if final is None else (final(x, p) if len(f_sizes) == 2 else final(x))
            Hs, gs = ca.hessian(ls, z)
            Hf, gf = ca.hessian(lf, x)
        except RuntimeError as exc:
            raise ConfigError(
                "CasADi could not expand the cost functions to SX and differentiate them twice "
                "(external calls, callbacks without derivatives?); pass expandable functions or "
                "SX expressions"
            ) from exc
        ix, iu = slice(0, n_x), slice(n_x, n_x + n_u)
        self._stage_value = ca.Function("l", [x, u, p], [ls]).map(T)
        self._final_value = ca.Function("l_T", [x, p], [lf])
        self._stage_derivs = ca.Function(
            "l_derivs", [x, u, p],
            [ls, gs[ix], gs[iu], ca.vec(Hs[ix, ix]), ca.vec(Hs[iu, iu]), ca.vec(Hs[iu, ix])],
        ).map(T)
        self._final_derivs = ca.Function("l_T_derivs", [x, p], [lf, gf, Hf])

    @classmethod
    def from_expressions(
        cls,
        x: ca.SX,
        u: ca.SX,
        stage: ca.SX,
        final: ca.SX | None,
        horizon: int,
        p: ca.SX | None = None,
        params: ArrayLike | None = None,
    ) -> CasadiCost:
        """Build from SX symbols ``x``, ``u`` (, ``p``) and scalar expressions ``stage``, ``final``.

        ``final`` may depend on ``x`` and ``p`` only (not on ``u``).
        """
        ins = [x, u] if p is None else [x, u, p]
        fins = [x] if p is None else [x, p]
        try:
            f_stage = ca.Function("l", ins, [stage])
            f_final = None if final is None else ca.Function("l_T", fins, [final])
        except RuntimeError as exc:
            raise ConfigError(
                "cost expressions depend on symbols other than x, u (and p); the final cost "
                "may depend on x and p only"
            ) from exc
        return cls(f_stage, f_final, horizon, params)

    def values(self, X: ArrayLike, U: ArrayLike) -> FloatArray:
        """Per-step costs ``l(x_t, u_t, p_t)`` and ``l_T(x_T, p_T)``, shape (T + 1,)."""
        Xa, Ua = self._check(X, U)
        P = self.params
        out = np.empty(self._T + 1)
        out[:-1] = np.asarray(self._stage_value(Xa[:-1].T, Ua.T, P[:-1].T)).ravel()
        out[-1] = float(self._final_value(Xa[-1], P[-1]))
        return out

    def quadratize(self, X: ArrayLike, U: ArrayLike) -> QuadraticModel:
        """Exact gradients and Hessians at every step (one mapped CasADi call)."""
        Xa, Ua = self._check(X, U)
        T, n_x, n_u, P = self._T, self.n_x, self.n_u, self.params
        lv, lx, lu, lxx, luu, lux = self._stage_derivs(Xa[:-1].T, Ua.T, P[:-1].T)
        fl, fx, fxx = self._final_derivs(Xa[-1], P[-1])
        value = np.append(np.asarray(lv).ravel(), float(fl))
        lx_all = np.vstack([np.asarray(lx).T, np.asarray(fx).ravel()])
        lxx_all = np.concatenate(
            [_vec_to_batch(lxx, T, n_x, n_x), np.asarray(fxx, dtype=np.float64)[None]], axis=0
        )
        return QuadraticModel(
            value=value,
            lx=lx_all,
            lu=np.asarray(lu).T.reshape(T, n_u),
            lxx=lxx_all,
            luu=_vec_to_batch(luu, T, n_u, n_u),
            lux=_vec_to_batch(lux, T, n_u, n_x),
        )
