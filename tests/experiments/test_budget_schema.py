"""Budget values checked by content before any work: the schema specs, the bounds, each defect
of issue 9 as the user meets it, and random JSON thrown at `--set` for every experiment."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ocskills import cli
from ocskills.core.exceptions import ConfigError, OcskillsError, UnknownNameError
from ocskills.experiments import Experiment, RunConfig, all_experiments, get_experiment
from ocskills.experiments.framework.budget import max_trials
from ocskills.experiments.framework.overrides import parse_assignments
from ocskills.experiments.framework.schema import (
    Choice,
    Count,
    Flag,
    ListOf,
    Nullable,
    Number,
    Record,
    check_at_most,
    check_schema,
    machine_limit,
    machine_memory_bytes,
)

# --- the specs ------------------------------------------------------------------------------


def test_count_bounds_and_types() -> None:
    spec = Count(2, 5)
    for ok in (2, 5):
        spec.check("n", ok)
    for bad in (1, 6, 2.0, True, "3", None):
        with pytest.raises(ConfigError, match=r"n must be an integer in \[2, 5\]"):
            spec.check("n", bad)


def test_count_default_maximum_is_what_memory_holds() -> None:
    memory = machine_memory_bytes()
    assert memory > 2**20
    assert Count(1, item_bytes=2**20).upper == memory // 2**20 == machine_limit(2**20)
    with pytest.raises(ConfigError, match="integer in"):
        Count(1, item_bytes=2**20).check("n", memory // 2**20 + 1)


def test_number_positive_finite_and_range() -> None:
    positive = Number(positive=True, maximum=1.0)
    positive.check("dt", 1e-3)
    for bad in (0.0, -0.02, 1.5, math.nan, math.inf, True):
        with pytest.raises(ConfigError, match="dt must be a positive number <= 1"):
            positive.check("dt", bad)
    Number(-1.0, 1.0).check("x", -1)  # an int is a number
    with pytest.raises(ConfigError, match=r"x must be a number in \[-1, 1\]"):
        Number(-1.0, 1.0).check("x", 1.01)


def test_list_record_choice_flag_nullable() -> None:
    items = ListOf(Choice(("a", "b")), 1, 2)
    items.check("l", ["a", "b"])
    for bad in ([], ["a", "b", "a"], ["c"], "a"):
        with pytest.raises(ConfigError, match="l must be a list of 1..2 items"):
            items.check("l", bad)
    rec = Record({"p": Count(1, 10), "q": Flag()})
    rec.check("r", {"p": 3, "q": False})
    with pytest.raises(ConfigError, match=r"missing keys \['q'\]"):
        rec.check("r", {"p": 3})
    with pytest.raises(ConfigError, match=r"unknown keys \['z'\]"):
        rec.check("r", {"p": 3, "q": True, "z": 1})
    with pytest.raises(ConfigError, match="'p': 0"):
        rec.check("r", {"p": 0, "q": True})
    Nullable(Count(1, 2)).check("n", None)
    with pytest.raises(ConfigError, match="null or an integer"):
        Nullable(Count(1, 2)).check("n", 3)


def test_check_schema_names_where_and_skips_unknown_keys() -> None:
    schema = {"n": Count(1, 3)}
    check_schema(schema, {"other": "anything"})
    with pytest.raises(ConfigError, match=r"^n must be") as info:
        check_schema(schema, {"n": 0}, "exp 'x'")
    assert info.value.__notes__ == ["in exp 'x'"]


def test_choice_with_a_kind_is_an_unknown_name() -> None:
    with pytest.raises(UnknownNameError, match="unknown push model 'hip'; valid push model "
                       "names: shoulder, table"):
        Choice(("table", "shoulder"), "push model").check("push_model", "hip")
    with pytest.raises(ConfigError, match="push_model must be one of 'table', 'shoulder'"):
        Choice(("table", "shoulder"), "push model").check("push_model", 3)


def _trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    return {"metrics": {"x": 1.0}}


def _aggregate(records: Any, config: Mapping[str, Any]) -> dict[str, float]:
    return {"x": 1.0}


def test_experiment_schema_must_cover_and_accept_its_budgets() -> None:
    budgets = {b: {"trials": 1, "n": 2} for b in ("smoke", "default", "paper")}
    Experiment("s-ok", "ok", budgets, _trial, _aggregate, schema={"n": Count(1, 3)})
    with pytest.raises(ConfigError, match=r"keys \['n'\] have no entry in the schema"):
        Experiment("s-missing", "missing", budgets, _trial, _aggregate, schema={})
    with pytest.raises(ConfigError, match="n must be an integer in"):
        Experiment("s-bad", "bad", budgets, _trial, _aggregate, schema={"n": Count(3, 4)})


def test_every_builtin_experiment_declares_a_schema() -> None:
    builtin = [e for e in all_experiments() if e.run_trial.__module__.startswith("ocskills.")]
    assert len(builtin) >= 6
    missing = {e.name for e in builtin if e.schema is None}
    assert not missing, missing


# --- each defect of issue 9 as the user meets it ----------------------------------------------


def _reproduce(capsys: pytest.CaptureFixture[str], tmp_path: Path, name: str,
               *args: str) -> tuple[int, str]:
    code = cli.main(["reproduce", name, "--budget", "smoke", "--out", str(tmp_path / "out"),
                     "--executor", "serial", "--no-progress", *args])
    return code, capsys.readouterr().err


REFUSED = [
    ("models-crosscheck", ["--set", "states=0"], "states must be an integer in [1,"),
    ("ch8-viapoint", ["--set", "n_eval=0"], "n_eval must be an integer in [1,"),
    ("ch8-viapoint", ["--set", "n_eval=-5"], "n_eval must be an integer"),
    ("ch8-viapoint", ["--set", "n_eval=1e23"], "expects an integer"),
    ("ch8-viapoint", ["--set", "n_plot=60"], "n_plot (60) must not exceed n_eval (50)"),
    ("ch8-viapoint", ["--set", 'episodes_noise={"pmp":3}'], "missing keys ['dmp',"),
    ("ch8-viapoint", ["--set", 'episodes_noise={"pmp":"x","dmp":33,"pi2_iterations":2}'],
     "'pmp': 'x'"),
    ("ch8-viapoint", ["--set", 'episodes_noise={"pmp":30,"dmp":33,"pi2_iterations":2,"y":1}'],
     "unknown keys ['y']"),
    ("control-validation", ["--set", "lq_problems=0"], "lq_problems must be an integer in [1,"),
    ("control-validation", ["--set", "swingup=[]"], "swingup must be a list of 1..10 items"),
    ("control-validation", ["--set", 'swingup=["double_pendulum"]'], "must include 'pendulum'"),
    ("ch8-balance4", ["--set", "plan_dt=-0.02"], "plan_dt must be a positive number"),
    ("ch8-balance4", ["--set", "plan_dt=0.015"], "plan_dt (0.015 s) must be a positive multiple"),
    ("ch8-balance4", ["--set", "duration=1e9"], "duration must be a positive number <= 3600"),
    ("ch8-balance4", ["--set", "duration=0.2"], "too short for a first phase"),
    ("ch8-balance4", ["--set", "eval_rollouts=0"], "eval_rollouts must be an integer in [1,"),
    ("ch8-balance4", ["--set", "plot_rollouts=5"], "plot_rollouts (5) must not exceed"),
    ("ch8-balance4", ["--set", "pmp_popsize=1"], "pmp_popsize must be null or an integer"),
    ("models-crosscheck", ["--trials", "1000000000000"], "trials must be an integer <= "),
    ("models-crosscheck", ["--seed", str(2**64)], f"seed must be an integer <= {2**63 - 1}"),
    ("models-crosscheck", ["--set", "states=" + "[" * 5000 + "]" * 5000], "nests lists/dicts"),
    ("ch8-balance4", ["--set", "push_sweep=" + "[" * 20 + "]" * 20], "nests lists/dicts"),
]


@pytest.mark.parametrize(("name", "args", "message"), REFUSED)
def test_bad_values_are_one_line_exit_2_before_any_work(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, name: str, args: list[str], message: str
) -> None:
    start = time.monotonic()
    code, err = _reproduce(capsys, tmp_path, name, *args)
    assert code == 2, err
    assert err.startswith("error: ") and err.count("\n") == 1
    assert message in err
    assert time.monotonic() - start < 5.0  # no seeds derived, no model built
    assert not (tmp_path / "out").exists()  # nothing written


def test_trial_bound_is_what_memory_holds() -> None:
    exp = get_experiment("models-crosscheck")
    assert RunConfig.create(exp, "smoke", max_trials(), 0).n_trials == max_trials()
    with pytest.raises(ConfigError, match=f"trials must be an integer <= {max_trials()}, got"):
        RunConfig.create(exp, "smoke", max_trials() + 1, 0)


def test_smallest_valid_crosscheck_runs_and_compares(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """The lower bound itself is accepted and the run compares states (exit 0)."""
    code, err = _reproduce(capsys, tmp_path, "models-crosscheck", "--set", "states=1",
                           "--trials", "1")
    assert code == 0, err
    results = json.loads((tmp_path / "out" / "models-crosscheck" / "results.json").read_text())
    assert results["config"]["sizes"]["states"] == 1
    assert 0.0 < results["metrics"]["mass_matrix_err"] < 1e-9  # three models really compared


# --- random JSON at --set, for every experiment -----------------------------------------------

_SCALARS = (st.none() | st.booleans() | st.integers(-(2**70), 2**70)
            | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=8))
_JSON = st.recursive(_SCALARS, lambda inner: st.lists(inner, max_size=4)
                     | st.dictionaries(st.text(max_size=6), inner, max_size=4), max_leaves=12)


def _near(default: Any) -> st.SearchStrategy[Any]:
    """Values of the budget value's type, the ones most likely to slip past a type check."""
    if isinstance(default, bool):
        return st.booleans()
    if isinstance(default, int):
        return st.integers(-10, 10) | st.integers(-(2**66), 2**66)
    if isinstance(default, float):
        return st.floats(allow_nan=False) | st.floats(-1.0, 1.0) | st.integers(-5, 5)
    if isinstance(default, list):
        item = _near(default[0]) if default else _SCALARS
        return st.lists(item, max_size=4)
    if isinstance(default, dict):
        return st.fixed_dictionaries({k: _near(v) for k, v in default.items()},
                                     optional={"extra": _SCALARS})
    if isinstance(default, str):
        return st.sampled_from([default, "", "x", default.upper()])
    return _JSON


def _assignment(exp: Experiment) -> st.SearchStrategy[str]:
    sizes = exp.sizes("smoke")
    keys = st.sampled_from(sorted(sizes))

    def text(key: str) -> st.SearchStrategy[str]:
        values = _near(sizes[key]) | _JSON
        as_json = values.map(lambda v: json.dumps(v))
        return (as_json | st.text(max_size=12)).map(lambda t: f"{key}={t}")

    return keys.flatmap(text) | st.text(max_size=12)


SCHEMA_EXPERIMENTS = [e.name for e in all_experiments()
                      if e.schema is not None and e.run_trial.__module__.startswith("ocskills.")]


@pytest.mark.parametrize("name", SCHEMA_EXPERIMENTS)
def test_random_set_values_are_accepted_or_refused_as_user_errors(name: str) -> None:
    """Any `--set` text: the configuration is built, or a user error (exit 2, one line) is
    raised - never another exception. The CLI path is the same code: parse, then RunConfig
    (the only step before the folder is created)."""
    exp = get_experiment(name)

    @settings(max_examples=150, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow])
    @given(items=st.lists(_assignment(exp), min_size=1, max_size=3))
    def check(items: list[str]) -> None:
        try:
            config = RunConfig.create(exp, "smoke", None, 0, parse_assignments(items))
        except OcskillsError as exc:
            assert cli._user_error(exc), exc
            assert "\n" not in cli._one_line(exc)
            return
        assert exp.schema is not None
        check_schema(exp.schema, config.sizes)  # what is accepted fits the schema
        json.dumps(config.trial_config, allow_nan=False)  # finite, plain JSON

    check()


def test_check_at_most() -> None:
    check_at_most({"a": 3, "b": 3}, "a", "b")
    check_at_most({"a": 3}, "a", "b")  # absent: checked elsewhere
    with pytest.raises(ConfigError, match=r"^a \(4\) must not exceed b \(3\)$"):
        check_at_most({"a": 4, "b": 3}, "a", "b")
