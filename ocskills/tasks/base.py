r"""The task base class and the one episode loop of ocskills.

:class:`EpisodicTask` implements the :class:`~ocskills.core.protocols.Task` protocol; a concrete
task only states its dynamics, bounds, initial state, costs and termination. :func:`rollout` runs
an episode of every task on both backends with the one loop
:func:`~ocskills.core.rollout.simulate`:

.. math:: u_t = \operatorname{clip}(\pi(x_t, t) + \varepsilon_t, u_{min}, u_{max}), \quad
          \varepsilon_t \sim \mathcal N(0, \operatorname{diag}(\sigma^2)), \quad
          x_{t+1} = f(x_t, u_t)

until the horizon or a terminal state. The noise ``eps_0 .. eps_{T-1}`` is drawn in one block
right after the context and the initial state, so the same generator seed gives the same noise on
the symbolic and the MuJoCo backend.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar, cast

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.protocols import Dynamics, Policy, Simulator
from ocskills.core.records import Rollout, Trajectory
from ocskills.core.rollout import simulate, simulator_step
from ocskills.core.seeding import SeedLike, make_rng
from ocskills.core.shapes import FloatArray, check_array

#: Backends of :func:`rollout`.
BACKENDS = ("symbolic", "mujoco")


def symmetric_bounds(
    limit: float | FloatArray, n: int | None = None
) -> tuple[FloatArray, FloatArray]:
    """The box ``[-limit, limit]`` as ``(lower, upper)``, each (n,).

    Parameters
    ----------
    limit : float or array_like, shape (n,)
        Half widths (``>= 0``; ``inf`` for an unbounded component), in the control's units.
    n : int, optional
        Size of the box for a scalar ``limit`` (default: the size of the array ``limit``).

    Raises
    ------
    ConfigError
        For a negative or NaN half width.
    """
    if n is None:
        lim = np.array(limit, dtype=np.float64).reshape(-1)
    else:
        lim = np.full(int(n), float(limit))
    if np.any(np.isnan(lim)) or np.any(lim < 0):
        raise ConfigError(f"bounds need half widths >= 0, got {lim}")
    return -lim, lim.copy()


class EpisodicTask(ABC):
    """Base class of the sequential tasks (see :class:`~ocskills.core.protocols.Task`).

    Subclasses provide ``control_bounds``, ``initial_state``, ``step_cost`` and usually
    ``terminated``, and set in ``__post_init__`` (or as dataclass fields) the attributes behind
    the shared properties:

    - ``_dyn`` - the smooth model, returned by :attr:`dynamics`;
    - ``horizon_steps`` - the number of control steps of a full episode, returned by
      :attr:`horizon` (tasks given by a duration compute it with
      :func:`~ocskills.tasks.options.duration_steps`);
    - ``noise_std`` - the isotropic control noise std (default 0), giving
      :attr:`control_noise_std`.

    A task with other noise (or another horizon or model) overrides the property. Optional
    hooks:

    - :meth:`transition` - the true environment step of the symbolic backend (default: the
      smooth model ``dynamics.step``); tasks with non-smooth events (walls, obstacles) override
      it;
    - :meth:`event_cost` - extra cost of a transition ``x -> x_next`` (border hit, fall), added
      to the step cost on both backends (default 0);
    - :meth:`final_cost` - cost of the final state ``c_T(x_T)`` (default 0);
    - :meth:`extrinsic_cost` - whole-episode cost (default: summed step costs + final cost);
    - :meth:`simulator` - a stepping simulator for ``backend="mujoco"`` (rigid bodies only).
    """

    name: str = ""
    #: Backends this task can be rolled out on.
    backends: ClassVar[tuple[str, ...]] = ("symbolic",)
    #: Standard deviation of the control noise, the same on every control [control units].
    noise_std: float = 0.0
    #: Number of control steps of a full episode (set by the subclass).
    horizon_steps: int
    _dyn: Dynamics

    # -- shared properties ---------------------------------------------------------------
    @property
    def dynamics(self) -> Dynamics:
        """Smooth model dynamics (used by planners; the environment may add events)."""
        return self._dyn

    @property
    def horizon(self) -> int:
        """Number of control steps of a full episode (``horizon_steps``)."""
        return int(self.horizon_steps)

    @property
    def control_noise_std(self) -> FloatArray:
        """Standard deviation of the additive Gaussian control noise (n_u,): ``noise_std``."""
        return np.full(self.n_u, float(self.noise_std))

    # -- required ------------------------------------------------------------------------
    @property
    @abstractmethod
    def control_bounds(self) -> tuple[FloatArray, FloatArray]:
        """Lower and upper control bounds, each (n_u,)."""

    @abstractmethod
    def initial_state(
        self, rng: np.random.Generator, context: FloatArray | None = None
    ) -> FloatArray:
        """Initial state ``x_0`` (n_x,) given the context."""

    @abstractmethod
    def step_cost(self, x: FloatArray, u: FloatArray, t: int) -> float:
        """Immediate cost ``c(x_t, u_t, t)``."""

    # -- optional hooks ------------------------------------------------------------------
    @property
    def n_x(self) -> int:
        """State dimension."""
        return int(self.dynamics.n_x)

    @property
    def n_u(self) -> int:
        """Control dimension."""
        return int(self.dynamics.n_u)

    @property
    def dt(self) -> float:
        """Control time step [s]."""
        return float(self.dynamics.dt)

    @property
    def context_dim(self) -> int:
        """Dimension of the context ``s^0`` (0 for a task without context)."""
        return 0

    @property
    def state_bounds(self) -> tuple[FloatArray, FloatArray]:
        """Box that contains every reachable state (infinite by default), each (n_x,)."""
        return np.full(self.n_x, -np.inf), np.full(self.n_x, np.inf)

    def sample_context(self, rng: np.random.Generator) -> FloatArray | None:
        """Draw a context; ``None`` for a task without context."""
        return None

    def check_context(self, context: ArrayLike | None) -> FloatArray | None:
        """Validate a user-given context (shape (context_dim,), finite)."""
        if self.context_dim == 0:
            if context is not None:
                raise ConfigError(f"task {self.name!r} has no context; pass context=None")
            return None
        # a missing context (None) is rejected by check_array as a ShapeError
        return check_array("context", cast("ArrayLike", context), (self.context_dim,))

    def final_cost(self, x: FloatArray) -> float:
        """Cost ``c_T(x_T)`` of the final state of a full episode (0 by default)."""
        return 0.0

    def extrinsic_cost(self, trajectory: Trajectory) -> float:
        """Episode cost ``C(tau)``: summed step costs plus the final cost (unless terminated)."""
        final = 0.0 if trajectory.terminated else self.final_cost(trajectory.states[-1])
        return trajectory.total_step_cost + final

    def terminated(self, x: FloatArray) -> bool:
        """Whether ``x`` ends the episode (False by default)."""
        return False

    def transition(self, x: FloatArray, u: FloatArray, t: int) -> FloatArray:
        """True environment step of the symbolic backend (default: the model step)."""
        return self.dynamics.step(x, u)

    def event_cost(self, x: FloatArray, u: FloatArray, x_next: FloatArray, t: int) -> float:
        """Extra cost of the transition ``x_t -> x_{t+1}`` (0 by default)."""
        return 0.0

    def simulator(self) -> Simulator:
        """Stepping simulator of ``backend="mujoco"``.

        Raises
        ------
        ConfigError
            For tasks without a MuJoCo twin (point masses).
        """
        raise ConfigError(
            f"task {self.name!r} has no MuJoCo twin; valid backends: {', '.join(self.backends)}"
        )


class TaskCost:
    """A task's costs as the :class:`~ocskills.core.protocols.Cost` of a planner.

    ``stage(x, u, t) = task.step_cost(x, u, t)`` and ``final(x) = task.final_cost(x)``; the
    event costs of non-smooth environment events (border hits, falls) are not part of it.
    """

    def __init__(self, task: EpisodicTask) -> None:
        self.task = task

    def stage(self, x: FloatArray, u: FloatArray, t: int) -> float:
        """Step cost ``c(x_t, u_t, t)``."""
        return float(self.task.step_cost(x, u, t))

    def final(self, x: FloatArray) -> float:
        """Final cost ``c_T(x_T)``."""
        return float(self.task.final_cost(x))


def _open_loop(controls: ArrayLike, n_u: int) -> FloatArray:
    arr = check_array("controls", controls, (None, n_u))
    if arr.shape[0] < 1:
        raise ShapeError("controls", (None, n_u), arr.shape)
    return arr


def rollout(
    task: EpisodicTask,
    policy_or_controls: Policy | FloatArray,
    rng: SeedLike = None,
    backend: str = "symbolic",
    context: ArrayLike | None = None,
    noise: bool = True,
    n_steps: int | None = None,
) -> Rollout:
    """Run one episode of ``task`` and return it with its cost.

    Parameters
    ----------
    task : EpisodicTask
        The task.
    policy_or_controls : Policy or array_like, shape (T, n_u)
        A feedback policy (``act(x, t)``) or an open-loop control sequence; an open-loop
        sequence fixes the number of steps ``T``.
    rng : int, Generator, SeedSequence or None
        Randomness of the context (if not given), the initial state and the control noise.
    backend : {"symbolic", "mujoco"}
        ``"symbolic"``: the task's environment step (:meth:`EpisodicTask.transition`);
        ``"mujoco"``: the task's MuJoCo twin (rigid-body tasks only).
    context : array_like, optional
        Context ``s^0``; drawn with ``task.sample_context(rng)`` if ``None``.
    noise : bool
        Add the task's control noise (``False``: noise-free evaluation).
    n_steps : int, optional
        Number of steps for a policy (default ``task.horizon``).

    Returns
    -------
    Rollout
        The :class:`~ocskills.core.records.Trajectory` (applied controls after noise and
        clipping, step costs including event costs, ``terminated``, context; ``info`` holds the
        commanded controls and the noise) and ``cost = task.extrinsic_cost(trajectory)``.

    Raises
    ------
    ConfigError
        Unknown backend or one the task does not support; bad ``n_steps``.
    ShapeError, NonFiniteError
        Controls or policy outputs of the wrong shape or non-finite.
    DivergenceError
        If the state becomes non-finite; the message names the step.
    """
    if not isinstance(task, EpisodicTask):
        raise ConfigError(
            f"rollout needs a sequential EpisodicTask, got {type(task).__name__} (the cannon is "
            "a one-step contextual task: use its cost(context, params))"
        )
    if backend not in BACKENDS:
        raise ConfigError(f"unknown backend {backend!r}; valid backends: {', '.join(BACKENDS)}")
    if backend not in task.backends:
        raise ConfigError(
            f"task {task.name!r} does not support backend {backend!r}; valid backends: "
            f"{', '.join(task.backends)}"
        )
    n_u = task.n_u
    run_policy: Policy | FloatArray
    if isinstance(policy_or_controls, Policy) and not isinstance(policy_or_controls, np.ndarray):
        run_policy = policy_or_controls
        steps = task.horizon if n_steps is None else n_steps
        if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 1:
            raise ConfigError(f"n_steps must be a positive integer, got {n_steps!r}")
        n_total = int(steps)
    else:
        run_policy = _open_loop(policy_or_controls, n_u)
        n_total = run_policy.shape[0]
        if n_steps is not None and n_steps != n_total:
            raise ConfigError(f"n_steps={n_steps} contradicts the {n_total} open-loop controls")
    gen = make_rng(rng)
    ctx = task.sample_context(gen) if context is None else task.check_context(context)
    x = check_array("initial state", task.initial_state(gen, ctx), (task.n_x,))
    std = np.asarray(task.control_noise_std, dtype=np.float64)
    eps = gen.standard_normal((n_total, n_u)) * std if noise else np.zeros((n_total, n_u))
    lo, hi = task.control_bounds

    step = (task.transition if backend == "symbolic"
            else simulator_step(task.simulator(), x))

    def cost(x_t: FloatArray, u: FloatArray, x_next: FloatArray, t: int) -> float:
        return task.step_cost(x_t, u, t) + float(task.event_cost(x_t, u, x_next, t))

    run = simulate(step, run_policy, x, eps, (lo, hi), n_steps=n_total, n_u=n_u,
                   terminated=task.terminated, stage_cost=cost,
                   label=f"rollout of {task.name!r} ({backend})")
    traj = Trajectory(
        states=run.states,
        controls=run.controls,
        dt=task.dt,
        step_costs=run.step_costs,
        terminated=run.terminated,
        context=ctx,
        info={"backend": backend, "commanded": run.actions, "noise": eps[:run.n_steps].copy()},
    )
    return Rollout(trajectory=traj, cost=float(task.extrinsic_cost(traj)), backend=backend)
