"""ILQGOptions, AicoOptions, RiccatiOptions: every field validated, errors name field and range."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest

from ocskills.control import AicoOptions, ILQGOptions, RiccatiOptions
from ocskills.core.exceptions import ConfigError, UnknownNameError
from ocskills.core.options import replace_options

BAD_ILQG = [
    ("max_iter", 2.5, r"max_iter must be an integer >= 1"),
    ("max_iter", True, r"max_iter must be an integer >= 1"),
    ("max_iter", 0, r"max_iter must be an integer >= 1"),
    ("tol_fun", np.nan, r"tol_fun must be a finite number in \[0, inf\)"),
    ("tol_grad", -1.0, r"tol_grad must be a finite number in \[0, inf\)"),
    ("gradient_mu_max", np.inf, r"gradient_mu_max must be a finite number"),
    ("mu_init", "1e-6", r"mu_init must be a finite number"),
    ("mu_max", 1e-9, r"mu_max must be a finite number in \[1e-06, inf\)"),
    ("mu_factor", 1.0, r"mu_factor must be a finite number in \(1, inf\)"),
    ("reg_type", "other", r"reg_type must be one of \('control', 'state'\)"),
    ("alphas", (1.0, 2.0), r"alphas must be a non-empty tuple of step sizes in \(0, 1\]"),
    ("alphas", [1.0], r"alphas must be a non-empty tuple"),
    ("z_min", np.nan, r"z_min must be a finite number"),
    ("parallel_line_search", 1, r"parallel_line_search must be True or False"),
    ("max_state", 0.0, r"max_state must be a finite number in \(0, inf\)"),
    ("noise", 0.1, r"noise must be a NoiseModel or None"),
]

BAD_AICO = [
    ("eta", 0.0, r"eta must be a finite number in \(0, 1\]"),
    ("eta", 1.5, r"eta must be a finite number in \(0, 1\]"),
    ("max_iter", 2.5, r"max_iter must be an integer >= 1"),
    ("max_iter", True, r"max_iter must be an integer >= 1"),
    ("tol", np.nan, r"tol must be a finite number in \[0, inf\)"),
    ("simulate", "euler", r"simulate must be one of \('linear', 'nonlinear'\)"),
    ("process_noise", -1e-3, r"process_noise must be a finite number in \[0, inf\)"),
    ("process_noise", [[np.nan]], r"process_noise must be a number or an array"),
    ("control_noise_std", [-1.0], r"control_noise_std must be .* finite and >= 0"),
    ("torque_limit_weight", 0.0, r"torque_limit_weight must be a number or an array of numbers, "
                                 r"finite and > 0"),
    ("state_limit_weight", [1.0, 0.0], r"state_limit_weight must be .* finite and > 0"),
    ("prior_precision", np.inf, r"prior_precision must be a finite number in \(0, inf\)"),
    ("compute_beliefs", "yes", r"compute_beliefs must be True or False"),
    ("guard", "sometimes", r"guard must be one of \('off', 'on_failure', 'always'\)"),
    ("proximal_weight", 0.0, r"proximal_weight must be a finite number in \(0, 1e\+12\)"),
    ("proximal_weight", 1e12, r"proximal_weight must be a finite number in \(0, 1e\+12\)"),
    ("proximal_factor", 1.0, r"proximal_factor must be a finite number in \(1, inf\)"),
    ("max_proximal_weight", -1.0, r"max_proximal_weight must be a finite number in \(0, inf\)"),
    ("min_proximal_ratio", 1.0, r"min_proximal_ratio must be a finite number in \[0, 1\)"),
    ("max_state", 0.0, r"max_state must be a finite number in \(0, inf\)"),
]


@pytest.mark.parametrize(("field", "value", "message"), BAD_ILQG)
def test_ilqg_options_reject_bad_fields(field: str, value: Any, message: str) -> None:
    with pytest.raises(ConfigError, match=r"^ILQGOptions\." + message):
        ILQGOptions(**{field: value})


@pytest.mark.parametrize(("field", "value", "message"), BAD_AICO)
def test_aico_options_reject_bad_fields(field: str, value: Any, message: str) -> None:
    with pytest.raises(ConfigError, match=r"^AicoOptions\." + message):
        AicoOptions(**{field: value})


def test_valid_options_keep_their_values() -> None:
    opts = AicoOptions(eta=0.5, max_iter=np.int64(7),  # type: ignore[arg-type]
                       torque_limit_weight=[1.0, 2.0], process_noise=np.eye(2), guard="always")
    assert opts.eta == 0.5 and opts.max_iter == 7 and opts.guard == "always"
    assert isinstance(opts.torque_limit_weight, np.ndarray)
    np.testing.assert_array_equal(opts.torque_limit_weight, [1.0, 2.0])
    assert ILQGOptions(gradient_mu_max=0.0, z_min=-1.0).gradient_mu_max == 0.0
    process_noise = RiccatiOptions(process_noise=np.eye(2)).process_noise
    assert isinstance(process_noise, np.ndarray) and process_noise.shape == (2, 2)
    for bad in ([1.0], 1.0, [[np.nan]]):
        with pytest.raises(ConfigError, match=r"RiccatiOptions\.control_noise must be an array "
                                              r"of at least 2 dimensions, finite"):
            RiccatiOptions(control_noise=bad)


def test_replace_options_names_unknown_fields() -> None:
    opts = replace_options(AicoOptions(), {"eta": 0.5})
    assert opts.eta == 0.5 and AicoOptions().eta == 1.0
    with pytest.raises(UnknownNameError, match="unknown AicoOptions field 'X_init'.*eta"):
        replace_options(AicoOptions(), {"X_init": None})
    with pytest.raises(ConfigError, match="eta"):
        replace_options(AicoOptions(), {"eta": 2.0})


def test_ilqg_options_boundaries_and_messages_in_full() -> None:
    """Each range end on both sides, and the whole message (control_ilqg_driver.md survivors)."""
    tiny: Any = -1e-300
    zero: Any = 0.0
    yes: Any = "yes"
    for field in ("tol_fun", "tol_grad", "gradient_mu_max", "mu_min", "mu_init"):
        with pytest.raises(ConfigError, match=rf"^ILQGOptions\.{field} must be a finite number "
                                              rf"in \[0, inf\), got -1e-300$"):
            ILQGOptions(**{field: tiny})
        assert getattr(ILQGOptions(**{field: zero}), field) == 0.0  # 0 is allowed
    # mu_max >= mu_init: equality allowed, just below refused
    assert ILQGOptions(mu_init=2.0, mu_max=2.0).mu_max == 2.0
    with pytest.raises(ConfigError, match=r"^ILQGOptions\.mu_max must be a finite number in "
                                          r"\[2, inf\), got 1\.9999999999999998$"):
        ILQGOptions(mu_init=2.0, mu_max=float(np.nextafter(2.0, 0.0)))
    assert ILQGOptions(mu_factor=float(np.nextafter(1.0, 2.0))).mu_factor > 1.0
    with pytest.raises(ConfigError, match=r"^ILQGOptions\.mu_factor must be a finite number in "
                                          r"\(1, inf\), got 1\.0$"):
        ILQGOptions(mu_factor=1.0)
    assert ILQGOptions(alphas=(1.0, 5e-324)).alphas == (1.0, 5e-324)  # (0, 1] both ends
    for bad in ((), (0.0,), (1.0, float(np.nextafter(1.0, 2.0))), (0.5, "0.1"), (np.nan,)):
        msg = r"^ILQGOptions\.alphas must be a non-empty tuple of step sizes in \(0, 1\], got "
        with pytest.raises(ConfigError, match=msg + re.escape(repr(bad)) + "$"):
            ILQGOptions(alphas=bad)  # type: ignore[arg-type]
    assert ILQGOptions(z_min=-5.0).z_min == -5.0  # any finite ratio
    assert ILQGOptions(max_state=5e-324).max_state == 5e-324
    with pytest.raises(ConfigError, match=r"^ILQGOptions\.max_state must be a finite number in "
                                          r"\(0, inf\), got -1\.0$"):
        ILQGOptions(max_state=-1.0)
    for flag in ("parallel_line_search", "compiled"):
        with pytest.raises(ConfigError, match=rf"^ILQGOptions\.{flag} must be True or False, "
                                              r"got 'yes'$"):
            ILQGOptions(**{flag: yes})
    with pytest.raises(ConfigError, match=r"^ILQGOptions\.noise must be a NoiseModel or None, "
                                          r"got float$"):
        ILQGOptions(noise=0.1)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"^ILQGOptions\.reg_type must be one of \('control', "
                                          r"'state'\), got 'lm'$"):
        ILQGOptions(reg_type="lm")
    with pytest.raises(ConfigError, match=r"^ILQGOptions\.max_iter must be an integer >= 1, "
                                          r"got 0$"):
        ILQGOptions(max_iter=0)
    assert ILQGOptions(max_iter=1).max_iter == 1
