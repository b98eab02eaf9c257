"""Budget keys and checks the ch. 10 experiments share: the sample loop and VIP's settings."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ocskills.core.exceptions import ConfigError
from ocskills.experiments.framework.schema import Choice, Count, Flag, Number, Schema
from ocskills.learn.policy_search import VIPSettings

#: Budget values of the sample loop and of VIP's settings (Algorithm 3).
VIP_SCHEMA: Schema = {
    "n_episodes": Count(1, 1_000_000),
    "eval_every": Count(1, 100_000),
    "popsize": Count(1, 10_000),
    "n_history": Count(2, 100_000),
    "n_iterations": Count(1, 1000),
    "n_gradient_steps": Count(1, 10_000),
    "n_act": Number(1.0, 1e6),
    "penalty": Number(positive=True),
    "penalty_reference": Choice(("none", "max", "sum")),
    "target_weights": Choice(("v", "model")),
    "start_from_target": Flag(),
    "rho_scale": Number(positive=True),
    "initial_std": Number(positive=True),
}


def check_config(config: Mapping[str, Any]) -> None:
    """Evaluations fall on iteration boundaries; VIP needs ``n_act`` samples in its history.

    Raises
    ------
    ConfigError
        ``eval_every`` not a multiple of ``popsize``, ``n_episodes`` not one of
        ``eval_every``, or ``n_history < max(8, n_act)``.
    """
    if config["eval_every"] % config["popsize"]:
        raise ConfigError(f"eval_every = {config['eval_every']} must be a multiple of popsize "
                          f"= {config['popsize']}")
    if config["n_episodes"] % config["eval_every"]:
        raise ConfigError(f"n_episodes = {config['n_episodes']} must be a multiple of "
                          f"eval_every = {config['eval_every']}")
    if config["n_history"] < max(8, config["n_act"]):
        raise ConfigError(f"n_history = {config['n_history']} must be at least max(8, n_act)")


def vip_settings(
    config: Mapping[str, Any], projection: str, learn_sigma2: bool = True
) -> VIPSettings:
    """Algorithm 3's settings from the budget; ``projection`` ``"i"`` or ``"m"``."""
    return VIPSettings(
        projection="i" if projection == "i" else "m", learn_sigma2=learn_sigma2,
        n_iterations=int(config["n_iterations"]),
        n_gradient_steps=int(config["n_gradient_steps"]), n_act=float(config["n_act"]),
        penalty=float(config["penalty"]), penalty_reference=config["penalty_reference"],
        target_weights=config["target_weights"],
        start_from_target=bool(config["start_from_target"]),
        rho_scale=float(config["rho_scale"]), initial_std=float(config["initial_std"]))
