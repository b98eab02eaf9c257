r"""Optional fast path for dynamics whose step is a CasADi ``Function``.

The planners talk to the dynamics through the :class:`~ocskills.core.protocols.Dynamics`
protocol, one batched ``step`` call per time step. For a model that also exposes its discrete
step as a CasADi function (the *capability*: an attribute ``step_function``, a
``casadi.Function`` ``(x (n_x,), u (n_u,)) -> x_next (n_x,)`` equal to ``dynamics.step``,
as :class:`~ocskills.symbolic.ode.OdeDynamics` has) the hot loops are compiled instead:

- a closed-loop rollout of the clipped time-varying affine law of the iLQG forward pass
  (Tassa, Mansard & Todorov 2014, eq. (4)), for several step sizes ``alpha`` at once,

  .. math:: \hat u_t = \operatorname{clip}\big(\bar u_t + \alpha k_t
            + K_t (\hat x_t - \bar x_t), lo, hi\big), \qquad
            \hat x_{t+1} = f(\hat x_t, \hat u_t),

  as one CasADi ``mapaccum`` over the horizon;
- an open-loop rollout ``x_{t+1} = f(x_t, u_t)`` likewise;
- the step together with its Jacobians ``A_t = df/dx``, ``B_t = df/du`` as one function
  mapped over the horizon; once one dynamics object has been linearized
  :data:`C_AFTER_CALLS` times (a planner run that iterates, a policy search), that function
  is compiled to C (:mod:`~ocskills.control.dynamics.c_codegen`, same results bit for bit),
  and from then on the closed-loop rollout steps as well, unless the caller asks for the
  virtual machine (``c_code=False``, the reference path).

All are evaluated through ``Function.buffer()`` straight into numpy arrays. These functions do
no validation: they return whatever the arithmetic gives (NaN/inf included) and the callers
check finiteness once, at the boundary, falling back to the protocol's ``step`` /
``jacobians`` where a slow-path rule (e.g. :class:`~ocskills.core.exceptions.DivergenceError`)
must decide. Dynamics without the capability (``LinearDynamics``, ``LwrDynamics``, user
models) always take the protocol path.
"""

from __future__ import annotations

import weakref
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.dynamics.c_codegen import compiled_c_function
from ocskills.core.exceptions import OcskillsError, ShapeError
from ocskills.core.protocols import Dynamics
from ocskills.core.types import FloatArray

#: Linearizations of one dynamics object after which its Jacobians are compiled to C.
C_AFTER_CALLS = 20


def _clip(u: ca.SX, lo: ca.SX, hi: ca.SX) -> ca.SX:
    """``np.clip`` semantics, NaN propagating (``fmin``/``fmax`` would drop a NaN)."""
    v = ca.if_else(u < lo, lo, u)
    return ca.if_else(v > hi, hi, v)


def _evaluate(fn: ca.Function, args: list[FloatArray], outs: list[FloatArray]) -> None:
    """Evaluate ``fn`` on C-contiguous float64 arrays (CasADi reads them column-major).

    Raises
    ------
    ShapeError
        An array whose size is not its input's or output's number of entries: CasADi would read
        only part of it or leave part of an output unwritten (``np.empty`` garbage).
    """
    for kind, arrays, nnz, names in (("input", args, fn.nnz_in, fn.name_in),
                                     ("output", outs, fn.nnz_out, fn.name_out)):
        for i, arr in enumerate(arrays):
            if arr.size != nnz(i):
                raise ShapeError(f"{fn.name()} {kind} {names(i)} (values)", (nnz(i),),
                                 (arr.size,))
    buf, run = fn.buffer()
    # the Python binding takes the size from the buffer itself; the stubs show the C++
    # signature (i, buffer, size)
    for i, arr in enumerate(args):
        buf.set_arg(i, arr.data)  # type: ignore[call-arg]
    for i, arr in enumerate(outs):
        buf.set_res(i, arr.data)  # type: ignore[call-arg]
    run()


def _c(arr: ArrayLike) -> FloatArray:
    return np.ascontiguousarray(arr, dtype=np.float64)


class CompiledDynamics:
    """Compiled rollouts and linearization of a CasADi step ``x_next = F(x, u)``.

    Parameters
    ----------
    step : casadi.Function
        ``(x (n_x,), u (n_u,)) -> x_next (n_x,)`` built from SX (or expandable) expressions.
    n_x, n_u : int
        State and control dimensions.

    Notes
    -----
    The mapped functions are built on first use and cached per horizon (and number of step
    sizes); every evaluation uses its own buffer, so one instance can be shared.
    """

    def __init__(self, step: ca.Function, n_x: int, n_u: int) -> None:
        self.n_x, self.n_u = int(n_x), int(n_u)
        x = ca.SX.sym("x", self.n_x)
        u = ca.SX.sym("u", self.n_u)
        # dense outputs: a buffer receives only the structural nonzeros
        xn = ca.densify(step.call([x, u])[0])
        self._step = ca.Function("step", [x, u], [xn])
        # transposed Jacobians: CasADi's column-major A^T is numpy's row-major A
        self._lin = ca.Function("lin", [x, u], [xn, ca.densify(ca.jacobian(xn, x).T),
                                                ca.densify(ca.jacobian(xn, u).T)])
        self._cache: dict[tuple[str, int, int], ca.Function] = {}
        self._lin_c: ca.Function | None = None
        self._closed_c: dict[int, ca.Function] = {}
        self._c_tried = False
        self._linearizations = 0

    def compile_c(self) -> bool:
        """Compile the linearization to C now (once); whether the C function is in use."""
        if not self._c_tried:
            self._c_tried = True
            self._lin_c = compiled_c_function(self._lin)
        return self._lin_c is not None

    def _closed_loop_step(self, na: int) -> ca.Function:
        """One step of the clipped affine law for ``na`` step sizes (columns of ``x``)."""
        n_x, n_u = self.n_x, self.n_u
        X = ca.SX.sym("x", n_x, na)
        xb, ub, k = ca.SX.sym("xb", n_x), ca.SX.sym("ub", n_u), ca.SX.sym("k", n_u)
        Kt = ca.SX.sym("Kt", n_x, n_u)  # K_t^T: column-major K^T == row-major K
        alpha = ca.SX.sym("alpha", 1, na)
        lo, hi = ca.SX.sym("lo", n_u), ca.SX.sym("hi", n_u)
        xs, us = [], []
        for j in range(na):
            uj = _clip(ub + alpha[0, j] * k + ca.mtimes(Kt.T, X[:, j] - xb), lo, hi)
            xs.append(self._step(X[:, j], uj))
            us.append(uj)
        return ca.Function("closed_loop", [X, xb, ub, k, Kt, alpha, lo, hi],
                           [ca.densify(ca.hcat(xs)), ca.densify(ca.hcat(us))])

    def _closed_loop_c(self, na: int) -> ca.Function:
        """:meth:`_closed_loop_step` compiled to C (the virtual machine's if that fails)."""
        fn = self._closed_c.get(na)
        if fn is None:
            vm = self._closed_loop_step(na)
            fn = compiled_c_function(vm) or vm
            self._closed_c[na] = fn
        return fn

    def _get(self, kind: str, T: int, na: int = 1) -> ca.Function:
        key = (kind, T, na)
        fn = self._cache.get(key)
        if fn is None:
            if kind == "lin":
                fn = self._lin.map(T, "serial")
            elif kind == "lin_c" and self._lin_c is not None:
                fn = self._lin_c.map(T, "serial")
            elif kind == "open":
                fn = self._step.mapaccum("open_loop", T)
            elif kind == "closed_c":
                fn = self._closed_loop_c(na).mapaccum("closed_loop_acc", T)
            else:
                fn = self._closed_loop_step(na).mapaccum("closed_loop_acc", T)
            self._cache[key] = fn
        return fn

    def linearize(self, X: FloatArray, U: FloatArray, c_code: bool = True,
                  ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(F (T, n_x), A (T, n_x, n_x), B (T, n_x, n_u))`` at ``X`` (T, n_x), ``U`` (T, n_u).

        ``c_code`` allows the C-compiled function (module docstring); the results are the same.
        """
        T = U.shape[0]
        self._linearizations += 1
        use_c = c_code and (self._lin_c is not None or (
            self._linearizations > C_AFTER_CALLS and self.compile_c()))
        F = np.empty((T, self.n_x))
        A = np.empty((T, self.n_x, self.n_x))
        B = np.empty((T, self.n_x, self.n_u))
        _evaluate(self._get("lin_c" if use_c else "lin", T), [_c(X), _c(U)], [F, A, B])
        return F, A, B

    def rollout_open_loop(self, x0: FloatArray, U: FloatArray) -> FloatArray:
        """States (T + 1, n_x) of ``x_{t+1} = F(x_t, u_t)`` (no checks)."""
        T = U.shape[0]
        X = np.empty((T + 1, self.n_x))
        X[0] = x0
        _evaluate(self._get("open", T), [_c(x0), _c(U)], [X[1:]])
        return X

    def rollout_feedback(
        self,
        X: FloatArray,
        U: FloatArray,
        k: FloatArray,
        K: FloatArray,
        alphas: FloatArray,
        u_low: FloatArray,
        u_high: FloatArray,
        x0: FloatArray | None = None,
        c_code: bool = True,
    ) -> tuple[FloatArray, FloatArray]:
        r"""Closed-loop rollouts of ``clip(U_t + alpha k_t + K_t (x - X_t))`` from ``X[0]``.

        ``X`` (T + 1, n_x) or (T, n_x) is the nominal trajectory, ``U`` (T, n_u), ``k``
        (T, n_u), ``K`` (T, n_u, n_x), ``alphas`` (n_alpha,), ``u_low``/``u_high`` (n_u,);
        ``x0`` (n_x,) starts the rollouts elsewhere than ``X[0]``; ``c_code`` allows the
        C-compiled step once the linearization is compiled (the same results).

        Returns
        -------
        Xn : ndarray, shape (n_alpha, T + 1, n_x)
        Un : ndarray, shape (n_alpha, T, n_u)
            Raw results: a diverging rollout carries on with inf/NaN (no checks).
        """
        na, (T, n_u), n_x = alphas.shape[0], U.shape, self.n_x
        start = X[0] if x0 is None else x0
        args = [
            _c(np.broadcast_to(start, (na, n_x))),
            _c(X[:T]),
            _c(U),
            _c(k),
            _c(K),  # (T, n_u, n_x) row-major == T column-major (n_x, n_u) blocks K_t^T
            _c(np.tile(alphas, T)),
            _c(np.tile(np.broadcast_to(u_low, (n_u,)), T)),
            _c(np.tile(np.broadcast_to(u_high, (n_u,)), T)),
        ]
        Xo = np.empty((T, na, n_x))
        Uo = np.empty((T, na, n_u))
        kind = "closed_c" if c_code and self._lin_c is not None else "closed"
        _evaluate(self._get(kind, T, na), args, [Xo, Uo])
        Xn = np.empty((na, T + 1, n_x))
        Xn[:, 0] = start
        Xn[:, 1:] = Xo.transpose(1, 0, 2)
        return Xn, np.ascontiguousarray(Uo.transpose(1, 0, 2))


_COMPILED: weakref.WeakKeyDictionary[Any, CompiledDynamics | None] = weakref.WeakKeyDictionary()


def compiled_dynamics(dynamics: Dynamics) -> CompiledDynamics | None:
    """The compiled fast path of ``dynamics``, or None if it lacks the capability.

    The capability is an attribute ``step_function``: a ``casadi.Function`` with inputs of
    shapes (n_x, 1), (n_u, 1) and a first output of shape (n_x, 1) that computes the same map
    as ``dynamics.step``; this is checked once at a test point (a subclass whose ``step``
    differs gets no fast path). Results are cached per dynamics object (weakly).
    """
    try:
        return _COMPILED[dynamics]
    except KeyError:
        pass
    except TypeError:  # unhashable or not weak-referenceable: no fast path
        return None
    fast = _build(dynamics)
    try:
        _COMPILED[dynamics] = fast
    except TypeError:
        return None
    return fast


def _build(dynamics: Dynamics) -> CompiledDynamics | None:
    fn = getattr(dynamics, "step_function", None)
    if not isinstance(fn, ca.Function):
        return None
    try:
        n_x, n_u = int(dynamics.n_x), int(dynamics.n_u)
        if (fn.n_in() != 2 or fn.n_out() < 1 or fn.size_in(0) != (n_x, 1)
                or fn.size_in(1) != (n_u, 1) or fn.size_out(0) != (n_x, 1)):
            return None
        if not fn.is_a("SXFunction"):
            fn = fn.expand()  # MX functions of elementary operations
        fast = CompiledDynamics(fn, n_x, n_u)
        # guard against a `step` that is not the function (e.g. a subclass overriding it)
        x = np.linspace(0.1, 0.3, n_x)
        u = np.linspace(-0.2, 0.2, n_u)
        ref = np.asarray(dynamics.step(x, u), dtype=np.float64)
        got = fast.rollout_open_loop(x, u[None])[1]
        if ref.shape != got.shape or not np.allclose(got, ref, rtol=1e-12, atol=1e-12):
            return None
        return fast
    except (RuntimeError, NotImplementedError, TypeError, ValueError, OcskillsError):
        return None  # e.g. a function with external calls that cannot be expanded
