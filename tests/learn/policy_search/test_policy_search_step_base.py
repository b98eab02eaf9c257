"""The base of the step-based Gaussian searches (Sec. 9.2, eq. (9.3)) by hand: the arrays the
update sees (unit noise, step costs with the final cost on the last step, basis; one step per
episode), the exploration drawn as sigma * width * the generator's normals, the noise
re-expressed around the mean, the clip of the mean, the messages in full. A recording
subclass stands in for REINFORCE & co. Tolerance 1e-12 (round-off) unless stated. Written for
the survivors of the mutation run (docs/mutation)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search import BoxSpace, GaussianStepSearch, StepRollout
from ocskills.learn.policy_search.gaussian_step import step_arrays

TOL = 1e-12
SPACE = BoxSpace([-1.0, 0.0, 2.0], [1.0, 3.0, 2.5])  # unequal widths


class Recorder(GaussianStepSearch):
    """Keeps what ``_delta`` receives and returns a fixed step."""

    step = np.zeros(3)

    def _delta(self, e: FloatArray, q: FloatArray, basis: FloatArray | None) -> FloatArray:
        self.seen = (e.copy(), q.copy(), basis)
        return self.step


def records(seed: int, k: int = 3, t: int = 4, basis: bool = True) -> list[StepRollout]:
    rng = np.random.default_rng(seed)
    return [StepRollout(rng.uniform(size=t), rng.normal(size=(t, 3)) * 0.01,
                        float(rng.uniform(1.0, 2.0)),
                        rng.uniform(size=(t, 3)) if basis else None) for _ in range(k)]


def test_step_arrays_by_hand() -> None:
    """e = noise / width, q = step costs with phi on the last step, the basis stacked (seed 0)."""
    recs = records(0)
    e, q, basis = step_arrays(recs, SPACE.width, per_episode=False)
    for k, r in enumerate(recs):
        np.testing.assert_allclose(e[k], r.noise / SPACE.width, atol=TOL)
        np.testing.assert_allclose(q[k], r.step_costs + [0, 0, 0, r.final_cost], atol=TOL)
        np.testing.assert_array_equal(basis[k], r.basis)  # type: ignore[index]
    e, q, basis = step_arrays(recs, SPACE.width, per_episode=True)
    assert e.shape == (3, 1, 3) and q.shape == (3, 1) and basis is None
    for k, r in enumerate(recs):
        np.testing.assert_allclose(e[k, 0], r.noise[0] / SPACE.width, atol=TOL)
        assert q[k, 0] == pytest.approx(r.step_costs.sum() + r.final_cost, abs=TOL)
    assert step_arrays(records(1, basis=False), SPACE.width, False)[2] is None


def test_step_arrays_messages() -> None:
    recs = [records(2, k=1)[0], records(3, k=1, t=2)[0]]
    with pytest.raises(ShapeError, match=r"^rollouts \(all must have the same number of steps\) "
                                         r"must have shape \(4,\), got shape \(2, 4\)$"):
        step_arrays(recs, SPACE.width, False)
    recs = [records(2, k=1)[0], records(3, k=1, basis=False)[0]]
    with pytest.raises(ConfigError, match=r"^either every roll-out carries basis activations "
                                          r"or none does$"):
        step_arrays(recs, SPACE.width, False)


@pytest.mark.parametrize("noise", ["step", "episode"])
def test_exploration_is_sigma_width_times_the_normals(noise: str) -> None:
    """noise[k, t] = sigma * width * z (z of default_rng(seed); one z per roll-out held over the
    steps with noise="episode"), around the mean, well inside the box (seed 4)."""
    sigma = np.array([0.01, 0.02, 0.03])
    mean = np.array([0.1, 1.0, 2.2])
    s = Recorder(SPACE, 4, mean, exploration_rate=sigma, popsize=3, noise=noise, seed=4)
    params, eps = s.ask_steps()
    z = np.random.default_rng(4).standard_normal((3, 4 if noise == "step" else 1, 3))
    np.testing.assert_allclose(params, np.tile(mean, (3, 1)), atol=TOL)
    np.testing.assert_allclose(eps, np.broadcast_to(z * sigma * SPACE.width, (3, 4, 3)),
                               atol=TOL)


@pytest.mark.parametrize("noise", ["step", "episode"])
def test_the_update_sees_the_noise_around_the_current_mean(noise: str) -> None:
    """Nominal parameters away from the mean shift e by to_unit(params) - u; "episode" gives one
    step with the episode cost and no basis (seed 5)."""
    s = Recorder(SPACE, 4, popsize=3, noise=noise, seed=5)
    recs = records(6)
    params = SPACE.from_unit(np.array([[0.5, 0.5, 0.5], [0.6, 0.5, 0.4], [0.5, 0.2, 0.5]]))
    s.tell_rollouts(params, recs)
    e, q, basis = s.seen
    offset = (SPACE.to_unit(params) - 0.5)[:, None, :]
    e0, q0, b0 = step_arrays(recs, SPACE.width, noise == "episode")
    np.testing.assert_allclose(e, e0 + offset, atol=TOL)
    np.testing.assert_array_equal(q, q0)
    if noise == "step":
        np.testing.assert_array_equal(basis, b0)
    else:
        assert basis is None and e.shape == (3, 1, 3)


def test_the_mean_is_clipped_into_the_unit_cube() -> None:
    """A step of (-5, 5, 0.25) from the center: u = (0, 1, 0.75); the next nominal parameters
    start there (seed 7)."""
    s = Recorder(SPACE, 2, popsize=2, seed=7)
    s.step = np.array([-5.0, 5.0, 0.25])
    params, noise = s.ask_steps()
    s.tell_rollouts(params, [StepRollout(np.ones(2), noise[k]) for k in range(2)])
    np.testing.assert_allclose(s.ask_steps()[0][0], SPACE.from_unit([0.0, 1.0, 0.75]), atol=TOL)


def test_defaults() -> None:
    s = Recorder(SPACE, 3)
    np.testing.assert_array_equal(s.sigma, [0.05, 0.05, 0.05])
    assert s.popsize == 10 and s.noise_mode == "step" and s.n_steps == 3
    np.testing.assert_allclose(s.mean, SPACE.center, atol=TOL)


def test_a_mean_outside_the_box_is_named() -> None:
    with pytest.raises(BoundsError, match=r"^mean\[0\] = 5 lies outside its range \[-1, 1\]$"):
        Recorder(SPACE, 3, [5.0, 1.0, 2.1])
    with pytest.raises(ShapeError, match=r"^mean must have shape \(3,\), got shape \(2,\)$"):
        Recorder(SPACE, 3, [0.0, 1.0])
