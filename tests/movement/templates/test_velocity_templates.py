"""Velocity-profile templates of the ch. 10 appendix: closed forms, switches, counts, policy."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.movement.templates import (
    M1Params,
    M2Params,
    VelocityTemplatePolicy,
    VelocityTemplates,
    m1_constants,
    m1_desired,
    m2_constants,
    m2_desired,
    velocity_template_box,
)

# one joint's m1: set-point 0.5 rad from q0 = 0.1 rad, start velocity -0.6 rad/s (a push)
P1 = M1Params(p1=np.array([0.5]), c1=np.array([0.7]), c2=np.array([1.3]), kp=np.array([100.0]),
              kd=np.array([10.0]), d1=np.array([0.4]), d2=np.array([0.6]))
P2 = M2Params(c1=np.array([0.9]), c2=np.array([2.5]), kp=np.array([100.0]),
              kd=np.array([10.0]), d1=np.array([0.3]))
Q0, V0 = np.array([0.1]), np.array([-0.6])


def two_link(seed: int = 0) -> tuple[VelocityTemplates, np.ndarray]:
    lo, hi = velocity_template_box([-0.3, 0.0], [0.7, 1.5], [1000.0, 2000.0], [200.0, 400.0])
    return VelocityTemplates(np.zeros(2), lo, hi), np.random.default_rng(seed).uniform(lo, hi)


def test_m1_velocity_is_the_appendix_formula() -> None:
    # the thesis' sigmoid expressions with the constants k1, k~1 written out; round-off 1e-12
    k1, kt = (float(a[0]) for a in m1_constants(P1.p1, Q0, V0, P1.c1, P1.c2, P1.d1, P1.d2))
    c1, c2, d1, d2, v0 = 0.7, 1.3, 0.4, 0.6, -0.6
    for t in (0.0, 0.1, 0.3, 0.4):
        expected = -k1 * (1.0 - 2.0 / (1.0 + np.exp(-6.0 / d1 * c1 * t))) + v0
        assert m1_desired(t, Q0, V0, P1)[1][0] == pytest.approx(expected, abs=1e-12)
    for t in (0.4001, 0.7, 0.95, 1.0):
        expected = kt * (1.0 - 2.0 / (1.0 + np.exp(-6.0 * c2 * (1.0 - (t - d1) / d2))))
        assert m1_desired(t, Q0, V0, P1)[1][0] == pytest.approx(expected, abs=1e-12)
    # continuity at d1: both formulas agree there (the condition that fixes k~1)
    acc = -k1 * (1.0 - 2.0 / (1.0 + np.exp(-6.0 * c1))) + v0
    dec = kt * (1.0 - 2.0 / (1.0 + np.exp(-6.0 * c2)))
    assert acc == pytest.approx(dec, abs=1e-12)


def test_m1_positions_integrate_the_velocity_and_end_at_the_set_point() -> None:
    t = np.linspace(0.0, 1.5, 150_001)
    q, v = m1_desired(t[:, None], Q0, V0, P1)
    # trapezoid rule on 1e-5 s steps: error ~ h^2 |v''| ~ 1e-10 * 1e2; tolerance 1e-7 rad
    integral = Q0[0] + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:, 0] + v[:-1, 0]) * 1e-5)])
    np.testing.assert_allclose(q[:, 0], integral, atol=1e-7)
    # end of the deceleration phase: at the set-point with zero velocity, and it stays there
    end = t >= 1.0
    np.testing.assert_allclose(q[end, 0], 0.5, atol=1e-12)
    np.testing.assert_allclose(v[end, 0], 0.0, atol=1e-12)


def test_m2_profile_closed_form_continuity_and_limit() -> None:
    k2, kt = (float(a[0]) for a in m2_constants([0.0], Q0, V0, P2.c1, P2.c2, P2.d1))
    for t in (0.35, 0.8, 2.0):
        assert m2_desired(t, Q0, V0, [0.0], P2)[1][0] == pytest.approx(
            kt * np.exp(-2.5 * (t - 0.3)), abs=1e-12)
    acc = -k2 * (1.0 - 2.0 / (1.0 + np.exp(-6.0 * 0.9))) - 0.6
    assert acc == pytest.approx(kt, abs=1e-12)  # no velocity jump at d1
    times = np.linspace(0.0, 3.0, 300_001)
    q, v = m2_desired(times[:, None], Q0, V0, [0.0], P2)
    integral = Q0[0] + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:, 0] + v[:-1, 0]) * 1e-5)])
    np.testing.assert_allclose(q[:, 0], integral, atol=1e-7)
    # converges to the upright value: after 40 time constants exp(-100) ~ 4e-44
    q_far = m2_desired(0.3 + 40.0, Q0, V0, [np.pi], P2)[0]
    assert q_far[0] == pytest.approx(np.pi, abs=1e-12)


def test_parameter_counts_of_the_appendix() -> None:
    # 12 + 9 for the 2-link, 22 + 17 = 39 for the 4-link model
    for n, (k1, k2) in ((2, (12, 9)), (4, (22, 17))):
        lo, hi = velocity_template_box(np.zeros(n), np.ones(n), np.ones(n), np.ones(n))
        templates = VelocityTemplates(np.zeros(n), lo, hi)
        assert (templates.k_m1, templates.k_m2, templates.k) == (k1, k2, k1 + k2)
        assert len(set(templates.parameter_names)) == k1 + k2


def test_split_reads_the_documented_layout() -> None:
    templates, w = two_link()
    m1, m2 = templates.split(w)
    names = templates.parameter_names
    assert m1.d2[0, 0] == w[names.index("m1.d2")]
    assert m1.kd[0, 1] == w[names.index("m1.kd.1")]
    assert m2.c2[0, 0] == w[names.index("m2.c2.0")]
    assert m2.d1[0, 0] == w[names.index("m2.d1")]


def test_policy_is_pd_tracking_of_the_plan() -> None:
    # with m2 starting from m1's planned end, the law is K_p (q_D - q) + K_d (v_D - qd) of the
    # plan at every step (m2's clock starts at the first step at or after d1 + d2); random
    # states, round-off tolerance 1e-9 Nm
    templates, w = two_link(3)
    dt = 0.01
    x0 = np.array([0.0, 0.0, -0.6, 3.6])
    policy = VelocityTemplatePolicy(templates, w, dt, 400, m2_start="planned")
    switch = int(policy.switch_step[0])
    m1, m2 = templates.split(w)
    assert (switch - 1) * dt < float((m1.d1 + m1.d2)[0, 0]) <= switch * dt
    q1, v1 = templates.planned(w, x0[:2], x0[2:], np.arange(switch) * dt)
    tau = (np.arange(switch, 400) - switch) * dt
    q2, v2 = m2_desired(tau[:, None], m1.p1, 0.0 * m1.p1, np.zeros(2),
                        M2Params(*(a[0] for a in m2)))
    rng = np.random.default_rng(1)
    for t in range(400):
        x = x0 if t == 0 else rng.normal(size=4)
        if t < switch:
            expected = m1.kp[0] * (q1[0, t] - x[:2]) + m1.kd[0] * (v1[0, t] - x[2:])
        else:
            expected = m2.kp[0] * (q2[t - switch] - x[:2]) + m2.kd[0] * (v2[t - switch] - x[2:])
        np.testing.assert_allclose(policy.act(x, t), expected, atol=1e-9)


def test_m2_measured_start_equals_planned_on_a_perfect_track() -> None:
    # at the switch the robot is exactly at m1's planned end (p1, 0): both readings then give
    # the same torques at every later state; round-off tolerance 1e-12 Nm
    templates, w = two_link(5)
    m1, _ = templates.split(w)
    measured = VelocityTemplatePolicy(templates, w, 0.01, 500, "measured")
    planned = VelocityTemplatePolicy(templates, w, 0.01, 500, "planned")
    switch = int(measured.switch_step[0])
    x_end = np.concatenate([m1.p1[0], np.zeros(2)])
    rng = np.random.default_rng(2)
    for t in range(switch + 20):
        x = x_end if t == switch else rng.normal(size=4)
        np.testing.assert_allclose(measured.act(x, t), planned.act(x, t), atol=1e-12)
    # a different state at the switch changes m2's profile under "measured" only
    a = VelocityTemplatePolicy(templates, w, 0.01, 500, "measured")
    b = VelocityTemplatePolicy(templates, w, 0.01, 500, "planned")
    for t in range(switch + 1):
        x = x_end + 0.1 if t == switch else np.zeros(4)
        ua, ub = a.act(x, t), b.act(x, t)
    assert not np.allclose(ua, ub)


def test_m1_start_reads_v0_as_measured_or_rest() -> None:
    # "measured": the plan starts at the pushed velocity, so u_0 = 0 (q = q_D, qd = v_D at t = 0);
    # "rest": the plan starts at rest, u_0 = -K_d qd_0 (q_D(0) = q_0), and the plan is the one
    # from v(0) = 0; round-off tolerance 1e-12 Nm
    templates, w = two_link(4)
    m1, _ = templates.split(w)
    x0 = np.array([0.0, 0.0, -0.6, 3.6])
    measured = VelocityTemplatePolicy(templates, w, 0.01, 500)
    rest = VelocityTemplatePolicy(templates, w, 0.01, 500, m1_start="rest")
    np.testing.assert_allclose(measured.act(x0, 0), 0.0, atol=1e-12)
    np.testing.assert_allclose(rest.act(x0, 0), -m1.kd[0] * x0[2:], atol=1e-12)
    q_plan, v_plan = templates.planned(w, x0[:2], np.zeros(2), [0.05])
    x = np.array([0.01, -0.02, 0.3, -0.4])
    expected = m1.kp[0] * (q_plan[0, 0] - x[:2]) + m1.kd[0] * (v_plan[0, 0] - x[2:])
    for t in range(1, 6):
        u = rest.act(x, t)
    np.testing.assert_allclose(u, expected, atol=1e-9)
    with pytest.raises(ConfigError, match="unknown m1_start 'pushed'; valid: measured, rest"):
        VelocityTemplatePolicy(templates, w, 0.01, 500, m1_start="pushed")


def test_bad_input() -> None:
    templates, w = two_link()
    with pytest.raises(ShapeError, match="velocity-template bounds for 2 joints"):
        VelocityTemplates(np.zeros(2), templates.lower[:-1], templates.upper[:-1])
    lo = templates.lower.copy()
    lo[0] = 0.0
    with pytest.raises(ConfigError, match=r"lower bounds of m1\.d1 must be > 0"):
        VelocityTemplates(np.zeros(2), lo, templates.upper)
    outside = w.copy()
    outside[templates.parameter_names.index("m1.p1.1")] = 2.0
    with pytest.raises(BoundsError, match=r"\[7\] = 2 lies outside its bounds \[0, 1.5\]"):
        templates.check_parameters(outside)
    with pytest.raises(ShapeError, match="velocity-template parameters"):
        templates.split(w[:-1])
    with pytest.raises(ConfigError, match="unknown m2_start 'end'"):
        VelocityTemplatePolicy(templates, w, 0.01, 500, "end")
    with pytest.raises(ConfigError, match="n_steps must be a positive integer"):
        VelocityTemplatePolicy(templates, w, 0.01, 0)
    policy = VelocityTemplatePolicy(templates, w, 0.01, 2)
    with pytest.raises(ConfigError, match="expects step 0"):
        policy.act(np.zeros(4), 1)
    with pytest.raises(ShapeError, match="states"):
        policy.act(np.zeros(3), 0)
    policy.act(np.zeros(4), 0)
    policy.act(np.zeros(4), 1)
    with pytest.raises(ConfigError, match=r"steps 0, 1, 2, ... < 2"):
        policy.act(np.zeros(4), 2)
