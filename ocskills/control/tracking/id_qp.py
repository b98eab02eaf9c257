r"""Torque-constrained inverse dynamics as a quadratic program (build, then solve).

The thesis finds torque-limited inverse-dynamics controls by 25 steps of gradient ascent; here
the same problem is a box-constrained QP solved to optimality:

.. math::

    \min_u \; \|\ddot q(u) - \ddot q_{des}\|_W^2 \quad\text{s.t.}\quad u_{min} \le u \le u_{max},
    \qquad \ddot q(u) = M^{-1}(S u - n) = A u + d,

with ``A = M^-1 S`` (n_q, n_u), ``d = -M^-1 n`` and ``c = qdd_des - d``. In qpsolvers' form
``min 1/2 u^T P u + q^T u`` this is ``P = 2 A^T W A``, ``q = -2 A^T W c`` (constant
``c^T W c``). Without active limits the solution is plain inverse dynamics, eq. (5.1).

:func:`build_id_qp` returns the problem (an :class:`IdQpProblem`, a ``qpsolvers.Problem`` that
also holds ``A``, ``d``, ``qdd_des`` and ``W``); :func:`solve_id_qp` solves it with OSQP (the QP
solver installed with ocskills; ``eps_abs = eps_rel = 1e-10``) and refines OSQP's answer on its
active set: the equality-constrained KKT system of the active set is solved exactly and the
active set is corrected (primal-dual active-set steps) until the KKT conditions hold to
round-off. The result carries the bound multipliers and the KKT residuals. Any failure raises
:class:`IdQpError` (a :class:`~ocskills.core.exceptions.SolverError`) carrying the problem.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import qpsolvers
import scipy.sparse as sp
from numpy.typing import ArrayLike
from qpsolvers import Problem

from ocskills.control.qp.box_kkt import box_kkt, refine_box_qp
from ocskills.control.tracking.controllers import (
    AccelerationTracker,
    DesiredTrajectory,
    RigidBodyModel,
)
from ocskills.control.tracking.gains import (
    acceleration_weight,
    actuation_argument,
    bound_vector,
    control_bounds,
    split_state,
)
from ocskills.core.exceptions import BoundsError, ConfigError, SolverError, UnknownNameError
from ocskills.core.shapes import FloatArray, check_array, check_bounds

#: OSQP settings of :func:`solve_id_qp` (overridable through ``**options``).
#: Largest linear term of the QP accepted: beyond it OSQP's infinity (1e30) and the round-off of
#: the objective make the problem meaningless.
QP_DATA_LIMIT = 1e20
OSQP_OPTIONS: dict[str, Any] = {
    "eps_abs": 1e-10, "eps_rel": 1e-10, "max_iter": 100_000, "polishing": False,
}


class IdQpProblem(Problem):
    """The inverse-dynamics QP: a ``qpsolvers.Problem`` plus the quantities that define it.

    Attributes
    ----------
    P, q, lb, ub : ndarray
        ``min 1/2 u^T P u + q^T u`` s.t. ``lb <= u <= ub`` (qpsolvers' convention).
    acc_gain : ndarray, shape (n_q, n_u)
        ``A = M^-1 S`` [rad/s^2 / Nm].
    acc_offset : ndarray, shape (n_q,)
        ``d = -M^-1 n`` [rad/s^2]: the accelerations at ``u = 0``.
    qdd_des : ndarray, shape (n_q,)
        Desired accelerations [rad/s^2].
    weight : ndarray, shape (n_q, n_q)
        ``W``.
    """

    def __init__(
        self, P: FloatArray, q: FloatArray, lb: FloatArray, ub: FloatArray,
        acc_gain: FloatArray, acc_offset: FloatArray, qdd_des: FloatArray, weight: FloatArray,
    ) -> None:
        super().__init__(P, q, lb=lb, ub=ub)
        self.acc_gain = acc_gain
        self.acc_offset = acc_offset
        self.qdd_des = qdd_des
        self.weight = weight

    @property
    def n_u(self) -> int:
        """Number of controls."""
        return int(self.acc_gain.shape[1])

    def accelerations(self, u: ArrayLike) -> FloatArray:
        """``qdd(u) = A u + d`` (n_q,) [rad/s^2]."""
        return np.asarray(self.acc_gain @ check_array("u", u, (self.n_u,)) + self.acc_offset)

    def objective(self, u: ArrayLike) -> float:
        """``||qdd(u) - qdd_des||_W^2``."""
        e = self.accelerations(u) - self.qdd_des
        return float(e @ self.weight @ e)


class IdQpError(SolverError):
    """The inverse-dynamics QP could not be solved; carries the problem.

    Attributes
    ----------
    problem : IdQpProblem
        The QP that failed (inspect or save it with ``problem.save``).
    cause : str
        ``"infeasible_bounds"``, ``"solver_exception"`` or ``"solver_failed"``.
    """

    def __init__(self, message: str, problem: IdQpProblem, cause: str) -> None:
        super().__init__(message)
        self.problem = problem
        self.cause = cause


class InfeasibleIdQpError(IdQpError, BoundsError):
    """The torque bounds are infeasible (a lower bound above its upper bound, or NaN)."""


@dataclass(frozen=True)
class IdQpSolution:
    """Solution of the inverse-dynamics QP with its optimality certificate.

    Attributes
    ----------
    u : ndarray, shape (n_u,)
        Optimal torques [Nm], inside ``[lb, ub]`` exactly.
    qdd : ndarray, shape (n_q,)
        Accelerations they produce, ``M^-1 (S u - n)`` [rad/s^2].
    objective : float
        ``||qdd - qdd_des||_W^2``.
    multipliers : ndarray, shape (n_u,)
        Bound multipliers ``z`` (qpsolvers' sign convention: ``z_i < 0`` at an active lower
        bound, ``> 0`` at an active upper bound, 0 for a free control), with
        ``P u + q + z = 0``.
    active_lower, active_upper : ndarray of bool, shape (n_u,)
        The active set.
    stationarity : float
        ``||P u + q + z||_inf``.
    primal_residual : float
        Largest bound violation ``max(lb - u, u - ub, 0)`` [Nm].
    dual_residual : float
        Largest sign violation of the multipliers (``z`` must be ``<= 0`` at lower, ``>= 0``
        at upper bounds and 0 elsewhere).
    complementarity : float
        ``max_i |z_i| * distance of u_i to its active bound`` (0 at an exact solution).
    refined : bool
        Whether the active-set refinement succeeded (otherwise OSQP's solution is returned).
    solver : str
        The QP solver used.
    problem : IdQpProblem
        The problem that was solved.
    """

    u: FloatArray
    qdd: FloatArray
    objective: float
    multipliers: FloatArray
    active_lower: np.ndarray
    active_upper: np.ndarray
    stationarity: float
    primal_residual: float
    dual_residual: float
    complementarity: float
    refined: bool
    solver: str
    problem: IdQpProblem = field(repr=False)

    @property
    def active_set(self) -> tuple[int, ...]:
        """Indices of the controls at a bound."""
        return tuple(int(i) for i in np.flatnonzero(self.active_lower | self.active_upper))


# -- build --------------------------------------------------------------------------------------
def build_id_qp(
    M: ArrayLike,
    n: ArrayLike,
    qdd_des: ArrayLike,
    S: ArrayLike | None,
    u_min: ArrayLike | None,
    u_max: ArrayLike | None,
    weight: ArrayLike | None = None,
) -> IdQpProblem:
    """Build the torque-constrained inverse-dynamics QP (see the module docstring).

    Parameters
    ----------
    M : array_like, shape (n_q, n_q)
        Mass matrix ``M(q)`` [kg m^2], symmetric positive definite.
    n : array_like, shape (n_q,)
        Bias forces ``n(q, qd)`` [Nm].
    qdd_des : array_like, shape (n_q,)
        Desired accelerations [rad/s^2].
    S : array_like, shape (n_q, n_u) or None
        Actuation matrix (``tau = S u``); ``None`` for identity (fully actuated).
    u_min, u_max : float or array_like, shape (n_u,)
        Torque bounds [Nm]; infinite entries allowed.
    weight : array_like, shape (n_q,) or (n_q, n_q), optional
        Acceleration weight ``W`` (identity by default), positive semi-definite.

    Returns
    -------
    IdQpProblem

    Raises
    ------
    ShapeError, NonFiniteError
        Bad shapes or entries.
    ConfigError
        ``M`` not symmetric positive definite, ``W`` not positive semi-definite, ``S`` with
        no column.
    InfeasibleIdQpError
        ``u_min > u_max`` somewhere (also a :class:`BoundsError`); carries the built problem.
    """
    Ma = check_array("M", M, ndim=2)
    nq = Ma.shape[0]
    Ma = check_array("M", Ma, (nq, nq))
    na = check_array("n", n, (nq,))
    qdd = check_array("qdd_des", qdd_des, (nq,))
    Sa = actuation_argument(S, nq)
    n_u = Sa.shape[1]
    if not np.allclose(Ma, Ma.T, rtol=1e-10, atol=1e-12):
        raise ConfigError("mass matrix M must be symmetric")
    try:
        chol = np.linalg.cholesky(Ma)
    except np.linalg.LinAlgError as exc:
        raise ConfigError("mass matrix M must be positive definite") from exc
    A = np.linalg.solve(chol.T, np.linalg.solve(chol, Sa))
    d = -np.linalg.solve(chol.T, np.linalg.solve(chol, na))
    W = acceleration_weight(weight, nq)
    c = qdd - d
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is refused below
        P = 2.0 * A.T @ W @ A
        P = 0.5 * (P + P.T)
        qv = -2.0 * A.T @ W @ c
    if not (np.all(np.isfinite(P)) and np.all(np.isfinite(qv))
            and np.max(np.abs(qv), initial=0.0) <= QP_DATA_LIMIT):
        raise ConfigError(
            f"the inverse-dynamics QP's data exceed {QP_DATA_LIMIT:g} (largest linear term "
            f"{np.max(np.abs(qv), initial=0.0):.3g}): qdd_des, n or the weights are too large to "
            "solve in double precision; scale them down"
        )
    lb = bound_vector("u_min", u_min, n_u, -np.inf)
    ub = bound_vector("u_max", u_max, n_u, np.inf)
    if np.any(lb == np.inf) or np.any(ub == -np.inf):
        raise BoundsError(
            "u_min must be < +inf and u_max > -inf (use -inf / +inf for an unbounded torque, "
            f"not the other way round), got u_min={lb.tolist()}, u_max={ub.tolist()}"
        )
    problem = IdQpProblem(P, qv, lb, ub, A, d, qdd, W)
    _check_problem_bounds(problem)
    return problem


def _check_problem_bounds(problem: IdQpProblem) -> tuple[FloatArray, FloatArray]:
    lb = np.full(problem.n_u, -np.inf) if problem.lb is None else problem.lb
    ub = np.full(problem.n_u, np.inf) if problem.ub is None else problem.ub
    try:
        return check_bounds("torque", lb, ub)
    except BoundsError as exc:
        raise InfeasibleIdQpError(
            f"inverse-dynamics QP is infeasible: {exc}", problem, "infeasible_bounds"
        ) from exc


# -- solve --------------------------------------------------------------------------------------
def solve_id_qp(problem: IdQpProblem, solver: str = "osqp", **options: Any) -> IdQpSolution:
    """Solve an inverse-dynamics QP from :func:`build_id_qp`.

    Parameters
    ----------
    problem : IdQpProblem
        The QP.
    solver : str
        A solver of ``qpsolvers.available_solvers`` (``"osqp"`` ships with ocskills).
    **options
        Solver settings; for OSQP they update :data:`OSQP_OPTIONS`.

    Returns
    -------
    IdQpSolution
        Torques, accelerations, active set, multipliers and KKT residuals.

    Raises
    ------
    ConfigError
        If ``problem`` is not an :class:`IdQpProblem`.
    UnknownNameError
        If ``solver`` is not installed.
    InfeasibleIdQpError
        Bounds with ``lb > ub`` (e.g. a problem edited after building).
    IdQpError
        The solver raised, did not converge or returned no solution; ``.problem`` holds the QP.
    """
    if not isinstance(problem, IdQpProblem):
        raise ConfigError(
            f"solve_id_qp needs an IdQpProblem from build_id_qp, got {type(problem).__name__}"
        )
    if solver not in qpsolvers.available_solvers:
        raise UnknownNameError("QP solver", solver, qpsolvers.available_solvers)
    lb, ub = _check_problem_bounds(problem)
    P_in: Any = problem.P
    P = P_in.toarray() if sp.issparse(P_in) else np.asarray(P_in, dtype=np.float64)
    q = np.asarray(problem.q, dtype=np.float64)
    opts = {**OSQP_OPTIONS, **options} if solver == "osqp" else dict(options)
    backend = Problem(sp.csc_matrix(P), q, lb=lb, ub=ub)
    try:
        with warnings.catch_warnings():
            # The two warnings the backend gives for outcomes handled below: OSQP 1.x's notice
            # about its future ``raise_error`` default, and qpsolvers' echo of a non-optimal
            # OSQP status (reported as an IdQpError with that status).
            warnings.filterwarnings(
                "ignore", "The default value of raise_error", PendingDeprecationWarning
            )
            warnings.filterwarnings("ignore", "OSQP exited with status", UserWarning)
            sol = qpsolvers.solve_problem(backend, solver=solver, **opts)
    except Exception as exc:  # any backend failure (qpsolvers, OSQPException, ...)
        raise IdQpError(
            f"QP solver {solver!r} raised {type(exc).__name__}: {exc}", problem, "solver_exception"
        ) from exc
    if not sol.found or sol.x is None or not np.all(np.isfinite(sol.x)):
        info = getattr(sol, "extras", {}).get("info")
        status = getattr(info, "status", "no solution")
        raise IdQpError(
            f"QP solver {solver!r} found no solution of the inverse-dynamics QP "
            f"(status: {status}); the problem is attached as .problem", problem, "solver_failed"
        )
    u0 = np.asarray(sol.x, dtype=np.float64)
    z0 = np.zeros_like(u0) if sol.z_box is None or len(sol.z_box) != len(u0) \
        else np.asarray(sol.z_box, dtype=np.float64)
    refined = refine_box_qp(P, q, lb, ub, u0, z0)
    if refined is None:
        u = np.clip(u0, lb, ub)  # OSQP's answer (accurate to its tolerances)
        lower = np.isfinite(lb) & (u - lb <= 1e-7 * (1.0 + np.abs(lb)))
        upper = np.isfinite(ub) & ~lower & (ub - u <= 1e-7 * (1.0 + np.abs(ub)))
    else:
        u, lower, upper = refined
        u = np.clip(u, lb, ub)
    z, stat, primal, dual, comp = box_kkt(P, q, lb, ub, u, lower, upper)
    return IdQpSolution(
        u=u, qdd=problem.accelerations(u), objective=problem.objective(u), multipliers=z,
        active_lower=lower, active_upper=upper, stationarity=stat, primal_residual=primal,
        dual_residual=dual, complementarity=comp, refined=refined is not None, solver=solver,
        problem=problem,
    )


# -- policy -------------------------------------------------------------------------------------
class ConstrainedInverseDynamicsPolicy(AccelerationTracker):
    """Inverse dynamics tracking within torque limits: the QP with the PD law for ``qdd_des``.

    ``qdd_des_t = diag(k_pos)(y_t - q_t) + diag(k_vel)(yd_t - qd_t) [+ ydd_t]`` (ch. 5.2.6)
    and ``u_t`` solves ``min ||qdd(u) - qdd_des_t||_W^2`` s.t. ``u_min <= u <= u_max``.
    Without active limits this is
    :class:`~ocskills.control.tracking.controllers.InverseDynamicsPolicy`.

    Parameters
    ----------
    model, trajectory, k_pos, k_vel
        As for :class:`~ocskills.control.tracking.controllers.AccelerationTracker`.
    u_min, u_max : float or array_like (n_u,)
        Torque limits [Nm].
    feedforward : bool
        Add ``ydd_t`` (requires ``trajectory.ydd``).
    weight : array_like (n_q,) or (n_q, n_q), optional
        ``W``.
    solver : str
        QP solver (see :func:`solve_id_qp`).

    Attributes
    ----------
    last_solution : IdQpSolution or None
        The QP solution of the latest :meth:`act`.
    """

    def __init__(
        self,
        model: RigidBodyModel,
        trajectory: DesiredTrajectory,
        k_pos: ArrayLike,
        k_vel: ArrayLike,
        u_min: ArrayLike,
        u_max: ArrayLike,
        feedforward: bool = True,
        weight: ArrayLike | None = None,
        solver: str = "osqp",
    ) -> None:
        super().__init__(model, trajectory, k_pos, k_vel, feedforward, weight)
        if solver not in qpsolvers.available_solvers:
            raise UnknownNameError("QP solver", solver, qpsolvers.available_solvers)
        self.u_min, self.u_max = control_bounds(u_min, u_max, self.n_u)
        self.solver = solver
        self.last_solution: IdQpSolution | None = None

    def problem(self, x: FloatArray, t: int) -> IdQpProblem:
        """The QP at state ``x = [q, qd]`` and step ``t`` (for inspection)."""
        q, qd = split_state(x, self.trajectory.n_q)
        return build_id_qp(self.model.mass_matrix(q), self.model.bias(q, qd),
                           self.desired_acceleration(x, t), self.S, self.u_min, self.u_max,
                           self.weight)

    def act(self, x: FloatArray, t: int) -> FloatArray:
        """Torques (n_u,) [Nm] within the limits."""
        solution = solve_id_qp(self.problem(x, t), self.solver)
        self.last_solution = solution
        return solution.u
