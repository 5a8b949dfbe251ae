"""The planning problem of a plan file, rebuilt from the file alone (for ``robocal simulate``).

A plan file holds what a virtual calibration needs: the robot (source, tool frame, tool points),
the model and measurement (pivot), noise, the seed and force of the identifiability pool, the
experiments and the test poses with their wrenches, ``gravity`` and the hung weights (``loads``),
``unmodelled_error`` and ``accuracy_floor`` (0 in files written before those keys).
:func:`problem_from_plan` rebuilds the :class:`~robocal.Problem` from them; with the scenario
instead, use ``scenario.problem``. A plan planned with a tracker records its stations and what each
sees at every experiment: the problem's line of sight is that record (:mod:`.recorded_sight`), so
the prediction and the simulated measurements leave out what the plan does not measure
(:mod:`.stations`), with one station or several, as with the scenario. A file with a tracker but
without that record (written by hand) needs the scenario.
"""

from __future__ import annotations

from ..errors import ScenarioError


def problem_from_plan(plan):
    """The :class:`~robocal.Problem` of a :class:`~robocal.plan_reader.PlanFile` (or a path).

    Raises:
        ScenarioError: the file lacks the model, noise or test poses (a hand-written plan: give
            the scenario instead), or it gives a tracker without what it sees at each experiment
            (:func:`~robocal.simulation.recorded_sight.recorded_sight`).
    """
    from ..measurements import get_measurement
    from ..models import build_model
    from ..models.stations import station_model
    from ..plan_reader import as_plan_file
    from ..planning.problem import Problem
    from .recorded_sight import recorded_sight

    plan = as_plan_file(plan)
    missing = [key for key, value in (("model", plan.model_kind), ("sigma", plan.sigma),
                                      ("test_poses", plan.test_q)) if value is None]
    if missing:
        raise ScenarioError(f"{plan.where} lacks {', '.join(missing)}: give the scenario it was "
                            "planned for (--scenario)")
    robot = plan.load_robot()
    sight = recorded_sight(plan, robot)
    name = plan.measurement or "position"
    measurement = get_measurement(name, **({"pivot_world": plan.pivot_world}
                                           if name == "distance" else {}))
    loads = None
    if plan.loads is not None:  # hung weights: the model's pool draws them, as the scenario's
        from ..loads import HungWeights

        loads = HungWeights(tuple(plan.loads["masses"]), tuple(plan.loads["load_com"]),
                            tuple(robot.tool_points[0]))
    force = plan.force_max if loads is None else loads.largest_force
    model = build_model(robot, plan.model_kind, measurement, plan.seed or 0, force,
                        bool(plan.gravity), loads)
    model = station_model(model, sight)  # several stations: their frames, as the scenario's
    if plan.parameters is not None and tuple(plan.parameters) != tuple(model.parameter_names):
        raise ScenarioError(f"{plan.where}: the rebuilt {plan.model_kind} model identifies other "
                            "parameters than the plan lists: give the scenario (--scenario)")
    return Problem(model, plan.sigma, plan.test_q, plan.test_wrench_world, plan.sigma_rot,
                   plan.test_position_world, line_of_sight=sight,
                   unmodelled_error=plan.unmodelled_error or 0.0,
                   accuracy_floor=plan.accuracy_floor or 0.0)


__all__ = ["problem_from_plan"]
