"""``DIR/simulation.json`` (``"format": "robocal.simulation/1"``) and the printed table.

Keys (SI units: m)::

    format                    "robocal.simulation/1"
    robocal_version           version that wrote it
    plan                      the plan file simulated (as given), or null
    model                     geometric | elastostatic | combined
    quantile                  the level of the quantile errors (0.95)
    trials, seed, repeats     what was run
    sources                   [{name, settings {size: value, SI}}] the error sources
    unmodelled_error,         m, the plan's terms the prediction includes (robocal.unmodelled_error);
      accuracy_floor          only when either is > 0 (without them the file is as before)
    predicted_rms_error       m, one per test pose: the plan's sqrt(eta_j)
    predicted_noise_rms_error, predicted_unmodelled_rms_error
                              m, one per test pose: its parts from the tracker's noise and from
                              what the model cannot express (in quadrature); only with the terms
    empirical_rms_error       m, one per test pose: sqrt(mean over trials of |error|^2)
    empirical_rms_stderr      m, one per test pose: Monte-Carlo standard error of the above
    predicted_quantile_error  m, one per test pose: quantile of |error| for the predicted Gaussian
    empirical_quantile_error  m, one per test pose: sample quantile of |error| over the trials
    before_rms_error          m, one per test pose: the nominal robot (before calibration)
    before_quantile_error     m, one per test pose
    summary                   {max_predicted_rms_error, max_empirical_rms_error,
                               max_predicted_quantile_error, max_empirical_quantile_error,
                               max_before_rms_error (m), rms_ratio_max, rms_ratio_mean,
                               noise_ratio_mean}
    warnings                  what the model does not express (sentences)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._version import __version__
from ..files import write_atomic
from .virtual import SimulationResult

SIMULATION_FORMAT = "robocal.simulation/1"


def _floats(a) -> list:
    return np.asarray(a, dtype=float).tolist()


def simulation_to_dict(result: SimulationResult, plan: str | None = None) -> dict:
    """The JSON-ready dictionary of a :class:`SimulationResult`."""
    r = result
    data = {
        "format": SIMULATION_FORMAT,
        "robocal_version": __version__,
        "plan": plan,
        "model": r.model_kind,
        "quantile": r.quantile,
        "trials": r.trials,
        "seed": r.seed,
        "repeats": r.repeats,
        "sources": [{"name": n, "settings": dict(s)} for n, s in r.sources],
        "predicted_rms_error": _floats(r.predicted_rms_error),
        "empirical_rms_error": _floats(r.empirical_rms_error),
        "empirical_rms_stderr": _floats(r.empirical_rms_stderr),
        "predicted_quantile_error": _floats(r.predicted_quantile_error),
        "empirical_quantile_error": _floats(r.empirical_quantile_error),
        "before_rms_error": _floats(r.before_rms_error),
        "before_quantile_error": _floats(r.before_quantile_error),
        "summary": {
            "max_predicted_rms_error": float(r.predicted_rms_error.max()),
            "max_empirical_rms_error": float(r.empirical_rms_error.max()),
            "max_predicted_quantile_error": float(r.predicted_quantile_error.max()),
            "max_empirical_quantile_error": float(r.empirical_quantile_error.max()),
            "max_before_rms_error": float(r.before_rms_error.max()),
            "rms_ratio_max": float(r.rms_ratio.max()),
            "rms_ratio_mean": float(r.rms_ratio.mean()),
            "noise_ratio_mean": float(r.noise_ratio.mean()),
        },
        "warnings": list(r.warnings),
    }
    if r.unmodelled_error or r.accuracy_floor:  # plans without them: the same file as before
        out = {}
        for key, value in data.items():
            out[key] = value
            if key == "sources":
                out["unmodelled_error"] = float(r.unmodelled_error)
                out["accuracy_floor"] = float(r.accuracy_floor)
            elif key == "predicted_rms_error":
                out["predicted_noise_rms_error"] = _floats(r.predicted_noise_rms_error)
                out["predicted_unmodelled_rms_error"] = _floats(r.predicted_unmodelled_rms_error)
        data = out
    return data


def write_simulation(result: SimulationResult, path: str | Path, plan: str | None = None) -> dict:
    """Write ``simulation.json`` atomically (the plan file's layout); returns the dictionary."""
    from ..plan_file import dumps_plan

    data = simulation_to_dict(result, plan)
    write_atomic(path, dumps_plan(data))
    return data


def simulation_table(result: SimulationResult) -> str:
    """The printed summary: worst test poses, predicted against empirical, mm."""
    r = result
    pct = f"{r.quantile:.0%}"
    lines = [f"virtual calibration: {r.trials} true robots ({r.model_kind} model; sources "
             + ", ".join(n for n, _ in r.sources) + f"), seed {r.seed}",
             f"{'':<22}{'predicted':>11}{'empirical':>11}{'ratio':>8}",
             ]
    worst = int(np.argmax(r.predicted_rms_error))
    emp_worst = int(np.argmax(r.empirical_rms_error))

    def row(label, pred, emp):
        ratio = emp / pred if pred > 0 else float("nan")
        return f"{label:<22}{pred * 1e3:>11.4f}{emp * 1e3:>11.4f}{ratio:>8.3f}"

    lines.append(row("max RMS error [mm]", r.predicted_rms_error.max(),
                     r.empirical_rms_error.max()))
    lines.append(row(f"max {pct} error [mm]", r.predicted_quantile_error.max(),
                     r.empirical_quantile_error.max()))
    lines.append(row(f"RMS at pose {worst} [mm]", r.predicted_rms_error[worst],
                     r.empirical_rms_error[worst]))
    stderr = float(np.mean(r.empirical_rms_stderr / r.empirical_rms_error))
    lines.append(f"empirical / predicted RMS over the {len(r.rms_ratio)} test poses: "
                 f"{r.rms_ratio.min():.3f}-{r.rms_ratio.max():.3f} (mean {r.rms_ratio.mean():.3f};"
                 f" Monte-Carlo standard error ~{stderr:.1%})")
    lines.append(f"before calibration (nominal robot, tracker-registered): max RMS "
                 f"{r.before_rms_error.max() * 1e3:.4f} mm, max {pct} "
                 f"{r.before_quantile_error.max() * 1e3:.4f} mm (worst empirical pose "
                 f"{emp_worst})")
    lines.append(f"fit residual / sigma: mean {r.noise_ratio.mean():.3f}")
    lines.append(error_terms_line(r))
    for w in r.warnings:
        lines.append(f"warning: {w}")
    return "\n".join(lines)


def error_terms_line(result: SimulationResult) -> str:
    """What the prediction assumes the model cannot express (stated even when nothing)."""
    r = result
    u, f = r.unmodelled_error, r.accuracy_floor
    line = (f"predicted with unmodelled_error = {u * 1e3:.4g} mm per coordinate, accuracy_floor = "
            f"{f * 1e3:.4g} mm")
    if not (u or f):
        return line + " (the tracker's noise only)"
    j = int(np.argmax(r.predicted_rms_error))
    return (line + f"; at pose {j}: noise {r.predicted_noise_rms_error[j] * 1e3:.4f} mm (+) "
            f"unmodelled {r.predicted_unmodelled_rms_error[j] * 1e3:.4f} mm")


__all__ = ["SIMULATION_FORMAT", "error_terms_line", "simulation_table", "simulation_to_dict",
           "write_simulation"]
