"""2-link template sets of Sec. 7.5.1.2 / 7.5.2: per-joint profiles, gain matrices, successors."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, NonFiniteError
from ocskills.movement.templates import (
    FixedSequence,
    PDBalancer,
    SetPointRegulator,
    balance_templates,
    run_episode,
    swingup_templates,
)
from ocskills.tasks import make_task

# a non-symmetric gain pair: a transposed K1 or K2, or swapped matrices, change the torque
K1 = np.array([[30.0, 7.0], [-4.0, 9.0]])
K2 = np.array([[5.0, -2.0], [1.5, 3.0]])
GAINS = np.r_[K1.ravel(), K2.ravel()]


def test_parameter_counts_of_the_thesis() -> None:
    # Sec. 7.5.1.2: 5 parameters for m0, m1, m3, 3 for m2, m4, two 2 x 2 matrices for m5;
    # Sec. 7.5.2: m0 with the 8 gains, m1 with 11
    s = swingup_templates(n_joints=2)
    assert [m.k for m in s.templates] == [5, 5, 3, 5, 3, 8]
    assert s.templates[1].parameter_names == ("a1", "o1", "a2", "o2", "d")
    assert s.templates[2].parameter_names == ("o1", "o2", "d")
    assert s.n_u == 2 and s.templates[2].extends_state and not s.templates[1].extends_state
    b = balance_templates()
    assert [m.k for m in b.templates] == [8, 11]
    assert b.templates[1].parameter_names[-3:] == ("q1_set", "q2_set", "d")


def test_two_link_peaks_follow_table_7_1_per_joint() -> None:
    # joint i: a_i (2 / (1 + exp(-6 o_i t / d)) - 1) (m1; m3 negated) and
    # a_i (1 - 2 / (1 + exp(o_i - o_i t / d))) (m0), written out by hand; tolerance 1e-12
    s = swingup_templates(n_joints=2)
    a1, o1, a2, o2, d = 6.0, 0.8, -3.0, 2.5, 0.4
    w = np.array([a1, o1, a2, o2, d])
    x = np.zeros(4)
    for t in (0.0, 0.07, 0.2, 0.4):
        asc = [a * (2.0 / (1.0 + np.exp(-6.0 * o / d * t)) - 1.0) for a, o in ((a1, o1), (a2, o2))]
        desc = [a * (1.0 - 2.0 / (1.0 + np.exp(o - o / d * t))) for a, o in ((a1, o1), (a2, o2))]
        np.testing.assert_allclose(s.templates[1].torque(x, t, w, np.zeros(2)), asc, atol=1e-12)
        np.testing.assert_allclose(s.templates[3].torque(x, t, w, np.zeros(2)),
                                   -np.array(asc), atol=1e-12)
        np.testing.assert_allclose(s.templates[0].torque(x, t, w, np.zeros(2)), desc, atol=1e-12)


def test_two_link_m2_m4_start_at_each_joints_last_torque() -> None:
    # "start" reading: u_i(0) = u_t,i for both joints, 0 at t = d (tolerance 1e-12)
    s = swingup_templates(n_joints=2)
    w = np.array([3.0, 0.7, 0.5])
    last = np.array([4.0, -1.5])
    for p in (2, 4):
        np.testing.assert_allclose(s.templates[p].torque(np.zeros(4), 0.0, w, last), last,
                                   atol=1e-12)
        np.testing.assert_allclose(s.templates[p].torque(np.zeros(4), 0.5, w, last), 0.0,
                                   atol=1e-12)
    # between: joint 2 with its own offset, a_2 = u_t,2 / tanh(o_2 / 2)
    a2 = -1.5 / np.tanh(0.7 / 2)
    t = 0.2
    expected = a2 * (1 - 2 / (1 + np.exp(0.7 - 0.7 / 0.5 * t)))
    assert s.templates[2].torque(np.zeros(4), t, w, last)[1] == pytest.approx(expected, abs=1e-12)


def test_matrix_pd_balancer_and_set_point_regulator() -> None:
    # m5 / balance m0: -K1 wrap(q) - K2 qd; m1: -K1 (q - q*) - K2 qd (tolerance 1e-12)
    q, qd = np.array([2.0 * np.pi + 0.1, -0.2]), np.array([0.3, -1.0])
    x = np.r_[q, qd]
    m5 = swingup_templates(n_joints=2).templates[5]
    wrapped = np.array([0.1, -0.2])
    np.testing.assert_allclose(m5.torque(x, 0.3, GAINS, np.zeros(2)),
                               -K1 @ wrapped - K2 @ qd, atol=1e-12)
    m1 = balance_templates().templates[1]
    set_point = np.array([0.05, 0.6])
    w = np.r_[GAINS, set_point, 0.4]
    xb = np.array([0.02, 0.1, 0.3, -1.0])
    np.testing.assert_allclose(m1.torque(xb, 0.1, w, np.zeros(2)),
                               -K1 @ (xb[:2] - set_point) - K2 @ xb[2:], atol=1e-12)
    assert m1.duration(w) == 0.4 and m1.n_steps(w, 0.01) == 40
    assert balance_templates(hold=3.0).templates[0].duration(GAINS) == 3.0


def test_balance_successors_m0_directly_or_m1_then_m0() -> None:
    b = balance_templates()
    assert b.allowed(None) == (0, 1)
    assert b.allowed(1) == (0,) and b.allowed(0) == ()
    assert b.check_next(None, 1) == 1 and b.check_next(1, 0) == 0
    with pytest.raises(ConfigError, match="'m1' is not allowed after 'm1'; allowed: m0"):
        b.check_next(1, 1)
    with pytest.raises(ConfigError, match="not allowed after 'm0'; allowed: none"):
        b.check_next(0, 1)


def test_balance_episode_runs_m1_then_m0_until_the_horizon() -> None:
    task = make_task("balance2-push", cost="ch7.5.2", push=10.0)
    b = balance_templates(hold=task.duration)
    lqr = [1250.0, 350.0, -1600.0, 60.0, 460.0, 140.0, -570.0, -50.0]
    ep = run_episode(task, b, FixedSequence([(1, [*lqr, 0.0, 0.2, 0.3]), (0, lqr)]), rng=0,
                     max_steps=task.horizon_steps)
    assert [s.template for s in ep.segments] == [1, 0]
    assert ep.segments[0].n_steps == 30  # d = 0.3 s at dt = 10 ms
    assert ep.states.shape == (task.horizon_steps + 1, 4)  # stands for the whole 5 s
    assert ep.segments[1].n_steps == task.horizon_steps - 30  # m0 cut at the horizon
    assert not ep.segments[-1].terminated  # no fall
    lo, hi = task.control_bounds
    assert np.all(ep.controls >= lo) and np.all(ep.controls <= hi)


def test_bad_two_link_input_is_rejected() -> None:
    s = swingup_templates(n_joints=2)
    with pytest.raises(BoundsError, match="parameters of template 'm1'"):
        s.templates[1].check_parameters([11.0, 1.0, 0.0, 1.0, 0.5])  # a1 above 10 Nm
    with pytest.raises(NonFiniteError, match=r"parameters of template 'm2' must be finite .*"
                                             r"entries at flat indices \[2\]"):
        s.templates[2].check_parameters([1.0, 1.0, np.nan])  # NaN duration
    with pytest.raises(ConfigError, match="1 or 2 joints, got 3"):
        swingup_templates(n_joints=3)
    with pytest.raises(ConfigError, match="bounds of shape"):
        PDBalancer("k", np.zeros(2), np.ones(2), n_joints=2)  # needs 8 gains
    with pytest.raises(ConfigError, match="lower bound > 0"):
        SetPointRegulator("r", np.zeros(11), np.ones(11))
    with pytest.raises(ConfigError, match="start index"):
        type(s)(s.templates, start=(), successors=s.successors, n_u=2)
