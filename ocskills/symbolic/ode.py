"""Discrete dynamics from a symbolic ODE, with exact Jacobians and batched evaluation.

:class:`OdeDynamics` implements the :class:`~ocskills.core.protocols.Dynamics` protocol for any
continuous vector field ``x_dot = f(x, u)`` written in CasADi: the rigid-body models, the point
masses of the puddle worlds, the via-point task and the cannon all go through it.
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np

from ocskills.core.exceptions import ConfigError, DivergenceError, ShapeError
from ocskills.core.options import is_real
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray
from ocskills.symbolic.integrators import integrator as get_integrator


class OdeDynamics:
    """``x_{t+1} = Phi(x_t, u_t)``: one integrator step (or ``substeps`` of them) of ``f``.

    Parameters
    ----------
    f : callable
        Continuous dynamics on CasADi SX symbols, ``f(x, u) -> x_dot`` (shape (n_x,)).
    n_x, n_u : int
        State and control dimensions.
    dt : float
        Control time step [s]; the control is held constant over it.
    integrator : str
        ``"euler"``, ``"semi_implicit_euler"`` or ``"rk4"``.
    n_q : int, optional
        Number of positions of a mechanical system ``x = [q, qd]`` (needed by semi-implicit Euler).
    substeps : int
        Integrator steps per control step (each of length ``dt / substeps``).
    name : str
        Name used for the compiled CasADi functions.

    Notes
    -----
    The step and its Jacobians ``A = dPhi/dx``, ``B = dPhi/du`` are CasADi SX functions, expanded
    and mapped over batches, so a horizon is evaluated in one call; ``step``, ``jacobians`` and
    ``continuous`` evaluate dense copies of them through ``Function.buffer()`` straight into
    numpy arrays (no ``DM`` conversion). The public ``step_function`` lets planners compile
    whole rollouts (:mod:`ocskills.control.dynamics.compiled_dynamics`).
    """

    def __init__(
        self,
        f: Callable[[ca.SX, ca.SX], ca.SX],
        n_x: int,
        n_u: int,
        dt: float,
        integrator: str = "rk4",
        n_q: int | None = None,
        substeps: int = 1,
        name: str = "dynamics",
    ) -> None:
        if not (is_real(dt) and np.isfinite(dt) and dt > 0):
            raise ConfigError(f"time step dt must be a positive finite number [s], got {dt}")
        if substeps < 1:
            raise ConfigError(f"substeps must be >= 1, got {substeps}")
        step_fn = get_integrator(integrator)
        self._n_x, self._n_u, self._dt = int(n_x), int(n_u), float(dt)
        self.integrator_name = integrator
        self.n_q = n_q
        self.substeps = int(substeps)
        x = ca.SX.sym("x", self._n_x)
        u = ca.SX.sym("u", self._n_u)
        xdot = f(x, u)
        if xdot.shape != (self._n_x, 1):
            raise ShapeError("f(x, u)", (self._n_x, 1), xdot.shape)
        self.continuous_function = ca.Function(f"{name}_f", [x, u], [xdot], ["x", "u"], ["xdot"])
        h = self._dt / self.substeps
        x_next = x
        for _ in range(self.substeps):
            x_next = step_fn(self.continuous_function, x_next, u, h, n_q)
        self.step_function = ca.Function(
            f"{name}_step", [x, u], [x_next], ["x", "u"], ["x_next"]
        ).expand()
        self.jacobian_function = ca.Function(
            f"{name}_jac",
            [x, u],
            [ca.jacobian(x_next, x), ca.jacobian(x_next, u)],
            ["x", "u"],
            ["A", "B"],
        ).expand()
        self._dense: dict[str, ca.Function] = {}
        self._mapped: dict[tuple[str, int], ca.Function] = {}

    # -- protocol ---------------------------------------------------------------------
    @property
    def n_x(self) -> int:
        """State dimension."""
        return self._n_x

    @property
    def n_u(self) -> int:
        """Control dimension."""
        return self._n_u

    @property
    def dt(self) -> float:
        """Control time step [s]."""
        return self._dt

    def step(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """Next state; ``x`` (n_x,) or (N, n_x), ``u`` (n_u,) or (N, n_u)."""
        xs, us, batched = self._inputs(x, u)
        res = self._call("step", xs, us, [(self._n_x,)])[0]
        if not np.all(np.isfinite(res)):
            raise DivergenceError(
                f"dynamics step produced non-finite states from finite inputs (dt={self._dt}); "
                "reduce dt or the controls"
            )
        return res if batched else res[0]

    def jacobians(self, x: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``A`` (…, n_x, n_x) and ``B`` (…, n_x, n_u) of the discrete step."""
        xs, us, batched = self._inputs(x, u)
        a_arr, b_arr = self._call("jac", xs, us, [(self._n_x, self._n_x), (self._n_x, self._n_u)])
        return (a_arr, b_arr) if batched else (a_arr[0], b_arr[0])

    # -- extras -----------------------------------------------------------------------
    def continuous(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """Time derivative ``f(x, u)`` at one point or a batch."""
        xs, us, batched = self._inputs(x, u)
        res = self._call("f", xs, us, [(self._n_x,)])[0]
        return res if batched else res[0]

    def _inputs(self, x: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray, bool]:
        """C-contiguous ``(N, n_x)``, ``(N, n_u)`` float64 inputs and whether ``x`` was batched."""
        xa = np.asarray(x, dtype=np.float64)
        batched = xa.ndim == 2
        if batched:
            xa = check_array("x", xa, (None, self._n_x))
            ua = check_array("u", u, (xa.shape[0], self._n_u))
        else:
            xa = check_array("x", xa, (self._n_x,))[None]
            ua = check_array("u", u, (self._n_u,))[None]
        return np.ascontiguousarray(xa), np.ascontiguousarray(ua), batched

    def _dense_function(self, key: str) -> ca.Function:
        """Dense copy of a public function for buffer evaluation (built on first use).

        A buffer receives only the structural nonzeros, hence ``densify``; the Jacobians are
        transposed, since CasADi's column-major ``A^T`` is numpy's row-major ``A``.
        """
        x = ca.SX.sym("x", self._n_x)
        u = ca.SX.sym("u", self._n_u)
        if key == "jac":
            a, b = self.jacobian_function(x, u)
            outs = [ca.densify(a.T), ca.densify(b.T)]
        else:
            fn = self.step_function if key == "step" else self.continuous_function
            outs = [ca.densify(fn(x, u))]
        return ca.Function(f"{self.step_function.name()}_{key}_dense", [x, u], outs)

    def _call(
        self, key: str, xs: FloatArray, us: FloatArray, shapes: list[tuple[int, ...]]
    ) -> list[FloatArray]:
        """Evaluate dense function ``key`` at ``N`` points straight into numpy arrays.

        CasADi reads and writes column-major data: an ``(N, n)`` C array is the ``(n, N)``
        matrix of the ``N`` mapped inputs, and an output block of shape ``shape`` per point
        fills ``(N, *shape)`` (the transposed Jacobians come out as ``A``, ``B``).
        """
        n = xs.shape[0]
        fn = self._dense.get(key)
        if fn is None:
            fn = self._dense[key] = self._dense_function(key)
        if n != 1:
            mapped = self._mapped.get((key, n))
            if mapped is None:
                mapped = fn.map(n, "serial")
                self._mapped[(key, n)] = mapped
            fn = mapped
        outs = [np.empty((n, *shape)) for shape in shapes]
        buf, run = fn.buffer()
        # the Python binding takes the size from the buffer; the stubs show (i, buffer, size)
        buf.set_arg(0, xs.data)  # type: ignore[call-arg]
        buf.set_arg(1, us.data)  # type: ignore[call-arg]
        for i, out in enumerate(outs):
            buf.set_res(i, out.data)  # type: ignore[call-arg]
        run()
        return outs
