"""The identification report: ``calibrated/report.json`` and the table printed for people.

``report.json`` (``"format": "robocal.identification/1"``; SI units: m, rad, rad/(N·m), m/N)::

    before, after, cross_validated   {rms, max}: 3-D distance per measured point, m (the
                      nominal model with only the tracker frame and tool points fitted; the
                      identified model; leave-one-experiment-out, each experiment predicted by a
                      fit without it). cross_validated is null when not run.
    parameters        [{name, value, std, unit}] identified parameters (compliances absolute,
                      geometric errors from nominal; tool offsets in the tool frame)
    poorly_determined names of the parameters whose std exceeds |value|
    dropped_parameters [{name, reason}] parameters fixed at nominal
    correlations      [{a, b, correlation}] the 10 strongest pairs (tracker frame coordinates
                      tracker<id>.tx ... rz included), strongest first
    outliers          [{experiment, target, repeat, residual (m), reason, line}]
    tracker_frames    [{id, xyz (m), rpy (rad, URDF), std ([tx, ty, tz, rx, ry, rz], m, rad)}]:
                      each station's frame in the robot base frame (p_world = R p_tracker + xyz)
    pivot             [x, y, z] m, world: the distance sensor's identified pivot (else null)
    tool_points       identified tool points, m, tool frame
    noise_ratio       residual std / sigma; chi_square {value, dof, p_value} its test
    repeatability     {std (m, per coordinate), groups} of repeated measurements, or null
    unmodelled_error  {value, std} m per coordinate: residual scatter above the tracker's
                      repeatability; accuracy_floor {value, std} m: held-out error left after
                      propagation (null without cross-validation); both for poses spread over
                      the joint ranges, std the scatter of a mean over the experiments;
                      unmodelled_significant: the data show errors the model does not have
                      (robocal.identification.unmodelled); joint_error_floor {value (m),
                      terms [names]}: the floor's share from joint errors of known form fitted
                      to the residuals (robocal.identification.joint_errors), or null
    predicted         {rms_error (m, per test pose), max_rms_error (m), covariance (3x3 m^2 per
                      test pose)} at the scenario's test poses with the identified parameters'
                      covariance plus the accuracy floor (as in a plan file); noise_rms_error,
                      unmodelled_rms_error (m per test pose): its parts in quadrature, from the
                      tracker's noise and from what the model cannot express (its propagation
                      through this fit, and the floor); quantile (0.95), quantile_error (m per
                      test pose: the radius the error stays within with that probability),
                      max_quantile_error (m)
    robot, model, measurement, sigma, sigma_rot, robust, measurements {file, points, experiments,
    stations, rows}
"""

from __future__ import annotations

import numpy as np

from .._version import __version__
from .frame_fit import transform_to_xyz_rpy
from .identify import Identification

REPORT_FORMAT = "robocal.identification/1"


def _floats(a) -> list:
    return np.asarray(a, dtype=float).tolist()


def _stats(s) -> dict | None:
    return None if s is None else {"rms": s.rms, "max": s.max}


def poorly_determined(ident: Identification) -> list[str]:
    """Parameters whose standard deviation exceeds their |value|."""
    return [p.name for p in ident.parameters if p.std > abs(p.value)]


def report_dict(ident: Identification, robot_source: str, measurements_file: str = "",
                robust: bool = False) -> dict:
    """The JSON-ready report of an identification (keys in the module docstring)."""
    model, table = ident.model, ident.table
    robot = model.robot
    frames = []
    for sid, M, std in zip(ident.stations, ident.frames, ident.frame_std):
        xyz, rpy = transform_to_xyz_rpy(M)
        frames.append({"id": sid, "xyz": xyz, "rpy": rpy, "std": _floats(std)})
    rows = {"position": 3, "pose": 6, "distance": 1}[table.kind] * len(table)
    predicted = None
    if ident.predicted_rms_error is not None:
        from ..quantile import error_norm_quantile

        quantile_error = np.atleast_1d(error_norm_quantile(ident.predicted_covariance, 0.95))
        predicted = {"rms_error": _floats(ident.predicted_rms_error),
                     "max_rms_error": float(ident.predicted_rms_error.max()),
                     "noise_rms_error": _floats(ident.predicted_noise_rms_error),
                     "unmodelled_rms_error": _floats(ident.predicted_unmodelled_rms_error),
                     "covariance": _floats(ident.predicted_covariance),
                     "quantile": 0.95, "quantile_error": _floats(quantile_error),
                     "max_quantile_error": float(quantile_error.max())}
    pivot = getattr(ident.applied.measurement, "pivot_world", None)
    rep = ident.repeatability
    return {
        "format": REPORT_FORMAT,
        "robocal_version": __version__,
        "robot": {"source": robot_source, "tool_frame": robot.tool_frame,
                  "joint_names": list(robot.joint_names)},
        "model": model.kind,
        "measurement": table.kind,
        "sigma": ident.sigma,
        "sigma_rot": ident.sigma_rot,
        "robust": bool(robust),
        "measurements": {"file": measurements_file, "points": len(table),
                         "experiments": len(table.experiments), "stations": len(table.stations),
                         "rows": rows},
        "before": _stats(ident.before),
        "after": _stats(ident.after),
        "cross_validated": _stats(ident.cross_validated),
        "parameters": [{"name": p.name, "value": p.value, "std": p.std, "unit": p.unit}
                       for p in ident.parameters],
        "poorly_determined": poorly_determined(ident),
        "dropped_parameters": [{"name": d.name, "reason": d.reason} for d in ident.dropped],
        "correlations": [{"a": a, "b": b, "correlation": c} for a, b, c in ident.correlations],
        "outliers": [{"experiment": o.experiment, "target": o.target, "repeat": o.repeat,
                      "residual": o.residual, "reason": o.reason, "line": o.line}
                     for o in ident.outliers],
        "tracker_frames": frames,
        "pivot": None if pivot is None else [float(x) for x in pivot],
        "tool_points": _floats(ident.tool_points),
        "noise_ratio": ident.noise_ratio,
        "chi_square": {"value": ident.chi_square, "dof": ident.dof, "p_value": ident.p_value},
        "repeatability": None if rep is None else {"std": rep[0], "groups": rep[1]},
        "predicted": predicted,
        **unmodelled_keys(ident),
    }


def unmodelled_keys(ident: Identification) -> dict:
    """``unmodelled_error`` and ``accuracy_floor`` ({value, std} m; accuracy_floor null without
    cross-validation), ``unmodelled_significant`` and ``joint_error_floor`` (:mod:`.unmodelled`)."""
    est = ident.unmodelled
    if est is None:
        return {}
    floor = (None if est.accuracy_floor is None else
             {"value": est.accuracy_floor, "std": est.accuracy_floor_std})
    joint = (None if est.joint_error_floor is None else
             {"value": est.joint_error_floor, "terms": list(est.joint_error_terms)})
    return {"unmodelled_error": {"value": est.unmodelled_error, "std": est.unmodelled_error_std},
            "accuracy_floor": floor, "unmodelled_significant": est.significant,
            "joint_error_floor": joint}


def _value(x: float, unit: str) -> str:
    """A parameter value for people: mm, mrad, or the SI unit."""
    if unit == "m":
        return f"{x * 1e3:+.4f} mm"
    if unit == "rad":
        return f"{x * 1e3:+.4f} mrad"
    return f"{x:+.4e} {unit}"


def format_report(ident: Identification, robot_source: str) -> str:
    """The printed summary of an identification."""
    model, table = ident.model, ident.table

    def mm(x: float) -> str:
        return f"{x * 1e3:9.4f}"

    lines = [
        f"robot {model.robot.name} ({robot_source}), {model.kind} calibration, {table.kind} "
        f"measurement, sigma = {ident.sigma * 1e3:g} mm",
        f"{len(table)} measured points from {len(table.experiments)} experiments, "
        f"{len(table.stations)} tracker station(s); {len(ident.parameters)} parameters identified"
        + (f", {len(ident.dropped)} fixed at nominal" if ident.dropped else ""),
        "",
        "residual per point [mm]       RMS       max",
        f"  before (nominal model)  {mm(ident.before.rms)} {mm(ident.before.max)}",
        f"  after (identified)      {mm(ident.after.rms)} {mm(ident.after.max)}",
    ]
    if ident.cross_validated is not None:
        cv = ident.cross_validated
        lines.append(f"  cross-validated         {mm(cv.rms)} {mm(cv.max)}   (leave one "
                     "experiment out)")
    verdict = ("consistent with the scenario's sigma" if 1e-3 < ident.p_value < 1 - 1e-3 else
               "the data are noisier than the scenario assumed (or the model misses an error)"
               if ident.noise_ratio > 1 else "the data are less noisy than the scenario assumed")
    lines += ["", f"noise: residual std / sigma = {ident.noise_ratio:.3f} (chi-square "
              f"{ident.chi_square:.1f} on {ident.dof} dof, p = {ident.p_value:.3g}): {verdict}"]
    if ident.unmodelled is not None:
        from .unmodelled import describe_estimate

        lines += describe_estimate(ident.unmodelled)
    if ident.repeatability is not None:
        std, groups = ident.repeatability
        lines.append(f"measured repeatability: {std * 1e3:.4f} mm per coordinate (1 sigma, "
                     f"{groups} repeated targets)")
    for sid, M, std in zip(ident.stations, ident.frames, ident.frame_std):
        xyz, rpy = transform_to_xyz_rpy(M)
        lines.append(f"tracker station {sid} in the robot base: xyz = "
                     f"[{', '.join(f'{x:.6f}' for x in xyz)}] m, rpy = "
                     f"[{', '.join(f'{x:.6f}' for x in rpy)}] rad (std "
                     f"{np.max(std[:3]) * 1e3:.4f} mm, {np.max(std[3:]) * 1e3:.4f} mrad)")
    pivot = getattr(ident.applied.measurement, "pivot_world", None)
    if pivot is not None:
        lines.append(f"pivot (world): [{', '.join(f'{x:.6f}' for x in pivot)}] m")
    lines += ["", "identified parameters (value +- std):"]
    width = max((len(p.name) for p in ident.parameters), default=10)
    for p in ident.parameters:
        flag = "   std > |value|" if p.std > abs(p.value) else ""
        lines.append(f"  {p.name:<{width}}  {_value(p.value, p.unit):>24} +- "
                     f"{_value(p.std, p.unit).lstrip('+'):>22}{flag}")
    weak = poorly_determined(ident)
    if weak:
        lines.append(f"warning: {len(weak)} parameter(s) have a std larger than their value "
                     "(not significantly different from nominal): " + ", ".join(weak))
    if ident.correlations:
        lines.append("strongest correlations: " + "; ".join(
            f"{a} / {b} {c:+.3f}" for a, b, c in ident.correlations[:4]))
    bad = [p.name for p in ident.parameters if p.unit in ("rad/(N·m)", "m/N") and p.value <= 0]
    if bad:
        lines.append("warning: compliance(s) identified <= 0 (not determined by these data; "
                     "robot.toml keeps the nominal value): " + ", ".join(bad))
    reasons: dict[str, list[str]] = {}
    for d in ident.dropped:
        reasons.setdefault(d.reason, []).append(d.name)
    for reason, names in reasons.items():
        lines.append(f"fixed at nominal: {', '.join(names)}: {reason}")
    if ident.outliers:
        lines.append("")
        lines.append(f"{len(ident.outliers)} suspicious point(s):")
        for o in ident.outliers:
            where = f" (line {o.line})" if o.line else ""
            lines.append(f"  experiment {o.experiment}, repeat {o.repeat}, target {o.target}"
                         f"{where}: {o.reason}")
    else:
        lines.append("no outliers")
    if ident.predicted_rms_error is not None:
        r = ident.predicted_rms_error
        j = int(np.argmax(r))
        lines += ["", f"predicted RMS position error at the {len(r)} test pose(s) with the "
                  f"identified model: max {r.max() * 1e3:.4f} mm, mean {r.mean() * 1e3:.4f} mm",
                  f"  at the worst pose: noise {ident.predicted_noise_rms_error[j] * 1e3:.4f} mm "
                  f"(+) unmodelled {ident.predicted_unmodelled_rms_error[j] * 1e3:.4f} mm, in "
                  "quadrature (the unmodelled part: the error the model cannot express, "
                  "through the fit and as the accuracy floor)"]
        from ..quantile import error_norm_quantile

        qe = np.atleast_1d(error_norm_quantile(ident.predicted_covariance, 0.95))
        lines.append(f"95% of the position errors within: max {qe.max() * 1e3:.4f} mm, mean "
                     f"{qe.mean() * 1e3:.4f} mm (quantile of the predicted Gaussian error)")
    return "\n".join(lines)


__all__ = ["REPORT_FORMAT", "format_report", "poorly_determined", "report_dict"]
