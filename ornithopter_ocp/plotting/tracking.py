"""Figure of a tracked manoeuvre: each case's altitude deviation from the plan and the tail rate asked of the
servo, for one controller (the time-varying LQR or the predictive controller)."""

from __future__ import annotations

import numpy as np

from .common import plt

__all__ = ["plot_tracking"]


def _data(result) -> dict:
    return result.to_json(histories=True) if hasattr(result, "to_json") else result


def plot_tracking(result, ax=None):
    """Altitude minus the planned altitude [m] and commanded tail rate [rad/s] over time, one line per case,
    with the servo's rate limit (the legends outside the panels, off the lines).

    Parameters
    ----------
    result : ControllerTracking or its JSON (with ``flights``)
    ax : array of two Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    d = _data(result)
    if ax is None:
        fig, ax = plt().subplots(2, 1, figsize=(9.0, 6.4), sharex=True, layout="constrained")
    else:
        fig = ax[0].figure
    tau = None
    for f in d.get("flights", []):
        t = np.asarray(f["t_s"], float)
        dev = np.asarray(f["altitude_m"], float) - np.asarray(f["altitude_reference_m"], float)
        ax[0].plot(t, dev, lw=1.0, label=f["case"])
        rate = np.abs(np.asarray(f["tail_command_rad"], float) - np.asarray(f["tail_deflection_rad"], float))
        tau = d.get("servo_time_constant_s", tau)
        if tau:
            ax[1].plot(t, rate / tau, lw=0.7)  # the colours of the panel above
    ax[0].axhline(0.0, color="0.6", lw=0.7)
    ax[0].set_ylabel("altitude - plan [m]")
    name = {"lqr": "time-varying LQR", "mpc": "predictive control"}.get(d.get("controller"), d.get("controller"))
    median = d.get("solve_time_s", {}).get("median")  # (a wall time: not in the result file)
    ax[0].set_title(f"{name}: the plan tracked under model error and a gust"
                    + (f" (update median {1e3 * median:.2g} ms)" if median is not None else ""), fontsize=10)
    outside = {"fontsize": 8, "loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0}
    ax[0].legend(title="case", title_fontsize=8, **outside)
    ax[0].grid(alpha=0.3)
    ax[1].axhline(d["rate_limit_rad_s"], color="k", ls="--", lw=1.0, label="servo rate limit")
    ax[1].set_ylabel("tail rate asked |u - s| / tau [rad/s]")
    ax[1].set_title("the rate each case asks of the tail servo (colours as above)", fontsize=9)
    ax[1].set_xlabel("time [s]")
    ax[1].set_yscale("symlog", linthresh=0.1)
    ax[1].legend(**outside)
    ax[1].grid(alpha=0.3)
    if ax[0].figure.get_layout_engine() is None:
        fig.tight_layout()
    return fig
