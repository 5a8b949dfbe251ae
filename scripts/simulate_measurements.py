"""Simulated tracker measurements of a plan, for trying ``robocal identify`` without a robot.

    python scripts/simulate_measurements.py SCENARIO.toml PLAN.json -o measurements.csv \\
        [--repeats 3] [--seed 0] [--truth truth.json]

A "true" robot is drawn around the scenario's nominal one (joint placement errors ~1 mm / 1 mrad,
compliances off by 20 %, :func:`robocal.identification.simulate.perturbed_values`), placed in front
of a tracker whose frame is unknown to robocal, and measured at the plan's experiments with the
scenario's noise sigma; a plan with hung weights gets the ``mass`` column. ``--truth`` writes
the true values and tracker frame to JSON. Until ``robocal simulate`` exists this script is the
README's walk-through step.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
import pinocchio as pin

import robocal
from robocal.identification import write_measurements
from robocal.identification.sheet import with_masses
from robocal.identification.simulate import perturbed_values, simulate_measurements


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("plan")
    parser.add_argument("-o", "--output", default="measurements.csv")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--truth", default=None, help="write the true values here (JSON)")
    args = parser.parse_args(argv)
    scenario = robocal.load_scenario(args.scenario)
    pb = scenario.problem
    plan = robocal.read_plan(args.plan)
    rng = np.random.default_rng(args.seed)
    truth = perturbed_values(pb.model, rng)
    applied = pb.model.apply(truth)
    tracker = pin.SE3(pin.rpy.rpyToMatrix(0.01, -0.02, 2.5), np.array([3.0, -1.5, 0.4]))
    table = simulate_measurements(applied, plan.q, plan.wrench_world, pb.sigma, rng, tracker,
                                  pb.sigma_rot, repeats=args.repeats)
    table = with_masses(table, plan.mass)
    write_measurements(table, args.output, scenario.robot.joint_kinds, comments=(
        f"simulated by scripts/simulate_measurements.py --seed {args.seed}: {args.plan}, "
        f"sigma = {pb.sigma:g} m",))
    if args.truth:
        data = {"parameters": dict(zip(pb.model.parameter_names, truth.tolist())),
                "tracker_xyz": tracker.translation.tolist(),
                "tracker_rpy": pin.rpy.matrixToRpy(tracker.rotation).tolist()}
        with open(args.truth, "w", encoding="utf-8") as f:
            json.dump(data, f, indent=1)
    print(f"{len(table)} simulated measurements written to {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
