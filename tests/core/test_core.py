"""Core layer: exception tree, shape checks, seeding, atomic files, records."""

from __future__ import annotations

import os
import pickle
from pathlib import Path

import numpy as np
import pytest

from ocskills.control.problem import box
from ocskills.core import (
    BoundsError,
    ConfigError,
    MissingDependencyError,
    NonFiniteError,
    OcskillsError,
    OutputError,
    ShapeError,
    Trajectory,
    UnknownNameError,
    atomic_write_json,
    atomic_write_npz,
    check_array,
    check_bounds,
    check_in_bounds,
    ensure_dir,
    make_rng,
    read_json,
    spawn_seeds,
)


def test_exception_tree_subclasses_builtins() -> None:
    assert issubclass(ShapeError, OcskillsError) and issubclass(ShapeError, ValueError)
    assert issubclass(UnknownNameError, LookupError) and issubclass(UnknownNameError, ConfigError)
    assert issubclass(OutputError, OSError)
    assert issubclass(MissingDependencyError, ImportError)


def test_errors_survive_pickling() -> None:
    # errors cross process-pool boundaries; a custom __init__ must not break unpickling
    import pickle

    for err in (ShapeError("x", (2, None), (3,)), NonFiniteError("x", [1, 4]),
                UnknownNameError("experiment", "nope", ["b", "a"]),
                MissingDependencyError("ray", "ray"), ConfigError("bad")):
        again = pickle.loads(pickle.dumps(err))
        assert type(again) is type(err) and str(again) == str(err)
        assert again.__dict__ == err.__dict__


def test_unknown_name_lists_valid_names() -> None:
    err = UnknownNameError("experiment", "nope", ["b", "a"])
    assert str(err) == "unknown experiment 'nope'; valid experiment names: a, b"
    assert err.valid == ("a", "b")


def test_check_array_shapes_and_values() -> None:
    x = check_array("x", [1, 2, 3], (3,))
    assert x.dtype == np.float64
    assert check_array("u", 2.0, (1,)).shape == (1,)
    assert check_array("X", np.zeros((4, 2)), (None, 2)).shape == (4, 2)
    with pytest.raises(ShapeError, match=r"x must have shape \(2,\), got shape \(3,\)"):
        check_array("x", [1, 2, 3], (2,))
    with pytest.raises(ShapeError, match=r"X must have shape \(any, 2\), got shape \(4, 3\)"):
        check_array("X", np.zeros((4, 3)), (None, 2))
    with pytest.raises(ShapeError, match=r"dt must be numeric with shape \(\), got str '0.01'"):
        check_array("dt", "0.01", ())
    err = pickle.loads(pickle.dumps(ShapeError("q", (2,), (), "str 'a'")))
    assert str(err) == "q must be numeric with shape (2,), got str 'a'"
    with pytest.raises(NonFiniteError, match="x must be finite"):
        check_array("x", [1.0, np.nan], (2,))
    with pytest.raises(NonFiniteError,
                       match=r"x must be finite \(no NaN or inf\), found non-finite entries at"):
        check_array("x", [np.inf], (1,))
    with pytest.raises(ShapeError, match=r"x must be numeric with shape \(2,\), got list"):
        check_array("x", ["a", "b"], (2,))
    assert np.isnan(check_array("x", [np.nan], (1,), finite=False)[0])


def test_complex_input_is_refused_not_truncated() -> None:
    """numpy casts complex to its real part with only a warning (before session 10 ``[1 + 2j]``
    became ``[1.0]``); a complex list raised numpy's TypeError. Both now raise ShapeError, and an
    unshaped check says so instead of showing shape ``()``."""
    msg = (r"^x must be numeric with shape \(2,\), got complex values "
           r"\(ndarray array\(\[1\.\+2\.j, 3\.\+0\.j\]\)\)$")
    with pytest.raises(ShapeError, match=msg):
        check_array("x", np.array([1 + 2j, 3]), (2,))
    with pytest.raises(ShapeError, match=r"^x must be numeric with shape \(2,\), got complex "
                       r"values \(list \[1j, 2\]\)$"):
        check_array("x", [1j, 2], (2,))
    with pytest.raises(ShapeError, match=r"^M must be numeric with shape \(any, any\), got str "
                       r"'ab'$"):
        check_array("M", "ab", ndim=2)
    with pytest.raises(ShapeError, match=r"^v must be numeric, got str 'ab'$"):
        check_array("v", "ab")
    err = pickle.loads(pickle.dumps(ShapeError("q", None, (), "str 'a'")))
    assert str(err) == "q must be numeric, got str 'a'" and err.expected is None
    np.testing.assert_array_equal(check_array("b", [True, 2], (2,)), [1.0, 2.0])  # not complex


def test_box_refuses_complex_and_text_bounds() -> None:
    """The problem's bound check (``control.problem.box``): a complex bound was truncated to its
    real part (array) or gave numpy's TypeError (list) before session 10."""
    with pytest.raises(ShapeError, match=r"^u_bounds lower bound must be numeric, got complex "
                       r"values \(ndarray array\(\[1\.\+1\.j, 2\.\+0\.j\]\)\)$"):
        box("u_bounds", (np.array([1 + 1j, 2]), None), 2)
    with pytest.raises(ShapeError, match=r"^u_bounds upper bound must be numeric, got complex "
                       r"values \(list \[1j, 2\]\)$"):
        box("u_bounds", (0, [1j, 2]), 2)
    with pytest.raises(ShapeError, match=r"^x_bounds upper bound must be numeric, got str 'a'$"):
        box("x_bounds", (-1, "a"), 2)
    lo, hi = box("u_bounds", (-1, [np.inf, 2]), 2)
    np.testing.assert_array_equal(lo, [-1, -1])
    np.testing.assert_array_equal(hi, [np.inf, 2])


def test_bounds_checks() -> None:
    lo, hi = check_bounds("u", [-1, -2], [1, 2])
    np.testing.assert_array_equal(hi, [1, 2])
    with pytest.raises(BoundsError, match="lower bound 3 > upper bound 1 at index 1"):
        check_bounds("u", [0, 3], [1, 1])
    with pytest.raises(BoundsError, match=r"u\[0\] = 5 lies outside its bounds \[-1, 1\]"):
        check_in_bounds("u", [5.0], [-1.0], [1.0])
    with pytest.raises(ShapeError, match=r"u upper bound must have shape \(2,\), got shape \(1,\)"):
        check_bounds("u", [0, 1], [1])


def test_seeding_is_reproducible_and_independent() -> None:
    # trial i's seed is the first word of the i-th child of SeedSequence(root): derived here
    # independently, so a changed derivation (another child, another word) fails
    children = np.random.SeedSequence(3).spawn(4)
    assert spawn_seeds(3, 4) == [int(c.generate_state(1, dtype=np.uint32)[0]) for c in children]
    assert spawn_seeds(3, 4) != spawn_seeds(4, 4)  # the root seed matters
    assert spawn_seeds(3, 6)[:4] == spawn_seeds(3, 4)  # trial i's seed does not depend on n
    assert len(set(spawn_seeds(3, 100))) == 100
    a = make_rng(5).normal(size=3)
    b = make_rng(5).normal(size=3)
    np.testing.assert_array_equal(a, b)  # exact equality: same seed, same stream
    with pytest.raises(ConfigError, match=r"seed must be a non-negative integer, got -1"):
        make_rng(-1)
    with pytest.raises(ConfigError,
                       match=r"seed must be an int, a SeedSequence, a Generator or None, got"):
        make_rng("seed")  # type: ignore[arg-type]


def test_atomic_json_roundtrip(tmp_path: Path) -> None:
    path = atomic_write_json(tmp_path / "sub" / "r.json", {"a": np.float64(1.5), "b": np.arange(3),
                                                           "c": float("nan")})
    assert read_json(path) == {"a": 1.5, "b": [0, 1, 2], "c": None}
    assert not [p for p in path.parent.iterdir() if p.name.endswith(".tmp")]
    npz = atomic_write_npz(tmp_path / "a.npz", x=np.eye(2))
    np.testing.assert_array_equal(np.load(npz)["x"], np.eye(2))


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write into read-only folders")
def test_unwritable_folder_raises_output_error(tmp_path: Path) -> None:  # pragma: no cover
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    with pytest.raises(OutputError, match=str(ro)):
        ensure_dir(ro)


def test_output_error_for_impossible_folder(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputError, match="cannot create output folder"):
        ensure_dir(blocker / "sub")
    with pytest.raises(OutputError, match="not a folder"):
        ensure_dir(blocker)
    with pytest.raises(OutputError, match=r"cannot create output folder"):
        atomic_write_json("/proc/ocskills-forbidden/r.json", {})


def test_trajectory_record_checks_lengths() -> None:
    traj = Trajectory(np.zeros((4, 2)), np.zeros((3, 1)), 0.1, np.ones(3))
    assert traj.n_steps == 3 and traj.total_step_cost == 3.0
    np.testing.assert_allclose(traj.times, [0.0, 0.1, 0.2, 0.3], rtol=0, atol=1e-15)
    with pytest.raises(ShapeError, match=r"states must have shape \(4, any\), got shape \(3, 2\)"):
        Trajectory(np.zeros((3, 2)), np.zeros((3, 1)), 0.1, np.ones(3))
