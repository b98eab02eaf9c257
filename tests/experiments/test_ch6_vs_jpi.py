"""``ch6-vs-jpi`` at smoke: the synergies and the online JPI loop fail at the same limits."""

from __future__ import annotations

from pathlib import Path

import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.experiments import run_experiment


def test_ch6_vs_jpi_smoke(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # smoke: fast growth (size 0.3 / s at 2 s per lap; 0.3 + 0.25 t laps/s at size 0.6): both
    # controllers tip over within 4.5 s, at sizes / frequencies within 5 % of each other (0.7 %
    # and 0.2 % here: the same optimization, offline or online), and the online loop costs more
    # CPU per control step than the look-up
    monkeypatch.setenv("OCSKILLS_CACHE", str(tmp_path / "cache"))
    result = run_experiment("ch6-vs-jpi", budget="smoke", executor="serial",
                            out_dir=tmp_path / "out", progress=False)
    m = result.metrics
    assert set(m) == {"size_limit_rel_diff", "speed_limit_rel_diff", "online_speedup"}
    for key in ("size_limit_rel_diff", "speed_limit_rel_diff"):
        value = m[key]
        assert value is not None and 0.0 <= value < 0.05
    speedup = m["online_speedup"]
    assert speedup is not None and speedup > 1.0
    size, speed = result.records
    assert (size["kind"], speed["kind"]) == ("size", "speed")
    for rec in result.records:
        for name in ("ks", "jpi"):
            assert rec[name]["fall_time"] is not None and rec[name]["limit"] > 0
    # the size limit is a fraction of the polygon (0.97 here), reached at 0.3 / s
    assert 0.3 < size["ks"]["limit"] < 1.35
    assert [p.name for p in result.figures] == ["ch6_vs_jpi.png"]


def test_ch6_vs_jpi_needs_two_trials(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"runs 2 trials \(size, speed\)"):
        run_experiment("ch6-vs-jpi", budget="smoke", trials=1, executor="serial",
                       out_dir=tmp_path / "out", progress=False)
