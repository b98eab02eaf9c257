"""Two refusals no test reached (docs/mutation/learn_policy_search.md, session 10c).

``StepBasedSearch.ask_steps`` refusing the noise of a subclass (wrong shape, steps outside the
box), driven by a stub search; and the refused step of VIP's line search
(``minimize_iprojection``, Sec. 10.4.2): a start so close to the minimizer that every trial
length of the first step raises ``KL(q || p_R)``, so the point stays and ``delta`` shrinks
16-fold before the second step.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from vip_problems import random_projection_problem

from ocskills.core.exceptions import SolverError
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search import BoxSpace, StepBasedSearch, StepRollout
from ocskills.learn.policy_search.contextual import (
    ProjectionParams,
    ProjectionProblem,
    iprojection_objective,
    minimize_iprojection,
)


class BadNoise(StepBasedSearch):
    """A step search that returns the noise it is given (2 roll-outs, mean 0)."""

    def __init__(self, noise: FloatArray) -> None:
        super().__init__(BoxSpace([-1.0], [1.0]), n_steps=3, seed=0)
        self._noise = np.asarray(noise, dtype=np.float64)

    @property
    def popsize(self) -> int:
        return 2

    def _ask_steps(self) -> tuple[FloatArray, FloatArray]:
        return np.zeros((2, 1)), self._noise

    def _tell_rollouts(self, params: FloatArray, rollouts: list[StepRollout]) -> None:
        pass

    def _mean(self) -> FloatArray:
        return np.zeros(1)

    def _get_state(self) -> dict[str, Any]:
        return {}

    def _set_state(self, state: dict[str, Any]) -> None:
        pass


def test_ask_steps_returns_noise_of_the_right_shape_inside_the_box() -> None:
    # steps at exactly +-1 (the bounds) are inside
    noise = np.array([[[1.0], [0.5], [-1.0]], [[0.0], [0.0], [0.0]]])
    params, out = BadNoise(noise).ask_steps()
    np.testing.assert_array_equal(params, np.zeros((2, 1)))
    np.testing.assert_array_equal(out, noise)


@pytest.mark.parametrize("shape", [(2, 2, 1), (2, 3, 2), (1, 3, 1), (2, 3)])
def test_ask_steps_refuses_noise_of_another_shape(shape: tuple[int, ...]) -> None:
    expected = rf"^BadNoise produced noise of shape \({', '.join(map(str, shape))},?\)$"
    with pytest.raises(SolverError, match=expected):
        BadNoise(np.zeros(shape)).ask_steps()


def test_ask_steps_refuses_a_step_outside_the_bounds() -> None:
    # one step of one roll-out at 1 + 1e-9 (the box is [-1, 1])
    noise = np.zeros((2, 3, 1))
    noise[1, 2, 0] = 1.0 + 1e-9
    with pytest.raises(SolverError,
                       match=r"^BadNoise produced step parameters outside the bounds$"):
        BadNoise(noise).ask_steps()


_FACTORS = np.array([4.0, 1.0, 0.25, 1.0 / 16, 1.0 / 64, 1.0 / 256])

# 300 steps of minimize_iprojection from random_projection_problem(1, 1, 6, 3, 1, 2.0)'s
# parameters (the values printed to 16 digits), then log v_0 moved by 3e-3
_NEAR_MINIMUM = ProjectionParams(
    np.array([[-3.0577719489722575 + 3e-3, -7.508010202179131, -4.706912021878424, 0.0,
               -6.211553425139742, -9.489134798255133]]),
    np.array([-8.90773650815129]), np.array([-2.767624917896399]),
    np.array([[2.207402559150679, -1.8654204636182228, -2.132056093695355]]),
    np.array([[-2.6498949649986914]]))


def _trials(problem: ProjectionProblem, start: ProjectionParams, delta: float
            ) -> tuple[list[ProjectionParams], FloatArray]:
    """The line search's six trial points ``x - eta_f g`` and their objective values.

    ``eta_f = delta f / max |g|`` for ``f`` in ``{4, 1, 1/4, 1/16, 1/64, 1/256}``; no point
    here is near the log bounds (+-60), so no clip is needed.
    """
    _, grad = iprojection_objective(problem, start)
    gmax = max(float(np.max(np.abs(g))) for g in grad)
    direction = ProjectionParams(*(-g for g in grad))
    points = [start.step(direction, np.array([delta * f / gmax])) for f in _FACTORS]
    values = np.array([iprojection_objective(problem, p, gradient=False)[0][0] for p in points])
    return points, values


def test_a_refused_step_keeps_the_point_and_shrinks_delta_16_fold() -> None:
    # by hand from the acceptance rule (a trial is taken only if it lowers the objective):
    # at delta = 1 every trial raises the value (the smallest by ~2e-4), so step 1 returns the
    # start exactly; step 2 then tries delta = 1/16 and takes the best of its trials (a
    # length of 1/64 of delta lowers the value by ~7e-5); round-off 1e-12
    problem, _ = random_projection_problem(1, 1, 6, 3, 1, log_scale=2.0)
    start = _NEAR_MINIMUM
    value = iprojection_objective(problem, start, gradient=False)[0]
    _, first = _trials(problem, start, 1.0)
    assert np.all(first > value[0] + 1e-4)
    out, out_value = minimize_iprojection(problem, start, 1)
    for name in ProjectionParams._fields:
        np.testing.assert_array_equal(getattr(out, name), getattr(start, name), err_msg=name)
    np.testing.assert_array_equal(out_value, value)

    points, second = _trials(problem, start, 1.0 / 16)
    best = int(np.argmin(second))
    assert second[best] < value[0] - 5e-5
    expected = points[best].normalized()
    out, out_value = minimize_iprojection(problem, start, 2)
    np.testing.assert_allclose(out_value, second[best], rtol=0, atol=1e-12)
    for name in ProjectionParams._fields:
        np.testing.assert_allclose(getattr(out, name), getattr(expected, name), rtol=0,
                                   atol=1e-12, err_msg=name)
