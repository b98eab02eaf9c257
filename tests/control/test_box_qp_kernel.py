"""The compiled box QP against :func:`~ocskills.control.qp.box_qp.box_qp_core`."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control.qp.box_qp import BoxQPStatus, box_qp_core
from ocskills.control.qp.box_qp_kernel import box_qp_kernel
from ocskills.core.types import FloatArray

SETTINGS = (100, 1e-10, 1e-14, 0.6, 1e-22, 0.1)


def _kernel(H: FloatArray, g: FloatArray, lo: FloatArray, hi: FloatArray,
            x0: FloatArray) -> tuple[FloatArray, np.ndarray, FloatArray, int, int]:
    n = g.size
    x, free = x0.copy(), np.zeros(n, dtype=bool)
    L, idx = np.zeros((n, n)), np.zeros(n, dtype=np.int64)
    status, it, _, nf = box_qp_kernel(H, g, lo, hi, x, np.zeros((n, n)), False, *SETTINGS,
                                      free, L, idx)
    return x, free, L[:nf, :nf], status, it


@pytest.mark.parametrize("seed", range(20))
def test_kernel_equals_box_qp_core(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 7))
    M = rng.standard_normal((n, n))
    H = M @ M.T + 0.1 * np.eye(n)
    g = 5.0 * rng.standard_normal(n)  # large gradients: bounds active
    lo, hi = -rng.uniform(0.1, 1.0, n), rng.uniform(0.1, 1.0, n)
    x0 = np.clip(rng.standard_normal(n), lo, hi)
    ref = box_qp_core(H, g, lo, hi, x0.copy())
    x, free, L, status, it = _kernel(H, g, lo, hi, x0)
    assert status == int(ref.status) and it == ref.iterations
    assert np.array_equal(free, ref.free)
    # same iterates up to the rounding of the factorisations: 1e-12 on |x| <= 1
    np.testing.assert_allclose(x, ref.x, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(L, ref.chol_free, rtol=0.0, atol=1e-12 * max(1.0, np.abs(H).max()))


def test_kernel_all_clamped_and_not_positive_definite() -> None:
    H = np.eye(2)
    x, free, L, status, _ = _kernel(H, np.array([10.0, -10.0]), -np.ones(2), np.ones(2),
                                    np.zeros(2))
    assert status == BoxQPStatus.ALL_CLAMPED and not free.any() and L.size == 0
    np.testing.assert_array_equal(x, [-1.0, 1.0])
    *_, status, _ = _kernel(-np.eye(2), np.zeros(2), -np.ones(2), np.ones(2), np.zeros(2))
    assert status == BoxQPStatus.NOT_POSITIVE_DEFINITE
