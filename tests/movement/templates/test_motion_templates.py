"""Motion templates of Table 7.1: profiles on hand-checked times, successors, state extension."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, NonFiniteError, UnknownNameError
from ocskills.movement.templates import (
    PDBalancer,
    SigmoidTemplate,
    TemplateSet,
    height_from_last_torque,
    swingup_templates,
)

X0 = np.array([np.pi, 0.0])
ZERO = np.zeros(1)


def u(templates: TemplateSet, p: int, t: float, w: list[float], u_last: float = 0.0) -> float:
    """Torque of template ``p`` at time ``t`` [s]."""
    return float(templates.templates[p].torque(X0, t, np.array(w), np.array([u_last]))[0])


def test_m0_formula_at_hand_checked_times() -> None:
    # a0 (1 - 2 / (1 + exp(o0 - o0 t / d0))), written out by hand; round-off tolerance 1e-12
    s = swingup_templates()
    a, o, d = 2.0, 4.0, 0.5
    for t in (0.0, 0.1, 0.25, 0.5):
        expected = a * (1.0 - 2.0 / (1.0 + np.exp(o - o / d * t)))
        assert u(s, 0, t, [a, o, d]) == pytest.approx(expected, abs=1e-12)
    assert u(s, 0, 0.5, [a, o, d]) == pytest.approx(0.0, abs=1e-12)  # falls to 0 at t = d0


def test_m1_positive_m3_negative_ascending_formula() -> None:
    # a1 (2 / (1 + exp(-6 o1 t / d1)) - 1); m3 is m1 with a negative sign (tolerance 1e-12)
    s = swingup_templates()
    a, o, d = 3.0, 0.7, 0.4
    for t in (0.0, 0.05, 0.2, 0.4):
        expected = a * (2.0 / (1.0 + np.exp(-6.0 * o / d * t)) - 1.0)
        assert u(s, 1, t, [a, o, d]) == pytest.approx(expected, abs=1e-12)
        assert u(s, 3, t, [a, o, d]) == pytest.approx(-expected, abs=1e-12)
    assert u(s, 1, 0.0, [a, o, d]) == 0.0


def test_m2_m4_start_at_the_last_torque() -> None:
    # "start" reading: u(0) = u_t exactly; "height" reading: a2 = u_t (tolerance 1e-12)
    s = swingup_templates()
    o, d = 3.0, 0.6
    assert u(s, 2, 0.0, [o, d], u_last=2.5) == pytest.approx(2.5, abs=1e-12)
    assert u(s, 4, 0.0, [o, d], u_last=-1.5) == pytest.approx(-1.5, abs=1e-12)
    assert u(s, 2, d, [o, d], u_last=2.5) == pytest.approx(0.0, abs=1e-12)
    a2 = 2.5 / np.tanh(o / 2)
    t = 0.2
    assert u(s, 2, t, [o, d], 2.5) == pytest.approx(
        a2 * (1 - 2 / (1 + np.exp(o - o / d * t))), abs=1e-12)
    h = swingup_templates(start_reading="height")
    assert u(h, 2, 0.0, [o, d], 2.5) == pytest.approx(2.5 * np.tanh(o / 2), abs=1e-12)
    assert height_from_last_torque(2.5, o, "height") == 2.5


def test_m5_pd_law_on_wrapped_angle() -> None:
    # -k1 w - k2 w' with w wrapped: q = 2 pi + 0.1 is 0.1 rad from upright (tolerance 1e-12)
    s = swingup_templates()
    m5 = s.templates[5]
    x = np.array([2 * np.pi + 0.1, -0.3])
    assert float(m5.torque(x, 1.0, np.array([10.0, 2.0]), ZERO)[0]) == pytest.approx(
        -10.0 * 0.1 - 2.0 * -0.3, abs=1e-12)
    assert m5.duration(np.array([10.0, 2.0])) == 20.0 and m5.ends_episode


def test_durations_in_steps() -> None:
    s = swingup_templates()
    assert s.templates[1].n_steps(np.array([1.0, 1.0, 0.42]), 0.05) == 8
    assert s.templates[1].n_steps(np.array([1.0, 1.0, 0.05]), 0.05) == 1
    assert s.templates[5].n_steps(np.array([1.0, 1.0]), 0.05) == 400


def test_successor_order_and_balancer() -> None:
    s = swingup_templates()
    assert s.allowed(None) == (0,)
    seq = [0]
    for _ in range(6):
        seq.append(s.allowed(seq[-1])[0])
    assert seq == [0, 3, 4, 1, 2, 3, 4]
    assert all(5 in s.allowed(p) for p in range(5)) and s.allowed(5) == ()
    ends = swingup_templates(balance_after="peak_ends")
    assert [5 in ends.allowed(p) for p in range(5)] == [True, False, True, False, True]


def test_successor_rules_enforced() -> None:
    s = swingup_templates()
    with pytest.raises(ConfigError, match="not allowed after 'm0'; allowed: m3, m5"):
        s.check_next(0, 1)
    with pytest.raises(ConfigError, match="at the start"):
        s.check_next(None, 3)
    with pytest.raises(ConfigError, match="episode has ended"):
        s.check_next(5, 0)
    with pytest.raises(ConfigError, match="outside 0 .. 5"):
        s.check_next(0, 6)
    with pytest.raises(UnknownNameError, match="valid motion template names: m0, m1"):
        s.index("m9")
    assert s.index("m4") == 4


def test_state_extension_of_m2_m4_only() -> None:
    s = swingup_templates()
    z = np.array([[0.1, 0.2, 3.0], [0.4, 0.5, -1.0]])  # [angle, velocity, u_t]
    assert [m.extends_state for m in s.templates] == [False, False, True, False, True, False]
    np.testing.assert_array_equal(s.template_state(2, z), z)
    np.testing.assert_array_equal(s.template_state(1, z), z[:, :2])
    np.testing.assert_array_equal(s.template_state(5, z[0]), z[0, :2])


def test_padding_of_parameters() -> None:
    s = swingup_templates()
    assert s.k_max == 3
    np.testing.assert_array_equal(s.pad(2, [1.0, 0.5]), [1.0, 0.5, 0.0])
    np.testing.assert_array_equal(s.unpad(2, [1.0, 0.5, 0.0]), [1.0, 0.5])


def test_parameters_outside_their_space() -> None:
    s = swingup_templates()
    with pytest.raises(BoundsError, match=r"parameters of template 'm1'\[0\] = 6"):
        s.templates[1].check_parameters([6.0, 1.0, 0.5])
    with pytest.raises(NonFiniteError, match=r"parameters of template 'm1' must be finite .*"
                                             r"entries at flat indices \[1\]"):
        s.templates[1].check_parameters([1.0, np.nan, 0.5])
    with pytest.raises(ValueError, match="shape"):
        s.templates[2].check_parameters([1.0, 1.0, 0.5])


def test_bad_template_definitions() -> None:
    lo, hi = np.array([0.0, 0.1, 0.05]), np.array([5.0, 10.0, 2.0])
    with pytest.raises(ConfigError, match="shape must be"):
        SigmoidTemplate("x", "flat", 1.0, lo, hi)
    with pytest.raises(ConfigError, match="duration d needs a lower bound > 0"):
        SigmoidTemplate("x", "ascending", 1.0, np.zeros(3), hi)
    with pytest.raises(ConfigError, match="3 parameter names"):
        SigmoidTemplate("x", "ascending", 1.0, lo[:2], hi[:2])
    with pytest.raises(ConfigError, match="unknown start reading"):
        swingup_templates(start_reading="end")
    with pytest.raises(ConfigError, match="unknown balance_after"):
        swingup_templates(balance_after="never")
    up = SigmoidTemplate("up", "ascending", 1.0, lo, hi)
    pd = PDBalancer("pd", np.zeros(2), np.ones(2))
    with pytest.raises(ConfigError, match="only templates that end the episode"):
        TemplateSet((up, pd), 0, {0: (), 1: ()})
    with pytest.raises(ConfigError, match="outside 0 .. 1"):
        TemplateSet((up, pd), 0, {0: (2,), 1: ()})
    with pytest.raises(ConfigError, match="distinct"):
        TemplateSet((up, up), 0, {0: (1,), 1: (0,)})
    with pytest.raises(ConfigError, match="exactly the keys"):
        TemplateSet((up, pd), 0, {0: (1,)})
