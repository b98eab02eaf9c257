r"""Fitted Q-iteration by advantage-weighted regression (Algorithm 1, ch. 4.3).

Each iteration ``k`` (with ``V_0 = 0``):

1. ``Q_{k+1} = Regress(D_k)`` on the targets ``r_i + gamma^{d_i} V_k(s'_i)`` (eq. (4.2));
2. ``A(i) = Q_{k+1}(s_i, a_i) - V_k(s_i)``, the local ``m_A(s_i)``, ``sigma_A(s_i)`` (eq. (4.14))
   and the weights ``u_i = exp(tau (A(i) - m_A(s_i)) / sigma_A(s_i))`` (eq. (4.13));
3. ``V_{k+1} = WeightedRegress(D_V, U)`` on the states (eqs. (4.11), (4.12)), optionally bounded
   by ``max_{i | w_i(s) > 0.001} Q_{k+1}(i)`` (ch. 4.4.1).

The regressions are the hooks ``fit_q`` and ``fit_v`` (generic regressors here; LAWER reuses the
neighbour sets of its LWR fits across iterations); the state neighbour sets of ``s_i`` and
``s'_i`` are found once per FQI run, for the unique rows of ``[s_i; s'_i]`` (within an episode
``s'_t = s_{t+1}``, so this halves the work of every ``V`` fit).

``Q_{k+1}`` is queried only at the data pairs ``(s_i, a_i)``; no maximization over actions.
Options for the readings of the text: ``value_targets="targets"`` regresses ``V`` on the Bellman
targets ``Q~_{k+1}(i)`` (Algorithm 1: ``WeightedRegress(D_k(V_k), U)``; eq. (4.15) names them
``Q_{k+1}``), ``"fitted"`` on the fitted ``Q_{k+1}(s_i, a_i)`` (eq. (4.11)'s ``D_V``); the bound
uses the same values. ``variance_center`` selects the reading of eq. (4.14)
(:mod:`~ocskills.learn.value.advantages`). After the ``L`` iterations the policy of eq. (4.17) is
fitted with the last weights (:mod:`~ocskills.learn.value.awr_policy`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, ShapeError, UnknownNameError
from ocskills.core.seeding import SeedLike
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray, IntArray
from ocskills.learn.regression.base import Predictor, Regressor
from ocskills.learn.regression.lwr import LwrIndex, metric_bandwidth, neighbour_weights
from ocskills.learn.value.advantages import (
    VARIANCE_CENTERS,
    Neighbours,
    advantage_statistics,
    advantage_weights,
    state_index,
    value_bound,
)
from ocskills.learn.value.awr_policy import AwrPolicyModel, fit_awr_policy
from ocskills.learn.value.ce_fqi import ZeroFunction
from ocskills.learn.value.collect import Observation
from ocskills.learn.value.fqi import FitResult, FittedQIteration
from ocskills.learn.value.history import Transitions
from ocskills.learn.value.policies import GaussianPolicy

#: Readings of the values the weighted V-regression is fitted to.
VALUE_TARGETS = ("targets", "fitted")
#: Kernel weight above which a sample counts for the bound of ``V`` (ch. 4.4.1: 0.001).
VALUE_BOUND_THRESHOLD = 1e-3


class AwrFqi(FittedQIteration):
    """FQI by advantage-weighted regression with pluggable regressors (module docstring).

    Parameters
    ----------
    n_s : int
        Observation dimension.
    lower, upper : array_like, shape (n_a,)
        Action bounds.
    state_metric : array_like, shape (n_s,) or (n_s, n_s)
        ``D`` of the state kernel (m_A, sigma_A, the bound and the policy).
    q_regressor : Regressor
        ``Regress`` of ``Q`` on ``[s, a]``.
    v_regressor : Regressor
        ``WeightedRegress`` of ``V`` on ``s`` (must accept sample weights).
    tau : float
        Greediness ``tau >= 0`` of the soft-max policy, eq. (4.13).
    value_targets : {"targets", "fitted"}
        Values the V-regression is fitted to (module docstring).
    variance_center : {"own", "query"}
        Reading of eq. (4.14).
    bound_value : bool
        Bound ``V`` by the local maximum of ``Q`` (ch. 4.4.1).
    sigma_init : array_like, shape (n_a,), optional
        Initial exploration std of eq. (4.17) (default: half the action range).
    alpha0 : float
        Weight of ``sigma_init^2`` (thesis: 3).
    neighbours : int, optional
        ``k`` of the kernel sums and the policy fit.
    compiled : bool
        Compute the kernel statistics of eq. (4.14) and the bound with the compiled kernels of
        :mod:`~ocskills.learn.value.advantage_kernel` (round-off from the numpy reference
        arithmetic of :mod:`~ocskills.learn.value.advantages`, the default here).
    threads : int
        Threads of the neighbour searches and the compiled kernels (results do not depend on
        it; experiments run trials side by side with 1 each).
    gamma, iterations, seed
        See :class:`~ocskills.learn.value.fqi.FittedQIteration`.
    """

    def __init__(
        self,
        n_s: int,
        lower: ArrayLike,
        upper: ArrayLike,
        state_metric: ArrayLike,
        q_regressor: Regressor,
        v_regressor: Regressor,
        tau: float = 1.0,
        *,
        value_targets: str = "targets",
        variance_center: str = "own",
        bound_value: bool = False,
        sigma_init: ArrayLike | None = None,
        alpha0: float = 3.0,
        neighbours: int | None = None,
        compiled: bool = False,
        threads: int = 1,
        gamma: float = 0.99,
        iterations: int = 50,
        seed: SeedLike = None,
    ) -> None:
        super().__init__(n_s, lower, upper, gamma, iterations, seed)
        lo, hi = self.lower, self.upper
        if value_targets not in VALUE_TARGETS:
            raise UnknownNameError("value target", value_targets, VALUE_TARGETS)
        if variance_center not in VARIANCE_CENTERS:
            raise UnknownNameError("variance center", variance_center, VARIANCE_CENTERS)
        advantage_weights(np.zeros(1), np.zeros(1), np.ones(1), tau)  # validates tau
        if not (np.isfinite(alpha0) and alpha0 >= 0):
            raise ConfigError(f"alpha0 must be >= 0, got {alpha0}")
        self.state_bandwidth = metric_bandwidth(state_metric, n_s)
        self.q_regressor, self.v_regressor = q_regressor, v_regressor
        self.tau = float(tau)
        self.value_targets, self.variance_center = value_targets, variance_center
        self.bound_value = bool(bound_value)
        if sigma_init is None:
            sig = (hi - lo) / 2.0
        else:
            sig = check_array("sigma_init", sigma_init, (lo.shape[0],))
        if not np.all(np.isfinite(sig) & (sig >= 0)):
            raise ConfigError(f"sigma_init must be finite and >= 0, got {sig.tolist()}")
        self.alpha0 = float(alpha0)
        self.neighbours = neighbours
        if int(threads) != threads or threads < 1:
            raise ConfigError(f"threads must be a positive integer, got {threads!r}")
        self.compiled, self.threads = bool(compiled), int(threads)
        self.q: Predictor = ZeroFunction()
        self.v: Predictor = ZeroFunction()
        self.weights: FloatArray = np.zeros(0)
        self.policy_model = AwrPolicyModel(sig, self.alpha0, neighbours=neighbours)
        self._index: LwrIndex | None = None
        self._near: Neighbours | None = None
        self._queries: FloatArray = np.zeros((0, n_s))
        self._query_rows: IntArray = np.zeros(0, dtype=np.int64)
        self._near_states: Neighbours | None = None
        self._v_states: FloatArray = np.zeros(0)

    def start(self, data: Transitions) -> None:
        """Index the data states and find the state neighbours of ``s_i``, ``s'_i``; ``V_0 = 0``."""
        if data.n_a != self.lower.shape[0]:
            raise ShapeError("actions", (None, self.lower.shape[0]), data.actions.shape)
        self._index = state_index(data.states, self.state_bandwidth)
        # [s_i; s'_i] without repeats: s'_t = s_{t+1} within an episode, so about half of the
        # 2N queries recur; V is evaluated at the unique rows and gathered back.
        self._queries, rows = np.unique(
            np.vstack([data.states, data.next_states]), axis=0, return_inverse=True
        )
        self._query_rows = rows.reshape(-1)
        self._near = neighbour_weights(
            self._index, self._queries / self.state_bandwidth, k=self.neighbours,
            workers=self.threads,
        )
        at_states = self._query_rows[: data.n]
        self._near_states = (self._near[0][at_states], self._near[1][at_states])
        self._v_states = np.zeros(data.n)
        self.weights = np.ones(data.n)

    def fit_q(self, data: Transitions, targets: FloatArray) -> FloatArray:
        """``Q_{k+1} = Regress(D_k)``; returns ``Q_{k+1}(s_i, a_i)`` (N,)."""
        self.q = self.q_regressor.fit(data.state_actions, targets)
        return self.q.predict(data.state_actions)

    def fit_v(self, data: Transitions, values: FloatArray, weights: FloatArray) -> FloatArray:
        """``V_{k+1} = WeightedRegress``; returns it at the unique rows of ``[s_i; s'_i]``."""
        self.v = self.v_regressor.fit(data.states, values, weights)
        return self.v.predict(self._queries)

    def iterate(self, data: Transitions, targets: FloatArray) -> FloatArray:
        """Steps 1-3 of the module docstring; returns ``V_{k+1}(s'_i)``."""
        index, near, at_states = self._index, self._near, self._near_states
        if index is None or near is None or at_states is None or index.n_samples != data.n:
            raise ConfigError("AwrFqi.iterate needs start(data) first (FittedQIteration.fit)")
        q_fit = self.fit_q(data, targets)
        adv = q_fit - self._v_states
        if self.compiled:  # numba is imported on first use: it takes seconds to load
            from ocskills.learn.value.advantage_kernel import advantage_statistics_on

            m_a, s_a = advantage_statistics_on(*at_states, adv, self.variance_center == "own")
        else:
            m_a, s_a = advantage_statistics(index, adv, self.variance_center, near=at_states)
        u = advantage_weights(adv, m_a, s_a, self.tau)
        y = targets if self.value_targets == "targets" else q_fit
        values = self.fit_v(data, y, u)
        if self.bound_value:
            values = np.minimum(values, self._bound(index, y, near))
        values = values[self._query_rows]
        self.weights = u
        self._v_states = values[: data.n]
        return values[data.n:]

    def _bound(self, index: LwrIndex, values: FloatArray, near: Neighbours) -> FloatArray:
        """The bound of ``V`` (ch. 4.4.1) at the unique rows of ``[s_i; s'_i]``."""
        if self.compiled:
            from ocskills.learn.value.advantage_kernel import value_bound_on

            return value_bound_on(*near, values, VALUE_BOUND_THRESHOLD)
        return value_bound(index, self._queries, values, VALUE_BOUND_THRESHOLD, near=near)

    def fit(self) -> FitResult:
        """:meth:`FittedQIteration.fit` with the compiled kernels on ``threads`` threads."""
        if not self.compiled:
            return super().fit()
        from ocskills.learn.regression.lwr_kernel import numba_threads

        with numba_threads(self.threads):
            return super().fit()

    def improve(self, data: Transitions) -> None:
        """Fit the policy of eq. (4.17) with the last advantage weights."""
        self.policy_model = fit_awr_policy(
            data.states, data.actions, self.weights, self.state_bandwidth,
            self.policy_model.sigma_init, self.alpha0, self.neighbours,
            near=self._near_states,
        )

    def policy(self, observe: Observation, explore: bool) -> GaussianPolicy:
        """``N(mu(s), sigma^2(s))`` of eq. (4.17) if ``explore``, else ``mu(s)``."""
        model = self.policy_model
        return GaussianPolicy(
            model.mean, model.std, observe, self.lower, self.upper, self.rng, explore
        )
