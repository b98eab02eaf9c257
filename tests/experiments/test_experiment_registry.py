"""Experiment declaration, registry and run configuration."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from ocskills.core.exceptions import ConfigError, UnknownNameError
from ocskills.core.seeding import spawn_seeds
from ocskills.experiments import (
    Experiment,
    RunConfig,
    experiment_names,
    get_experiment,
    load_plugin,
    register,
    unregister,
)

toy = load_plugin(Path(__file__).with_name("toy_experiments.py"))


def _budgets(**sizes: Any) -> dict[str, dict[str, Any]]:
    return {b: {"trials": 2, **sizes} for b in ("smoke", "default", "paper")}


def _make(name: str = "reg-test", **kwargs: Any) -> Experiment:
    fields: dict[str, Any] = {
        "name": name,
        "description": "registry test",
        "budgets": _budgets(),
        "run_trial": toy.mean_trial,
        "aggregate": toy.aggregate,
    }
    fields.update(kwargs)
    return Experiment(**fields)


def test_experiment_rejects_bad_declarations() -> None:
    with pytest.raises(ConfigError, match="budgets"):
        _make(budgets={"smoke": {"trials": 1}, "default": {"trials": 1}})
    with pytest.raises(ConfigError, match="trials"):
        _make(budgets={**_budgets(), "paper": {"trials": 0}})
    with pytest.raises(ConfigError, match="name"):
        _make(name="Has Spaces")
    with pytest.raises(ConfigError, match="reference"):
        _make(reference={"x": [1, 2]})


def _positive_samples(config: Any) -> None:
    if config.get("samples", 1) <= 0:
        raise ConfigError(f"samples must be > 0, got {config['samples']}")


def test_check_config_guards_budgets_and_overrides() -> None:
    with pytest.raises(ConfigError, match="check_config"):
        _make(check_config=3)
    with pytest.raises(ConfigError, match="samples must be > 0"):  # a declared budget
        _make(budgets=_budgets(samples=0), check_config=_positive_samples)
    exp = _make(budgets=_budgets(samples=5), check_config=_positive_samples)
    assert RunConfig.create(exp, "smoke", None, 0, {"samples": 3}).sizes["samples"] == 3
    with pytest.raises(ConfigError, match="samples must be > 0"):  # the user's override
        RunConfig.create(exp, "smoke", None, 0, {"samples": -1})


def test_default_trials_and_budget_lookup() -> None:
    exp = toy.TOY_MEAN
    assert [exp.default_trials(b) for b in ("smoke", "default", "paper")] == [4, 6, 20]
    with pytest.raises(UnknownNameError, match="smoke"):
        exp.default_trials("huge")


def test_register_lookup_and_duplicates() -> None:
    exp = _make("reg-dup")
    try:
        assert register(exp) is exp
        assert get_experiment("reg-dup") is exp
        assert "reg-dup" in experiment_names()
        register(exp)  # the same object again is fine
        with pytest.raises(ConfigError, match="already registered"):
            register(_make("reg-dup"))
        assert register(_make("reg-dup"), replace=True) is not exp
    finally:
        unregister("reg-dup")


def test_register_as_decorator() -> None:
    try:
        @register
        def factory() -> Experiment:
            return _make("reg-deco")

        assert callable(factory)
        assert get_experiment("reg-deco").description == "registry test"
    finally:
        unregister("reg-deco")


def test_unknown_experiment_lists_valid_names() -> None:
    with pytest.raises(UnknownNameError, match=r"unknown experiment") as info:
        get_experiment("no-such-experiment")
    assert "toy-mean" in str(info.value)
    assert isinstance(info.value, LookupError)


def test_plugin_errors() -> None:
    with pytest.raises(ConfigError, match="cannot import"):
        load_plugin("no_such_module_for_ocskills")
    with pytest.raises(ConfigError, match="does not exist"):
        load_plugin("/nonexistent/plugin.py")


def test_run_config_hash_and_seeds() -> None:
    exp = toy.TOY_MEAN
    base = RunConfig.create(exp, "smoke", None, 0)
    assert base.n_trials == 4
    assert base.trial_seeds == spawn_seeds(0, 4)
    assert base.trial_config == {"trials": 4, "samples": 200, "budget": "smoke"}
    others = [
        RunConfig.create(exp, "smoke", None, 1),
        RunConfig.create(exp, "smoke", 5, 0),
        RunConfig.create(exp, "default", 4, 0),
    ]
    assert len({base.hash, *(c.hash for c in others)}) == 4
    assert RunConfig.create(exp, "smoke", 4, 0).hash == base.hash


@pytest.mark.parametrize("trials", [0, -1, 2.5, True])
def test_run_config_rejects_bad_trials(trials: Any) -> None:
    with pytest.raises(ConfigError, match="trials"):
        RunConfig.create(toy.TOY_MEAN, "smoke", trials, 0)


def test_run_config_rejects_bad_seed_and_budget() -> None:
    with pytest.raises(ConfigError, match="seed"):
        RunConfig.create(toy.TOY_MEAN, "smoke", None, -1)
    with pytest.raises(UnknownNameError, match="budget"):
        RunConfig.create(toy.TOY_MEAN, "medium", None, 0)
