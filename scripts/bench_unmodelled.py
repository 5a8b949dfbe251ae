"""How well one calibration predicts the next: unmodelled_error and accuracy_floor estimated by
``robocal identify`` from one simulated calibration of a truth with errors the model lacks (link
sag, joint-periodic gear/encoder errors), then the next calibration's RMS error at held-out poses
predicted (``robocal.evaluate`` with the estimated terms) against the realised one.

Per seed: one truth (``draw_truth(reference, sources, seed)``), a first calibration at random
poses (``--poses``), identified with cross-validation; a next calibration at other random poses
(:func:`robocal.simulation.trial.run_trial`, the code behind ``robocal simulate``) and its error at
``--test-poses`` held-out poses. Prints per seed the estimates (workspace reference on and off, in
the same run), the predicted and realised RMS and their ratio, then the fraction of seeds within
25 %. With the workspace reference the floor comes from the joint errors of known form fitted to
the residuals (:mod:`robocal.identification.joint_errors`); without it, from the calibration's
own poses. ``--oracle`` adds what a perfect estimate would predict (the truth's own unmodelled error,
from a noise-free fit over 300 poses, at 1000 poses): the next calibration's own scatter.

``--variant`` adds to the truth an error outside the family the joint errors fit (sag under the
weight, once-per-turn): ``harmonic2`` the twice-per-turn part of ``joint_periodic`` four times its
default (``second`` 2: scale 6e-5 rad, gear tooth and strain-wave errors), ``backlash``
``gravity_backlash`` (half backlash 5e-5 rad scale, flank set by the sign of the gravity torque),
``thermal`` ``thermal_scale`` (link expansion 2e-5 RMS drifting from pose to pose); ``--size``
sets the variant's size (``second``, ``angle``, ``scale``) instead; ``--extended`` puts the first
calibration at the most extended of five times as many random poses (the next one stays random). The other
sources draw the same numbers in every variant. Three estimators in the same run: ``ws`` (the
workspace reference with the fitted joint errors, what identify does), ``old`` (the workspace
reference without them: identify's fallback, the estimator before them) and ``cal`` (no workspace
reference: the calibration's own poses).

    python scripts/bench_unmodelled.py --seeds 30
    python scripts/bench_unmodelled.py --seeds 20 --oracle --variant backlash
"""

from __future__ import annotations

import argparse
from unittest import mock

import numpy as np

import robocal
from robocal.identification import identify, simulate_measurements
from robocal.identification import unmodelled as unmodelled_module
from robocal.measurements import get_measurement
from robocal.models import build_model
from robocal.simulation.source import get_source
from robocal.simulation.trial import TrialSetup, run_trial
from robocal.simulation.truth import draw_truth, reference_model

SOURCES = ("placement", "tool_point", "link_sag", "joint_periodic")

VARIANTS = {  # name: (source changed or added to SOURCES' defaults, its size key, the size)
    "default": None,
    "harmonic2": ("joint_periodic", "second", 2.0),
    "backlash": ("gravity_backlash", "angle", 5e-5),
    "thermal": ("thermal_scale", "scale", 2e-5),
}

ESTIMATORS = ("ws", "old", "cal")


def truth_sources(variant: str, size: float | None = None):
    """The error sources of one variant (module docstring; ``size``: its size instead)."""
    settings = {name: None for name in SOURCES}
    if VARIANTS[variant] is not None:
        name, key, default = VARIANTS[variant]
        settings[name] = {key: default if size is None else size}
    return tuple(get_source(name, table) for name, table in settings.items())


def estimate(model, table, sigma, estimator: str):
    """identify's unmodelled estimate with one estimator (module docstring)."""
    if estimator == "old":
        with mock.patch.object(unmodelled_module, "fit_joint_errors", lambda *a, **k: None):
            return identify(model, table, sigma).unmodelled
    return identify(model, table, sigma, workspace_reference=estimator == "ws").unmodelled


def zeros(q):
    return np.zeros((len(q), 6))


def oracle_floor(model, reference, sources, seed: int, sigma: float) -> float:
    """The truth's mean square unmodelled error (3-D, m^2): a noise-free fit over 300 poses,
    its error at 1000 others."""
    robot = model.robot
    rng = np.random.default_rng([seed, 50])
    q, tq = robot.random_configurations(300, rng), robot.random_configurations(1000, rng)
    setup = TrialSetup(model, reference, sources, q, zeros(q), tq, zeros(tq), sigma * 1e-4,
                       None, 1, seed)
    return float(np.mean(np.sum(run_trial(setup, 0).after ** 2, axis=1)))


def one_seed(model, reference, sources, seed: int, poses: int, test_poses: int, sigma: float,
             oracle: bool = False, estimators=ESTIMATORS, extended: bool = False) -> dict:
    """One drawn robot: u and f estimated by identify from a calibration of ``poses`` random
    poses (with each of ``estimators``, module docstring), the next
    calibration (other poses) predicted at ``test_poses`` held-out poses against its realised
    RMS error: ``ratio`` and ``noise_ratio`` (the prediction without the terms) per choice."""
    robot = model.robot
    truth = draw_truth(reference, sources, seed, 0)
    q1 = robot.random_configurations(poses, np.random.default_rng([seed, 1]))
    if extended:  # the first calibration at the most extended of 5 x poses random ones
        pool = robot.random_configurations(5 * poses, np.random.default_rng([seed, 1]))
        q1 = pool[np.argsort(-unmodelled_module.sensitivity(robot, pool))[:poses]]
    table = simulate_measurements(truth, q1, zeros(q1), sigma, np.random.default_rng([seed, 2]))
    est = {w: estimate(model, table, sigma, w) for w in estimators}
    q2 = robot.random_configurations(poses, np.random.default_rng([seed, 3]))
    tq = robot.random_configurations(test_poses, np.random.default_rng([seed, 4]))
    after = run_trial(TrialSetup(model, reference, sources, q2, zeros(q2), tq, zeros(tq), sigma,
                                 None, 1, seed), 0).after
    realised = float(np.sqrt(np.mean(np.sum(after**2, axis=1))))

    def predicted(u, f):  # the RMS predicted in all, and with the tracker's noise alone
        ev = robocal.evaluate(model, q2, zeros(q2), tq, zeros(tq), sigma, unmodelled_error=u,
                              accuracy_floor=f)
        return (float(np.sqrt(np.mean(ev.rms_error**2))),
                float(np.sqrt(np.mean(ev.noise_rms_error**2))))

    parts = {w: predicted(e.unmodelled_error, e.accuracy_floor) for w, e in est.items()}
    out = {"seed": seed, "realised": realised, "est": est,
           "ratio": {w: total / realised for w, (total, _) in parts.items()},
           "noise_ratio": {w: noise / realised for w, (_, noise) in parts.items()}}
    if oracle:
        f2 = oracle_floor(model, reference, sources, seed, sigma)
        out["oracle_floor"] = np.sqrt(f2)
        out["ratio"]["oracle"] = predicted(np.sqrt(f2 / 3), np.sqrt(f2))[0] / realised
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robot", default="fanuc_m710ic_50")
    parser.add_argument("--model", default="geometric")
    parser.add_argument("--seeds", type=int, default=30)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--poses", type=int, default=30, help="poses of each calibration")
    parser.add_argument("--test-poses", type=int, default=200)
    parser.add_argument("--sigma", type=float, default=2e-5, help="tracker noise, m")
    parser.add_argument("--oracle", action="store_true")
    parser.add_argument("--variant", choices=sorted(VARIANTS), default="default",
                        help="an error outside the fitted family added to the truth")
    parser.add_argument("--extended", action="store_true",
                        help="the first calibration at the most extended (largest |dp/dq|) "
                        "of 5 x --poses random poses, not at random ones")
    parser.add_argument("--size", type=float, default=None,
                        help="the variant's size instead of its default (its source's key)")
    args = parser.parse_args(argv)
    robot = robocal.load_robot(args.robot)
    model = build_model(robot, args.model, get_measurement("position"), 0, 1.0)
    reference = reference_model(model)
    sources = truth_sources(args.variant, args.size)
    print(f"{args.robot}, {args.model} model, {args.poses} poses per calibration, "
          f"{args.test_poses} held-out poses, sigma {args.sigma * 1e3:g} mm, truth variant "
          f"{args.variant}: {', '.join(s.describe() for s in sources)}; um = micrometres")
    print("seed   u_ws    f_ws +- std   f_old  f_cal  realised | ratio ws  old  cal" +
          ("  oracle  f_oracle" if args.oracle else ""))
    ratios: dict = {}
    referred: dict = {}  # per estimator: were the values referred to the workspace
    z, z_u, rel = [], [], []
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        r = one_seed(model, reference, sources, seed, args.poses, args.test_poses, args.sigma,
                     args.oracle, extended=args.extended)
        ws, old, cal = (r["est"][w] for w in ESTIMATORS)
        line = (f"{seed:4d} {ws.unmodelled_error * 1e6:6.1f} {ws.accuracy_floor * 1e6:7.1f} +- "
                f"{ws.accuracy_floor_std * 1e6:5.1f} {old.accuracy_floor * 1e6:6.1f} "
                f"{cal.accuracy_floor * 1e6:6.1f} {r['realised'] * 1e6:9.1f} | "
                f"{r['ratio']['ws']:8.2f} {r['ratio']['old']:4.2f} {r['ratio']['cal']:4.2f}")
        if args.oracle:
            line += f"  {r['ratio']['oracle']:6.2f}  {r['oracle_floor'] * 1e6:8.1f}"
            rel.append(ws.accuracy_floor / r["oracle_floor"])
            z.append((ws.accuracy_floor - r["oracle_floor"]) / max(ws.accuracy_floor_std, 1e-12))
            z_u.append((ws.unmodelled_error - r["oracle_floor"] / np.sqrt(3))
                       / max(ws.unmodelled_error_std, 1e-12))
        print(line, flush=True)
        for key, value in r["ratio"].items():
            ratios.setdefault(key, []).append(value)
        for key, e in r["est"].items():
            referred.setdefault(key, []).append(e.workspace)
    names = {"ws": "joint errors (ws)", "old": "without them (old)", "cal": "calibration poses",
             "oracle": "oracle"}
    for key, values in ratios.items():
        v = np.array(values)
        print(f"{names[key]:>20}: ratio predicted/realised mean {v.mean():.3f}, sd {v.std():.3f}, "
              f"within 25 %: {np.mean(np.abs(v - 1) <= 0.25):.0%} of {len(v)}" +
              (f"; referred to the workspace in {sum(referred[key])}" if key in referred else ""))
    if z:
        print(f"f_ws / oracle f: mean {np.mean(rel):.3f}, sd {np.std(rel):.3f}")
        print(f"(f_ws - oracle f) / f_ws std: mean {np.mean(z):+.2f}, sd {np.std(z):.2f}; "
              f"(u_ws - oracle f / sqrt 3) / u_ws std: mean {np.mean(z_u):+.2f}, sd "
              f"{np.std(z_u):.2f} (an honest std gives sd ~1)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
