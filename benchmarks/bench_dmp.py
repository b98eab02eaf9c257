r"""DMP benchmark: our DMP against movement_primitives' (DFKI) ``DMP``, measured in one run.

For a 1-D and a 10-D smooth demonstration of ``N = 500`` steps (``N + 1`` samples, ``dt = 10 ms``,
``T = 5 s``; a minimum-jerk movement plus sines under a ``sin^3`` window, so it starts and ends at
rest; seeded), both DMPs imitate the demonstration and reproduce it open loop from its start to
its goal. Settings are matched so that both integrate the same continuous system:

- transformation system ``ydd = (alpha (beta (g - y) - tau yd - beta (g - y0) s) + f(s)) / tau^2``
  with ``alpha = 25``, ``beta = 6.25``, ``tau = T`` (movement_primitives' defaults; ours
  ``form="pastor"`` <-> their ``smooth_scaling=True``; ``--form schaal-unscaled`` <-> ``False``);
- canonical system ``s = exp(-alpha_s t / T)`` with ``alpha_s = -ln 0.01`` (their choice: the
  phase reaches 0.01 at ``T``); the same ``K`` basis centers, equally spaced in time
  (our ``spacing="time"``); the widths differ by design (theirs overlap at 0.8, ours at
  ``exp(-1)``, see :mod:`ocskills.movement.dmp.primitive`), so the fitted weights differ;
- the same ridge coefficient; derivatives of the demonstration by finite differences in each
  library (theirs also zero the final velocity and acceleration; the demonstration ends at rest);
- integrators: ``rk4`` = our classical RK4 with step ``dt`` vs their ``"rk4-cython"`` (their
  default); ``euler`` = our explicit Euler with 10 sub-steps vs their ``"euler-cython"`` with
  ``int_dt = dt / 10`` (semi-implicit Euler, their default ``int_dt``).

Measured per case: the imitation error, i.e. the RMS over all samples and DoFs of
``y_reproduced - y_demo`` [unit of y], of each and the ratio ours / theirs; the wall time of
imitate + rollout (median over ``--repeats`` timed rounds after one warm-up; the two libraries
take turns within each round) of each and the ratio ours / theirs. Timings are for reading only;
nothing asserts on them.

A diagnostic column (``err mp@start``, not timed) repeats the peer's rollout with its forcing
term evaluated at the start of each (sub)step: movement_primitives 0.9.1 evaluates it at the
end (``dmp_step_rk4``: ``T = [t, t + dt/2, t + dt]`` with ``t`` the step's end time; the Euler
steps: ``phase(current_t)`` after ``current_t += int_dt``), a shift of one step ``dt`` (RK4) or
``int_dt`` (Euler). The column is obtained by wrapping its ``forcing_term`` (same weights,
phase evaluated at ``t - shift``) and separates that shift from the rest of the error.

Run ``python benchmarks/bench_dmp.py [--quick] [--basis K] [--form F] [--out results.json]``;
needs movement_primitives (extra ``bench``), exit code 2 without it.
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from types import ModuleType
from typing import Any

import numpy as np

from ocskills.core.exceptions import ConfigError, MissingDependencyError, ShapeError
from ocskills.core.io import atomic_write_json
from ocskills.core.seeding import make_rng
from ocskills.core.shapes import FloatArray
from ocskills.movement import DmpConfig, dmp_rollout, imitate

DT = 0.01  # [s]
N_STEPS = 500
DOFS = (1, 10)
ALPHA_Y = 25.0  # movement_primitives' defaults for alpha_y, beta_y
BETA_Y = 6.25
ALPHA_S = float(-np.log(0.01))  # their canonical_system_alpha(0.01, T, 0)
REGULARIZATION = 1e-8
SUBSTEPS = 10  # Euler sub-steps per dt (their default int_dt = 1 ms for dt = 10 ms)
#: integrator name -> (our method, our substeps, their step_function)
INTEGRATORS: dict[str, tuple[str, int, str]] = {
    "rk4": ("rk4", 1, "rk4-cython"),
    "euler": ("euler", SUBSTEPS, "euler-cython"),
}
FORMS = {"pastor": True, "schaal-unscaled": False}  # our form -> their smooth_scaling
PEER = "movement_primitives"


def load_movement_primitives() -> ModuleType:
    """Import ``movement_primitives.dmp`` (extra ``bench``) or raise MissingDependencyError."""
    try:
        return importlib.import_module("movement_primitives.dmp")
    except ImportError as exc:
        raise MissingDependencyError("movement-primitives", "bench") from exc


# -- the demonstration -----------------------------------------------------------------------


def make_demonstration(n_dofs: int, n_steps: int = N_STEPS, dt: float = DT,
                       seed: int = 0, n_sines: int = 3) -> FloatArray:
    r"""A smooth demonstration ``y`` (n_steps + 1, n_dofs) that starts and ends at rest.

    .. math:: y(t) = y_0 + (g - y_0) m(x) + \sin^3(\pi x) \sum_j a_j \sin(2 \pi f_j x + \phi_j),
              \quad x = t / T,

    with the minimum-jerk profile ``m(x) = 10 x^3 - 15 x^4 + 6 x^5`` and ``T = n_steps dt``;
    ``y0, g ~ U(-1, 1)``, ``a_j ~ U(-0.5, 0.5)``, ``f_j ~ U(0.5, 3)``, ``phi_j ~ U(0, 2 pi)``
    per DoF. The window ``sin^3`` has zero value, slope and curvature at both ends.
    """
    rng = make_rng(seed)
    x = np.arange(n_steps + 1)[:, None] / n_steps
    y0, g = rng.uniform(-1.0, 1.0, n_dofs), rng.uniform(-1.0, 1.0, n_dofs)
    y = y0 + (g - y0) * (10 * x**3 - 15 * x**4 + 6 * x**5)
    window = np.sin(np.pi * x) ** 3
    for _ in range(n_sines):
        a = rng.uniform(-0.5, 0.5, n_dofs)
        f = rng.uniform(0.5, 3.0, n_dofs)
        phi = rng.uniform(0.0, 2 * np.pi, n_dofs)
        y = y + window * a * np.sin(2 * np.pi * f * x + phi)
    return np.asarray(y, dtype=np.float64)


# -- the two DMPs ----------------------------------------------------------------------------


def our_config(n_basis: int, duration: float, form: str) -> DmpConfig:
    """Our DMP with movement_primitives' constants (``tau = T``, see the module docstring)."""
    return DmpConfig(n_basis=n_basis, alpha_s=ALPHA_S, alpha_z=ALPHA_Y, beta_z=BETA_Y,
                     tau=duration, duration=duration, form=form, spacing="time")


def run_ours(demo: FloatArray, dt: float, config: DmpConfig, integrator: str) -> FloatArray:
    """Imitate ``demo`` (N + 1, D) and roll out from its start to its goal; ``y`` (N + 1, D)."""
    method, substeps, _ = INTEGRATORS[integrator]
    fit = imitate(demo, dt, config, regularization=REGULARIZATION)
    traj = dmp_rollout(fit.weights, demo[0], demo[-1], config, dt, demo.shape[0] - 1,
                       method=method, substeps=substeps)
    return traj.y


def run_theirs(mp: ModuleType, demo: FloatArray, dt: float, n_basis: int, form: str,
               integrator: str) -> FloatArray:
    """The same with ``movement_primitives.dmp.DMP`` (``imitate`` then ``open_loop``)."""
    _, substeps, step_function = INTEGRATORS[integrator]
    n = demo.shape[0] - 1
    t = np.arange(n + 1) * dt
    dmp = mp.DMP(demo.shape[1], execution_time=n * dt, dt=dt, n_weights_per_dim=n_basis,
                 int_dt=dt / substeps, smooth_scaling=FORMS[form], alpha_y=ALPHA_Y,
                 beta_y=BETA_Y)
    dmp.imitate(t, demo, regularization_coefficient=REGULARIZATION)
    _, y = dmp.open_loop(step_function=step_function)
    return np.asarray(y, dtype=np.float64)


class StepStartForcing:
    """The peer's forcing term with its phase evaluated ``shift`` [s] earlier (diagnostic)."""

    def __init__(self, inner: Any, shift: float) -> None:
        self.inner = inner
        self.shift = shift

    def phase(self, t: Any) -> Any:
        """Phase at ``t - shift``."""
        return self.inner.phase(np.asarray(t, dtype=np.float64) - self.shift)

    def forcing_term(self, z: Any) -> Any:
        """The wrapped forcing term at phase ``z``."""
        return self.inner.forcing_term(z)


def run_theirs_at_step_start(mp: ModuleType, demo: FloatArray, dt: float, n_basis: int,
                             form: str, integrator: str) -> FloatArray:
    """:func:`run_theirs` with the forcing term evaluated at each (sub)step's start."""
    _, substeps, step_function = INTEGRATORS[integrator]
    n = demo.shape[0] - 1
    dmp = mp.DMP(demo.shape[1], execution_time=n * dt, dt=dt, n_weights_per_dim=n_basis,
                 int_dt=dt / substeps, smooth_scaling=FORMS[form], alpha_y=ALPHA_Y,
                 beta_y=BETA_Y)
    dmp.imitate(np.arange(n + 1) * dt, demo, regularization_coefficient=REGULARIZATION)
    shift = dt if integrator == "rk4" else dt / substeps
    dmp.forcing_term = StepStartForcing(dmp.forcing_term, shift)
    _, y = dmp.open_loop(step_function=step_function)
    return np.asarray(y, dtype=np.float64)


def rms_error(y: FloatArray, demo: FloatArray, who: str) -> float:
    """RMS of ``y - demo`` over all samples and DoFs [unit of y]."""
    if y.shape != demo.shape:
        raise ShapeError(f"{who} reproduction", demo.shape, y.shape)
    return float(np.sqrt(np.mean((y - demo) ** 2)))


# -- measurement -----------------------------------------------------------------------------


@dataclass
class Measurement:
    """One case (DoFs, integrator): errors and median wall times of both libraries."""

    n_dofs: int
    integrator: str
    ours_error: float
    theirs_error: float
    error_ratio: float
    theirs_error_step_start: float
    ours_seconds: float
    theirs_seconds: float
    time_ratio: float


def _timed(fn: Callable[[], FloatArray]) -> tuple[float, FloatArray]:
    start = time.perf_counter()
    y = fn()
    return time.perf_counter() - start, y


def measure_case(mp: ModuleType, demo: FloatArray, n_basis: int, form: str, integrator: str,
                 repeats: int) -> Measurement:
    """One warm-up run each, then ``repeats`` rounds in which the two take turns."""
    config = our_config(n_basis, (demo.shape[0] - 1) * DT, form)
    runners: dict[str, Callable[[], FloatArray]] = {
        "ours": lambda: run_ours(demo, DT, config, integrator),
        PEER: lambda: run_theirs(mp, demo, DT, n_basis, form, integrator),
    }
    errors = {name: rms_error(fn(), demo, name) for name, fn in runners.items()}  # warm-up
    times: dict[str, list[float]] = {name: [] for name in runners}
    for _ in range(repeats):
        for name, fn in runners.items():
            seconds, y = _timed(fn)
            times[name].append(seconds)
            errors[name] = rms_error(y, demo, name)  # deterministic: the same every round
    ours_s, theirs_s = statistics.median(times["ours"]), statistics.median(times[PEER])
    return Measurement(
        n_dofs=demo.shape[1], integrator=integrator, ours_error=errors["ours"],
        theirs_error=errors[PEER], error_ratio=errors["ours"] / errors[PEER],
        theirs_error_step_start=rms_error(
            run_theirs_at_step_start(mp, demo, DT, n_basis, form, integrator), demo, PEER),
        ours_seconds=ours_s, theirs_seconds=theirs_s, time_ratio=ours_s / theirs_s)


# -- output ----------------------------------------------------------------------------------

COLUMNS = ("DoFs", "integrator", "err ours", "err mp", "err ours/mp", "ms ours", "ms mp",
           "time ours/mp", "err mp@start")


def format_table(results: Sequence[Measurement]) -> str:
    """A fixed-width table, one row per case."""
    rows = [list(COLUMNS)] + [
        [str(m.n_dofs), m.integrator, f"{m.ours_error:.3e}", f"{m.theirs_error:.3e}",
         f"{m.error_ratio:.3f}", f"{1e3 * m.ours_seconds:.2f}", f"{1e3 * m.theirs_seconds:.2f}",
         f"{m.time_ratio:.3f}", f"{m.theirs_error_step_start:.3e}"]
        for m in results]
    widths = [max(len(r[i]) for r in rows) for i in range(len(COLUMNS))]
    return "\n".join("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True))
                     for r in rows)


def describe(args: argparse.Namespace, mp: ModuleType, repeats: int) -> str:
    """One header line: problem, settings, versions."""
    version = getattr(sys.modules.get("movement_primitives"), "__version__", "?")
    return (f"DMP imitation of a {N_STEPS}-step demonstration (dt {DT} s), K = {args.basis}, "
            f"form {args.form}, alpha {ALPHA_Y}, beta {BETA_Y}, alpha_s {ALPHA_S:.4f}, "
            f"seed {args.seed}; median of {repeats} rounds of imitate + rollout; "
            f"peer {PEER} {version}, numpy {np.__version__}")


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    """Command line."""
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 timed rounds (smoke test)")
    parser.add_argument("--repeats", type=int, default=None,
                        help="timed rounds per case (default 15, --quick 3)")
    parser.add_argument("--basis", type=int, default=20, help="basis functions per DoF")
    parser.add_argument("--form", choices=tuple(FORMS), default="pastor",
                        help="our DMP form (pastor <-> smooth_scaling=True)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the demonstrations")
    parser.add_argument("--out", default=None, help="write the results as JSON to this path")
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and print the table; exit code 2 if movement_primitives is missing."""
    args = parse_args(argv)
    repeats = args.repeats if args.repeats is not None else (3 if args.quick else 15)
    if repeats < 1 or args.basis < 2:
        raise ConfigError(f"need --repeats >= 1 and --basis >= 2 (movement_primitives needs "
                          f"2 basis functions), got {repeats} and {args.basis}")
    try:
        mp = load_movement_primitives()
    except MissingDependencyError as exc:
        print(exc, file=sys.stderr)
        return 2
    results = [measure_case(mp, make_demonstration(d, seed=args.seed + d), args.basis,
                            args.form, integrator, repeats)
               for d in DOFS for integrator in INTEGRATORS]
    print(describe(args, mp, repeats))
    print(format_table(results))
    if args.out:
        report: dict[str, Any] = {
            "config": {"n_steps": N_STEPS, "dt": DT, "dofs": list(DOFS), "basis": args.basis,
                       "form": args.form, "seed": args.seed, "repeats": repeats,
                       "regularization": REGULARIZATION, "euler_substeps": SUBSTEPS},
            "results": [asdict(m) for m in results]}
        atomic_write_json(args.out, report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
