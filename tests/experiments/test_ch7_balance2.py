"""ch7-balance2 at smoke: every metric, model vs MuJoCo, figures; the strategy metrics by hand."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from ch7_checks import smoke_curve_metrics

from ocskills.core.exceptions import ConfigError
from ocskills.experiments.ch07_templates.balance2 import aggregate, check_config
from ocskills.experiments.framework.registry import get_experiment

FORCES = (10, 15, 20, 25)


def test_smoke_run_reports_every_metric(tmp_path: Path) -> None:
    # a fall costs 10 000 in either simulator
    result, m = smoke_curve_metrics("ch7-balance2", tmp_path, ("mt_tree", "mt_gauss"))
    for f in FORCES:
        assert m[f"uses_hip_strategy_F{f}"] in (0.0, 1.0)  # one trial
        assert m[f"fallen_rate_F{f}"] in (0.0, 1.0)
    assert [p.name for p in result.figures] == ["ch7_balance2_curves.png",
                                                "ch7_balance2_strategies.png"]
    record = json.loads(next((tmp_path / "ch7-balance2").glob("trials/*.json")).read_text())
    final = record["record"]["runs"]["mt_tree"]["final"]
    assert len(final) == 4
    for ep in final:
        # a fall ends the episode early with the -10 000 penalty; else it lasts the horizon
        n = len(ep["states"])
        assert ep["terminal"] == (n < 101)
        assert (ep["return"] < -10_000.0) == ep["terminal"]
        assert ep["templates"][0]["template"] in ("m0", "m1")


def _episode(first: str, max_hip: float, terminal: bool) -> dict[str, object]:
    states = np.zeros((5, 4))
    states[2, 1] = max_hip
    return {"templates": [{"template": first}], "states": states.tolist(), "terminal": terminal,
            "return": -1.0}


def test_strategy_metrics_on_hand_made_records() -> None:
    # trial 1: ankle, ankle, hip, hip (fallen at 25); trial 2: ankle, m1 with a small bend
    # (0.2 rad: no hip strategy), hip, m0 only with a large bend (not the hip strategy)
    def trial(final: list[dict[str, object]]) -> dict[str, object]:
        return {"runs": {"mt_tree": {"returns": [-5.0, -2.0], "episodes": [4, 8],
                                     "final": final}}}

    records = [
        trial([_episode("m0", 0.1, False), _episode("m0", 0.2, False),
               _episode("m1", 0.8, False), _episode("m1", 1.2, True)]),
        trial([_episode("m0", 0.1, False), _episode("m1", 0.2, False),
               _episode("m1", 0.5, False), _episode("m0", 1.0, True)]),
    ]
    m = aggregate(records, {"forces": list(FORCES)})
    assert [m[f"uses_hip_strategy_F{f}"] for f in FORCES] == [0.0, 0.0, 1.0, 0.5]
    assert [m[f"fallen_rate_F{f}"] for f in FORCES] == [0.0, 0.0, 0.0, 1.0]
    assert m["final_return_mt_tree_mean"] == pytest.approx(-2.0)


def test_budgets_and_config_checks() -> None:
    exp = get_experiment("ch7-balance2")
    paper = exp.budgets["paper"]
    assert paper["forces"] == [10.0, 15.0, 20.0, 25.0] and paper["episodes"] == 20
    assert paper["n_min"] == 8 and paper["eta_exp"] == 25.0 and paper["methods"] == ["mt_tree"]
    config = dict(exp.budgets["smoke"])
    with pytest.raises(ConfigError, match="forces must not repeat"):
        check_config({**config, "forces": [10.0, 10.0]})
    with pytest.raises(ConfigError, match="must not exceed N_opt"):
        check_config({**config, "m_opt": 50, "n_opt": 20})
