"""The planning problem of a plan file, rebuilt from the file alone (for ``robocal simulate``).

A plan file holds what a virtual calibration needs: the robot (source, tool frame, tool points),
the model and measurement (pivot), noise, the seed and force of the identifiability pool, the
experiments and the test poses with their wrenches, ``unmodelled_error`` and ``accuracy_floor``
(0 in files written before those keys). :func:`problem_from_plan` rebuilds the
:class:`~robocal.Problem` from them; with the scenario instead, use ``scenario.problem``. A plan
measured from several tracker stations needs the scenario: its ``[[tracker]]`` and cell give the
line of sight the prediction and the simulated measurements use (:mod:`.stations`).
"""

from __future__ import annotations

from ..errors import ScenarioError


def problem_from_plan(plan):
    """The :class:`~robocal.Problem` of a :class:`~robocal.plan_reader.PlanFile` (or a path).

    Raises:
        ScenarioError: the file lacks the model, noise or test poses (a hand-written plan: give
            the scenario instead), or it is measured from several tracker stations.
    """
    from ..measurements import get_measurement
    from ..models import build_model
    from ..plan_reader import as_plan_file
    from ..planning.problem import Problem

    plan = as_plan_file(plan)
    missing = [key for key, value in (("model", plan.model_kind), ("sigma", plan.sigma),
                                      ("test_poses", plan.test_q)) if value is None]
    if missing:
        raise ScenarioError(f"{plan.where} lacks {', '.join(missing)}: give the scenario it was "
                            "planned for (--scenario)")
    stations = len((plan.tracker or {}).get("stations") or ())
    if stations >= 2 and (plan.measurement or "position") in ("position", "pose"):
        raise ScenarioError(f"{plan.where} is measured from {stations} tracker stations: give "
                            "the scenario it was planned for (--scenario), whose [[tracker]] "
                            "and cell give each experiment's line of sight")
    robot = plan.load_robot()
    name = plan.measurement or "position"
    measurement = get_measurement(name, **({"pivot_world": plan.pivot_world}
                                           if name == "distance" else {}))
    model = build_model(robot, plan.model_kind, measurement, plan.seed or 0, plan.force_max)
    if plan.parameters is not None and tuple(plan.parameters) != tuple(model.parameter_names):
        raise ScenarioError(f"{plan.where}: the rebuilt {plan.model_kind} model identifies other "
                            "parameters than the plan lists: give the scenario (--scenario)")
    return Problem(model, plan.sigma, plan.test_q, plan.test_wrench_world, plan.sigma_rot,
                   plan.test_position_world, unmodelled_error=plan.unmodelled_error or 0.0,
                   accuracy_floor=plan.accuracy_floor or 0.0)


__all__ = ["problem_from_plan"]
