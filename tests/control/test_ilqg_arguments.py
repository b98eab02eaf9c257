"""iLQG backward pass: argument checks of the noise model and the pass, and their boundaries.

Written against the surviving mutants of ``make mutation`` on ``control/ilqg`` and
``control/qp`` (``docs/mutation/control_ilqg_qp.md``): every check names the argument and
the expected shape in the full message, and each numerical threshold is tested on both
sides, so a check that no longer runs, names another argument or moves its boundary fails
here.
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.control.ilqg.backward import NoiseModel, backward_pass, checked_model, noise_terms
from ocskills.control.ilqg.recursion import backward_recursion
from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.types import FloatArray

T, NX, NU = 3, 2, 2


def test_state_cov_must_be_symmetric_psd_with_a_round_off_margin() -> None:
    msg = r"^state_cov must be symmetric positive semi-definite$"
    with pytest.raises(ConfigError, match=msg):  # PSD symmetric part, but not symmetric
        NoiseModel(state_cov=np.array([[1.0, 0.5], [0.0, 1.0]])).checked(NX, NU)
    with pytest.raises(ConfigError, match=msg):  # symmetric, eigenvalue -0.5
        NoiseModel(state_cov=np.diag([-0.5, 1.0])).checked(NX, NU)
    with pytest.raises(ConfigError, match=msg):  # eigenvalue -2e-12: beyond the margin
        NoiseModel(state_cov=np.diag([-2e-12, 1.0])).checked(NX, NU)
    # the margin is 1e-12 (eigvalsh of a diagonal matrix is exact): -1e-12 and -6e-13 pass,
    # and so do a zero covariance and a semi-definite one
    for d in (-1e-12, -6e-13, 0.0):
        W = np.diag([d, 1.0])
        checked = NoiseModel(state_cov=W).checked(NX, NU)
        assert checked.state_cov is not None
        np.testing.assert_array_equal(checked.state_cov, W)
    NoiseModel(state_cov=np.zeros((NX, NX))).checked(NX, NU)


@pytest.mark.parametrize("name", ["control_std", "control_multiplicative_std"])
def test_control_noise_stds_are_checked_by_name(name: str) -> None:
    with pytest.raises(ShapeError, match=rf"^{name} must have shape \(2,\), got shape \(3,\)$"):
        NoiseModel(**{name: np.ones(3)}).checked(NX, NU)
    with pytest.raises(ConfigError, match=rf"^{name} must be non-negative$"):
        NoiseModel(**{name: np.array([0.1, -1e-300])}).checked(NX, NU)
    zero = NoiseModel(**{name: np.zeros(NU)}).checked(NX, NU)  # zero noise is allowed
    np.testing.assert_array_equal(getattr(zero, name), np.zeros(NU))


def test_noise_terms_are_the_variances() -> None:
    W = np.diag([0.1, 0.2])
    sm2, sa2, cov = noise_terms(NoiseModel(W, np.array([0.5, 2.0]), np.array([3.0, 0.25])))
    assert sm2 is not None and sa2 is not None and cov is W
    np.testing.assert_array_equal(sm2, [9.0, 0.0625])  # exact squares
    np.testing.assert_array_equal(sa2, [0.25, 4.0])
    assert noise_terms(None) == (None, None, None)
    assert noise_terms(NoiseModel()) == (None, None, None)


def _model() -> QuadraticModel:
    return QuadraticModel(np.zeros(T + 1), np.ones((T + 1, NX)), np.ones((T, NU)),
                          np.broadcast_to(np.eye(NX), (T + 1, NX, NX)),
                          np.broadcast_to(np.eye(NU), (T, NU, NU)), np.zeros((T, NU, NX)))


def _pass_args() -> tuple[FloatArray, FloatArray, FloatArray]:
    A = np.broadcast_to(np.eye(NX), (T, NX, NX))
    B = np.broadcast_to(0.1 * np.eye(NX, NU), (T, NX, NU))
    return A, B, np.zeros((T, NU))


#: the label of each cost derivative in the messages and its expected shape (T = 3, n = 2)
COST_FIELDS = [("value", "cost value", "(4,)"), ("lx", "cost l_x", "(4, 2)"),
               ("lu", "cost l_u", "(3, 2)"), ("lxx", "cost l_xx", "(4, 2, 2)"),
               ("luu", "cost l_uu", "(3, 2, 2)"), ("lux", "cost l_ux", "(3, 2, 2)")]


def _escaped(shape: tuple[int, ...] | str) -> str:
    """A shape as the messages print it, escaped for a regular expression."""
    return str(shape).replace("(", r"\(").replace(")", r"\)")


@pytest.mark.parametrize(("field", "label", "want"), COST_FIELDS)
def test_backward_pass_names_each_cost_derivative(field: str, label: str, want: str) -> None:
    A, B, U = _pass_args()
    model = _model()
    arr = getattr(model, field)
    bad = np.concatenate([arr, arr[..., :1]], axis=-1)  # one entry too many on the last axis
    with pytest.raises(ShapeError, match=rf"^{label} must have shape {_escaped(want)}, "
                                         rf"got shape {_escaped(bad.shape)}$"):
        backward_pass(A, B, model._replace(**{field: bad}), U)


def test_backward_pass_names_each_array_argument() -> None:
    A, B, U = _pass_args()
    model = _model()
    shape_a = r"^A must have shape \(any, any, any\), got shape \(3, 2\)$"
    with pytest.raises(ShapeError, match=shape_a):
        backward_pass(A[0:3, 0], B, model, U)
    shape_b = r"^B must have shape \(3, 2, any\), got shape \(2, 2, 2\)$"
    with pytest.raises(ShapeError, match=shape_b):
        backward_pass(A, B[:2], model, U)
    with pytest.raises(ShapeError, match=r"^U must have shape \(3, 2\), got shape \(3, 1\)$"):
        backward_pass(A, B, model, U[:, :1])
    with pytest.raises(ShapeError, match=r"^k_warm must have shape \(3, 2\), got shape \(2, 2\)$"):
        backward_pass(A, B, model, U, k_warm=np.zeros((2, NU)))
    with pytest.raises(ShapeError, match=r"^u_low must have shape \(2,\), got shape \(3,\)$"):
        backward_pass(A, B, model, U, -np.ones(3), np.ones(3))
    with pytest.raises(ShapeError, match=r"^control upper bound must have shape \(2,\), got sh"):
        backward_pass(A, B, model, U, -np.ones(2), np.ones(3))
    shape_w = r"^state_cov must have shape \(2, 2\), got shape \(3, 3\)$"
    with pytest.raises(ShapeError, match=shape_w):
        backward_pass(A, B, model, U, noise=NoiseModel(state_cov=np.eye(3)))
    with pytest.raises(ConfigError, match=r"^regularization mu must be finite and >= 0, got inf$"):
        backward_pass(A, B, model, U, mu=np.inf)
    with pytest.raises(ConfigError,
                       match=r"^reg_type must be one of \('control', 'state'\), got 'lm'$"):
        backward_pass(A, B, model, U, reg_type="lm")


def test_backward_pass_refuses_a_non_square_A() -> None:
    """Defect found by the driver's mutation run: a (T, 2, 3) ``A`` raised numpy's ValueError."""
    A, B, U = _pass_args()
    wide = np.concatenate([A, A[..., :1]], axis=2)  # (3, 2, 3)
    for compiled in (True, False):
        with pytest.raises(ShapeError, match=r"^A must have shape \(3, 2, 2\), got shape "
                                             r"\(3, 2, 3\)$"):
            backward_pass(wide, B, _model(), U, compiled=compiled)


def test_backward_pass_runs_the_kernel_by_default(monkeypatch: pytest.MonkeyPatch) -> None:
    """``compiled=True`` is the default: the reference loop runs only for ``compiled=False``."""
    from ocskills.control.ilqg import recursion_reference

    calls: list[int] = []
    real = recursion_reference.reference_recursion

    def spy(*args: object, **kwargs: object) -> object:
        calls.append(1)
        return real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(recursion_reference, "reference_recursion", spy)
    A, B, U = _pass_args()
    kernel = backward_pass(A, B, _model(), U)
    assert calls == []
    reference = backward_pass(A, B, _model(), U, compiled=False)
    assert calls == [1]
    direct = backward_recursion(np.array(A), np.array(B), checked_model(_model(), T, NX, NU),
                                U, np.full(NU, -np.inf), np.full(NU, np.inf), 0.0, "control",
                                None)
    assert calls == [1]  # backward_recursion's default is the kernel too
    np.testing.assert_array_equal(direct.k, kernel.k)
    np.testing.assert_allclose(kernel.k, reference.k, rtol=1e-12, atol=0)  # round-off


def test_backward_pass_checks_the_noise_for_n_u() -> None:
    A, B, U = _pass_args()
    with pytest.raises(ShapeError, match=r"^control_std must have shape \(2,\), got shape \(3,\)$"):
        backward_pass(A, B, _model(), U, noise=NoiseModel(control_std=np.ones(3)))


def test_backward_pass_warm_starts_the_box_qps(monkeypatch: pytest.MonkeyPatch) -> None:
    """The reference loop starts each box QP from ``k_warm`` projected onto the step's box."""
    from ocskills.control.ilqg import recursion_reference

    starts: list[FloatArray] = []
    factors: list[tuple[FloatArray, object]] = []
    real = recursion_reference.box_qp_core

    def spy(H: FloatArray, g: FloatArray, lo: FloatArray, hi: FloatArray, x: FloatArray,
            **kwargs: object) -> object:
        starts.append(x.copy())
        factors.append((H.copy(), kwargs.get("chol")))
        return real(H, g, lo, hi, x, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(recursion_reference, "box_qp_core", spy)
    A, B, U = _pass_args()
    U = np.full((T, NU), 0.05)
    lo, hi = np.full(NU, -0.1), np.full(NU, 0.1)  # l_u = 1: the Newton step -1 leaves the box
    warm = np.array([[0.2, -0.01], [-0.3, 0.0], [0.01, 0.02]])
    bp = backward_pass(A, B, _model(), U, lo, hi, k_warm=warm, compiled=False)
    assert bp.failed_step is None and len(starts) == T
    # steps run from t = T - 1 down; the box of du is [lo - u, hi - u] = [-0.15, 0.05]
    want = np.clip(warm, lo - U, hi - U)[::-1]
    np.testing.assert_array_equal(np.array(starts), want)
    # and from the Cholesky factor of the QP's H already computed (lower; 1e-14 relative)
    for H, L in factors:
        assert isinstance(L, np.ndarray)
        np.testing.assert_allclose(np.tril(L) @ np.tril(L).T, H, rtol=1e-14, atol=0)
    np.testing.assert_allclose(factors[0][0], 1.01 * np.eye(NU), rtol=1e-14)  # I + B^T I B
