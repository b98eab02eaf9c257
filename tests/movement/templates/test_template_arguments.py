"""Motion templates of Table 7.1 and their sets: defaults, boundaries and the full messages.

The tests that kill the survivors of the mutation run of ``movement/templates/``
(docs/mutation/movement_templates_kinematic.md): the PD profile of m5 in closed form, the
balancing set of Sec. 7.5.2 (its 5 s hold, its state extension by 2 torques), padding and state
slices as float arrays, and every argument check with its message in full.
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError, UnknownNameError
from ocskills.movement.templates import (
    PDBalancer,
    SetPointRegulator,
    SigmoidTemplate,
    TemplateSet,
    balance_templates,
    gain_names,
    height_from_last_torque,
    pd_profile,
    swingup_templates,
)

LO, HI = np.array([0.0, 0.1, 0.05]), np.array([5.0, 10.0, 2.0])


def test_pd_profile_closed_form() -> None:
    # -k1 w - k2 w' of Table 7.1 (m5), both terms non-zero and of different signs; exact
    assert pd_profile(0.3, -2.0, 10.0, 1.5) == -10.0 * 0.3 - 1.5 * -2.0
    assert pd_profile(-0.2, 0.5, 4.0, 2.0) == pytest.approx(0.8 - 1.0, abs=1e-15)


def test_balance_set_defaults_and_state_extension() -> None:
    # Sec. 7.5.2: m0 holds for the episode's remaining 5 s by default; the decision state is
    # [q (2), qd (2), u_t (2)] and both templates see [q, qd]; a short hold is allowed
    b = balance_templates()
    gains = np.zeros(8)
    assert b.templates[0].duration(gains) == 5.0 and b.n_u == 2
    m0, m1 = b.templates
    assert isinstance(m0, PDBalancer) and isinstance(m1, SetPointRegulator)
    assert m0.n_joints == 2 and m1.n_joints == 2
    z = np.arange(6.0)
    for p in (0, 1):
        np.testing.assert_array_equal(b.template_state(p, z), z[:4])
    assert balance_templates(hold=0.5).templates[0].duration(gains) == 0.5
    for hold in (0.0, -1.0):
        with pytest.raises(ConfigError, match=rf"^hold must be a duration > 0 \[s\], got {hold}$"):
            balance_templates(hold=hold)


def test_template_set_arrays_are_float() -> None:
    # integer input comes back as float64 arrays of the documented shapes
    s = swingup_templates()
    assert s.template_state(1, [1, 2, 3]).dtype == np.float64
    assert s.unpad(2, [1, 2, 3]).dtype == np.float64
    np.testing.assert_array_equal(s.unpad(2, [[1, 2, 0], [3, 4, 0]]), [[1.0, 2.0], [3.0, 4.0]])
    with pytest.raises(ShapeError, match=r"^parameters of template 'm2' must have shape \(2,\), "
                                         r"got shape \(3,\)$"):
        s.pad(2, [1.0, 0.5, 0.2])
    with pytest.raises(UnknownNameError, match=r"^unknown motion template 'm9'; valid motion "
                                               r"template names: m0, m1, m2, m3, m4, m5$"):
        s.index("m9")


def test_state_of_a_regulator_is_one_dimensional() -> None:
    m1 = balance_templates().templates[1]
    m5 = swingup_templates().templates[5]
    w = np.r_[np.zeros(8), 0.0, 0.0, 0.5]
    for template, params in ((m1, w), (m5, np.zeros(2))):
        with pytest.raises(ShapeError, match=r"^state must have shape \(any,\), got shape "
                                             r"\(1, 4\)$"):
            template.torque(np.zeros((1, 4)), 0.0, params, np.zeros(2))


def test_template_definitions_full_messages() -> None:
    with pytest.raises(ConfigError, match=r"^template 'x': n_joints must be >= 1, got 0$"):
        SigmoidTemplate("x", "ascending", 1.0, LO, HI, n_joints=0)
    with pytest.raises(ConfigError, match=r"^shape must be 'ascending' or 'descending', got "
                                          r"'flat'$"):
        SigmoidTemplate("x", "flat", 1.0, LO, HI)
    for sign in (0.0, 2.0, -0.5):
        with pytest.raises(ConfigError, match=rf"^sign must be \+1 or -1, got {sign}$"):
            SigmoidTemplate("x", "ascending", sign, LO, HI)
    with pytest.raises(ConfigError, match=r"^unknown start reading 'end'; valid readings: "
                                          r"start, height$"):
        SigmoidTemplate("x", "descending", 1.0, LO[1:], HI[1:], from_last_torque=True,
                        start_reading="end")
    with pytest.raises(ConfigError, match=r"^template 'x': 3 parameter names \('a', 'o', 'd'\) "
                                          r"but bounds of shape \(2,\)$"):
        SigmoidTemplate("x", "ascending", 1.0, LO[:2], HI[:2])
    with pytest.raises(ConfigError, match=r"^template 'x': the duration d needs a lower bound "
                                          r"> 0$"):
        SigmoidTemplate("x", "ascending", 1.0, np.zeros(3), HI)
    with pytest.raises(ConfigError, match=r"^template 'r': n_joints must be >= 1, got 0$"):
        SetPointRegulator("r", np.ones(3), np.ones(3), n_joints=0)
    with pytest.raises(ConfigError, match=r"^template 'k': n_joints must be >= 1, got 0$"):
        gain_names("k", 0)
    for hold in (0.0, np.inf, np.nan):
        with pytest.raises(ConfigError, match=r"^hold must be a duration > 0 \[s\], got "):
            PDBalancer("pd", np.zeros(2), np.ones(2), hold=hold)
    with pytest.raises(ConfigError, match=r"^template 'r': the duration d needs a lower bound "
                                          r"> 0$"):
        SetPointRegulator("r", np.zeros(11), np.ones(11))


def test_height_from_last_torque_default_reading_and_offsets() -> None:
    # default "start": a_2 tanh(o / 2) = u_t; a large offset (tanh = 1 in float64) is no error;
    # o = 0 refused; round-off tolerance 1e-12
    assert height_from_last_torque(2.5, 3.0) == pytest.approx(2.5 / np.tanh(1.5), abs=1e-12)
    assert height_from_last_torque(-1.5, 80.0) == -1.5
    with pytest.raises(ConfigError, match=r"^offset o = 0: a descending profile cannot start at "
                                          r"the last torque$"):
        height_from_last_torque(1.0, 0.0)
    with pytest.raises(ConfigError, match=r"^unknown start reading 'end'; valid readings: "
                                          r"start, height$"):
        height_from_last_torque(1.0, 1.0, "end")


def test_swingup_reading_reaches_m2_and_m4() -> None:
    # "height": a_2 = u_t, so u(0) = u_t tanh(o / 2) for both m2 and m4 (tolerance 1e-12)
    s = swingup_templates(start_reading="height")
    for p, u_t in ((2, 2.5), (4, -1.5)):
        u0 = s.templates[p].torque(np.zeros(2), 0.0, np.array([3.0, 0.6]), np.array([u_t]))
        assert float(u0[0]) == pytest.approx(u_t * np.tanh(1.5), abs=1e-12)
    with pytest.raises(ConfigError, match=r"^unknown balance_after 'never'; valid: any, "
                                          r"peak_ends$"):
        swingup_templates(balance_after="never")


def test_parameter_names_and_the_duration_bound() -> None:
    # Table 7.1: (a, o, d), or (o, d) for the templates that start at the last torque; the
    # duration is the last parameter, its lower bound alone must be > 0
    assert SigmoidTemplate("x", "ascending", 1.0, LO, HI).parameter_names == ("a", "o", "d")
    assert SigmoidTemplate("y", "descending", 1.0, LO[1:], HI[1:],
                           from_last_torque=True).parameter_names == ("o", "d")
    with pytest.raises(ConfigError, match=r"^template 'x': the duration d needs a lower bound "
                                          r"> 0$"):
        SigmoidTemplate("x", "ascending", 1.0, np.array([0.5, 0.5, 0.0]), HI)
    assert swingup_templates(hold=5.0).templates[5].duration(np.zeros(2)) == 5.0


def test_gain_names_and_stored_boxes() -> None:
    # one joint: (k1, k2) of Table 7.1; n joints: K1 then K2, each row-major, 1-based indices
    assert gain_names("k", 1) == ("k1", "k2")
    assert gain_names("k", 2) == ("K1_11", "K1_12", "K1_21", "K1_22",
                                  "K2_11", "K2_12", "K2_21", "K2_22")
    m = SigmoidTemplate("x", "ascending", 1.0, [0.0, 0.1, 0.05],  # type: ignore[arg-type]
                        [5.0, 10.0, 2.0])  # type: ignore[arg-type]
    for a in (m.lower, m.upper):
        assert isinstance(a, np.ndarray) and a.dtype == np.float64
    with pytest.raises(BoundsError, match=r"^template 'x' parameters: lower bound 6 > upper "
                                          r"bound 5 at index 0"):
        SigmoidTemplate("x", "ascending", 1.0, np.array([6.0, 0.1, 0.05]), HI)
    assert PDBalancer("pd", np.zeros(2), np.ones(2), hold=0.5).duration(np.zeros(2)) == 0.5
    with pytest.raises(ConfigError, match=r"^template 'pd': n_joints must be >= 1, got 0$"):
        PDBalancer("pd", np.zeros(2), np.ones(2), n_joints=0)


def test_template_set_normalizes_and_checks_its_arguments() -> None:
    up = SigmoidTemplate("up", "ascending", 1.0, LO, HI)
    pd = PDBalancer("pd", np.zeros(2), np.ones(2))
    s = TemplateSet([up, pd], 0, {0: [1], 1: []})  # type: ignore[arg-type, dict-item]
    assert s.templates == (up, pd) and isinstance(s.templates, tuple)
    assert s.allowed(0) == (1,) and s.allowed(1) == ()
    with pytest.raises(ConfigError, match=r"^start index 2 outside 0 \.\. 1$"):
        TemplateSet((up, pd), 2, {0: (1,), 1: ()})
    with pytest.raises(ConfigError, match=r"^successors need exactly the keys 0 \.\. 1, got "
                                          r"\[0\]$"):
        TemplateSet((up, pd), 0, {0: (1,)})
    with pytest.raises(ConfigError, match=r"^n_u must be >= 1, got 0$"):
        TemplateSet((up, pd), 0, {0: (1,), 1: ()}, n_u=0)
