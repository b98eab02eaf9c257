"""``AicoOptions``: every field's range at its end points, the messages matched in full.

Complements ``test_planner_options.py`` (one bad value per field, message prefixes) with the
boundaries that tell ``>`` from ``>=`` and open from closed ranges, and the whole message
(field, range, received value), written against the survivors of the mutation run of
``control/aico/options.py`` (``docs/mutation/control_aico.md``). No randomness.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest

from ocskills.control.aico.options import AicoOptions
from ocskills.core.exceptions import ConfigError

#: (field, value, the whole message after "AicoOptions.")
REFUSED = [
    ("eta", 0.0, "eta must be a finite number in (0, 1], got 0.0"),
    ("eta", 1.0 + 1e-12, f"eta must be a finite number in (0, 1], got {1.0 + 1e-12!r}"),
    ("max_iter", 0, "max_iter must be an integer >= 1, got 0"),
    ("tol", -1e-300, "tol must be a finite number in [0, inf), got -1e-300"),
    ("simulate", "Linear", "simulate must be one of ('linear', 'nonlinear'), got 'Linear'"),
    ("process_noise", -1e-300, "process_noise must be a finite number in [0, inf), got -1e-300"),
    ("process_noise", "q", "process_noise must be a number or an array of numbers, finite, "
                           "got 'q'"),
    ("control_noise_std", [-1e-300], "control_noise_std must be a number or an array of "
                                     "numbers, finite and >= 0, got [-1e-300]"),
    ("torque_limit_weight", [1.0, 0.0], "torque_limit_weight must be a number or an array of "
                                        "numbers, finite and > 0, got [1.0, 0.0]"),
    ("state_limit_weight", 0.0, "state_limit_weight must be a number or an array of numbers, "
                                "finite and > 0, got 0.0"),
    ("prior_precision", 0.0, "prior_precision must be a finite number in (0, inf), got 0.0"),
    ("compute_beliefs", 1, "compute_beliefs must be True or False, got 1"),
    ("guard", "never", "guard must be one of ('off', 'on_failure', 'always'), got 'never'"),
    ("max_proximal_weight", 0.0, "max_proximal_weight must be a finite number in (0, inf), "
                                 "got 0.0"),
    ("proximal_weight", 0.0, "proximal_weight must be a finite number in (0, 1e+12), got 0.0"),
    ("proximal_factor", 1.0, "proximal_factor must be a finite number in (1, inf), got 1.0"),
    ("min_proximal_ratio", -1e-300, "min_proximal_ratio must be a finite number in [0, 1), "
                                    "got -1e-300"),
    ("min_proximal_ratio", 1.0, "min_proximal_ratio must be a finite number in [0, 1), got 1.0"),
    ("max_state", 0.0, "max_state must be a finite number in (0, inf), got 0.0"),
    ("compiled", "no", "compiled must be True or False, got 'no'"),
]


@pytest.mark.parametrize(("field", "value", "message"), REFUSED)
def test_each_field_refuses_the_value_just_outside_its_range(field: str, value: Any,
                                                             message: str) -> None:
    with pytest.raises(ConfigError, match="^" + re.escape("AicoOptions." + message) + "$"):
        AicoOptions(**{field: value})


def test_the_proximal_weight_is_below_the_maximum_of_the_same_options() -> None:
    """The range of ``proximal_weight`` is ``(0, max_proximal_weight)`` of these options."""
    assert AicoOptions(max_proximal_weight=10.0, proximal_weight=9.5).proximal_weight == 9.5
    with pytest.raises(ConfigError, match="^" + re.escape(
            "AicoOptions.proximal_weight must be a finite number in (0, 10), got 10.0") + "$"):
        AicoOptions(max_proximal_weight=10.0, proximal_weight=10.0)


#: values at the closed ends of the ranges (and just inside the open ones), all accepted
ACCEPTED: list[dict[str, Any]] = [
    {"eta": 1.0}, {"eta": 1e-300}, {"max_iter": 1}, {"tol": 0.0}, {"process_noise": 0.0},
    {"control_noise_std": [0.0]}, {"torque_limit_weight": 1e-300},
    {"state_limit_weight": [1e-300, 2.0]}, {"prior_precision": 1e-300},
    {"compute_beliefs": np.bool_(False)}, {"guard": "on_failure"},
    {"max_proximal_weight": 2.0, "proximal_weight": 1.999}, {"proximal_weight": 1e-300},
    {"proximal_factor": 1.0 + 1e-12}, {"min_proximal_ratio": 0.0},
    {"min_proximal_ratio": 1.0 - 1e-12}, {"max_state": 1e-300}, {"compiled": False},
    {"simulate": "nonlinear"},
]


@pytest.mark.parametrize("fields", ACCEPTED)
def test_each_field_accepts_its_end_points_and_keeps_the_value(fields: dict[str, Any]) -> None:
    opts = AicoOptions(**fields)
    for name, value in fields.items():
        np.testing.assert_array_equal(getattr(opts, name), value)


def test_array_settings_become_float_arrays_and_scalars_stay() -> None:
    """Arrays are stored as float64 ndarrays (``check_numbers``); a scalar noise stays as
    given (the solve expands it to ``q I``). A process noise array with a negative entry is
    accepted here: its positive semi-definiteness is checked at the solve."""
    opts = AicoOptions(process_noise=[[1.0, 0.0], [0.0, -1.0]], control_noise_std=[0, 1],
                       torque_limit_weight=[1, 2])
    for name in ("process_noise", "control_noise_std", "torque_limit_weight"):
        value = getattr(opts, name)
        assert isinstance(value, np.ndarray) and value.dtype == np.float64, name
    assert AicoOptions(process_noise=2).process_noise == 2
    assert AicoOptions().control_noise_std is None
