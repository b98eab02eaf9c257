r"""The finite-difference policy gradient with fixed basis functions on the cannon (Sec. 10.5).

The baseline of Fig. 10.3 (Kober et al. 2010): the policy is linear in fixed normalized Gaussian
RBFs ``phi(s)`` of the scaled context (a ``fd_centers x fd_centers`` grid on the unit square,
widths ``fd_width`` in units of the spacing), ``w(s) = lower + width * Theta phi(s)`` with
``Theta`` (2, n_features) in [0, 1] (the features sum to one, so ``w`` stays in its box).
:class:`~ocskills.learn.policy_search.FiniteDifference` (Sec. 9.3.1.1) learns ``Theta``: each
iteration draws ``fd_contexts`` contexts, runs the mean and every perturbed ``Theta`` on all of
them (common contexts within an iteration) and regresses the mean costs. The curve is the mean
miss distance of the mean ``Theta`` on the test contexts, recorded at the first iteration
boundary at or after each multiple of ``eval_every`` episodes.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ocskills.core.seeding import make_rng
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search import BoxSpace, FiniteDifference
from ocskills.learn.value.rbf_value import RbfFeatures
from ocskills.tasks.cannon import CannonTask


def features(rbf: RbfFeatures, contexts: FloatArray, space: BoxSpace) -> FloatArray:
    """``phi(s)`` (n, n_features) of contexts (n, 2) scaled to the unit square by ``space``."""
    return np.array([rbf(c) for c in space.to_unit(contexts)])


def learn_fd(
    task: CannonTask, config: Mapping[str, Any], tests: FloatArray, seed: int
) -> dict[str, Any]:
    """One FD learning run of ``fd_episodes`` episodes (module docstring)."""
    params = BoxSpace(*task.param_bounds)
    contexts = BoxSpace(*task.context_bounds)
    n_c = int(config["fd_centers"])
    rbf = RbfFeatures(np.zeros(2), np.ones(2), (n_c, n_c), float(config["fd_width"]))
    n_f = rbf.n_features
    search = FiniteDifference(BoxSpace.uniform(2 * n_f, 0.0, 1.0),
                              perturbation=float(config["fd_perturbation"]),
                              learning_rate=float(config["fd_learning_rate"]), seed=seed + 2)
    rng = make_rng(seed + 3)
    phi_tests = features(rbf, tests, contexts)

    def policy(theta: FloatArray, phi: FloatArray) -> FloatArray:
        """Parameters (..., n, 2) of ``Theta`` (..., 2 n_f) at features (n, n_f)."""
        unit = np.einsum("nf,...df->...nd", phi, theta.reshape(*theta.shape[:-1], 2, n_f))
        return np.asarray(params.lower + params.width * unit)

    def distance() -> float:
        w = policy(search.mean, phi_tests)
        return float(np.mean(np.abs(task.impact_position(tests, w) - tests[:, 0])))

    k = int(config["fd_contexts"])
    every = int(config["eval_every"])
    episodes, curve = [0], [distance()]
    used, next_eval = 0, every
    while used < int(config["fd_episodes"]):
        thetas = search.ask()                                     # (J + 1, 2 n_f)
        s = task.sample_context(rng, k)
        w = policy(thetas, features(rbf, s, contexts))            # (J + 1, k, 2)
        costs = np.asarray(task.cost(np.tile(s, (thetas.shape[0], 1)), w.reshape(-1, 2)))
        search.tell(thetas, costs.reshape(thetas.shape[0], k).mean(axis=1))
        used += thetas.shape[0] * k
        if used >= next_eval:
            episodes.append(used)
            curve.append(distance())
            next_eval += every * ((used - next_eval) // every + 1)
    return {"episodes": episodes, "distance": curve,
            "final_params": policy(search.mean, phi_tests).tolist()}
