"""CasadiCost arguments: every message in full, the horizon and parameter-size boundaries."""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np
import pytest

from ocskills.control.costs.casadi_cost import CasadiCost
from ocskills.core.exceptions import ConfigError, ShapeError

X_SYM, U_SYM = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
STAGE = ca.Function("l", [X_SYM, U_SYM], [ca.sumsqr(X_SYM) + 3.0 * U_SYM[0] ** 2])


def test_functions_of_the_wrong_kind_are_refused_in_full() -> None:
    x, u, p = X_SYM, U_SYM, ca.SX.sym("p", 1)
    with pytest.raises(ConfigError, match=r"^stage cost must be a casadi\.Function, got SX$"):
        CasadiCost(ca.sumsqr(x), None, 3)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"^final cost must be a casadi\.Function, got str$"):
        CasadiCost(STAGE, "lT", 3)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"^stage cost 'l' takes 1 inputs; valid: \(x, u\) or "
                                          r"\(x, u, p\)$"):
        CasadiCost(ca.Function("l", [x], [ca.sumsqr(x)]), None, 3)
    with pytest.raises(ConfigError, match=r"^final cost 'lT' takes 3 inputs; valid: \(x\) or "
                                          r"\(x, p\)$"):
        CasadiCost(STAGE, ca.Function("lT", [x, u, p], [ca.sumsqr(x)]), 3)


def test_output_and_input_shapes_are_refused_in_full() -> None:
    x, u = X_SYM, U_SYM
    with pytest.raises(ShapeError, match=r"^stage cost output must have shape \(1, 1\), got "
                                         r"shape \(2, 1\)$"):
        CasadiCost(ca.Function("l", [x, u], [x]), None, 3)
    with pytest.raises(ShapeError, match=r"^final cost output must have shape \(1, 1\), got "
                                         r"shape \(1, 2\)$"):
        CasadiCost(STAGE, ca.Function("lT", [x], [x.T]), 3)
    # a function without outputs: our error, not CasADi's range check (fixed defect)
    with pytest.raises(ShapeError, match=r"^stage cost output must be numeric with shape "
                                         r"\(1, 1\), got a function without outputs$"):
        CasadiCost(ca.Function("l", [x, u], []), None, 3)
    M = ca.SX.sym("M", 2, 3)
    with pytest.raises(ShapeError, match=r"^stage cost input M must have shape \(any, 1\), got "
                                         r"shape \(2, 3\)$"):
        CasadiCost(ca.Function("l", [x, M], [ca.sumsqr(x)], ["x", "M"], ["l"]), None, 3)
    with pytest.raises(ShapeError, match=r"^final cost input x must have shape \(2, 1\), got "
                                         r"shape \(1, 1\)$"):
        CasadiCost(STAGE, ca.Function("lT", [u], [ca.sumsqr(u)]), 3)


def test_parameter_sizes_of_stage_and_final_must_agree() -> None:
    x, u, p1, p2 = X_SYM, U_SYM, ca.SX.sym("p", 1), ca.SX.sym("p", 2)
    stage = ca.Function("l", [x, u, p1], [p1[0] * ca.sumsqr(x)])
    with pytest.raises(ShapeError, match=r"^final cost input p must have shape \(1, 1\), got "
                                         r"shape \(2, 1\)$"):
        CasadiCost(stage, ca.Function("lT", [x, p2], [ca.sumsqr(x) * p2[1]]), 3,
                   params=np.ones(1))
    # the same size is accepted; a final cost alone may take the parameters (n_p from it)
    both = CasadiCost(stage, ca.Function("lT", [x, p1], [p1[0] * ca.sumsqr(x)]), 2,
                      params=[[1.0], [2.0], [3.0]])
    X, U = np.ones((3, 2)), np.zeros((2, 1))
    np.testing.assert_array_equal(both.values(X, U), [2.0, 4.0, 6.0])  # p_t * |x|^2, exact
    only_final = CasadiCost(STAGE, ca.Function("lT", [x, p2], [p2[0] * x[0] + p2[1] * x[1]]),
                            2, params=[0.5, -1.0])
    assert only_final.n_p == 2 and only_final.params.shape == (3, 2)
    np.testing.assert_array_equal(only_final.values(X, U), [2.0, 2.0, -0.5])


def test_horizon_boundaries() -> None:
    for bad in (0, -1, True, 1.5, "3"):
        with pytest.raises(ConfigError, match=rf"^horizon must be a positive integer, got "
                                              rf"{bad!r}$"):
            CasadiCost(STAGE, None, bad)  # type: ignore[arg-type]
    # T = 1 (and a numpy integer): one stage and the final step, by hand (exact)
    for T in (1, np.int64(1)):
        cost = CasadiCost(STAGE, ca.Function("lT", [X_SYM], [10.0 * X_SYM[1]]), T)  # type: ignore[arg-type]
        X, U = np.array([[1.0, 2.0], [3.0, -1.0]]), np.array([[0.5]])
        np.testing.assert_array_equal(cost.values(X, U), [5.75, -10.0])
        model = cost.quadratize(X, U)
        np.testing.assert_array_equal(model.lx, [[2.0, 4.0], [0.0, 10.0]])
        np.testing.assert_array_equal(model.luu, [[[6.0]]])


def test_parameter_arrays_in_full() -> None:
    x, u, p = X_SYM, U_SYM, ca.SX.sym("p", 1)
    stage = ca.Function("l", [x, u, p], [p[0] * ca.sumsqr(x)])
    with pytest.raises(ShapeError, match=r"^params must have shape \(1,\), got shape \(2,\)$"):
        CasadiCost(stage, None, 3, params=[1.0, 2.0])
    with pytest.raises(ShapeError, match=r"^params must have shape \(4, 1\), got shape "
                                         r"\(3, 1\)$"):
        CasadiCost(stage, None, 3, params=np.ones((3, 1)))
    with pytest.raises(ConfigError, match=r"^the cost functions take parameters p \(n_p = 1\): "
                                          r"pass params$"):
        CasadiCost(stage, None, 3)
    with pytest.raises(ConfigError, match=r"^params given, but neither cost function takes a "
                                          r"parameter input p$"):
        CasadiCost(STAGE, None, 3, params=np.ones((4, 1)))
    # integer parameters are converted; without parameters n_p = 0 and params is (T + 1, 0)
    ints = CasadiCost(stage, None, 2, params=[[1], [2], [3]])
    assert ints.params.dtype == np.float64
    np.testing.assert_array_equal(ints.values(np.ones((3, 2)), np.zeros((2, 1))), [2.0, 4.0, 0.0])
    plain = CasadiCost(STAGE, None, 3)
    assert plain.n_p == 0 and plain.params.shape == (4, 0)
    assert (plain.n_x, plain.n_u) == (2, 1)


class _Square(ca.Callback):
    """A Python callback ``y = x^2`` without derivatives."""

    def __init__(self) -> None:
        ca.Callback.__init__(self)
        self.construct("square", {})

    def get_n_in(self) -> int:
        return 1

    def get_n_out(self) -> int:
        return 1

    def eval(self, arg: Sequence[ca.DM]) -> list[ca.DM]:
        return [arg[0] ** 2]


def test_functions_casadi_cannot_use_are_refused() -> None:
    x, u, y = ca.MX.sym("x", 2), ca.MX.sym("u", 1), ca.MX.sym("y", 1)
    # a free variable: CasADi evaluates it as NaN (the cost was NaN before the check; fixed
    # defect), so it is refused, for the stage and the final cost
    free = ca.Function("l", [x, u], [ca.sumsqr(x) + y * u[0]], {"allow_free": True})
    with pytest.raises(ConfigError, match=r"^stage cost 'l' has free variables \(y\); valid: "
                                          r"functions of their inputs only$"):
        CasadiCost(free, None, 3)
    w = ca.MX.sym("w", 1)
    free_final = ca.Function("lT", [x], [ca.sumsqr(x) * y + w], {"allow_free": True})
    with pytest.raises(ConfigError, match=r"^final cost 'lT' has free variables \(y, w\)"):
        CasadiCost(STAGE, free_final, 3)
    # a callback without derivatives: CasADi's RuntimeError from the Hessian was raised
    # unwrapped before (fixed defect); now our error, chained to CasADi's
    square = _Square()
    no_derivs = ca.Function("l", [x, u], [square(x[0]) + ca.sumsqr(u)])
    with pytest.raises(ConfigError, match=r"^CasADi could not expand the cost functions to SX "
                                          r"and differentiate them twice \(external calls, "
                                          r"callbacks without derivatives\?\); pass expandable "
                                          r"functions or SX expressions$") as info:
        CasadiCost(no_derivs, None, 3)
    assert isinstance(info.value.__cause__, RuntimeError)


def test_from_expressions_refuses_foreign_symbols_in_full() -> None:
    x, u, y = ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("y", 1)
    message = (r"^cost expressions depend on symbols other than x, u \(and p\); the final "
               r"cost may depend on x and p only$")
    with pytest.raises(ConfigError, match=message):
        CasadiCost.from_expressions(x, u, ca.sumsqr(x) + y[0], None, 3)
    with pytest.raises(ConfigError, match=message):
        CasadiCost.from_expressions(x, u, ca.sumsqr(x), u[0], 3)  # final cost of u
