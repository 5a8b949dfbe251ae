"""Planner benchmark: speed of the exchange, quality against the certified bound, scaling.

Prints figures measured in one run (ratios, not absolute targets):

1. D-optimal plan for UR10 geometric calibration (27 base parameters: one tracker target off the
   last axis, 2,000 candidates, m = 30): our rank-r exchange against the same exchange with the
   determinant of every candidate recomputed (a DetMax-style baseline), time and log det.
2. Test-pose plan, same set-up, 8 test poses: gap to the certified relaxation bound.
3. Combined calibration of a 6-DOF arm, 20,000 candidates, 200 test poses, m = 30: time of the
   whole plan, of one exchange sweep, of the same sweep computed naively (each inverse
   recomputed; extrapolated from a few positions), their ratio, the sweep's GFLOP/s against
   numpy's matrix product in the same run, and how a sweep's time grows with candidates and
   test poses.

4. Whole plans before/after in the same run (``legacy()``: every candidate evaluated at every
   exchange position, one joint SLSQP, the bound's full certificate): UR10 combined, 200 test
   poses, m = 30, N = 5k / 20k / 50k, stage times, same design, max RMS error and gap; m = 10
   and m = 100 at N = 5k. With ``--baseline DIR`` (a checkout of an earlier commit, e.g.
   ``git worktree add /tmp/base e1217e7``) each case is also planned by that code in a child
   process, alternated with this one, and the CPU and wall ratios and plan identity printed.
   Then -j 1 against -j 2 (same plan), the dense sweep's GFLOP/s as a share of numpy's
   one-thread matrix product (the best of three alternated rounds of each, and each round's own
   share), and the peak memory.
5. A sweep over m (5..100) for UR10 geometric, UR10 combined and the KR 270 on its track
   (combined), N = 5k: whole plan and stage times.
6. Refinement: m = 300 on the paper's 2R arm and m = 100 UR10 combined, block-coordinate against
   the joint SLSQP.
7. -j 1 against -j 2 as the CLI runs them (starts in a process pool, threads over candidate
   blocks), alternated three times: each wall ratio, their median, same plan bytes.
8. Peak memory (getrusage) of a plan at N = 200k.

Usage: python scripts/bench_planner.py [--robot ur10] [--quick] [--parts 1,2,3,4,...]
       [--legacy-up-to N] [--baseline DIR]
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import resource
import time

import numpy as np
from threadpoolctl import threadpool_limits

import robocal
from robocal.criteria import DOptimality, TestPose
from robocal.models import build_model
from robocal.plan_file import dumps_plan, plan_to_dict
from robocal.planning import planner as planner_module
from robocal.planning import refine_blocks
from robocal.planning.candidates import build_pool
from robocal.planning.exchange import exchange, greedy_start, information
from robocal.planning.planner import PlannerOptions, Problem, plan_experiments
from robocal.planning.refine import refine


def _timed(fn, *a, **k):
    t = time.perf_counter()
    out = fn(*a, **k)
    return out, time.perf_counter() - t


def gemm_gflops(n: int = 1500, repeat: int = 3) -> float:
    a = np.random.default_rng(0).normal(size=(n, n))
    a @ a
    t = time.perf_counter()
    for _ in range(repeat):
        a @ a
    return 2 * n**3 * repeat / (time.perf_counter() - t) / 1e9


def sweep_flops(N: int, r: int, p: int, s: int, r0: int = 3) -> float:
    """Floating-point operations of one candidate evaluation of the test-pose objective."""
    k = s * r0
    return N * (2 * r * p * p + 2 * r * r * p + 2 * r * p * k + 2 * r * r * k + 2 * r * k + 9 * r**3)


def part_d_optimal(robot_name: str, quick: bool):
    robot = robocal.load_robot(robot_name, tool_points=[[0.05, 0.03, 0.1]])
    model = build_model(robot, "geometric")
    rng = np.random.default_rng(7)
    test_q = robot.random_configurations(8, rng)
    problem = Problem(model, 5e-5, test_q, np.zeros((8, 6)))
    print(f"== 1. D-optimal, {robot_name} geometric: {len(model.parameter_names)} base parameters, "
          "2000 candidates, m = 30")
    pool = build_pool(model, 2000, 1, 1.0, problem.row_sigma, np.random.default_rng(0))
    start = greedy_start(pool.rows, 30, np.random.default_rng(1), random_first=10)
    fast, t_fast = _timed(exchange, pool.rows, DOptimality(), start)
    naive, t_naive = _timed(exchange, pool.rows, DOptimality(), start, naive=True)
    print(f"   rank-r exchange:              {t_fast:6.2f} s, log det = {-fast.value:.4f}, "
          f"{fast.sweeps} sweeps")
    print(f"   determinants recomputed:      {t_naive:6.2f} s, log det = {-naive.value:.4f}, "
          f"{naive.sweeps} sweeps")
    print(f"   speed-up {t_naive / t_fast:.1f}x, same design: {fast.design == naive.design}")
    plan, t_plan = _timed(plan_experiments, problem,
                          PlannerOptions(30, "D", candidates=2000, starts=4, refine=False))
    print(f"   full D plan (4 starts): {t_plan:.2f} s, log det = {plan.evaluation.criteria['D']:.4f}"
          f" (scaled information; published: 174 s SOCP, 6.6 s DetMax)")
    print("== 2. test-pose, same set-up, 8 test poses")
    plan, t_plan = _timed(plan_experiments, problem,
                          PlannerOptions(30, "test-pose", candidates=2000, starts=4, refine=False))
    lb = plan.lower_bound
    print(f"   plan {t_plan:.2f} s: max RMS {plan.evaluation.max_rms_error * 1e3:.5f} mm, bound "
          f"{lb.max_rms_error * 1e3:.5f} mm: gap {lb.gap:.2%} on the RMS error, {lb.gap_eta:.2%} "
          f"on eta (relaxed design {lb.relaxed_max_rms_error * 1e3:.5f} mm)")
    refined = plan_experiments(problem, PlannerOptions(30, "test-pose", candidates=2000, starts=4))
    print(f"   with continuous refinement: {refined.evaluation.max_rms_error * 1e3:.5f} mm "
          f"(gap {refined.lower_bound.gap:+.2%}: {'below' if refined.lower_bound.gap < 0 else 'above'}"
          " the pool's bound)")


def part_combined(robot_name: str, quick: bool):
    robot = robocal.load_robot(robot_name, tool_points=[[0.0, 0.0, 0.1]])
    model = build_model(robot, "combined")
    configs, dirs, s = (200, 24, 50) if quick else (800, 24, 200)
    rng = np.random.default_rng(3)
    test_q = robot.random_configurations(s, rng)
    f = rng.normal(size=(s, 3))
    test_w = np.zeros((s, 6))
    test_w[:, :3] = 300 * f / np.linalg.norm(f, axis=1, keepdims=True)
    problem = Problem(model, 3e-5, test_q, test_w)
    pool = build_pool(model, configs, dirs, 300.0, problem.row_sigma, np.random.default_rng(0))
    N, r, p = pool.rows.shape
    print(f"== 3. {robot_name} combined: {p} parameters, {N} candidates, {s} test poses, m = 30")
    G = problem.scaled_test_rows()
    obj = TestPose(G)
    start = greedy_start(pool.rows, 30, np.random.default_rng(1), random_first=10)
    _, t_screened = _timed(exchange, pool.rows, obj, start, max_sweeps=1)
    _, t_sweep = _timed(exchange, pool.rows, obj, start, max_sweeps=1, screen=False)
    print(f"   one sweep with exact screening:     {t_screened:7.2f} s; every candidate evaluated "
          f"{t_sweep:7.2f} s ({t_sweep / t_screened:.1f}x, the same design)")
    positions = 2
    M = information(pool.rows, start)
    t = time.perf_counter()
    for pos in range(positions):
        i = start[pos]
        obj.additions(M - pool.rows[i].T @ pool.rows[i], pool.rows, naive=True)
    t_naive = (time.perf_counter() - t) / positions * 30
    flops = sweep_flops(N, r, p, s) * 30
    print(f"   dense sweep (30 positions):         {t_sweep:7.2f} s, {flops / t_sweep / 1e9:.2f} GFLOP/s")
    print(f"   same sweep, inverses recomputed:    {t_naive:7.2f} s (from {positions} positions)")
    print(f"   ratio naive / rank-r:               {t_naive / t_sweep:7.1f}x")
    gemm = gemm_gflops()
    print(f"   numpy matrix product, 1 thread:     {gemm:7.2f} GFLOP/s; sweep reaches "
          f"{flops / t_sweep / 1e9 / gemm:.0%} of it")
    print("   dense sweep time against candidates (test poses fixed) and test poses (candidates "
          "fixed):")
    for frac in (0.25, 0.5, 1.0):
        n = int(N * frac)
        _, t_n = _timed(exchange, pool.rows[:n], obj, [c for c in start if c < n][:30]
                        if all(c < n for c in start) else list(range(30)), max_sweeps=1,
                        screen=False)
        print(f"     N = {n:6d}: {t_n:6.2f} s  ({t_n / t_sweep:.2f} of full, linear: {frac:.2f})")
    for frac in (0.25, 0.5, 1.0):
        k = max(1, int(s * frac))
        o = TestPose(G[:k])
        _, t_k = _timed(exchange, pool.rows, o, start, max_sweeps=1, screen=False)
        print(f"     s = {k:6d}: {t_k:6.2f} s  ({t_k / t_sweep:.2f} of full, linear: {frac:.2f})")
    # the whole plan of this set-up, before and after: part 4


@contextlib.contextmanager
def legacy():
    """The code paths before issue 13: no screening in the exchange, one joint SLSQP, the
    relaxation bound certified by the full gradient every time."""
    from robocal.planning import bound as bound_module

    exchange_before, joint_before = planner_module.exchange, refine_blocks.JOINT_VARIABLES
    bound_before = bound_module.relaxation_bound
    planner_module.exchange = functools.partial(exchange, screen=False)
    refine_blocks.JOINT_VARIABLES = 10**9
    bound_module.relaxation_bound = functools.partial(bound_before, screen=False)
    try:
        yield
    finally:
        planner_module.exchange, refine_blocks.JOINT_VARIABLES = exchange_before, joint_before
        bound_module.relaxation_bound = bound_before


def combined_problem(robot_name: str, s: int = 200, kind: str = "combined", seed: int = 3):
    robot = robocal.load_robot(robot_name, tool_points=[[0.0, 0.0, 0.1]])
    model = build_model(robot, kind)
    rng = np.random.default_rng(seed)
    test_q = robot.random_configurations(s, rng)
    f = rng.normal(size=(s, 3))
    test_w = np.zeros((s, 6))
    test_w[:, :3] = 300 * f / np.linalg.norm(f, axis=1, keepdims=True)
    return Problem(model, 3e-5, test_q, test_w)


def _options(m: int, N: int, **kw) -> PlannerOptions:
    return PlannerOptions(m, "test-pose", force_max=300.0, candidates=max(1, N // 25),
                          force_directions=24, starts=2, **kw)


def _stage_seconds_text(st: dict) -> str:
    return " + ".join(f"{k} {st[k]:.1f}" for k in ("pool", "bound", "exchange", "refine") if k in st)


def _stages(plan) -> str:
    return _stage_seconds_text(plan.diagnostics.stage_seconds)


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _plan_record(N: int, m: int, jobs: int = 1) -> dict:
    """One whole plan of part 4's set-up: CPU (this process) and wall seconds, stage times,
    plan digest; ``jobs`` as the CLI's ``-j`` (:func:`robocal.batch.plan_executor`: starts in
    a process pool, threads over candidate blocks)."""
    import hashlib

    from robocal.batch import plan_executor

    problem = combined_problem("ur10")
    c0, t0 = time.process_time(), time.perf_counter()
    with plan_executor(jobs) as (executor, workers):
        plan = plan_experiments(problem, _options(m, N), executor=executor, workers=workers)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    d = plan_to_dict(plan)
    for key in ("elapsed", "diagnostics"):  # timings differ from run to run
        d.pop(key, None)
    return {"wall": wall, "cpu": cpu, "stages": dict(plan.diagnostics.stage_seconds),
            "rms": plan.evaluation.max_rms_error, "gap": plan.lower_bound.gap,
            "bound": plan.lower_bound.max_rms_error,
            "design": hashlib.sha256(plan.q.tobytes() + plan.wrench_world.tobytes()).hexdigest()[:16],
            "digest": hashlib.sha256(dumps_plan(d).encode()).hexdigest()[:16]}


def _baseline_record(baseline: str, N: int, m: int) -> dict:
    """The same plan computed by the robocal of another checkout (``--baseline``, e.g. a git
    worktree of an earlier commit), in a child process that imports it first."""
    import json
    import os
    import subprocess
    import sys

    env = dict(os.environ, PYTHONPATH=os.path.abspath(baseline))
    out = subprocess.run([sys.executable, os.path.abspath(__file__), "--child", f"{N},{m}"],
                         env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _stage_text(rec: dict) -> str:
    """:func:`_stages` of a plan record (:func:`_plan_record`)."""
    return _stage_seconds_text(rec["stages"])


def dense_sweep_share(N: int = 5000, rounds: int = 3) -> list[tuple[float, float]]:
    """GFLOP/s of one dense exchange sweep (every candidate evaluated, UR10 combined, 200 test
    poses, m = 30) and of numpy's one-thread matrix product measured just before it, in
    ``rounds`` alternated rounds: [(sweep, product), ...]. Both rates move with the machine's
    load (the product's by up to 1.6x between runs here), so the share is taken from the best
    round of each."""
    problem = combined_problem("ur10")
    pool = build_pool(problem.model, N // 25, 24, 300.0, problem.row_sigma,
                      np.random.default_rng(0))
    n, r, p = pool.rows.shape
    obj = TestPose(problem.scaled_test_rows())
    start = greedy_start(pool.rows, 30, np.random.default_rng(1), random_first=10)
    out = []
    for _ in range(rounds):
        gemm = gemm_gflops()
        _, t = _timed(exchange, pool.rows, obj, start, max_sweeps=1, screen=False)
        out.append((sweep_flops(n, r, p, 200) * 30 / t / 1e9, gemm))
    return out


def dense_sweep_text(rounds: list[tuple[float, float]]) -> str:
    """The best sweep rate against the best product rate, and each round's share."""
    rate, gemm = max(x for x, _ in rounds), max(g for _, g in rounds)
    each = ", ".join(f"{x / g:.0%}" for x, g in rounds)
    return (f"{rate:.2f} GFLOP/s, {rate / gemm:.0%} of numpy's one-thread matrix product "
            f"({gemm:.2f} GFLOP/s; best of {len(rounds)} alternated rounds each; the rounds' "
            f"own shares {each})")


def part_whole_plans(quick: bool, legacy_up_to: int, baseline: str | None = None):
    problem = combined_problem("ur10")
    cases = [(5000, 30), (5000, 10)] if quick else [(5000, 30), (20000, 30), (50000, 30),
                                                    (5000, 10), (5000, 100)]
    print("== 4. whole plan, UR10 combined (30 parameters), 200 test poses, 2 starts: "
          "before (legacy) / after, same run" + (f"; baseline {baseline} alternated" if baseline
                                                 else ""))
    for N, m in cases:
        if baseline:  # the other checkout first, then this one: alternated, same load
            base = _baseline_record(baseline, N, m)
            now = _plan_record(N, m)
            print(f"   N = {N:6d}, m = {m:3d}: now {now['wall']:6.1f} s wall, {now['cpu']:6.1f} s CPU"
                  f" ({_stage_text(now)}); baseline {base['wall']:6.1f} s wall, {base['cpu']:6.1f}"
                  f" s CPU ({_stage_text(base)}): {base['cpu'] / now['cpu']:.2f}x CPU, "
                  f"{base['wall'] / now['wall']:.2f}x wall; max RMS {now['rms'] * 1e3:.5f} / "
                  f"{base['rms'] * 1e3:.5f} mm, gap {now['gap']:+.2%} / {base['gap']:+.2%}, "
                  f"same design: {now['design'] == base['design']}, same plan file: "
                  f"{now['digest'] == base['digest']} (bound {now['bound'] / base['bound'] - 1:+.1e}"
                  " relative)", flush=True)
        opts = _options(m, N)
        plan, t = _timed(plan_experiments, problem, opts)
        line = (f"   N = {N:6d}, m = {m:3d}: after {t:6.1f} s ({_stages(plan)}), max RMS "
                f"{plan.evaluation.max_rms_error * 1e3:.5f} mm, gap {plan.lower_bound.gap:+.2%}")
        if N <= legacy_up_to and m == 30:  # legacy m = 10 takes about 6 minutes
            with legacy():
                old, t_old = _timed(plan_experiments, problem, opts)
            same = dumps_plan(plan_to_dict(old)) == dumps_plan(plan_to_dict(plan))
            line += (f"; before {t_old:6.1f} s ({_stages(old)}), max RMS "
                     f"{old.evaluation.max_rms_error * 1e3:.5f} mm: {t_old / t:.1f}x, "
                     f"same plan: {same}")
        print(line, f"; peak {_peak_mb():.0f} MB", flush=True)
    jobs_speedup(5000 if quick else 20000, rounds=1)
    print(f"   dense sweep (every candidate evaluated, N = 5000): "
          f"{dense_sweep_text(dense_sweep_share())}")
    print(f"   peak memory so far: {_peak_mb():.0f} MB")


def part_m_sweep(quick: bool):
    N = 2000 if quick else 5000
    ms = (5, 10, 30, 100) if quick else (5, 10, 20, 30, 50, 100)
    print(f"== 5. sweep over m, N = {N}, 200 test poses, 2 starts (whole plan in s: pool + bound "
          "+ exchange + refine)")
    for robot_name, kind in (("ur10", "geometric"), ("ur10", "combined"),
                             ("kuka_kr270_r2700_track", "combined")):
        problem = combined_problem(robot_name, kind=kind)
        p, r = len(problem.model.parameter_names), problem.model.rows_per_experiment
        print(f"   {robot_name} {kind} ({p} parameters, {r} rows per experiment):")
        for m in ms:
            if m * r < p:
                print(f"     m = {m:3d}: n/a (m r = {m * r} < p = {p})")
                continue
            try:
                plan, t = _timed(plan_experiments, problem, _options(m, N))
            except robocal.errors.InvalidInput as err:  # a model without forces: N / 25 poses
                print(f"     m = {m:3d}: n/a ({err})")
                continue
            gap = "" if plan.lower_bound is None else f", gap {plan.lower_bound.gap:+.2%}"
            print(f"     m = {m:3d}: {t:6.1f} s ({_stages(plan)}){gap}", flush=True)


def part_refinement(quick: bool):
    print("== 6. refinement: block-coordinate (default above "
          f"{refine_blocks.JOINT_VARIABLES} variables) against one joint SLSQP")
    from pathlib import Path

    paper = robocal.load_scenario(Path(__file__).resolve().parent / "examples" / "paper_2r_five.toml")
    cases = [("paper 2R arm (elasto-static)", paper.problem, paper.options.force_max, 300, 128),
             ("UR10 combined", combined_problem("ur10"), 300.0, 100, 200)]
    for label, problem, force_max, m, configs in cases[1:] if quick else cases:
        model = problem.model
        pool = build_pool(model, configs, 24, force_max, problem.row_sigma,
                          np.random.default_rng(0))
        obj = TestPose(problem.scaled_test_rows())
        start = greedy_start(pool.rows, m, np.random.default_rng(1), random_first=m // 3)
        design = list(exchange(pool.rows, obj, start, max_sweeps=2).design)
        q, w = pool.q[design], pool.wrench_world[design]
        blocks, t_b = _timed(refine, model, obj, q, w, problem.row_sigma, force_max)
        line = (f"   {label}, m = {m}: blocks {t_b:6.1f} s, max RMS "
                f"{np.sqrt(blocks.start_value) * 1e3:.5f} -> {np.sqrt(blocks.value) * 1e3:.5f} mm")
        if not quick:
            joint, t_j = _timed(refine, model, obj, q, w, problem.row_sigma, force_max,
                                joint=True)
            line += (f"; joint SLSQP {t_j:6.1f} s -> {np.sqrt(joint.value) * 1e3:.5f} mm "
                     f"({t_j / t_b:.1f}x)")
        print(line, flush=True)


def jobs_speedup(N: int, rounds: int = 3) -> None:
    """-j 1 against -j 2 as the CLI runs them (:func:`_plan_record`), alternated ``rounds``
    times in this process: each pair's wall ratio, their median, and plan identity."""
    ratios, same = [], True
    for k in range(rounds):
        one, two = _plan_record(N, 30, jobs=1), _plan_record(N, 30, jobs=2)
        ratios.append(one["wall"] / two["wall"])
        same = same and one["digest"] == two["digest"]
        print(f"   -j 1 / -j 2, N = {N}, m = 30, round {k + 1}: {one['wall']:.1f} s / "
              f"{two['wall']:.1f} s wall: {ratios[-1]:.2f}x ({_stage_text(one)} / "
              f"{_stage_text(two)}; this process's CPU {one['cpu']:.1f} / {two['cpu']:.1f} s)",
              flush=True)
    print(f"   -j 2 speed-up: median {float(np.median(ratios)):.2f}x of {rounds}, same plan "
          f"file: {same}")


def part_jobs(quick: bool):
    N = 5000 if quick else 20000
    print(f"== 7. -j 1 against -j 2 (start 0 and its refinement here while the other start runs"
          f" in a process; threads over candidate blocks in the bound), UR10 combined, N = {N},"
          " m = 30, alternated")
    jobs_speedup(N)


def part_memory(quick: bool):
    N = 50000 if quick else 200000
    problem = combined_problem("ur10")
    print(f"== 8. memory: UR10 combined, N = {N}, m = 30 (peak resident set of this process)")
    before = _peak_mb()
    plan, t = _timed(plan_experiments, problem, _options(30, N, refine=False))
    print(f"   plan {t:.1f} s ({_stages(plan)}); peak {_peak_mb():.0f} MB (before {before:.0f} MB;"
          f" the pool's rows are {N * 3 * 30 * 8 / 1e6:.0f} MB)")


PARTS = {1: lambda a: part_d_optimal("ur10", a.quick), 2: None,
         3: lambda a: part_combined(a.robot, a.quick),
         4: lambda a: part_whole_plans(a.quick, a.legacy_up_to, a.baseline),
         5: lambda a: part_m_sweep(a.quick), 6: lambda a: part_refinement(a.quick),
         7: lambda a: part_jobs(a.quick), 8: lambda a: part_memory(a.quick)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="ur10", help="robot of part 3 (default ur10)")
    parser.add_argument("--quick", action="store_true", help="small sizes (smoke run)")
    parser.add_argument("--parts", default="1,3,4,5,6,7,8",
                        help="parts to run, comma separated (part 1 includes 2)")
    parser.add_argument("--legacy-up-to", type=int, default=20000,
                        help="largest N whose whole plan is also run the legacy way (slow)")
    parser.add_argument("--baseline", default=None,
                        help="a checkout of robocal (e.g. `git worktree add /tmp/base e1217e7`) "
                             "whose whole plans part 4 alternates with this one's")
    parser.add_argument("--child", default=None, help=argparse.SUPPRESS)  # N,m: one plan, JSON
    args = parser.parse_args(argv)
    if args.child:
        import json

        N, m = (int(x) for x in args.child.split(","))
        print(json.dumps(_plan_record(N, m)))
        return 0
    with threadpool_limits(limits=1, user_api="blas"):
        for k in (int(x) for x in args.parts.split(",")):
            if PARTS.get(k) is not None:
                PARTS[k](args)
    print(f"peak memory of the run: {_peak_mb():.0f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
