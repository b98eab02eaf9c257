"""``ch6-robustness`` at smoke: slower gains tolerate a larger robot; a gain too low fails."""

from __future__ import annotations

from pathlib import Path

import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.experiments import run_experiment
from ocskills.experiments.ch06_synergies.robustness import length_range


def test_ch6_robustness_smoke(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # smoke: length factors 1 and 2 (masses x 8), 4 s of the figure eight with 0.25 kg (x 8)
    # in each hand; the kick with K_P in {1, 50}, K_D = 0.01. The original robot stands with
    # every gain setting; at twice its size only the slowest gains (20, 0) keep it up (the
    # loop gain grows with the size: K_P times the pCoM per unit s, and so does h/g); on the
    # kick K_P = 1 is too slow to catch the kick, K_P = 50 holds it
    monkeypatch.setenv("OCSKILLS_CACHE", str(tmp_path / "cache"))
    result = run_experiment("ch6-robustness", budget="smoke", executor="serial",
                            out_dir=tmp_path / "out", progress=False)
    m = result.metrics
    assert set(m) == {f"length_range_kp{kp}_{end}" for kp in (80, 50, 20)
                      for end in ("min", "max")} | {"gain_region_decades_kp",
                                                     "gain_region_decades_kd"}
    assert m["length_range_kp80_min"] == m["length_range_kp80_max"] == 1.0
    assert m["length_range_kp50_min"] == m["length_range_kp50_max"] == 1.0
    assert (m["length_range_kp20_min"], m["length_range_kp20_max"]) == (1.0, 2.0)
    assert m["gain_region_decades_kp"] == 0.0 and m["gain_region_decades_kd"] == 0.0
    grid = [r for r in result.records if r["kind"] == "gains"]
    assert [(r["kp"], r["stood"]) for r in grid] == [(1.0, [False]), (50.0, [True])]
    sweeps = [r for r in result.records if r["kind"] == "lengths"]
    for rec in sweeps:  # the scaled robot's q_init is the original's (shift_com to 1e-6 rad)
        assert all(r["q_init_change_rad"] < 1e-6 for r in rec["runs"])
    assert sorted(p.name for p in result.figures) == ["ch6_robustness_gains.png",
                                                      "ch6_robustness_lengths.png"]


def test_length_range_is_the_run_around_one() -> None:
    factors = [0.5, 0.7, 0.85, 1.0, 1.2, 1.5, 2.0]
    assert length_range(factors, [True, False, True, True, True, False, True]) == (0.85, 1.2)
    assert length_range(factors[::-1], [True, False, True, True, True, False, True][::-1]) \
        == (0.85, 1.2)
    assert length_range(factors, [True] * 3 + [False] + [True] * 3) == (None, None)
    assert length_range([0.9, 1.15], [True, True]) == (0.9, 1.15)


def test_ch6_robustness_trials_must_match_the_grids(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"runs 5 trials \(one per gain setting"):
        run_experiment("ch6-robustness", budget="smoke", trials=2, executor="serial",
                       out_dir=tmp_path / "out", progress=False)
