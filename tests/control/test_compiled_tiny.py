"""The compiled CasADi fast path on a tiny model, against closed forms and numpy loops.

A two-state, one-control discrete step (a damped pendulum-like map, ``dt = 0.1``),

.. math:: f(x, u) = \\big(x_0 + h x_1,\\; x_1 + h (u \\sin x_0 - 0.5 x_1^2)\\big),

has the closed-form Jacobians ``A = [[1, h], [h u cos x_0, 1 - h x_1]]``,
``B = [[0], [h sin x_0]]``; each C compilation of it takes ~0.06 CPU-s, so these tests
compile into a fresh ``$OCSKILLS_CACHE`` (pytest's ``tmp_path``) every time. Tolerance:
1e-15 absolute where numpy evaluates the same expression (round-off of a few operations
on values below 2), bit-for-bit equality between the C code and CasADi's virtual machine
(the module's claim). Seeds stated per test.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pytest

from ocskills.control.dynamics import c_codegen
from ocskills.control.dynamics.c_codegen import (
    FLAGS,
    c_compiler,
    cache_dir,
    compiled_c_function,
)
from ocskills.control.dynamics.compiled_dynamics import (
    C_AFTER_CALLS,
    CompiledDynamics,
    compiled_dynamics,
)

H = 0.1
ATOL = 1e-15

needs_cc = pytest.mark.skipif(c_compiler() is None, reason="no C compiler")


def _tiny_function(name: str = "tiny") -> ca.Function:
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    xn = ca.vertcat(x[0] + H * x[1], x[1] + H * (u * ca.sin(x[0]) - 0.5 * x[1] ** 2))
    return ca.Function(name, [x, u], [xn])


def _f(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    return np.array([x[0] + H * x[1], x[1] + H * (u[0] * np.sin(x[0]) - 0.5 * x[1] ** 2)])


def _jac(x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    A = np.array([[1.0, H], [H * u[0] * np.cos(x[0]), 1.0 - H * x[1]]])
    B = np.array([[0.0], [H * np.sin(x[0])]])
    return A, B


class Tiny:
    """A dynamics object with the capability (``step_function``) and a matching ``step``."""

    n_x, n_u, dt = 2, 1, H

    def __init__(self, offset: float = 0.0) -> None:
        self.step_function = _tiny_function()
        self.offset = offset  # added to ``step`` only: a step that differs from its function

    def step(self, x: Any, u: Any) -> np.ndarray:
        return _f(np.asarray(x, float), np.atleast_1d(np.asarray(u, float))) + self.offset

    def jacobians(self, x: Any, u: Any) -> tuple[np.ndarray, np.ndarray]:
        return _jac(np.asarray(x, float), np.atleast_1d(np.asarray(u, float)))


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("OCSKILLS_CACHE", str(tmp_path))
    monkeypatch.delenv("OCSKILLS_CASADI_C", raising=False)
    return tmp_path


def _data(T: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, (T, 2)), rng.uniform(-2.0, 2.0, (T, 1))


@needs_cc
@pytest.mark.parametrize("c_code", [False, True])
def test_linearize_equals_the_closed_form(cache: Path, c_code: bool) -> None:
    """F, A, B at 7 random points (seed 1) against the closed form, 1e-15; both paths."""
    fast = CompiledDynamics(_tiny_function(), 2, 1)
    if c_code:
        assert fast.compile_c() and fast.compile_c()  # once; True again
    X, U = _data(7, 1)
    F, A, B = fast.linearize(X, U, c_code=c_code)
    assert F.shape == (7, 2) and A.shape == (7, 2, 2) and B.shape == (7, 2, 1)
    for t in range(7):
        At, Bt = _jac(X[t], U[t])
        np.testing.assert_allclose(F[t], _f(X[t], U[t]), rtol=0, atol=ATOL)
        np.testing.assert_allclose(A[t], At, rtol=0, atol=ATOL)  # not A^T: A[1, 0] != A[0, 1]
        np.testing.assert_allclose(B[t], Bt, rtol=0, atol=ATOL)


@needs_cc
def test_linearization_switches_to_c_after_the_documented_count(cache: Path) -> None:
    """The first C_AFTER_CALLS = 20 linearizations use the virtual machine, the 21st compiles
    the C function (once) and uses it, with the same bits; ``c_code=False`` never compiles."""
    assert C_AFTER_CALLS == 20
    X, U = _data(3, 2)
    ref = CompiledDynamics(_tiny_function(), 2, 1)
    for _ in range(30):
        ref.linearize(X, U, c_code=False)
    assert ref._lin_c is None and not ref._c_tried
    fast = CompiledDynamics(_tiny_function(), 2, 1)
    want = ref.linearize(X, U, c_code=False)
    for _ in range(C_AFTER_CALLS):
        got = fast.linearize(X, U)
    assert fast._lin_c is None and not fast._c_tried
    got = fast.linearize(X, U)
    assert fast._lin_c is not None and ("lin_c", 3, 1) in fast._cache
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)
    assert len(list((cache / "casadi").glob("lin_*.so"))) == 1


def _feedback_loop(X: np.ndarray, U: np.ndarray, k: np.ndarray, K: np.ndarray,
                   alpha: float, lo: np.ndarray, hi: np.ndarray, x0: np.ndarray,
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The clipped affine law (Tassa et al. 2014, eq. (4)) step by step in numpy."""
    T = U.shape[0]
    xs, us = [x0], []
    for t in range(T):
        u = np.clip(U[t] + alpha * k[t] + K[t] @ (xs[-1] - X[t]), lo, hi)
        us.append(u)
        xs.append(_f(xs[-1], u))
    return np.array(xs), np.array(us)


@needs_cc
@pytest.mark.parametrize("c_code", [False, True])
def test_rollout_feedback_equals_the_numpy_loop(cache: Path, c_code: bool) -> None:
    """Three step sizes, asymmetric limits active on both sides, a start ``x0`` away from
    ``X[0]`` and a nominal trajectory of T + 1 states (seed 3): 1e-15 absolute."""
    rng = np.random.default_rng(3)
    T = 6
    X = rng.uniform(-1.0, 1.0, (T + 1, 2))
    U = rng.uniform(-1.0, 1.0, (T, 1))
    k = rng.uniform(-2.0, 2.0, (T, 1))
    K = rng.uniform(-1.5, 1.5, (T, 1, 2))
    alphas, lo, hi = np.array([1.0, 0.5, 0.0]), np.array([-0.7]), np.array([0.4])
    fast = CompiledDynamics(_tiny_function(), 2, 1)
    if c_code:
        assert fast.compile_c()
    x0 = np.array([0.25, -0.5])
    for start in (None, x0):
        Xn, Un = fast.rollout_feedback(X, U, k, K, alphas, lo, hi, x0=start, c_code=c_code)
        assert Xn.shape == (3, T + 1, 2) and Un.shape == (3, T, 1)
        assert Un.flags.c_contiguous
        s = X[0] if start is None else x0
        for j, a in enumerate(alphas):
            xw, uw = _feedback_loop(X, U, k, K, float(a), lo, hi, s)
            np.testing.assert_allclose(Xn[j], xw, rtol=0, atol=ATOL)
            np.testing.assert_allclose(Un[j], uw, rtol=0, atol=ATOL)
        assert np.any(Un == -0.7) and np.any(Un == 0.4)  # both limits active
    assert (("closed_c" if c_code else "closed"), T, 3) in fast._cache
    # scalar limits broadcast; T rows of X suffice
    Xs, Us = fast.rollout_feedback(X[:T], U, k, K, alphas, -0.7, 0.4,  # type: ignore[arg-type]
                                   c_code=c_code)
    Xf, Uf = fast.rollout_feedback(X, U, k, K, alphas, lo, hi, c_code=c_code)
    np.testing.assert_array_equal(Xs, Xf)
    np.testing.assert_array_equal(Us, Uf)


@needs_cc
@pytest.mark.parametrize("c_code", [False, True])
def test_clip_propagates_nan_like_numpy(cache: Path, c_code: bool) -> None:
    """A NaN feed-forward gives a NaN control and state (``np.clip`` semantics), not a
    limit; limits exactly at the control leave it unchanged."""
    fast = CompiledDynamics(_tiny_function(), 2, 1)
    if c_code:
        assert fast.compile_c()
    X, U = np.zeros((2, 2)), np.array([[0.3], [0.3]])
    k = np.array([[np.nan], [0.0]])
    Xn, Un = fast.rollout_feedback(X, U, k, np.zeros((2, 1, 2)), np.ones(1), -np.ones(1),
                                   np.ones(1), c_code=c_code)
    assert np.isnan(Un[0, 0, 0]) and np.isnan(Xn[0, 1, 1]) and np.isnan(Xn[0, 2]).all()
    _, Ue = fast.rollout_feedback(X, U, np.zeros((2, 1)), np.zeros((2, 1, 2)), np.ones(1),
                                  np.full(1, 0.3), np.full(1, 0.3), c_code=c_code)
    np.testing.assert_array_equal(Ue, np.full((1, 2, 1), 0.3))


def test_open_loop_rollout_equals_the_numpy_loop() -> None:
    """``x_{t+1} = f(x_t, u_t)`` over 8 steps (seed 4), 1e-15; the start row is ``x0``."""
    fast = CompiledDynamics(_tiny_function(), 2, 1)
    _, U = _data(8, 4)
    x0 = np.array([0.4, -0.3])
    X = fast.rollout_open_loop(x0, U)
    want = [x0]
    for t in range(8):
        want.append(_f(want[-1], U[t]))
    assert X.shape == (9, 2)
    np.testing.assert_allclose(X, np.array(want), rtol=0, atol=ATOL)


@needs_cc
def test_compiled_c_function_is_keyed_cached_and_bit_exact(
        cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The library is ``$OCSKILLS_CACHE/casadi/{name}_{sha1[:20]}.so`` of the serialized
    function, the CasADi version and the flags; a second call loads it without building;
    its results equal the virtual machine's bit for bit (seed 5)."""
    fn = _tiny_function("tiny_key")
    got = compiled_c_function(fn)
    assert got is not None and got.name() == "tiny_key"
    digest = hashlib.sha1(fn.serialize().encode() + str(ca.CasadiMeta.version()).encode()
                          + " ".join(FLAGS).encode()).hexdigest()[:20]
    target = cache / "casadi" / f"tiny_key_{digest}.so"
    assert cache_dir() == cache / "casadi"
    assert sorted(p.name for p in (cache / "casadi").iterdir()) == [target.name]
    assert FLAGS == ("-O1", "-ffp-contract=off", "-fPIC", "-shared")
    X, U = _data(5, 5)
    for x, u in zip(X, U, strict=True):
        np.testing.assert_array_equal(np.asarray(got(x, u)), np.asarray(fn(x, u)))

    def no_build(*args: Any) -> None:
        raise AssertionError("rebuilt a cached library")

    monkeypatch.setattr(c_codegen, "_build", no_build)
    again = compiled_c_function(fn)
    assert again is not None and float(again(X[0], U[0])[1]) == float(fn(X[0], U[0])[1])


def test_cache_dir_default_and_environment(monkeypatch: pytest.MonkeyPatch,
                                          tmp_path: Path) -> None:
    monkeypatch.delenv("OCSKILLS_CACHE", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    assert cache_dir() == tmp_path / ".cache" / "ocskills" / "casadi"
    monkeypatch.setenv("OCSKILLS_CACHE", "")  # empty: the default
    assert cache_dir() == tmp_path / ".cache" / "ocskills" / "casadi"
    monkeypatch.setenv("OCSKILLS_CACHE", "~/elsewhere")
    assert cache_dir() == tmp_path / "elsewhere" / "casadi"


def test_c_compiler_from_the_environment(monkeypatch: pytest.MonkeyPatch,
                                         tmp_path: Path) -> None:
    fake = tmp_path / "mycc"
    fake.write_text("#!/bin/sh\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.delenv("OCSKILLS_CASADI_C", raising=False)
    monkeypatch.delenv("CC", raising=False)
    assert c_compiler() is None  # no `cc` on this PATH
    (tmp_path / "cc").symlink_to(fake)
    assert c_compiler() == str(tmp_path / "cc")  # the default name
    monkeypatch.setenv("CC", "mycc")
    assert c_compiler() == str(fake)
    for off, want in (("0", None), ("1", str(fake)), ("", str(fake)), ("no", str(fake))):
        monkeypatch.setenv("OCSKILLS_CASADI_C", off)
        assert c_compiler() == want, off


def test_failed_compilation_leaves_no_file(cache: Path, monkeypatch: pytest.MonkeyPatch,
                                           tmp_path: Path) -> None:
    """A compiler that fails: None (the caller keeps the virtual machine), nothing left in
    the cache folder (the temporary folder is removed), the same on a second try."""
    monkeypatch.setenv("CC", "false")
    if c_compiler() is None:
        pytest.skip("no `false` on the PATH")
    fn = _tiny_function("tiny_fail")
    assert compiled_c_function(fn) is None
    assert list((cache / "casadi").iterdir()) == []
    assert compiled_c_function(fn) is None
    fast = CompiledDynamics(fn, 2, 1)
    assert not fast.compile_c() and fast._c_tried
    X, U = _data(2, 6)
    vm = fast._closed_loop_c(1)
    assert fast._closed_loop_c(1) is vm is fast._closed_c[1]  # the virtual machine's, kept
    assert vm.class_name() == "SXFunction"
    F = fast.linearize(X, U)[0]  # falls back to the virtual machine
    np.testing.assert_allclose(F[1], _f(X[1], U[1]), rtol=0, atol=ATOL)


def test_capability_accepts_the_documented_signature_only() -> None:
    """``compiled_dynamics`` checks inputs (n_x, 1), (n_u, 1), first output (n_x, 1) (more
    outputs allowed), and that ``step`` equals the function at a test point within 1e-12."""
    good = Tiny()
    fast = compiled_dynamics(good)
    assert isinstance(fast, CompiledDynamics) and (fast.n_x, fast.n_u) == (2, 1)
    assert compiled_dynamics(good) is fast
    assert compiled_dynamics(Tiny(offset=1e-13)) is not None  # round-off: accepted
    assert compiled_dynamics(Tiny(offset=1e-11)) is None  # a different map
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    xn = _tiny_function()(x, u)
    cases = {
        "two outputs": (ca.Function("f", [x, u], [xn, ca.sum1(x)]), True),
        "no output": (ca.Function("f", [x, u], []), False),
        "three inputs": (ca.Function("f", [x, u, ca.SX.sym("p")], [xn]), False),
        "x as a row": (ca.Function("f", [x.T, u], [xn]), False),
        "u of size 2": (ca.Function("f", [x, ca.vertcat(u, ca.SX.sym("v"))], [xn]), False),
        "output of size 3": (ca.Function("f", [x, u], [ca.vertcat(xn, u)]), False),
        "output as a row": (ca.Function("f", [x, u], [xn.T]), False),
    }
    for what, (fn, ok) in cases.items():
        dyn = Tiny()
        dyn.step_function = fn
        assert (compiled_dynamics(dyn) is not None) is ok, what
    wrong_n = Tiny()
    wrong_n.n_x = 3
    assert compiled_dynamics(wrong_n) is None


def test_capability_of_objects_that_cannot_be_cached() -> None:
    """Unhashable or not weakly referenceable dynamics get no fast path (no error)."""

    class Unhashable(Tiny):
        __hash__ = None  # type: ignore[assignment]

    class Slotted:
        __slots__ = ("step_function",)
        n_x, n_u = 2, 1

        def __init__(self) -> None:
            self.step_function = _tiny_function()

        def step(self, x: Any, u: Any) -> np.ndarray:
            return _f(np.asarray(x, float), np.atleast_1d(np.asarray(u, float)))

    assert compiled_dynamics(Unhashable()) is None
    assert compiled_dynamics(Slotted()) is None  # type: ignore[arg-type]


def test_a_step_that_raises_or_has_another_shape_gets_no_fast_path() -> None:
    class Raises(Tiny):
        def step(self, x: Any, u: Any) -> np.ndarray:
            raise ValueError("not at this point")

    class Flat(Tiny):
        def step(self, x: Any, u: Any) -> np.ndarray:
            return np.concatenate([super().step(x, u), [0.0]])

    assert compiled_dynamics(Raises()) is None
    assert compiled_dynamics(Flat()) is None


def _two_control_function() -> ca.Function:
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 2)
    return ca.Function("tiny2", [x, u], [ca.vertcat(x[0] + H * u[1], x[1] + H * u[0] * x[0])])


@needs_cc
@pytest.mark.parametrize("c_code", [False, True])
def test_two_controls_against_the_closed_form(cache: Path, c_code: bool) -> None:
    """n_u = 2 (CasADi would broadcast a scalar control symbol silently): f = (x_0 + h u_1,
    x_1 + h u_0 x_0), A = [[1, 0], [h u_0, 1]], B = [[0, h], [h x_0, 0]]; limits per
    control (seed 7), 1e-15."""
    fast = CompiledDynamics(_two_control_function(), 2, 2)
    if c_code:
        assert fast.compile_c()
    rng = np.random.default_rng(7)
    T = 8
    X, U = rng.uniform(-1, 1, (T + 1, 2)), rng.uniform(-1, 1, (T, 2))
    F, A, B = fast.linearize(X[:T], U, c_code=c_code)
    for t in range(T):
        (x0, _), (u0, u1) = X[t], U[t]
        np.testing.assert_allclose(F[t], [x0 + H * u1, X[t, 1] + H * u0 * x0], rtol=0, atol=ATOL)
        np.testing.assert_allclose(A[t], [[1, 0], [H * u0, 1]], rtol=0, atol=ATOL)
        np.testing.assert_allclose(B[t], [[0, H], [H * x0, 0]], rtol=0, atol=ATOL)
    k, K = rng.uniform(-2, 2, (T, 2)), rng.uniform(-1, 1, (T, 2, 2))
    lo, hi = np.array([-0.2, -0.05]), np.array([0.3, 0.1])
    Xn, Un = fast.rollout_feedback(X, U, k, K, np.ones(1), lo, hi, c_code=c_code)
    for i in range(2):  # each limit of each control active at some step
        assert np.any(Un[0, :, i] == lo[i]) and np.any(Un[0, :, i] == hi[i])
    x = X[0]
    for t in range(T):
        u = np.clip(U[t] + k[t] + K[t] @ (x - X[t]), lo, hi)
        np.testing.assert_allclose(Un[0, t], u, rtol=0, atol=ATOL)
        x = np.array([x[0] + H * u[1], x[1] + H * u[0] * x[0]])
        np.testing.assert_allclose(Xn[0, t + 1], x, rtol=0, atol=ATOL)


@needs_cc
def test_mapped_functions_are_built_once_and_the_c_step_used_only_when_allowed(
        cache: Path) -> None:
    """The mapped functions are cached per (kind, horizon, step sizes); the closed-loop step
    is compiled (a loaded library, not the SX function) only after ``compile_c`` and with
    ``c_code=True`` (the default)."""
    fast = CompiledDynamics(_tiny_function(), 2, 1)
    assert fast._get("open", 3) is fast._get("open", 3)
    assert fast._get("lin", 3) is fast._get("lin", 3)
    X, U = _data(3, 8)
    k, K, al = np.zeros((3, 1)), np.zeros((3, 1, 2)), np.array([1.0, 0.5])
    lim = np.ones(1)
    fast.rollout_feedback(X, U, k, K, al, -lim, lim)
    assert fast._closed_c == {} and set(fast._cache) == {("open", 3, 1), ("lin", 3, 1),
                                                         ("closed", 3, 2)}
    assert fast.compile_c()
    fast.rollout_feedback(X, U, k, K, al, -lim, lim, c_code=False)
    assert fast._closed_c == {}
    want = fast.rollout_feedback(X, U, k, K, al, -lim, lim, c_code=False)
    got = fast.rollout_feedback(X, U, k, K, al, -lim, lim)  # default: C
    assert set(fast._closed_c) == {2} and ("closed_c", 3, 2) in fast._cache
    c_step = fast._closed_loop_c(2)
    assert fast._closed_loop_c(2) is c_step and c_step.class_name() != "SXFunction"
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)


def _script(path: Path, body: str) -> str:
    path.write_text("#!/bin/sh\n" + body + "\n")
    path.chmod(0o755)
    return str(path)


@needs_cc
def test_compiler_exit_status_output_and_timeout(cache: Path, tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch,
                                                 capfd: pytest.CaptureFixture[str]) -> None:
    """A compiler that builds the library but exits 1 is a failure (None); its output is
    captured (nothing reaches the terminal); one slower than ``COMPILE_TIMEOUT`` is a
    failure; a nested ``$OCSKILLS_CACHE`` is created, and a second function in the same
    folder is built too. The temporary folder is inside the cache folder (same file system:
    the final ``os.replace`` is atomic)."""
    real = c_compiler()
    assert real is not None
    exit1 = f'"{real}" "$@"; echo noise >&2; exit 1'
    monkeypatch.setenv("CC", _script(tmp_path / "cc_exit1", exit1))
    assert compiled_c_function(_tiny_function("t_exit")) is None
    out = capfd.readouterr()
    assert "noise" not in out.err + out.out
    monkeypatch.setattr(c_codegen, "COMPILE_TIMEOUT", 0.3)
    monkeypatch.setenv("CC", _script(tmp_path / "cc_slow", f'sleep 1.5; exec "{real}" "$@"'))
    assert compiled_c_function(_tiny_function("t_slow")) is None
    monkeypatch.setattr(c_codegen, "COMPILE_TIMEOUT", 900.0)
    monkeypatch.setenv("CC", real)
    monkeypatch.setenv("OCSKILLS_CACHE", str(tmp_path / "a" / "b"))
    dirs: list[Any] = []
    temporary = c_codegen.tempfile.TemporaryDirectory

    def spy(*args: Any, **kwargs: Any) -> Any:
        dirs.append(kwargs.get("dir"))
        return temporary(*args, **kwargs)

    monkeypatch.setattr(c_codegen.tempfile, "TemporaryDirectory", spy)
    assert compiled_c_function(_tiny_function("t_one")) is not None
    assert compiled_c_function(_tiny_function("t_two")) is not None
    assert dirs == [tmp_path / "a" / "b" / "casadi"] * 2
