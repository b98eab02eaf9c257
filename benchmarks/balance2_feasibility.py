"""Largest push the 2-link balancer can recover from: a trajectory-optimization bound.

For a push ``F`` [N s] at ``push_frame`` the script solves, by direct multiple shooting with
IPOPT on the symbolic model (RK4, ``dt`` = 20 ms, ``horizon`` s),

    min  0.01 sum_t u_t^T u_t
    s.t. x_0 = push state of F,  x_{t+1} = f(x_t, u_t),  |u| <= (70, 500) Nm,
         q_t inside the fall ranges,  x_N = 0 (upright at rest),

and reports whether IPOPT finds a feasible point (``dt`` = 20 ms, twice the task's control
step, to keep the solves short; torques held over 20 ms). Feasible means some torque trajectory
inside the limits keeps the robot inside the ranges and brings it back to rest; no feasible
point at ``F`` is evidence (IPOPT is a local solver, and staying up for 5 s is weaker than
coming to rest after ``horizon`` s) that no policy, templates or other, balances that push.
A bisection
over ``F`` gives the largest recoverable push for each reading of the ranges and of the push
point. ``--templates`` then runs CMA-ES (popsize 30, ``sigma`` 0.3) on the 21 velocity-profile
template parameters of ``ch10-balance2-single`` at each of ``--forces`` and prints the best
episode's fall time: what the movement representation reaches below that bound.
``--balance4 NORM ...`` instead counts, for 16 random physical push vectors of each norm on the
4-link balancer, those after which a torque trajectory inside the limits and Table 8.6's ranges
comes to rest within 1 s in a posture the torque limits can hold. ``--balance4-templates`` runs
the same CMA-ES on the 39 template parameters of ``ch10-balance4-random`` at fixed push vectors
of that experiment (trial 0 of root seed 0; ``--pushes`` their indices, ``--norms`` rescales
them) for each reading of m1's start velocity (``--m1-starts``) and prints the best episode's
fall time, in each template box (``--boxes``). Usage::

    PYTHONPATH=. python benchmarks/balance2_feasibility.py [--templates --episodes 1500]
    PYTHONPATH=. python benchmarks/balance2_feasibility.py --balance4 5 10 15 25
    PYTHONPATH=. python benchmarks/balance2_feasibility.py --balance4-templates --episodes 900

Not a timing benchmark; a diagnosis of the model (README, "Velocity-profile templates and the
balancing experiments").
"""

from __future__ import annotations

import argparse
import itertools

import casadi as ca
import numpy as np

from ocskills.core.seeding import make_rng
from ocskills.core.types import FloatArray
from ocskills.experiments.ch10_vip.balance4_random import BALANCE4_BOXES, balance4_templates
from ocskills.experiments.ch10_vip.balance_setup import (
    Starts,
    balance2_task,
    balance2_templates,
    template_policy,
    template_space,
)
from ocskills.experiments.framework.budget import spawn_seeds
from ocskills.learn.policy_search import CMAES
from ocskills.movement.templates import M1_STARTS, VelocityTemplates
from ocskills.symbolic.model import SymbolicModel
from ocskills.tasks.balance2 import JOINT_RANGES, Balance2Push
from ocskills.tasks.balance4 import Balance4Push
from ocskills.tasks.push_batch import run_push_batch
from ocskills.tasks.rigid import PushBalanceTask


def recoverable_from(model: SymbolicModel, x0: FloatArray, lower: FloatArray,
                     upper: FloatArray, limits: FloatArray, horizon: float, dt: float = 0.02,
                     upright: bool = True) -> bool:
    """Whether IPOPT finds a torque trajectory from ``x0`` inside the ranges and limits.

    It must end at rest after ``horizon`` s: upright (``upright``) or in any posture whose
    gravity torques are inside the limits (so that it can be held for ever).
    """
    f = model.forward_dynamics_fn
    n_q, steps = model.n_q, int(round(horizon / dt))
    x = ca.MX.sym("x", 2 * n_q, steps + 1)
    u = ca.MX.sym("u", n_q, steps)
    g = [x[:, 0] - x0]
    for t in range(steps):
        xt, ut = x[:, t], u[:, t]
        k1 = f(xt, ut)
        k2 = f(xt + dt / 2 * k1, ut)
        k3 = f(xt + dt / 2 * k2, ut)
        k4 = f(xt + dt * k3, ut)
        g.append(x[:, t + 1] - (xt + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)))
    lbg, ubg = [0.0] * (2 * n_q * (steps + 1)), [0.0] * (2 * n_q * (steps + 1))
    if upright:
        g.append(x[:, steps])
        lbg += [0.0] * (2 * n_q)
        ubg += [0.0] * (2 * n_q)
    else:
        g += [x[n_q:, steps], model.gravity_fn(x[:n_q, steps])]
        lbg += [0.0] * n_q + list(-limits)
        ubg += [0.0] * n_q + list(limits)
    lbx = np.tile(np.concatenate([lower, np.full(n_q, -50.0)]), steps + 1)
    ubx = np.tile(np.concatenate([upper, np.full(n_q, 50.0)]), steps + 1)
    z = ca.vertcat(ca.vec(x), ca.vec(u))
    nlp = {"x": z, "f": dt * ca.sumsqr(u), "g": ca.vertcat(*g)}
    solver = ca.nlpsol("s", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": False,
                                           "ipopt.max_iter": 1000})
    solver(x0=np.zeros(z.shape[0]), lbx=np.concatenate([lbx, np.tile(-limits, steps)]),
           ubx=np.concatenate([ubx, np.tile(limits, steps)]), lbg=lbg, ubg=ubg)
    return bool(solver.stats()["success"])


def recoverable(task: Balance2Push, ranges: tuple[tuple[float, float], ...], force: float,
                horizon: float = 3.0, dt: float = 0.02) -> bool:
    """2-link: whether a push ``force`` [N s] can be stopped, back upright after ``horizon``."""
    x0 = np.concatenate([np.zeros(2), task.push_velocity(force)])
    (a_lo, a_hi), (h_lo, h_hi) = ranges
    return recoverable_from(task.model, x0, np.array([a_lo, h_lo]), np.array([a_hi, h_hi]),
                            np.array([70.0, 500.0]), horizon, dt)


def balance4_fraction(norm: float, n_pushes: int = 16, seed: int = 0,
                      horizon: float = 1.0, dt: float = 0.02) -> float:
    """4-link, physical pushes: fraction of random push vectors of ``norm`` [N s] stoppable.

    Directions uniform on the sphere as ``ch10-balance4-random`` draws them (from its own seed,
    so not the same vectors); stoppable:
    at rest after ``horizon`` s in a posture that the torque limits can hold, inside Table 8.6.
    """
    task = Balance4Push(push_model="physical", noise_std=0.0, push_norm=norm)
    rng = np.random.default_rng(seed)
    lower, upper = task.joint_ranges
    limits = np.array([70.0, 500.0, 500.0, 250.0])
    ok = 0
    for _ in range(n_pushes):
        x0 = task.initial_state(rng, task.sample_context(rng))
        ok += recoverable_from(task.model, x0, lower, upper, limits, horizon, dt, upright=False)
    return ok / n_pushes


def largest_force(task: Balance2Push, ranges: tuple[tuple[float, float], ...],
                  lo: float = 10.0, hi: float = 30.0, tol: float = 1.25) -> float:
    """Bisection for the largest recoverable push [N s] in ``[lo, hi]``."""
    if recoverable(task, ranges, hi):
        return hi
    while hi - lo > tol:
        mid = (lo + hi) / 2
        if recoverable(task, ranges, mid):
            lo = mid
        else:
            hi = mid
    return lo


def template_reach(task: PushBalanceTask, templates: VelocityTemplates, push: FloatArray,
                   episodes: int, starts: Starts = ("measured", "measured"),
                   seed: int = 0) -> tuple[float, float, FloatArray]:
    """CMA-ES (popsize 30, sigma 0.3) on the templates at the fixed context ``push``.

    Returns the best episode's reward, its fall time [s] (5 s: it kept balance) and parameters.
    """
    es = CMAES(template_space(templates), exploration_rate=0.3, popsize=30, seed=seed)
    best, best_t, best_w = -np.inf, 0.0, es.mean
    for _ in range(episodes // 30):
        w = es.ask()
        out = run_push_batch(task, template_policy(task, templates, w, starts),
                             np.tile(push, (w.shape[0], 1)))
        es.tell(w, out.costs)
        i = int(np.argmin(out.costs))
        if -out.costs[i] > best:
            best, best_t, best_w = -float(out.costs[i]), float(out.fall_times[i]), w[i]
    return best, best_t, best_w


def fall_joints(task: PushBalanceTask, templates: VelocityTemplates, w: FloatArray,
                push: FloatArray, starts: Starts) -> str:
    """Names of the joints outside the ranges at the fall of ``w`` (k,) ("none": no fall)."""
    policy = template_policy(task, templates, w, starts)
    x = task.initial_state(np.random.default_rng(0), push)[None]
    (lo_q, hi_q), (lo_u, hi_u) = task.joint_ranges, task.control_bounds
    names = ("ankle", "knee", "hip", "arm")
    for t in range(task.horizon_steps):
        u = np.clip(policy.act_batch(x, t), lo_u, hi_u)
        x = np.asarray(task.dynamics.step(x, u)).reshape(1, -1)
        q = x[0, :task.n_q]
        out = np.flatnonzero((q < lo_q) | (q > hi_q))
        if out.size:
            return "+".join(f"{names[j]} {'below' if q[j] < lo_q[j] else 'above'}"
                            for j in out)
    return "none"


def experiment_pushes(n: int = 16, norm: float = 25.0) -> FloatArray:
    """The push vectors (n, 4) [N s] of ``ch10-balance4-random``'s trial 0 (root seed 0)."""
    task = Balance4Push(push_model="physical", noise_std=0.0, push_norm=norm)
    pick = make_rng(spawn_seeds(0, 1)[0])
    return np.array([task.sample_context(pick) for _ in range(n)])


def balance4_template_reach(indices: list[int], norms: list[float], starts: list[str],
                            boxes: list[str], episodes: int) -> None:
    """Print CMA-ES' best episode on the 4-link templates per box, push, norm and m1 start."""
    task = Balance4Push(push_model="physical", noise_std=0.0)
    pushes = experiment_pushes()
    for box, i, norm, m1 in itertools.product(boxes, indices, norms, starts):
        templates, push = balance4_templates(box), pushes[i] * norm / 25.0
        pair = (m1, "measured")
        reward, t_fall, w = template_reach(task, templates, push, episodes, pair)
        print(f"4-link templates ({box} box) + CMA-ES, push {i} = {np.round(push, 1).tolist()} "
              f"Ns, m1_start {m1:8s}, {episodes} episodes: best reward {reward:9.1f}, kept "
              f"balance for {t_fall:4.2f} s (fall: "
              f"{fall_joints(task, templates, w, push, pair)})", flush=True)


def main() -> None:
    """Print the largest recoverable push per range reading and push point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--templates", action="store_true")
    parser.add_argument("--balance4-templates", action="store_true")
    parser.add_argument("--pushes", type=int, nargs="+", default=[0, 2, 10])
    parser.add_argument("--norms", type=float, nargs="+", default=[25.0, 10.0])
    parser.add_argument("--m1-starts", nargs="+", default=list(M1_STARTS), choices=M1_STARTS)
    parser.add_argument("--boxes", nargs="+", default=list(BALANCE4_BOXES),
                        choices=list(BALANCE4_BOXES))
    parser.add_argument("--balance4", type=float, nargs="*", metavar="NORM")
    parser.add_argument("--push-frame", default="torso_tip", choices=("torso_tip", "hip"))
    parser.add_argument("--dt", type=float, default=0.02, help="shooting step [s] (0.02)")
    parser.add_argument("--episodes", type=int, default=1500)
    parser.add_argument("--forces", type=float, nargs="+", default=[10.0, 12.5, 15.0, 17.5, 20.0])
    args = parser.parse_args()
    if args.balance4_templates:
        balance4_template_reach(args.pushes, args.norms, args.m1_starts, args.boxes,
                                args.episodes)
        return
    if args.templates:
        frame = "hip" if args.push_frame == "hip" else "shoulder"
        task, templates = balance2_task(frame), balance2_templates()
        for force in args.forces:
            reward, t_fall, _ = template_reach(task, templates, np.array([force]),
                                               args.episodes)
            print(f"templates + CMA-ES, push at {args.push_frame}, F = {force:5.2f} Ns, "
                  f"{args.episodes} episodes: best reward {reward:9.1f}, kept balance for "
                  f"{t_fall:4.2f} s", flush=True)
        return
    if args.balance4 is not None:
        for norm in args.balance4 or [5.0, 10.0, 15.0, 25.0]:
            print(f"4-link, 16 random physical pushes of |f| = {norm:5.2f} Ns: "
                  f"{balance4_fraction(norm, dt=args.dt):.3f} stoppable", flush=True)
        return
    readings = {
        "ch10.5.1 verbatim (ankle [-0.4, 0.8])": JOINT_RANGES["ch10.5.1"],
        "ch10.5.1 ankle sign flipped ([-0.8, 0.4])": ((-0.8, 0.4), JOINT_RANGES["ch10.5.1"][1]),
        "no ranges": ((-3.0, 3.0), (-3.0, 3.0)),
    }
    for frame in ("torso_tip", "hip"):
        task = Balance2Push(ranges="ch10.5.1", push_frame=frame)
        for name, ranges in readings.items():
            f_max = largest_force(task, ranges)
            print(f"push at {frame:9s} | {name:45s} | largest recoverable F = {f_max:5.2f} Ns",
                  flush=True)


if __name__ == "__main__":
    main()
