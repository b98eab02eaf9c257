"""SymbolicModel's interface: CasADi function names, argument names in messages, substeps, repr.

Written against survivors of the first mutation run of ``symbolic/model.py``
(``docs/mutation/symbolic_costs_dynamics.md``). The function names matter beyond cosmetics:
they name the C functions that :mod:`ocskills.control.dynamics.compiled_dynamics` generates, so
two functions of one model must not share a name, and a name must be a valid identifier.
Deterministic (no random draws); values compared to round-off (1e-12) where both sides compute
the same thing in a different order, exactly where they compute it identically.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ocskills.core import ShapeError, UnknownNameError
from ocskills.robots.catalog import robot_spec
from ocskills.robots.urdf import parse_urdf
from ocskills.symbolic.model import SymbolicModel, _ident

ACROBOT_URDF = robot_spec("acrobot").to_urdf()
ACROBOT = SymbolicModel.from_urdf(ACROBOT_URDF)  # n_q = 2, n_u = 1 (the elbow)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("acrobot_M", "acrobot_M"),  # capitals and single underscores kept
        ("My Robot-2.urdf", "My_Robot_2_urdf"),  # every run of other characters -> one "_"
        ("__arm--3__", "arm_3"),  # no leading, trailing or doubled "_"
        ("a", "a"),
        ("2dof", "m_2dof"),  # a name must start with a letter
        ("2a", "m_2a"),
        ("_7_", "m_7"),
        ("", "model"),
        ("--", "model"),
    ],
)
def test_ident_makes_a_valid_casadi_name(text: str, expected: str) -> None:
    assert _ident(text) == expected


def test_every_function_has_its_documented_name_and_argument_names() -> None:
    m = ACROBOT
    expected = {
        "mass_matrix_fn": ("acrobot_M", ["q"], ["M"]),
        "bias_fn": ("acrobot_bias", ["q", "qd"], ["n"]),
        "gravity_fn": ("acrobot_gravity", ["q"], ["g"]),
        "inverse_dynamics_fn": ("acrobot_rnea", ["q", "qd", "qdd"], ["tau"]),
        "joint_forward_dynamics_fn": ("acrobot_aba", ["q", "qd", "tau"], ["qdd"]),
        "forward_dynamics_fn": ("acrobot_xdot", ["x", "u"], ["xdot"]),
        "com_fn": ("acrobot_com", ["q"], ["com"]),
        "com_jacobian_fn": ("acrobot_com_jac", ["q"], ["J"]),
        "energy_fn": ("acrobot_energy", ["q", "qd"], ["T", "V"]),
    }
    for attr, (name, ins, outs) in expected.items():
        fn = getattr(m, attr)
        assert (fn.name(), fn.name_in(), fn.name_out()) == (name, ins, outs), attr
    pos, jac = m.frame_position_fn("link2_tip"), m.frame_jacobian_fn("link2_tip")
    assert (pos.name(), pos.name_in(), pos.name_out()) == ("acrobot_link2_tip_pos", ["q"], ["p"])
    assert (jac.name(), jac.name_in(), jac.name_out()) == ("acrobot_link2_tip_jac", ["q"], ["J"])
    assert pos.size_out(0) == (3, 1) and jac.size_out(0) == (3, 2)


def test_a_nameless_urdf_names_the_model_robot() -> None:
    urdf = parse_urdf(ACROBOT_URDF.replace('name="acrobot"', 'name=""', 1))
    model = SymbolicModel(urdf)
    assert urdf.name == "" and model.name == "robot" and model.urdf is urdf
    assert model.mass_matrix_fn.name() == "robot_M"
    assert SymbolicModel(urdf, name="my arm").energy_fn.name() == "my_arm_energy"


def test_unknown_actuated_joint_message_in_full() -> None:
    with pytest.raises(UnknownNameError,
                       match=r"^unknown joint 'knee'; valid joint names: elbow, shoulder$"):
        SymbolicModel.from_urdf(ACROBOT_URDF, actuated=["shoulder", "knee"])


Q2 = np.array([0.3, -0.4])
BAD = np.zeros(3)


@pytest.mark.parametrize(
    ("method", "args", "bad", "name"),
    [
        ("mass_matrix", (Q2,), 0, "q"),
        ("bias", (Q2, Q2), 0, "q"),
        ("bias", (Q2, Q2), 1, "qd"),
        ("gravity_torque", (Q2,), 0, "q"),
        ("forward_dynamics", (Q2, Q2, Q2), 0, "q"),
        ("forward_dynamics", (Q2, Q2, Q2), 1, "qd"),
        ("forward_dynamics", (Q2, Q2, Q2), 2, "tau"),
        ("inverse_dynamics", (Q2, Q2, Q2), 0, "q"),
        ("inverse_dynamics", (Q2, Q2, Q2), 1, "qd"),
        ("inverse_dynamics", (Q2, Q2, Q2), 2, "qdd"),
        ("com", (Q2,), 0, "q"),
        ("com_jacobian", (Q2,), 0, "q"),
        ("kinetic_energy", (Q2, Q2), 0, "q"),
        ("kinetic_energy", (Q2, Q2), 1, "qd"),
        ("potential_energy", (Q2,), 0, "q"),
        ("energy", (Q2, Q2), 0, "q"),
        ("energy", (Q2, Q2), 1, "qd"),
    ],
)
def test_shape_messages_name_the_argument(method: str, args: tuple[np.ndarray, ...], bad: int,
                                          name: str) -> None:
    getattr(ACROBOT, method)(*args)  # the right shapes pass
    wrong = list(args)
    wrong[bad] = BAD
    with pytest.raises(ShapeError, match=rf"^{name} must have shape \(2,\), got shape \(3,\)$"):
        getattr(ACROBOT, method)(*wrong)


@pytest.mark.parametrize("method", ["frame_position", "frame_jacobian"])
def test_frame_shape_messages_name_q(method: str) -> None:
    with pytest.raises(ShapeError, match=r"^q must have shape \(2,\), got shape \(3,\)$"):
        getattr(ACROBOT, method)("link2_tip", BAD)


def test_state_derivative_takes_n_u_controls_of_an_underactuated_model() -> None:
    x, u = np.array([0.3, -0.4, 0.5, 0.2]), np.array([1.5])
    xdot = ACROBOT.state_derivative(x, u)  # u has n_u = 1 entry, not n_q = 2
    qdd = ACROBOT.forward_dynamics(x[:2], x[2:], np.array([0.0, 1.5]))  # tau = S u
    np.testing.assert_allclose(xdot, np.concatenate([x[2:], qdd]), rtol=1e-12, atol=1e-12)
    with pytest.raises(ShapeError, match=r"^u must have shape \(1,\), got shape \(2,\)$"):
        ACROBOT.state_derivative(x, np.zeros(2))
    with pytest.raises(ShapeError, match=r"^x must have shape \(4,\), got shape \(2,\)$"):
        ACROBOT.state_derivative(Q2, u)


@pytest.mark.parametrize("integrator", ["rk4", "euler", "semi_implicit_euler"])
def test_discrete_substeps_are_steps_of_dt_over_substeps(integrator: str) -> None:
    x, u = np.array([0.3, -0.4, 0.5, 0.2]), np.array([1.5])
    coarse = ACROBOT.discrete(0.1, integrator, substeps=4)
    fine = ACROBOT.discrete(0.025, integrator)
    assert coarse.substeps == 4 and coarse.dt == 0.1
    expected = x
    for _ in range(4):
        expected = fine.step(expected, u)
    # the same four steps of 0.025 s, composed symbolically vs. numerically: round-off
    np.testing.assert_allclose(coarse.step(x, u), expected, rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(ACROBOT.discrete(0.1, integrator).step(x, u) - expected)) > 1e-6


def test_discrete_functions_carry_the_model_name() -> None:
    dyn = ACROBOT.discrete(0.01)
    assert dyn.step_function.name() == "acrobot_step"
    assert dyn.continuous_function.name() == "acrobot_f"
    other = SymbolicModel.from_urdf(ACROBOT_URDF.replace('name="acrobot"', 'name="2 arm"', 1))
    assert other.discrete(0.01).jacobian_function.name() == "m_2_arm_jac"
    assert isinstance(dyn.step_function, ca.Function)


def test_repr_names_the_model_its_sizes_and_joints() -> None:
    assert repr(ACROBOT) == "SymbolicModel('acrobot', n_q=2, n_u=1, joints=['shoulder', 'elbow'])"
