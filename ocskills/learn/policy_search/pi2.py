r"""PI2: Policy Improvement with Path Integrals (Theodorou et al. 2010; thesis ch. 9.2.2).

Notation (Theodorou et al. 2010, JMLR 11, Table 2): ``K`` roll-outs ``tau_k`` of ``T`` steps;
parameters ``theta`` (dim,); step ``t`` of roll-out ``k`` runs with ``theta + eps_{k,t}``
(eq. (9.3) of the thesis); immediate costs ``q_{k,t}``, terminal cost ``phi_k``; basis
activations ``g_{k,t}`` (dim,) through which ``theta`` acts on the controls,
``a_t = g_t^T (theta + eps_t)``.

1. Projection of the noise onto the basis (the part of ``eps`` that changed the controls),

   .. math:: M_{k,t} = \frac{R^{-1} g_{k,t} g_{k,t}^T}{g_{k,t}^T R^{-1} g_{k,t}},

   computed per block of parameters that share one basis (e.g. the weights of one DMP DoF),
   with ``R = r I``; ``M = I`` where no basis is given and ``M = 0`` where ``g = 0``.
2. Cost-to-go of every roll-out and time step,

   .. math:: S_{k,t} = \phi_k + \sum_{j=t}^{T-1} q_{k,j}
             + \frac{1}{2} \sum_{j=t+1}^{T-1} (\theta + M_{k,j}\varepsilon_{k,j})^T R
             (\theta + M_{k,j}\varepsilon_{k,j}).

3. Probabilities per time step with the customary min-max normalization
   (``lambda = (max_k S - min_k S) / h``, ``h = 10``),

   .. math:: P_{k,t} = \frac{\exp(-h \tilde S_{k,t})}{\sum_l \exp(-h \tilde S_{l,t})},
             \qquad \tilde S_{k,t} = \frac{S_{k,t} - \min_l S_{l,t}}
             {\max_l S_{l,t} - \min_l S_{l,t}}.

4. Per-step update :math:`\delta\theta_t = \sum_k P_{k,t} M_{k,t} \varepsilon_{k,t}`.
5. Temporal averaging, per parameter ``j``, weighted by the steps still to go and by the
   parameter's activation ``w_{j,t} = mean_k |g_{k,t,j}|`` (1 without a basis),

   .. math:: [\delta\theta]_j = \frac{\sum_{t=0}^{T-1} (T - t)\, w_{j,t}\,
             [\delta\theta_t]_j}{\sum_{t=0}^{T-1} (T - t)\, w_{j,t}}.

6. ``theta <- clip(theta + delta theta)`` and the exploration decays,
   ``sigma <- max(decay * sigma, sigma_min)``.

The exploration standard deviation ``sigma`` is given in unit-cube coordinates of the
:class:`BoxSpace` (like CMA-ES' exploration rate), i.e. ``eps ~ N(0, diag((sigma * width)^2))``.
Per-step parameters are clipped into the box and the *effective* noise is recorded. With noise
held over the episode (``noise="episode"`` or ``T = 1``) an episode evaluator can drive PI2:
then ``S_{k,t} = C(tau_k)`` and, without a basis, ``M = I`` (the episode-based version).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.seeding import SeedLike
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search.search_space import BoxSpace
from ocskills.learn.policy_search.step_based import StepBasedSearch, StepRollout
from ocskills.learn.policy_search.unit_gaussian import noise_inside

IntArray = NDArray[np.intp]

__all__ = ["PI2", "pi2_delta", "pi2_probabilities", "project_noise"]


def pi2_probabilities(S: ArrayLike, h: float = 10.0) -> FloatArray:
    """Step 3: ``P_{k,t} = exp(-h S~_{k,t}) / sum_l exp(-h S~_{l,t})`` per column ``t``.

    Parameters
    ----------
    S : array_like, shape (K, T)
        Costs-to-go of ``K`` roll-outs at ``T`` steps.
    h : float
        Eliteness ``h = (max S - min S) / lambda``; larger values favour the best roll-outs.

    Returns
    -------
    ndarray, shape (K, T)
        Columns sum to 1; a column with equal costs gives equal probabilities.
    """
    s = np.asarray(S, dtype=np.float64)
    lo = s.min(axis=0, keepdims=True)
    span = s.max(axis=0, keepdims=True) - lo
    norm = np.divide(s - lo, span, out=np.zeros_like(s), where=span > 0)
    e = np.exp(-h * norm)
    return np.asarray(e / e.sum(axis=0, keepdims=True), dtype=np.float64)


def project_noise(
    eps: ArrayLike, basis: ArrayLike | None, blocks: Sequence[IntArray] | None = None
) -> FloatArray:
    """Step 1: ``M_{k,t} eps_{k,t}`` with ``M = g g^T / (g^T g)`` per block (``R = r I``).

    Parameters
    ----------
    eps : array_like, shape (K, T, dim)
        Noise of each roll-out and step.
    basis : array_like, shape (K, T, dim), or None
        Activations ``g``; ``None`` gives ``M = I`` (returns ``eps``).
    blocks : sequence of index arrays, optional
        Parameter groups that share one basis (one projection each); parameters in no block
        keep ``M = I``. ``None``: all parameters form one block.

    Returns
    -------
    ndarray, shape (K, T, dim)
    """
    e = np.asarray(eps, dtype=np.float64)
    if basis is None:
        return e.copy()
    g = np.asarray(basis, dtype=np.float64)
    out = e.copy()
    groups = [np.arange(e.shape[-1])] if blocks is None else list(blocks)
    for idx in groups:
        gb, eb = g[..., idx], e[..., idx]
        gg = np.sum(gb * gb, axis=-1, keepdims=True)  # g^T g
        ge = np.sum(gb * eb, axis=-1, keepdims=True)  # g^T eps
        coef = np.divide(ge, gg, out=np.zeros_like(gg), where=gg > 0)
        out[..., idx] = coef * gb
    return out


def pi2_delta(
    theta: ArrayLike,
    eps: ArrayLike,
    step_costs: ArrayLike,
    final_costs: ArrayLike,
    basis: ArrayLike | None = None,
    *,
    blocks: Sequence[IntArray] | None = None,
    h: float = 10.0,
    control_cost: float = 0.0,
) -> FloatArray:
    """The PI2 parameter update ``delta theta`` (steps 1-5 of the module docstring).

    Parameters
    ----------
    theta : array_like, shape (dim,)
        Current parameters.
    eps : array_like, shape (K, T, dim)
        Executed noise relative to ``theta``.
    step_costs : array_like, shape (K, T)
        Immediate costs ``q_{k,t}``.
    final_costs : array_like, shape (K,)
        Terminal costs ``phi_k``.
    basis : array_like, shape (K, T, dim), optional
        Activations ``g_{k,t}``.
    blocks : sequence of index arrays, optional
        See :func:`project_noise`.
    h : float
        Eliteness of the min-max normalized exponentiation (10 is customary).
    control_cost : float
        ``r`` of ``R = r I`` in the parameter control-cost term of ``S`` (0 switches it off).

    Returns
    -------
    ndarray, shape (dim,)
    """
    th = np.asarray(theta, dtype=np.float64)
    e = np.asarray(eps, dtype=np.float64)
    q = np.asarray(step_costs, dtype=np.float64)
    n_k, n_t, dim = e.shape
    if q.shape != (n_k, n_t):
        raise ShapeError("step_costs", (n_k, n_t), q.shape)
    me = project_noise(e, basis, blocks)  # M_{k,t} eps_{k,t}
    # S_{k,t} = phi_k + sum_{j>=t} q_{k,j} + 1/2 sum_{j>t} (theta + M eps)^T R (theta + M eps)
    S = np.cumsum(q[:, ::-1], axis=1)[:, ::-1] + np.asarray(final_costs, float)[:, None]
    if control_cost:
        ctrl = 0.5 * control_cost * np.sum((th + me) ** 2, axis=-1)  # (K, T)
        ctrl_to_go = np.cumsum(ctrl[:, ::-1], axis=1)[:, ::-1]
        S = S + np.concatenate([ctrl_to_go[:, 1:], np.zeros((n_k, 1))], axis=1)
    P = pi2_probabilities(S, h)  # (K, T)
    d_t = np.einsum("kt,ktd->td", P, me)  # delta theta_t, (T, dim)
    w = np.ones((n_t, dim)) if basis is None else np.mean(np.abs(np.asarray(basis)), axis=0)
    w = w * (n_t - np.arange(n_t, dtype=np.float64))[:, None]  # (T - t) w_{j,t}
    den = w.sum(axis=0)
    num = np.sum(w * d_t, axis=0)
    return np.divide(num, den, out=np.zeros(dim), where=den > 0)


class PI2(StepBasedSearch):
    """PI2 with per-step (or per-episode) Gaussian exploration of the parameters.

    Parameters
    ----------
    space : BoxSpace
        Parameter box (e.g. DMP weights and gains, Table 8.3).
    n_steps : int
        Steps ``T`` of a roll-out.
    mean : array_like, shape (dim,), optional
        Initial parameters; the box center if omitted.
    exploration_rate : float or array_like, shape (dim,)
        Initial noise standard deviation ``sigma`` in unit-cube coordinates.
    popsize : int
        New roll-outs per update ``K`` (Theodorou et al. use 10).
    n_reuse : int
        Best roll-outs of earlier updates re-used in the next one (their noise is re-expressed
        relative to the new mean); 0 disables re-use.
    h : float
        Eliteness of the probabilities (step 3).
    decay : float
        Exploration decay factor per update, in ``(0, 1]``.
    min_exploration : float
        Lower limit of ``sigma`` (unit-cube coordinates).
    noise : {"step", "episode"}
        ``"step"``: a fresh ``eps_t`` at every step (eq. (9.3)); ``"episode"``: one draw per
        roll-out held over the episode.
    blocks : sequence of sequences of int, optional
        Parameter groups sharing one basis (see :func:`project_noise`).
    control_cost : float
        ``r`` of the parameter control cost in ``S`` (0 by default).
    seed : int, Generator, SeedSequence or None
        Source of the exploration noise.

    Notes
    -----
    ``ask_steps()`` returns ``K`` copies of the mean and the noise ``(K, T, dim)``;
    ``tell_rollouts(params, rollouts)`` applies steps 1-6 with ``eps_{k,t} = params_k +
    noise_{k,t} - theta``. The projection and the control cost use ``R = r I`` in parameter
    units.
    """

    def __init__(
        self,
        space: BoxSpace,
        n_steps: int,
        mean: ArrayLike | None = None,
        *,
        exploration_rate: float | Any = 0.05,
        popsize: int = 10,
        n_reuse: int = 0,
        h: float = 10.0,
        decay: float = 1.0,
        min_exploration: float = 0.0,
        noise: str = "step",
        blocks: Sequence[Sequence[int]] | None = None,
        control_cost: float = 0.0,
        seed: SeedLike = None,
    ) -> None:
        super().__init__(space, n_steps, seed=seed)
        sigma = np.broadcast_to(np.asarray(exploration_rate, dtype=np.float64), (space.dim,))
        if not (np.all(np.isfinite(sigma)) and np.all(sigma > 0)):
            raise ConfigError(f"exploration_rate must be > 0, got {exploration_rate!r}")
        if int(popsize) != popsize or popsize < 2:
            raise ConfigError(f"popsize must be an integer >= 2, got {popsize!r}")
        if int(n_reuse) != n_reuse or n_reuse < 0:
            raise ConfigError(f"n_reuse must be a non-negative integer, got {n_reuse!r}")
        if not (0.0 < decay <= 1.0):
            raise ConfigError(f"decay must lie in (0, 1], got {decay!r}")
        if not (h > 0 and np.isfinite(h)):
            raise ConfigError(f"h must be > 0, got {h!r}")
        if noise not in ("step", "episode"):
            raise ConfigError(f"noise must be 'step' or 'episode', got {noise!r}")
        if min_exploration < 0 or control_cost < 0:
            raise ConfigError("min_exploration and control_cost must be >= 0")
        self._blocks: list[IntArray] | None = None
        if blocks is not None:
            self._blocks = [np.asarray(b, dtype=np.intp) for b in blocks]
            flat = np.concatenate(self._blocks) if self._blocks else np.array([], np.intp)
            if flat.size and (flat.min() < 0 or flat.max() >= space.dim):
                raise ConfigError(f"block indices must lie in [0, {space.dim})")
            if np.unique(flat).size != flat.size:
                raise ConfigError("a parameter may belong to one block only")
        self._theta = space.center if mean is None else space.check(mean, "mean").copy()
        self._sigma = sigma.copy()
        self._popsize = int(popsize)
        self.n_reuse = int(n_reuse)
        self.h = float(h)
        self.decay = float(decay)
        self.min_exploration = float(min_exploration)
        self.noise_mode = noise
        self.control_cost = float(control_cost)
        # re-used roll-outs: executed per-step parameters (T, dim) and their records
        self._reuse: list[tuple[FloatArray, StepRollout]] = []

    @property
    def popsize(self) -> int:
        """New roll-outs per update ``K``."""
        return self._popsize

    @property
    def exploration(self) -> FloatArray:
        """Current noise standard deviation in unit-cube coordinates, shape (dim,)."""
        return self._sigma.copy()

    def _draw(self, n: int, n_steps: int) -> FloatArray:
        std = self._sigma * self.space.width
        steps = n_steps if self.noise_mode == "step" else 1
        eps = self._rng.standard_normal((n, steps, self.dim)) * std
        eps = np.broadcast_to(eps, (n, n_steps, self.dim))
        # clip the executed parameters into the box; record the effective noise
        return noise_inside(self.space, self._theta, self.space.clip(self._theta + eps))

    def _decay(self) -> None:
        self._sigma = np.maximum(self._sigma * self.decay, self.min_exploration)

    def _ask_steps(self) -> tuple[FloatArray, FloatArray]:
        params = np.repeat(self._theta[None, :], self._popsize, axis=0)
        return params, self._draw(self._popsize, self.n_steps)

    def _tell_rollouts(self, params: FloatArray, rollouts: list[StepRollout]) -> None:
        executed = [params[k][None, :] + r.noise for k, r in enumerate(rollouts)]
        pool = list(zip(executed, rollouts, strict=True)) + self._reuse
        n_steps = {r.n_steps for _, r in pool}
        if len(n_steps) != 1:
            raise ShapeError("rollouts (all must have the same number of steps)",
                             (pool[0][1].n_steps,), tuple(sorted(n_steps)))
        with_basis = {r.basis is not None for _, r in pool}
        if len(with_basis) != 1:
            raise ConfigError("either every roll-out carries basis activations or none does")
        eps = np.stack([x - self._theta for x, _ in pool])
        q = np.stack([r.step_costs for _, r in pool])
        phi = np.array([r.final_cost for _, r in pool])
        basis = (np.stack([r.basis for _, r in pool])  # type: ignore[misc]
                 if with_basis == {True} else None)
        delta = pi2_delta(self._theta, eps, q, phi, basis, blocks=self._blocks, h=self.h,
                          control_cost=self.control_cost)
        self._theta = self.space.clip(self._theta + delta)
        if self.n_reuse:
            order = np.argsort([r.cost for _, r in pool], kind="stable")[: self.n_reuse]
            self._reuse = [pool[i] for i in order]
        self._decay()

    def _mean(self) -> FloatArray:
        return self._theta.copy()

    def _get_state(self) -> dict[str, Any]:
        return {
            "theta": self._theta.copy(),
            "sigma": self._sigma.copy(),
            "reuse": [(x.copy(), r) for x, r in self._reuse],
        }

    def _set_state(self, state: dict[str, Any]) -> None:
        self._theta = np.array(state["theta"], dtype=np.float64)
        self._sigma = np.array(state["sigma"], dtype=np.float64)
        self._reuse = list(state["reuse"])
