"""Optimized LAWER's activations (eqs. (7.6)-(7.9)): the schedule, the step's edge cases, messages.

Written against the surviving mutants of ``make mutation`` on ``activations.py`` (README,
Development): the thesis' defaults (Sec. 7.5.1.1), the refresh schedule at ``M_opt = 1``, what
``on_step`` receives, the start activations at row sums 0 and in (0, 1], the step on a zero
gradient and on no data, the documented ranges at their ends, messages in full.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy import sparse

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.learn.value.activations import (
    ActivationProblem,
    activation_gradient,
    activation_step,
    initial_activations,
    make_problem,
    optimize_activations,
)

KERNEL = sparse.csr_matrix(np.kron(np.eye(2), np.ones((3, 3))))
Q = np.array([-1.0, -2.0, -0.5, -3.0, -1.5, -2.5])


class Refresh:
    """A refresh whose advantages change with every call (so the schedule shows in ``u``)."""

    def __init__(self) -> None:
        self.calls: list[np.ndarray] = []

    def __call__(self, u: np.ndarray) -> ActivationProblem:
        self.calls.append(u.copy())
        shift = np.cos(np.arange(6) + len(self.calls))
        return make_problem(Q, Q - shift, KERNEL)


def test_defaults_are_the_thesis_settings() -> None:
    # eta = 1, lambda = 0.025, N_opt = 1000, M_opt = 100 (Sec. 7.5.1.1): the defaults give the
    # explicit call's activations bit for bit, after 10 refreshes
    u0 = initial_activations(KERNEL, 1.0)
    plain, explicit = Refresh(), Refresh()
    u = optimize_activations(u0, plain)[0]
    v = optimize_activations(u0, explicit, 1.0, 0.025, 1000, 100, 0.01)[0]
    np.testing.assert_array_equal(u, v)
    assert len(plain.calls) == len(explicit.calls) == 10
    other = optimize_activations(u0, Refresh(), 1.0, 0.025, 1000, 101, 0.01)[0]
    assert np.max(np.abs(other - u)) > 1e-6


@pytest.mark.parametrize("compiled", [True, False])
def test_refresh_every_step_and_what_on_step_sees(compiled: bool) -> None:
    # M_opt = 1 is valid: a refresh before each of the 3 steps; on_step gets k = 0, 1, 2 and the
    # problem of the latest refresh; lambda = 0 is valid (the advantages alone)
    refresh = Refresh()
    seen: list[tuple[int, ActivationProblem]] = []
    problems: list[ActivationProblem] = []

    def keep(u: np.ndarray) -> ActivationProblem:
        problems.append(refresh(u))
        return problems[-1]

    on_step = None if compiled else (lambda k, u, p: seen.append((k, p)))
    optimize_activations(np.full(6, 0.5), keep, 1.0, 0.0, 3, 1, on_step=on_step)
    assert len(refresh.calls) == 3
    if not compiled:
        assert [k for k, _ in seen] == [0, 1, 2]
        assert all(p is q for (_, p), q in zip(seen, problems, strict=True))


def test_start_activations_at_small_and_zero_row_sums() -> None:
    # eta / sum_j w_ij clipped to [0, 1]; a row of sum 0 counts as sum 1; "ones" all 1 (exact)
    w = sparse.csr_matrix(np.array([[0.5, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 2.0]]))
    np.testing.assert_array_equal(initial_activations(w, 0.25), [0.5, 0.25, 0.125])
    np.testing.assert_array_equal(initial_activations(w, 1.0), [1.0, 1.0, 0.5])
    ones = initial_activations(w, 0.25, "ones")
    assert ones.shape == (3,) and np.all(ones == 1.0)
    with pytest.raises(ConfigError, match=r"^unknown activation start 'zeros'; valid: uniform, "
                                          r"ones$"):
        initial_activations(w, 1.0, "zeros")
    # eta must be finite and positive (before: eta = 0 gave all-zero activations, a dead
    # start of the ascent, and eta = inf all ones, silently)
    for eta in (0.0, -0.5, np.inf, np.nan):
        with pytest.raises(ConfigError, match=rf"^eta must be finite and > 0, got {eta}$"):
            initial_activations(w, eta)


def test_normalizer_z_and_the_advantage_term() -> None:
    # Z = mean_i |Q(s_i, a_i)| of eq. (7.8), also below 1 (here 0.5); 1 where it would be 0
    # (all Q = 0) or for no data (without a warning); with lambda = 0 the gradient of eq.
    # (7.9) is A / Z (round-off 1e-15)
    q = np.array([-0.25, 0.5, -0.75, 0.5, -0.25, -0.75])
    v = q - np.arange(6.0)
    prob = make_problem(q, v, KERNEL)
    assert prob.z == pytest.approx(0.5, abs=1e-15)
    np.testing.assert_allclose(activation_gradient(np.full(6, 0.3), prob, 1.0, 0.0),
                               np.arange(6.0) / 0.5, rtol=1e-15)
    assert make_problem(np.zeros(6), v, KERNEL).z == 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        empty = make_problem(np.zeros(0), np.zeros(0), sparse.csr_matrix((0, 0)))
    assert empty.z == 1.0 and empty.advantages.shape == (0,)
    np.testing.assert_array_equal(prob.rowsum, np.full(6, 3.0))


@pytest.mark.parametrize("rule", ["projected", "raw"])
def test_step_on_a_zero_gradient_and_on_no_data(rule: str) -> None:
    # a zero gradient only clips u into [0, 1]; no activations give none (exact)
    np.testing.assert_array_equal(
        activation_step(np.array([-0.5, 0.3, 1.5]), np.zeros(3), rule=rule), [0.0, 0.3, 1.0])
    assert activation_step(np.zeros(0), np.zeros(0), rule=rule).shape == (0,)
    with pytest.raises(ConfigError, match=r"^unknown step rule 'newton'; valid: projected, raw$"):
        activation_step(np.zeros(2), np.zeros(2), rule="newton")


def test_messages_and_ranges() -> None:
    refresh = Refresh()
    with pytest.raises(ShapeError, match=r"^Q values must have shape \(any,\), got shape "
                                         r"\(6, 1\)$"):
        make_problem(Q[:, None], Q[:, None], KERNEL)
    with pytest.raises(ShapeError, match=r"^V values must have shape \(6,\), got shape \(5,\)$"):
        make_problem(Q, Q[:5], KERNEL)
    with pytest.raises(ShapeError, match=r"^activation kernel must have shape \(6, 6\), got "
                                         r"shape \(4, 4\)$"):
        make_problem(Q, Q, sparse.eye(4))
    with pytest.raises(ConfigError, match=r"^every row of the activation kernel needs a "
                                          r"positive sum$"):
        make_problem(Q[:2], Q[:2], sparse.csr_matrix(np.array([[1.0, 0.0], [0.0, 0.0]])))
    with pytest.raises(ConfigError, match=r"^need finite eta > 0, lambda >= 0, max_step > 0; "
                                          r"got 1.0, 0.025, 0.0$"):
        optimize_activations(np.ones(6), refresh, max_step=0.0)
    for eta, lam, step in ((np.inf, 0.0, 0.01), (1.0, np.nan, 0.01), (1.0, 0.0, np.inf),
                           (-1.0, 0.0, 0.01)):
        with pytest.raises(ConfigError, match=r"^need finite eta > 0, lambda >= 0, max_step > 0"):
            optimize_activations(np.ones(6), refresh, eta=eta, lam=lam, max_step=step)
    with pytest.raises(ConfigError, match=r"^need N_opt >= 0 and M_opt >= 1, got 5, 0$"):
        optimize_activations(np.ones(6), refresh, n_opt=5, m_opt=0)
    with pytest.raises(ShapeError, match=r"^activations must have shape \(any,\), got shape "
                                         r"\(2, 3\)$"):
        optimize_activations(np.ones((2, 3)), refresh)
    with pytest.raises(ConfigError, match=r"^start activations must lie in \[0, 1\]$"):
        optimize_activations(np.full(6, -0.1), refresh)
    with pytest.raises(ConfigError, match=r"^unknown step rule 'newton'; valid: projected, raw$"):
        optimize_activations(np.ones(6), refresh, rule="newton")
    assert not refresh.calls
