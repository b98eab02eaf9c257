"""AICO's argument checks and error messages, each named in full (ch. 8 appendix).

Every singular system of the message updates raises a ``SolverError`` that names the system;
the messages are matched from ``^`` to ``$`` so that a different system, a missing name or a
different error of the same class fails. Inputs are small hand-made matrices (no seeds).
"""

from __future__ import annotations

import numpy as np
import pytest
from exact_message import full

from ocskills.control.aico import gaussian_messages as gm
from ocskills.control.aico import riccati_messages as rm
from ocskills.control.aico.driver import straight_path
from ocskills.core.exceptions import ConfigError, ShapeError, SolverError

I2, Z2, z2 = np.eye(2), np.zeros((2, 2)), np.zeros(2)



def singular(what: str) -> str:
    return full(f"AICO: {what} is singular")


# -- singular systems of the Q_bar forms (eqs. (8.18)-(8.26)) ---------------------------------


def test_integrated_transition_names_the_control_precision() -> None:
    with pytest.raises(SolverError, match=singular("control precision H_hat_t")):
        gm.integrated_transition(I2, z2, np.ones((2, 1)), np.zeros((1, 1)), np.zeros(1), I2)


def test_controller_names_its_two_systems() -> None:
    """``I + V_bar Q`` = 0 for ``V_bar = -I``, ``Q = I``; ``M_t = 0`` for ``B = 0``, ``H = 0``."""
    B, H0, h0 = np.ones((2, 1)), np.zeros((1, 1)), np.zeros(1)
    with pytest.raises(SolverError, match=singular("I + V_bar Q (controller)")):
        gm.feedback_controller(z2, -I2, z2, Z2, I2, z2, B, np.eye(1), h0, I2)
    with pytest.raises(SolverError, match=singular("M_t (controller)")):
        gm.feedback_controller(z2, Z2, z2, Z2, I2, z2, np.zeros((2, 1)), H0, h0, Z2)


def test_message_updates_name_their_system() -> None:
    """``I + Q_bar V_bar``, ``I + S_bar W`` are 0 for ``Q_bar = I``, ``A = I``, ``V = S = -I``."""
    with pytest.raises(SolverError, match=singular("I + Q_bar V_bar (backward message)")):
        gm.backward_update(z2, -I2, z2, Z2, I2, z2, I2)
    with pytest.raises(SolverError, match=singular("I + S_bar W (forward message)")):
        gm.forward_update(z2, -I2, z2, Z2, I2, z2, I2)


def test_message_recursions_name_their_system() -> None:
    """The horizon recursions (T = 1): ``R_T = -I`` backward, ``S_0 = -I`` forward."""
    R = np.stack([Z2, -I2])
    r, A, a, Qb = np.zeros((2, 2)), I2[None], z2[None], I2[None]
    with pytest.raises(SolverError, match=singular("I + Q_bar V_bar (backward message)")):
        gm.backward_messages(r, R, A, a, Qb)
    with pytest.raises(SolverError, match=singular("I + S_bar W (forward message)")):
        gm.forward_messages(z2, -I2, r, np.zeros((2, 2, 2)), A, a, Qb)


# -- straight_path (the thesis' initialization, ch. 8.2.5) -----------------------------------


def test_straight_path_boundaries() -> None:
    """Via-points one step apart and the last one at ``T`` are valid; one step past is not."""
    X = straight_path([0.0], [[1.0], [2.0]], [1, 2], 2)
    np.testing.assert_array_equal(X, [[0.0], [1.0], [2.0]])
    X = straight_path(np.zeros(1), [[3.0]], np.array([3], dtype=np.int32), 3)
    np.testing.assert_array_equal(X, [[0.0], [1.0], [2.0], [3.0]])
    assert straight_path([0.0], [[1.0]], [1], np.int64(1)).shape == (2, 1)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=full(
            "via_steps must be strictly increasing in (0, 3], got [2, 4]")):
        straight_path([0.0], [[1.0], [2.0]], [2, 4], 3)
    with pytest.raises(ConfigError, match=full(
            "via_steps must be strictly increasing in (0, 3], got [0, 2]")):
        straight_path([0.0], [[1.0], [2.0]], [0, 2], 3)


@pytest.mark.parametrize("horizon", [0, -1, 2.0, True])
def test_straight_path_rejects_a_bad_horizon(horizon: object) -> None:
    with pytest.raises(ConfigError, match=full(
            f"horizon must be a positive integer, got {horizon!r}")):
        straight_path([0.0], [[1.0]], [1], horizon)  # type: ignore[arg-type]


@pytest.mark.parametrize(("x0", "via", "steps", "message"), [
    ([[0.0]], [[1.0]], [1], "x0 must have shape (any,), got shape (1, 1)"),
    ([0.0, 0.0], [[1.0]], [1], "via_states must have shape (any, 2), got shape (1, 1)"),
    ([0.0], [1.0], [1], "via_states must have shape (any, 1), got shape (1,)"),
    ([0.0], [[1.0]], [[1]], "via_steps (integers) must have shape (1,), got shape (1, 1)"),
    ([0.0], [[1.0], [2.0]], [1], "via_steps (integers) must have shape (2,), got shape (1,)"),
])
def test_straight_path_names_the_bad_argument(x0: object, via: object, steps: object,
                                              message: str) -> None:
    with pytest.raises(ShapeError, match=full(message)):
        straight_path(x0, via, steps, 4)  # type: ignore[arg-type]


def test_straight_path_wants_integer_steps() -> None:
    # float steps of the right shape: named as not integers (the shape message said "must
    # have shape (1,), got shape (1,)" before)
    with pytest.raises(ConfigError, match=full("via_steps must be integers, got float64 "
                                               "values [1.0]")):
        straight_path([0.0], [[1.0]], [1.0], 4)
    np.testing.assert_array_equal(straight_path([0.0], [[1.0]], np.array([2], np.int32), 4)[:, 0],
                                  [0.0, 0.5, 1.0, 1.0, 1.0])


# -- singular systems of the Riccati-form passes (both the kernels and the reference loops) ----


def _one_step(R_T: np.ndarray, H: float, B: float, Q: float) -> dict[str, np.ndarray]:
    return {"r": np.zeros((2, 2)), "R": np.stack([Z2, R_T]), "A": I2[None], "a": z2[None],
            "B": np.full((1, 2, 1), B), "H": np.full((1, 1, 1), H), "h": np.zeros((1, 1)),
            "Q": Q * I2[None]}


@pytest.mark.parametrize("compiled", [True, False])
def test_backward_pass_names_its_two_systems(compiled: bool) -> None:
    """``I + V_bar Q`` = 0 for ``R_T = -I``, ``Q = I``; ``M_t = 0`` for ``B = 0``, ``H = 0``."""
    for d, what in [(_one_step(-I2, 1.0, 1.0, 1.0), "I + V_bar Q (backward pass)"),
                    (_one_step(Z2, 0.0, 0.0, 0.0), "M_t = H_hat + B^T V_* B (backward pass)")]:
        with pytest.raises(SolverError, match=singular(what)):
            rm.backward_pass(d["r"], d["R"], d["A"], d["a"], d["B"], d["H"], d["h"], d["Q"],
                             compiled)


@pytest.mark.parametrize("compiled", [True, False])
def test_forward_pass_names_its_two_systems(compiled: bool) -> None:
    """``I + S_bar W_Q`` = 0 for ``S_0 = -I``, ``Q = I``; ``H_hat + B^T S_Q B`` = 0 for ``B = 0``,
    ``H = 0``."""
    for S0, d, what in [(-I2, _one_step(Z2, 1.0, 1.0, 1.0), "I + S_bar W_Q (forward pass)"),
                        (I2, _one_step(Z2, 0.0, 0.0, 0.0), "H_hat + B^T S_Q B (forward pass)")]:
        with pytest.raises(SolverError, match=singular(what)):
            rm.forward_pass(z2, S0, d["r"], d["R"], d["A"], d["a"], d["B"], d["H"], d["h"],
                            d["Q"], compiled)


def test_belief_names_its_precision() -> None:
    """``S + V + R = 0`` (``S = I``, ``V = -I``, ``R = 0``) has no belief."""
    with pytest.raises(SolverError, match=singular("belief precision S + V + R")):
        gm.belief(z2, I2, z2, -I2, z2, Z2)


def test_batched_solves_name_the_system() -> None:
    from ocskills.control.aico import batched_linalg as bl

    with pytest.raises(SolverError, match=singular("my system")):
        bl.solve(np.zeros((3, 2, 2)), np.ones((3, 2, 1)), "my system")
    with pytest.raises(SolverError, match=singular("my vector system")):
        bl.solve_vec(np.zeros((2, 2)), np.ones(2), "my vector system")
    np.testing.assert_array_equal(bl.solve_vec(2.0 * I2, np.ones(2), "x"), [0.5, 0.5])
