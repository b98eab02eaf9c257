"""Velocity-profile templates (ch. 10 appendix): layout, batches, m2 of the plan, argument checks.

The tests that kill the survivors of the mutation run of ``movement/templates/``
(docs/mutation/movement_templates_kinematic.md): every field of :meth:`VelocityTemplates.split`
by name, the plan after the switch against :func:`m2_desired` from ``(p_1, 0)``, a batch policy
against one policy per row, the box of :func:`velocity_template_box` written out, and the
boundaries and messages of the argument checks.
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.movement.templates import (
    M2Params,
    VelocityTemplatePolicy,
    VelocityTemplates,
    m1_desired,
    m2_desired,
    velocity_template_box,
)

BOX = velocity_template_box([-0.3, 0.0], [0.7, 1.5], [1000.0, 2000.0], [200.0, 400.0])


def templates_and_rows(seed: int = 0, b: int = 3) -> tuple[VelocityTemplates, np.ndarray]:
    """The 2-link templates (upright (0, 0.2) rad) and ``b`` uniform rows of the box."""
    lo, hi = BOX
    rows = np.random.default_rng(seed).uniform(lo, hi, (b, lo.size))
    return VelocityTemplates(np.array([0.0, 0.2]), lo, hi), rows


def test_split_gives_every_parameter_by_its_name() -> None:
    # each field of M1Params / M2Params is the entry of that name (layout of the module
    # docstring), per row of a batch; exact
    templates, rows = templates_and_rows(1)
    m1, m2 = templates.split(rows)
    names = templates.parameter_names
    for field in ("p1", "c1", "c2", "kp", "kd"):
        for j in range(2):
            np.testing.assert_array_equal(getattr(m1, field)[:, j],
                                          rows[:, names.index(f"m1.{field}.{j}")])
    for field in ("c1", "c2", "kp", "kd"):
        for j in range(2):
            np.testing.assert_array_equal(getattr(m2, field)[:, j],
                                          rows[:, names.index(f"m2.{field}.{j}")])
    np.testing.assert_array_equal(m1.d1, rows[:, [names.index("m1.d1")]])
    np.testing.assert_array_equal(m1.d2, rows[:, [names.index("m1.d2")]])
    np.testing.assert_array_equal(m2.d1, rows[:, [names.index("m2.d1")]])
    assert m1.p1.shape == (3, 2) and m1.d1.shape == m1.d2.shape == m2.d1.shape == (3, 1)


def test_plan_after_the_switch_is_m2_from_the_planned_end() -> None:
    # Fig. 10.7 with perfect tracking: from t = d1 + d2 on, m2's profile from (p1, 0) at the
    # time t - (d1 + d2), towards the upright (0, 0.2); per row of a batch of 3 with one start
    # (n,) broadcast; round-off tolerance 1e-12
    templates, rows = templates_and_rows(2)
    m1, m2 = templates.split(rows)
    times = np.linspace(0.0, 4.0, 81)
    q, v = templates.planned(rows, [0.1, -0.1], [0.5, -2.0], times)
    assert q.shape == v.shape == (3, 81, 2)
    for r in range(3):
        switch = float(m1.d1[r, 0] + m1.d2[r, 0])
        after = times >= switch
        p2 = M2Params(*(a[r] for a in m2))
        q2, v2 = m2_desired((times[after] - switch)[:, None], m1.p1[r], np.zeros(2),
                            [0.0, 0.2], p2)
        np.testing.assert_allclose(q[r, after], q2, atol=1e-12)
        np.testing.assert_allclose(v[r, after], v2, atol=1e-12)
        assert np.any(np.abs(q2[-1] - [0.0, 0.2]) < np.abs(q2[0] - [0.0, 0.2]))


def test_batch_policy_equals_one_policy_per_row() -> None:
    # B = 3 parameter rows act as three single policies (their own switch steps); round-off
    # tolerance 1e-12 Nm; random states (seed 4)
    templates, rows = templates_and_rows(3)
    batch = VelocityTemplatePolicy(templates, rows, 0.01, 300)
    singles = [VelocityTemplatePolicy(templates, rows[r], 0.01, 300) for r in range(3)]
    assert batch.batch_size == 3 and len(set(batch.switch_step.tolist())) > 1
    rng = np.random.default_rng(4)
    for t in range(300):
        x = rng.normal(size=(3, 4))
        u = batch.act_batch(x, t)
        assert u.shape == (3, 2)
        for r in range(3):
            np.testing.assert_allclose(u[r], singles[r].act(x[r], t), atol=1e-12)


def test_switch_step_is_the_first_step_at_or_after_d1_plus_d2() -> None:
    # d1 + d2 = 0.5 s at dt = 10 ms: m2 starts at step 50 (t = 0.5 s exactly), not 51;
    # 0.505 s: step 51; an integer index
    templates, rows = templates_and_rows(5, 1)
    names = templates.parameter_names
    w = rows[0].copy()
    w[names.index("m1.d1")], w[names.index("m1.d2")] = 0.25, 0.25
    policy = VelocityTemplatePolicy(templates, w, 0.01, 100)
    assert policy.switch_step.tolist() == [50] and policy.switch_step.dtype.kind == "i"
    w[names.index("m1.d2")] = 0.255
    assert VelocityTemplatePolicy(templates, w, 0.01, 100).switch_step.tolist() == [51]


def test_velocity_template_box_written_out() -> None:
    # the documented order: m1 (d1, d2, per joint p1, c1, c2, kp, kd), m2 (d1, per joint c1,
    # c2, kp, kd); distinct ranges for slopes, decay and the durations so that a swap shows
    lo, hi = velocity_template_box([-0.3, 0.0], [0.7, 1.5], [1000.0, 2000.0], [200.0, 400.0],
                                   slope=(0.1, 2.5), decay=(0.7, 9.0), acceleration=(0.2, 1.1),
                                   deceleration=(0.3, 1.6))
    np.testing.assert_array_equal(lo, [0.2, 0.3, -0.3, 0.1, 0.1, 0.0, 0.0,
                                       0.0, 0.1, 0.1, 0.0, 0.0,
                                       0.2, 0.1, 0.7, 0.0, 0.0, 0.1, 0.7, 0.0, 0.0])
    np.testing.assert_array_equal(hi, [1.1, 1.6, 0.7, 2.5, 2.5, 1000.0, 200.0,
                                       1.5, 2.5, 2.5, 2000.0, 400.0,
                                       1.1, 2.5, 9.0, 1000.0, 200.0, 2.5, 9.0, 2000.0, 400.0])
    with pytest.raises(ShapeError, match=r"^kp_upper must have shape \(2,\), got shape \(3,\)$"):
        velocity_template_box([0.0, 0.0], [1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0])
    with pytest.raises(ShapeError, match=r"^kd_upper must have shape \(2,\), got shape \(1,\)$"):
        velocity_template_box([0.0, 0.0], [1.0, 1.0], [1.0, 1.0], [1.0])
    with pytest.raises(BoundsError, match=r"^set points: lower bound 2 > upper bound 1 at index 1"):
        velocity_template_box([0.0, 2.0], [1.0, 1.0], [1.0, 1.0], [1.0, 1.0])


def test_templates_store_float_arrays_and_check_their_bounds() -> None:
    lo, hi = BOX
    t = VelocityTemplates([0, 0], lo.tolist(), hi.tolist())  # type: ignore[arg-type]
    for a in (t.upright, t.lower, t.upper):
        assert isinstance(a, np.ndarray) and a.dtype == np.float64
    assert t.n_joints == 2
    with pytest.raises(ShapeError, match=r"^upright must have shape \(any,\), got shape \(1, 2\)$"):
        VelocityTemplates(np.zeros((1, 2)), lo, hi)
    with pytest.raises(BoundsError, match=r"^velocity-template parameters: lower bound 2 > upper"):
        VelocityTemplates(np.zeros(2), np.r_[2.0, lo[1:]], hi)
    bad = lo.copy()
    names = t.parameter_names
    for name in ("m1.d2", "m1.c1.0", "m1.c2.1", "m2.c2.0", "m2.c1.1"):
        bad[names.index(name)] = 0.0
    with pytest.raises(ConfigError, match=r"^the lower bounds of m1\.d2, m1\.c1\.0, m1\.c2\.1, "
                                          r"m2\.c2\.0, m2\.c1\.1 must be > 0 \(durations, "
                                          r"slopes and decay rates\)$"):
        VelocityTemplates(np.zeros(2), bad, hi)


def test_check_parameters_of_a_batch_and_at_the_bounds() -> None:
    templates, rows = templates_and_rows(6)
    np.testing.assert_array_equal(templates.check_parameters(rows), rows)
    edges = np.stack([templates.lower, templates.upper])
    np.testing.assert_array_equal(templates.check_parameters(edges), edges)  # bounds inside
    with pytest.raises(ShapeError, match=r"^velocity-template parameters must have shape "
                                         r"\(any, 21\), got shape \(1, 20\)$"):
        templates.check_parameters(rows[0, :-1])
    # a row exactly at its bounds is inside: the first row outside is the one named
    at_bounds_then_outside = np.stack([templates.lower, templates.upper, rows[1]])
    at_bounds_then_outside[2, 7] = 2.0
    with pytest.raises(BoundsError, match=r"^velocity-template parameters \(row 2\)\[7\] = 2 "):
        templates.check_parameters(at_bounds_then_outside)
    rows[1, 7] = 2.0  # m1.p1.1 above 1.5 in the second row only
    with pytest.raises(BoundsError, match=r"^velocity-template parameters \(row 1\)\[7\] = 2 "
                                          r"lies outside its bounds \[0, 1\.5\]$"):
        templates.check_parameters(rows)


def test_policy_arguments() -> None:
    templates, rows = templates_and_rows(7, 1)
    for dt in (0.0, -0.01, np.inf, np.nan):
        with pytest.raises(ConfigError, match=r"^dt must be a step > 0 \[s\], got "):
            VelocityTemplatePolicy(templates, rows[0], dt, 10)
    for n_steps in (0, 1.5, True):
        with pytest.raises(ConfigError, match=r"^n_steps must be a positive integer, got "):
            VelocityTemplatePolicy(templates, rows[0], 0.01, n_steps)  # type: ignore[arg-type]
    assert VelocityTemplatePolicy(templates, rows[0], 0.01, 1).n_steps == 1
    with pytest.raises(ConfigError, match=r"^unknown m2_start 'end'; valid: measured, planned$"):
        VelocityTemplatePolicy(templates, rows[0], 0.01, 10, "end")
    policy = VelocityTemplatePolicy(templates, rows[0], 0.01, 2)
    with pytest.raises(ShapeError, match=r"^states must have shape \(1, 4\), got shape \(1, 3\)$"):
        policy.act(np.zeros(3), 0)
    policy.act(np.zeros(4), 0)
    with pytest.raises(ConfigError, match=r"^VelocityTemplatePolicy is called at step 0 but "
                                          r"expects step 1 \(steps 0, 1, 2, \.\.\. < 2 of one "
                                          r"episode\)$"):
        policy.act(np.zeros(4), 0)


def test_profiles_hold_the_start_state_before_the_start() -> None:
    # times before the template's start are clipped to t = 0 (the plan of `planned` evaluates
    # m2 there before the switch): position q0, velocity v0; round-off tolerance 1e-12
    templates, rows = templates_and_rows(8, 1)
    m1, m2 = templates.split(rows)
    q0, v0 = np.array([[0.1, -0.2]]), np.array([[0.4, 1.0]])
    for t in (-0.3, -0.05):
        q, v = m1_desired(np.array([[t]]), q0, v0, m1)
        np.testing.assert_allclose(q, q0, atol=1e-12)
        np.testing.assert_allclose(v, v0, atol=1e-12)
        q, v = m2_desired(np.array([[t]]), q0, v0, [0.0, 0.2], m2)
        np.testing.assert_allclose(q, q0, atol=1e-12)
        np.testing.assert_allclose(v, v0, atol=1e-12)
