"""The picture of a virtual calibration (PNG): the error distribution and the errors along the path.

Left: histogram of the error norm (mm) after calibration at the test pose with the largest
predicted RMS error, over the trials, with the predicted distribution's density (the derivative
of :func:`robocal.quantile.error_norm_cdf`) and the predicted and empirical quantiles. Right:
predicted and empirical RMS and quantile errors at each test pose (mm, against the test pose
index), the Monte-Carlo band of the empirical RMS (+-2 standard errors), and the error before
calibration on a second axis. matplotlib is imported here only.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ..files import write_atomic
from .virtual import SimulationResult


def plot_simulation(result: SimulationResult, path: str | Path, covariance=None,
                    title: str | None = None) -> Path:
    """Draw the figure and write it as PNG to ``path`` (atomically).

    Args:
        result: a :class:`SimulationResult`.
        covariance: the predicted covariances (s, 3, 3), m^2, for the density curve (default:
            the result's ``predicted_covariance``; None there too: no curve).
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    from ..quantile import error_norm_cdf

    r = result
    if covariance is None:
        covariance = r.predicted_covariance
    fig = Figure(figsize=(11, 4.8), dpi=110)
    ax1, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1, 1.5]})
    j = int(np.argmax(r.predicted_rms_error))
    e = r.error_norm[:, j] * 1e3
    ax1.hist(e, bins=max(10, min(60, r.trials // 5)), density=True, color="#9ecae1",
             edgecolor="#4a7fb0", label=f"{r.trials} trials")
    if covariance is not None:
        C = np.asarray(covariance)[j]
        x = np.linspace(0.0, max(e.max(), r.predicted_quantile_error[j] * 1e3) * 1.15, 120)
        cdf = np.array([error_norm_cdf(v * 1e-3, C) for v in x])
        ax1.plot(0.5 * (x[1:] + x[:-1]), np.diff(cdf) / np.diff(x), color="k", lw=1.2,
                 label="predicted density")
    pct = f"{r.quantile:.0%}"
    ax1.axvline(r.predicted_quantile_error[j] * 1e3, color="k", ls="--",
                label=f"predicted {pct}")
    ax1.axvline(r.empirical_quantile_error[j] * 1e3, color="#d62728", ls=":",
                label=f"empirical {pct}")
    ax1.set_xlabel("position error after calibration [mm]")
    ax1.set_ylabel("density [1/mm]")
    ax1.set_title(f"test pose {j} (largest predicted RMS)", fontsize=9)
    ax1.legend(fontsize=7)
    idx = np.arange(len(r.predicted_rms_error))
    ax2.plot(idx, r.predicted_rms_error * 1e3, "k-", lw=1.2, marker="_", ms=10,
             label="predicted RMS")
    ax2.plot(idx, r.empirical_rms_error * 1e3, "o", ms=3, color="#1f77b4", label="empirical RMS")
    band = 2 * r.empirical_rms_stderr * 1e3
    ax2.fill_between(idx, r.empirical_rms_error * 1e3 - band, r.empirical_rms_error * 1e3 + band,
                     color="#1f77b4", alpha=0.15, lw=0)
    ax2.plot(idx, r.predicted_quantile_error * 1e3, "k--", lw=1.0, marker="_", ms=10,
             label=f"predicted {pct}")
    ax2.plot(idx, r.empirical_quantile_error * 1e3, "s", ms=3, color="#d62728",
             label=f"empirical {pct}")
    ax2.set_xlabel("test pose")
    ax2.set_ylabel("after calibration [mm]")
    ax2.set_ylim(bottom=0)
    right = ax2.twinx()
    right.plot(idx, r.before_rms_error * 1e3, color="#999999", lw=0.8, marker="x", ms=4,
               label="before (RMS)")
    right.set_ylabel("before calibration, RMS [mm]", color="#777777")
    right.set_ylim(bottom=0)
    lines = ax2.get_legend_handles_labels()
    more = right.get_legend_handles_labels()
    ax2.legend(lines[0] + more[0], lines[1] + more[1], fontsize=7, loc="upper center",
               bbox_to_anchor=(0.5, -0.16), ncol=3)
    fig.suptitle(title or f"virtual calibration, {r.model_kind} model, {r.trials} true robots",
                 fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return write_atomic(path, buf.getvalue())


__all__ = ["plot_simulation"]
