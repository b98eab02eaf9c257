"""The optimized backward recursion against a plain transcription of its equations."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.control.ilqg.backward import NoiseModel, backward_pass
from ocskills.control.qp.box_qp import box_qp, box_qp_core
from ocskills.core.types import BoolArray, FloatArray

#: relative tolerance (to each array's largest entry): the reference recursion performs the
#: same floating-point operations as the plain equations (equal bit for bit with numpy's BLAS
#: here), the compiled kernel sums the same terms in index order (about 1e-15 here); the margin
#: allows another BLAS to round differently
RTOL = 1e-12

#: (k, K, dV, Vx, Vxx, free, noise weights, noise constant, failed step)
_Recursion = tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, BoolArray,
                   FloatArray, float, int | None]


def _plain_backward_pass(A: FloatArray, B: FloatArray, model: QuadraticModel, U: FloatArray,
                         lo: FloatArray, hi: FloatArray, mu: float, reg_type: str,
                         k_warm: FloatArray, noise: NoiseModel | None) -> _Recursion:
    """Tassa 2012 eqs. (5), (10), (11) with the box QP of Tassa 2014, written out directly."""
    T, n_x, n_u = B.shape
    ix, iu = slice(0, n_x), slice(n_x, n_x + n_u)
    k, K = np.zeros((T, n_u)), np.zeros((T, n_u, n_x))
    Vx, Vxx = np.zeros((T + 1, n_x)), np.zeros((T + 1, n_x, n_x))
    free, wts, const, dV = np.ones((T, n_u), bool), np.zeros((T, n_u)), 0.0, np.zeros(2)
    Vx[T], Vxx[T] = model.lx[T], 0.5 * (model.lxx[T] + model.lxx[T].T)
    terms = None
    if noise is not None:  # the tests give all three noise terms
        assert noise.state_cov is not None and noise.control_std is not None
        assert noise.control_multiplicative_std is not None
        terms = (noise.state_cov, noise.control_std**2, noise.control_multiplicative_std**2)
    for t in range(T - 1, -1, -1):
        F = np.concatenate([A[t], B[t]], axis=1)
        lzz = np.block([[model.lxx[t], model.lux[t].T], [model.lux[t], model.luu[t]]])
        VF = Vxx[t + 1] @ F
        Qzz = lzz + F.T @ VF
        Qz = np.concatenate([model.lx[t], model.lu[t]]) + F.T @ Vx[t + 1]
        Qx, Qu, Qxx, Quu, Qux = Qz[ix], Qz[iu], Qzz[ix, ix], Qzz[iu, iu], Qzz[iu, ix]
        if terms is not None:
            W, sc2, sm2 = terms
            BVB = np.einsum("ij,ij->j", F[:, iu], VF[:, iu])
            wts[t] = sm2 * BVB
            Qu, Quu = Qu + wts[t] * U[t], Quu + np.diag(wts[t])
            const += 0.5 * float(sc2 @ BVB)
            const += 0.5 * float(np.einsum("ij,ji->", W, Vxx[t + 1]))
        reg = mu * (F.T @ F if reg_type == "state" else np.eye(n_x + n_u))
        QuuF = Quu + reg[iu, iu] if mu > 0 else Quu
        QuxF = Qux + reg[iu, ix] if mu > 0 and reg_type == "state" else Qux
        QuuF = 0.5 * (QuuF + QuuF.T)
        lo_t, hi_t = lo - U[t], hi - U[t]
        res = box_qp(QuuF, Qu, lo_t, hi_t, np.clip(k_warm[t], lo_t, hi_t))
        if not res.success:
            return k, K, dV, Vx, Vxx, free, wts, const, t
        k_t, K_t = res.x, np.zeros((n_u, n_x))
        if res.free.any():
            K_t[res.free] = -np.linalg.solve(QuuF[np.ix_(res.free, res.free)], QuxF[res.free])
        free[t] = res.free
        dV += [k_t @ Qu, 0.5 * k_t @ Quu @ k_t]
        Vx[t] = Qx + K_t.T @ (Quu @ k_t + Qu) + Qux.T @ k_t
        Vt = Qxx + K_t.T @ (Quu @ K_t + Qux) + Qux.T @ K_t
        Vxx[t], k[t], K[t] = 0.5 * (Vt + Vt.T), k_t, K_t
    return k, K, dV, Vx, Vxx, free, wts, const, None


def _problem(seed: int, n_x: int, n_u: int, T: int, limit: float) -> tuple[
        FloatArray, FloatArray, QuadraticModel, FloatArray, FloatArray, FloatArray,
        np.random.Generator]:
    rng = np.random.default_rng(seed)
    A = np.eye(n_x) + 0.1 * rng.standard_normal((T, n_x, n_x))  # mildly unstable
    B = 0.3 * rng.standard_normal((T, n_x, n_u))
    M = rng.standard_normal((T + 1, n_x + n_u, n_x + n_u))
    H = 0.05 * M @ np.swapaxes(M, 1, 2) + 1e-2 * np.eye(n_x + n_u)  # convex stage costs
    model = QuadraticModel(rng.standard_normal(T + 1), rng.standard_normal((T + 1, n_x)),
                           rng.standard_normal((T, n_u)), H[:, :n_x, :n_x],
                           H[:T, n_x:, n_x:], H[:T, n_x:, :n_x])
    U = rng.uniform(-0.5 * limit, 0.5 * limit, (T, n_u))
    return A, B, model, U, -limit * np.ones(n_u), limit * np.ones(n_u), rng


@pytest.mark.parametrize(("seed", "n_x", "n_u"), [(0, 4, 2), (1, 8, 4), (2, 3, 1)])
@pytest.mark.parametrize(("mu", "reg_type"), [(0.0, "control"), (1e-2, "control"),
                                              (1e-2, "state")])
@pytest.mark.parametrize("noisy", [False, True])
@pytest.mark.parametrize("compiled", [True, False])
def test_recursion_equals_the_plain_equations(seed: int, n_x: int, n_u: int, mu: float,
                                              reg_type: str, noisy: bool, compiled: bool) -> None:
    A, B, model, U, lo, hi, rng = _problem(seed, n_x, n_u, T=40, limit=1.0)
    k_warm = rng.standard_normal(U.shape)
    noise = NoiseModel(1e-3 * np.eye(n_x), 0.1 * np.ones(n_u), 0.2 * np.ones(n_u)) \
        if noisy else None
    bp = backward_pass(A, B, model, U, lo, hi, mu, reg_type, k_warm, noise, compiled)
    ref = _plain_backward_pass(A, B, model, U, lo, hi, mu, reg_type, k_warm, noise)
    assert bp.failed_step is None and ref[-1] is None
    assert 0 < int((~bp.free).sum()) < bp.free.size  # the limits are active somewhere
    for got, want in zip(bp[:5], ref[:5], strict=True):
        assert np.max(np.abs(got - want)) <= RTOL * max(np.max(np.abs(want)), 1e-300)
    assert np.array_equal(bp.free, ref[5])
    np.testing.assert_allclose(bp.noise_weights, ref[6], rtol=RTOL, atol=0.0)
    assert bp.noise_constant == pytest.approx(ref[7], rel=RTOL)
    # unlimited: the box QP is never needed, the step is the Newton step of the plain pass
    inf = np.full(n_u, np.inf)
    bp_free = backward_pass(A, B, model, U, -inf, inf, mu, reg_type, None, noise, compiled)
    ref_free = _plain_backward_pass(A, B, model, U, -inf, inf, mu, reg_type,
                                    np.zeros_like(U), noise)
    assert bp_free.free.all()
    for got, want in zip(bp_free[:5], ref_free[:5], strict=True):
        assert np.max(np.abs(got - want)) <= 1e-10 * max(np.max(np.abs(want)), 1e-300)
        # (1e-10: the reference's box QP and the recursion's Cholesky solve round differently)


@pytest.mark.parametrize("step", [0, 7, 19])
@pytest.mark.parametrize("limited", [False, True])
@pytest.mark.parametrize("compiled", [True, False])
def test_failure_returns_the_steps_done_so_far(limited: bool, compiled: bool,
                                               step: int) -> None:
    """A failure at ``step``: the last step done first (19), one inside, and step 0 (the
    kernel's ``-1`` sentinel is "no failure", so 0 is the boundary); seed 3, RTOL."""
    A, B, model, U, lo, hi, _ = _problem(3, 4, 2, T=20, limit=1.0)
    luu = model.luu.copy()
    luu[step] -= 50.0 * np.eye(2)  # Q_uu indefinite at `step` (and no box-QP rescue)
    bad = model._replace(luu=luu)
    bp = backward_pass(A, B, bad, U, lo if limited else None, hi if limited else None,
                       compiled=compiled)
    ref = _plain_backward_pass(A, B, bad, U, lo if limited else -np.full(2, np.inf),
                               hi if limited else np.full(2, np.inf), 0.0, "control",
                               np.zeros_like(U), None)
    assert bp.failed_step == ref[-1] == step
    assert np.all(bp.k[:step + 1] == 0.0) and np.all(bp.K[:step + 1] == 0.0)
    for got, want in zip(bp[:5], ref[:5], strict=True):
        assert np.max(np.abs(got - want)) <= RTOL * max(np.max(np.abs(want)), 1e-300)


@pytest.mark.parametrize("seed", range(10))
def test_box_qp_with_the_given_factor_is_the_same_solve(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 6))
    M = rng.standard_normal((n, n))
    H = M @ M.T + 0.1 * np.eye(n)
    g = 5.0 * rng.standard_normal(n)
    lo, hi = -rng.uniform(0.1, 1.0, n), rng.uniform(0.1, 1.0, n)
    L = np.asarray(np.linalg.cholesky(H), dtype=np.float64)
    x0 = np.zeros(n)
    a = box_qp_core(H, g, lo, hi, x0)
    b = box_qp_core(H, g, lo, hi, x0, chol=L)
    # same iterates up to the factor's rounding (numpy's and LAPACK's Cholesky): 1e-12
    np.testing.assert_allclose(b.x, a.x, rtol=1e-12, atol=1e-12)
    assert np.array_equal(a.free, b.free) and a.status == b.status


def test_expected_change_sums_from_the_last_step_down() -> None:
    """``dV`` adds ``k^T Q_u`` and ``1/2 k^T Q_uu k`` from ``t = T - 1`` down, in that order
    bit for bit (one control: each term is one product; magnitudes over 8 decades so that
    the order shows, seed 12); after a failure at step ``f`` only the steps after ``f``; a
    pass that fails at its first step ``T - 1`` has ``dV = 0``."""
    from ocskills.control.ilqg.recursion import expected_change

    rng = np.random.default_rng(12)
    k, Qu, Quu_k = (rng.standard_normal((50, 1)) * 10.0 ** rng.uniform(-4, 4, (50, 1))
                    for _ in range(3))
    terms = ([float(k[t, 0] * Qu[t, 0]) for t in range(50)],
             [float((0.5 * k[t, 0]) * Quu_k[t, 0]) for t in range(50)])

    def summed(d: list[float], steps: range) -> float:
        total = 0.0
        for t in steps:
            total += d[t]
        return total

    for failed, first in ((None, 0), (20, 21)):
        got = expected_change(k, Qu, Quu_k, failed)
        for j in (0, 1):
            assert got[j] == summed(terms[j], range(49, first - 1, -1))
            assert got[j] != summed(terms[j], range(first, 50))  # the other order differs
    np.testing.assert_array_equal(expected_change(k, Qu, Quu_k, 49), [0.0, 0.0])


@pytest.mark.parametrize("side", ["lower", "upper"])
def test_a_bound_on_one_side_only_is_kept(side: str) -> None:
    """One finite side of the box (the other infinite) still makes the step a box QP: the
    reference loop equals the compiled kernel (round-off, RTOL) and ``U + k`` respects the
    finite side, which binds somewhere (seed 4; the unconstrained Newton step violates it)."""
    A, B, model, U, lo, hi, _ = _problem(4, 4, 2, T=30, limit=0.3)
    if side == "lower":
        hi = np.full(2, np.inf)
    else:
        lo = -np.full(2, np.inf)
    ref = backward_pass(A, B, model, U, lo, hi, compiled=False)
    ker = backward_pass(A, B, model, U, lo, hi, compiled=True)
    assert ref.failed_step is None and 0 < int((~ref.free).sum())  # the finite side binds
    assert np.all(U + ref.k >= lo - 1e-12) and np.all(U + ref.k <= hi + 1e-12)
    assert np.array_equal(ref.free, ker.free)
    for got, want in zip(ref[:5], ker[:5], strict=True):
        assert np.max(np.abs(got - want)) <= RTOL * max(np.max(np.abs(want)), 1e-300)


@pytest.mark.parametrize("term", ["state_cov", "control_std", "control_multiplicative_std"])
def test_each_noise_term_alone_reaches_the_reference_loop(term: str) -> None:
    """A noise model with one term only: the reference loop equals the compiled kernel
    (RTOL, seed 5) and differs from the noise-free pass (multiplicative noise changes the
    gains, additive noise only the noise constant)."""
    A, B, model, U, lo, hi, _ = _problem(5, 4, 2, T=20, limit=1.0)
    value = 1e-2 * np.eye(4) if term == "state_cov" else 0.2 * np.ones(2)
    noise = NoiseModel(**{term: value})
    ref = backward_pass(A, B, model, U, lo, hi, noise=noise, compiled=False)
    ker = backward_pass(A, B, model, U, lo, hi, noise=noise, compiled=True)
    for got, want in zip(ref[:5], ker[:5], strict=True):
        assert np.max(np.abs(got - want)) <= RTOL * max(np.max(np.abs(want)), 1e-300)
    np.testing.assert_allclose(ref.noise_weights, ker.noise_weights, rtol=RTOL, atol=0.0)
    assert ref.noise_constant == pytest.approx(ker.noise_constant, rel=RTOL)
    plain = backward_pass(A, B, model, U, lo, hi, compiled=False)
    if term == "control_multiplicative_std":
        assert np.max(np.abs(ref.k - plain.k)) > 1e-6 and np.all(ref.noise_weights > 0.0)
    else:
        assert ref.noise_constant > 0.0 and plain.noise_constant == 0.0
