"""The compiled planners (numba kernels, the default) against the numpy reference paths.

On nonlinear problems whose torque limits are active, iLQG (box QPs) and AICO (torque-limit
penalties) must give the same plans on both paths: the kernels sum the same products in another
order, so the plans differ by round-off, amplified by the iterations (about 1e-13 here).
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control import AicoOptions, ILQGOptions, solve
from ocskills.experiments.validation.control_problems import (
    balance4_push_problem,
    clipped_lqr_controls,
    swingup_problem,
)

#: states [rad, rad/s] of the two paths; observed differences are about 1e-13
STATE_TOL = 1e-10


@pytest.mark.parametrize("name", ["pendulum", "balance4"])
def test_ilqg_compiled_plan_equals_the_reference(name: str) -> None:
    if name == "pendulum":
        cp = swingup_problem("pendulum", horizon=80)
        start = np.full((cp.horizon, 1), 0.5)
    else:
        cp = balance4_push_problem(10.0, horizon=60)
        start = clipped_lqr_controls(cp)
    problem = cp.optimal_control_problem()
    fast = solve(problem, ILQGOptions(max_iter=200), init=start)
    ref = solve(problem, ILQGOptions(max_iter=200, compiled=False), init=start)
    assert ref.converged and fast.converged
    assert fast.info.free is not None and ref.info.free is not None
    assert not ref.info.free.all()  # the box QP clamps controls somewhere
    assert np.array_equal(fast.info.free, ref.info.free)
    assert fast.iterations == ref.iterations
    np.testing.assert_allclose(fast.x, ref.x, rtol=0.0, atol=STATE_TOL)
    u_scale = float(np.abs(cp.u_high).max())  # [N m]
    np.testing.assert_allclose(fast.u, ref.u, rtol=0.0, atol=STATE_TOL * u_scale)
    assert fast.cost == pytest.approx(ref.cost, rel=1e-12)


@pytest.mark.parametrize("beliefs", [False, True])
def test_aico_compiled_plan_equals_the_reference(beliefs: bool) -> None:
    cp = swingup_problem("pendulum", horizon=80)
    problem = cp.optimal_control_problem()
    fast = solve(problem, AicoOptions(max_iter=150, compute_beliefs=beliefs))
    ref = solve(problem, AicoOptions(max_iter=150, compute_beliefs=beliefs, compiled=False))
    assert ref.info.u_limit_active > 0  # the torque-limit penalties are active
    assert fast.iterations == ref.iterations
    np.testing.assert_allclose(fast.x, ref.x, rtol=0.0, atol=STATE_TOL)
    np.testing.assert_allclose(fast.K, ref.K, rtol=0.0, atol=1e-8 * np.abs(ref.K).max())
    assert fast.cost == pytest.approx(ref.cost, rel=1e-12)
    if beliefs:
        assert fast.info.sweep is not None and ref.info.sweep is not None
        assert fast.info.sweep.S is not None and ref.info.sweep.S is not None
        # S_0 = 1e10 I: forward messages are accurate to about 1e-6 relative (Sweep docs)
        np.testing.assert_allclose(fast.info.sweep.S, ref.info.sweep.S, rtol=1e-6,
                                   atol=1e-6 * np.abs(ref.info.sweep.S).max())
