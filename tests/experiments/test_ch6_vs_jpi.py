"""``ch6-vs-jpi`` at smoke: the synergies and the online JPI loop fail at the same limits."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.experiments import run_experiment
from ocskills.experiments.ch06_synergies.vs_jpi import grown_quantity, grown_size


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


def test_grown_size_starts_at_size_start() -> None:
    # size = size_start min(1, t / size_ramp) + size_rate t; size_start 0 is the plain ramp
    # of the smoke budget (exact to 1e-15)
    config = {"size_start": 0.6, "size_ramp": 2.0, "size_rate": 0.01}
    t = np.array([0.0, 1.0, 2.0, 12.0])
    np.testing.assert_allclose(grown_size(t, config), [0.0, 0.31, 0.62, 0.72], atol=1e-15)
    assert grown_quantity("size", 12.0, config) == pytest.approx(0.72, abs=1e-15)
    plain = {"size_start": 0.0, "size_ramp": 1.0, "size_rate": 0.3}
    np.testing.assert_allclose(grown_size(t, plain), 0.3 * t, atol=1e-15)
