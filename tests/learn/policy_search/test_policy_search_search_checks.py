"""The checks of the ask/tell bases (episode- and step-based) and of the step records, every
message in full: what a search refuses and how it names the argument, and that accepted input
comes back as float arrays. Written for the survivors of the mutation run (docs/mutation)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import (
    BoundsError,
    ConfigError,
    NonFiniteError,
    ShapeError,
    SolverError,
)
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search import (
    CMAES,
    PI2,
    BoxSpace,
    Budget,
    EpisodeBasedSearch,
    StepRollout,
)
from ocskills.learn.policy_search.budget import run_iterations
from ocskills.learn.policy_search.gaussian_step import check_step_data
from ocskills.learn.policy_search.unit_gaussian import UnitMean, check_rate

SPACE = BoxSpace([-1.0, 0.0, 2.0], [1.0, 3.0, 2.5])
NOISE = np.zeros((3, 3))


class Stub(UnitMean, EpisodeBasedSearch):
    """Proposes whatever ``out`` holds."""

    out: object = None
    popsize = 2

    def __init__(self) -> None:
        super().__init__(SPACE, seed=0)
        self._u = np.full(3, 0.5)

    def _ask(self) -> FloatArray:
        return self.out  # type: ignore[return-value]

    def _tell(self, params: FloatArray, costs: FloatArray) -> None:
        pass


@pytest.mark.parametrize(("out", "message"), [
    ([0.0, 1.0, 2.2], r"^Stub produced invalid candidates of shape \(3,\)$"),
    ([[0.0, 1.0]] * 2, r"^Stub produced invalid candidates of shape \(2, 2\)$"),
    ([[0.0, 1.0, np.nan]] * 2, r"^Stub produced invalid candidates of shape \(2, 3\)$"),
    ([[0.0, 1.0, 9.0]] * 2, r"^Stub produced candidates outside the bounds$"),
])
def test_invalid_candidates_are_solver_errors(out: object, message: str) -> None:
    s = Stub()
    s.out = out
    with pytest.raises(SolverError, match=message):
        s.ask()


def test_integer_candidates_come_back_as_floats() -> None:
    s = Stub()
    s.out = [[0, 1, 2], [1, 3, 2]]
    x = s.ask()
    assert x.dtype == np.float64
    np.testing.assert_array_equal(x, [[0.0, 1.0, 2.0], [1.0, 3.0, 2.0]])


def test_tell_names_its_arguments() -> None:
    cma, pi2 = CMAES(SPACE, seed=0), PI2(SPACE, 3, popsize=2, seed=0)
    recs = [StepRollout(np.ones(3), NOISE)] * 2
    bad = r"^params must have shape \(any, 3\), got shape \(2, 2\)$"
    with pytest.raises(ShapeError, match=bad):
        cma.tell(np.ones((2, 2)), [1.0, 2.0])
    with pytest.raises(ShapeError, match=bad):
        cma.tell_rollouts(np.ones((2, 2)), recs)
    with pytest.raises(ShapeError, match=bad):
        pi2.tell_rollouts(np.ones((2, 2)), recs)
    with pytest.raises(BoundsError, match=r"^params\[0\]\[0\] = 9 lies outside"):
        pi2.tell_rollouts(np.full((2, 3), 9.0), recs)
    with pytest.raises(ConfigError, match=r"^CMAES explores episode-wise and cannot use per-step "
                                          r"noise; tell it noise-free roll-outs \(noise == 0\) "
                                          r"or use a step-based method such as PI2$"):
        cma.tell_rollouts(cma.ask()[:2], [StepRollout(np.ones(3), NOISE + 1.0)] * 2)


def test_bad_rollout_records() -> None:
    pi2 = PI2(SPACE, 3, popsize=2, seed=0)
    params, _ = pi2.ask_steps()
    with pytest.raises(ConfigError, match=r"^rollouts\[1\] must be a StepRollout, got tuple$"):
        pi2.tell_rollouts(params, [StepRollout(np.ones(3), NOISE), (1, 2)])  # type: ignore[list-item]
    with pytest.raises(ShapeError, match=r"^rollouts\[0\]\.noise must have shape \(3, 3\), "
                                         r"got shape \(3, 2\)$"):
        pi2.tell_rollouts(params, [StepRollout(np.ones(3), np.zeros((3, 2)))] * 2)
    with pytest.raises(ShapeError, match=r"^step_costs must have shape \(any,\), got shape "
                                         r"\(3, 1\)$"):
        StepRollout(np.ones((3, 1)), NOISE)
    with pytest.raises(ShapeError, match=r"^step_costs must have shape \(any,\), got shape "
                                         r"\(0,\)$"):
        StepRollout(np.ones(0), np.zeros((0, 3)))
    with pytest.raises(NonFiniteError, match=r"^final_cost must be finite \(no NaN or inf\), "
                                             r"found non-finite entries$"):
        StepRollout(np.ones(3), NOISE, float("nan"))


def test_a_record_of_lists_holds_float_arrays() -> None:
    """C = sum q + phi = 1 + 2 + 0.5; S_t = phi + sum_{j >= t} q_j = [3.5, 2.5] (exact)."""
    r = StepRollout([1, 2], [[0, 0, 0], [0, 0, 1]], 0.5,  # type: ignore[arg-type]
                    [[1, 1, 1], [0, 1, 0]])  # type: ignore[arg-type]
    for a in (r.step_costs, r.noise, r.basis):
        assert isinstance(a, np.ndarray) and a.dtype == np.float64
    assert r.cost == 3.5 and r.n_steps == 2
    np.testing.assert_array_equal(r.cost_to_go(), [3.5, 2.5])
    assert type(StepRollout(np.ones(3), NOISE, 2).final_cost) is float  # an int is converted
    with pytest.raises(ShapeError, match=r"^basis must have shape \(3, 3\), got shape "
                                         r"\(3, 2\)$"):
        StepRollout(np.ones(3), NOISE, 0.0, np.ones((3, 2)))
    with pytest.raises(ConfigError,
                       match=r"^give n_iterations and/or n_episodes as the search budget$"):
        Budget()


@pytest.mark.parametrize(("args", "message"), [
    ((np.ones((2, 3)), np.ones((2, 3)), np.ones(3)),
     r"^e must have shape \(any, any, any\), got shape \(2, 3\)$"),
    ((np.ones((2, 3, 2)), np.ones((2, 4)), np.ones(2)),
     r"^q must have shape \(2, 3\), got shape \(2, 4\)$"),
    ((np.ones((2, 3, 2)), np.ones((2, 3)), np.ones(3)),
     r"^sigma must have shape \(2,\), got shape \(3,\)$"),
])
def test_step_data_messages(args: tuple, message: str) -> None:
    with pytest.raises(ShapeError, match=message):
        check_step_data(*args)


def test_rates_are_float_arrays() -> None:
    r = check_rate("rate", 1, 3)
    assert r.dtype == np.float64
    np.testing.assert_array_equal(r, [1.0, 1.0, 1.0])


def test_a_budget_of_one_episode_runs_one_iteration() -> None:
    """Episodes counted from 0: n_episodes = 1 runs one iteration of 2 episodes; 5 runs three
    (2, 4, 6: none starts once 5 are used)."""
    def counter() -> object:
        calls: list[int] = []

        def iteration() -> tuple[int, bool, str]:
            calls.append(1)
            return 2 * len(calls), True, "note"
        return iteration

    for n_episodes, expected in ((1, 1), (5, 3)):
        assert run_iterations(Budget(n_episodes=n_episodes), CMAES(SPACE, seed=0),
                              counter()) == (expected, "n_episodes")  # type: ignore[arg-type]


def test_the_progress_bar_only_when_asked(capsys: pytest.CaptureFixture[str]) -> None:
    """tqdm on stderr: the search's name, n of n_iterations, the episodes in the postfix."""
    def iteration() -> tuple[int, bool, str]:
        return 5, True, "cost=1"

    run_iterations(Budget(n_iterations=3), CMAES(SPACE, seed=0), iteration)
    assert capsys.readouterr().err == ""
    run_iterations(Budget(n_iterations=3), CMAES(SPACE, seed=0), iteration, progress=True)
    err = capsys.readouterr().err
    assert "CMAES" in err and "3/3" in err and "cost=1, episodes=5" in err
    assert "4/3" not in err and "6/3" not in err


def test_noise_clipped_at_a_bound_executes_the_bound_exactly() -> None:
    """From the upper corner with a rate of 5, every step clipped there has noise exactly 0
    (theta + 0 = upper, no ulp nudged inward); the lower corner likewise (seed 9)."""
    for corner in (SPACE.upper, SPACE.lower):
        pi2 = PI2(SPACE, 4, mean=corner, exploration_rate=5.0, popsize=6, seed=9)
        params, noise = pi2.ask_steps()
        at_bound = (params + noise[:, 0, :] == corner)
        assert at_bound.sum() > 3
        assert np.all(noise[:, 0, :][at_bound] == 0.0)
