"""Budget overrides (``--set KEY=VALUE``): parsing, type checks, the runner and resuming."""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, UnknownNameError
from ocskills.experiments import Experiment, RunConfig, load_plugin, read_results, run_experiment
from ocskills.experiments.framework.overrides import (
    apply_overrides,
    format_assignments,
    parse_assignments,
    parse_value,
)

toy = load_plugin(Path(__file__).with_name("toy_experiments.py"))

#: One budget value of every JSON kind.
TYPED = {
    "trials": 2, "samples": 50, "scale": 2.0, "name": "table", "flag": True,
    "sweep": [10.0, 15.0], "models": ["table", "shoulder"], "nested": {"pmp": 3},
    "popsize": None, "empty": [],
}


def echo_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """A trial that reports the config it was given."""
    return {"metrics": {"estimate": float(config["scale"]) * len(config["sweep"])},
            "seen": dict(config)}


TYPED_EXP = Experiment(
    name="toy-typed", description="echoes its config",
    budgets={b: dict(TYPED) for b in ("smoke", "default", "paper")},
    run_trial=echo_trial, aggregate=toy.aggregate,
)
WHERE = "experiment 'toy-typed', budget 'smoke'"


@pytest.mark.parametrize(
    ("text", "value"),
    [("10", 10), ("0.01", 0.01), ("true", True), ("[10,15]", [10, 15]), ("null", None),
     ('{"pmp": 4}', {"pmp": 4}), ('"10"', "10"), ("shoulder", "shoulder"), ("", ""),
     ("True", "True"), ("[1,", "[1,"), (" 5 ", 5)],
)
def test_parse_value_json_then_plain_string(text: str, value: Any) -> None:
    parsed = parse_value(text)
    assert parsed == value and type(parsed) is type(value)  # 10 is an int, "10" a string


def test_parse_assignments_splits_at_the_first_equals_sign() -> None:
    got = parse_assignments(["sweep=[10, 15]", " name =a=b", "flag=false", "empty="])
    assert got == {"sweep": [10, 15], "name": "a=b", "flag": False, "empty": ""}


@pytest.mark.parametrize(
    ("items", "message"),
    [(["samples"], "KEY=VALUE"), (["=3"], "KEY=VALUE"), (["  =3"], "KEY=VALUE"),
     (["a=1", "a=2"], "more than once")],
)
def test_parse_assignments_refuses_malformed_items(items: list[str], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse_assignments(items)


@pytest.mark.parametrize(
    "overrides",
    [{"sweep": [1, 2.5], "name": "x", "flag": False}, {"nested": {"a": [1, {"b": None}]}},
     {"models": ["10"], "popsize": 8, "samples": 3}, {}],
)
def test_format_assignments_reads_back(overrides: dict[str, Any]) -> None:
    assert parse_assignments(format_assignments(overrides)) == overrides


def _types(value: Any) -> Any:
    """The Python types inside ``value``, nested like it ([5, 7.5] -> [int, float])."""
    if isinstance(value, list):
        return [_types(v) for v in value]
    if isinstance(value, dict):
        return {k: _types(v) for k, v in value.items()}
    return type(value)


@pytest.mark.parametrize(
    ("key", "given", "stored"),
    [("samples", 7, 7), ("scale", 3, 3.0), ("scale", np.float32(0.5), 0.5),
     ("name", "shoulder", "shoulder"), ("flag", False, False), ("sweep", [5, 7.5], [5.0, 7.5]),
     ("sweep", (5.0,), [5.0]), ("sweep", np.array([1.0, 2.0]), [1.0, 2.0]), ("sweep", [], []),
     ("models", ["a"], ["a"]), ("nested", {"dmp": 1}, {"dmp": 1}), ("popsize", 8, 8),
     ("popsize", "auto", "auto"), ("popsize", [1, "x"], [1, "x"]), ("empty", [1, "a"], [1, "a"]),
     ("samples", np.int64(9), 9)],
)
def test_values_that_fit_are_converted(key: str, given: Any, stored: Any) -> None:
    out = apply_overrides(TYPED, {key: given}, WHERE)
    assert out == {key: stored}
    assert json.loads(json.dumps(out)) == out  # plain JSON types (np.float32(0.5) exact)
    assert _types(out[key]) == _types(stored)  # 3 -> 3.0 where the budget holds a float


@pytest.mark.parametrize(
    ("key", "given", "expected"),
    [("samples", 2.5, "an integer"), ("samples", True, "an integer"),
     ("samples", "3", "an integer"), ("scale", "0.01x", "a number"), ("scale", False, "a number"),
     ("scale", [1.0], "a number"), ("name", 3, "a string"), ("flag", 1, "a bool"),
     ("flag", "True", "a bool"), ("sweep", 10, "a list"), ("sweep", [10, "a"], "a list of numbers"),
     ("models", [1], "a list of strings"), ("nested", [1], "a dict"),
     ("trials", 2.0, "an integer")],
)
def test_values_that_do_not_fit_name_key_value_and_type(
    key: str, given: Any, expected: str
) -> None:
    with pytest.raises(ConfigError, match=re.escape(f"config key {key!r} expects {expected}")
                       ) as info:
        apply_overrides(TYPED, {key: given}, WHERE)
    text = str(info.value)
    assert WHERE in text and f"config key {key!r} expects {expected}" in text
    assert f"got {given!r}" in text


@pytest.mark.parametrize("given", [float("nan"), float("inf"), [1.0, -np.inf], {"a": np.nan}])
def test_non_finite_numbers_are_refused(given: Any) -> None:
    with pytest.raises(ConfigError, match="must be finite"):
        apply_overrides(TYPED, {"popsize": given}, WHERE)  # even where anything fits


def test_unknown_key_lists_the_budget_keys() -> None:
    with pytest.raises(UnknownNameError, match=r"unknown config key") as info:
        apply_overrides(TYPED, {"sampels": 3}, WHERE)
    assert info.value.name == "sampels" and set(info.value.valid) == set(TYPED)
    assert "unknown config key 'sampels'; valid config key names: empty, flag," in str(info.value)
    with pytest.raises(UnknownNameError, match=r"unknown config key") as info:
        apply_overrides(TYPED, {"budget": "paper"}, WHERE)  # added by the runner, not a size
    assert any("--budget" in note for note in info.value.__notes__)


def test_overrides_must_be_a_mapping() -> None:
    with pytest.raises(ConfigError, match="parse_assignments"):
        apply_overrides(TYPED, ["samples=3"], WHERE)  # type: ignore[arg-type]


def test_run_config_hash_without_overrides_is_unchanged() -> None:
    plain = RunConfig.create(TYPED_EXP, "smoke", None, 3)
    identity = {"experiment": "toy-typed", "budget": "smoke", "seed": 3, "trials": 2,
                "sizes": TYPED}
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"))
    assert plain.hash == hashlib.sha256(text.encode()).hexdigest()[:16]  # as before --set
    assert RunConfig.create(TYPED_EXP, "smoke", None, 3, {}).hash == plain.hash
    assert RunConfig.create(TYPED_EXP, "smoke", None, 3, {"scale": 2}).hash == plain.hash
    changed = RunConfig.create(TYPED_EXP, "smoke", None, 3, {"scale": 2.5})
    assert changed.hash != plain.hash
    assert changed.as_dict()["overrides"] == {"scale": 2.5}
    assert changed.as_dict()["sizes"] == {**TYPED, "scale": 2.5}
    assert TYPED_EXP.budgets["smoke"]["scale"] == 2.0  # the registered budget is untouched


def test_trials_override_is_the_trial_count() -> None:
    by_set = RunConfig.create(TYPED_EXP, "smoke", None, 0, {"trials": 5})
    by_arg = RunConfig.create(TYPED_EXP, "smoke", 5, 0)
    assert (by_set.n_trials, by_set.hash, by_set.trial_seeds) == (5, by_arg.hash,
                                                                  by_arg.trial_seeds)
    assert RunConfig.create(TYPED_EXP, "smoke", 5, 0, {"trials": 5}).hash == by_arg.hash
    with pytest.raises(ConfigError, match="trials is given twice, as 4 .* and 5"):
        RunConfig.create(TYPED_EXP, "smoke", 4, 0, {"trials": 5})
    with pytest.raises(ConfigError, match="trials must be an integer >= 1, got 0"):
        RunConfig.create(TYPED_EXP, "smoke", None, 0, {"trials": 0})


def test_run_applies_and_records_overrides(tmp_path: Path) -> None:
    overrides = {"sweep": [1, 2, 3], "name": "shoulder", "scale": 1}
    res = run_experiment(TYPED_EXP, budget="smoke", executor="serial", out_dir=tmp_path,
                         overrides=overrides)
    for record in res.records:
        assert record["seen"] == {**TYPED, "sweep": [1.0, 2.0, 3.0], "name": "shoulder",
                                  "scale": 1.0, "budget": "smoke", "trials": 2}
    assert res.metrics["mean"] == 3.0  # 1.0 * len([1, 2, 3]), exact
    data = read_results(res.results_path)
    stored = {"sweep": [1.0, 2.0, 3.0], "name": "shoulder", "scale": 1.0}
    assert data["overrides"] == stored and data["config"]["overrides"] == stored
    trial = json.loads((tmp_path / "toy-typed" / "trials" / "trial_0000.json").read_text())
    assert trial["config"]["overrides"] == stored and trial["config"]["sizes"]["name"] == "shoulder"


def test_bad_override_fails_before_touching_the_disk(tmp_path: Path) -> None:
    with pytest.raises(UnknownNameError, match="valid config key names: samples, trials"):
        run_experiment("toy-mean", budget="smoke", executor="serial", out_dir=tmp_path,
                       overrides={"nope": 1})
    with pytest.raises(ConfigError, match="'samples' expects an integer"):
        run_experiment("toy-mean", budget="smoke", executor="serial", out_dir=tmp_path,
                       overrides={"samples": "many"})
    assert not (tmp_path / "toy-mean").exists()


def test_resume_with_another_override_is_refused(tmp_path: Path) -> None:
    kwargs: dict[str, Any] = {"budget": "smoke", "executor": "serial", "out_dir": tmp_path}
    first = run_experiment("toy-mean", **kwargs, overrides={"samples": 300})
    for other in ({"samples": 400}, None):
        with pytest.raises(ConfigError, match=r"results\.json in") as info:
            run_experiment("toy-mean", **kwargs, overrides=other)
        now = 400 if other else 200
        assert f"samples 300 here, {now} in this run" in str(info.value)
        assert "--out" in str(info.value)
    first.results_path.unlink()  # refused by the trial files too, not only by results.json
    with pytest.raises(ConfigError, match=r"trial file .*samples 300 here, 400 in this run"):
        run_experiment("toy-mean", **kwargs, overrides={"samples": 400})
    again = run_experiment("toy-mean", **kwargs, overrides={"samples": 300})
    assert again.n_resumed == 4 and again.metrics == first.metrics
