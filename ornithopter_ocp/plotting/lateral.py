"""Figures of six-degree-of-freedom results: the lateral mode shapes, a lateral flight, the turn branch."""

from __future__ import annotations

import cmath
import math

import numpy as np

from .common import plt, with_cycle_mean

__all__ = ["plot_lateral_modes", "plot_lateral_flight", "plot_turn_branch", "plot_six_dof_gusts"]

#: the lateral states of a mode shape, with the characteristic scale used to compare them
_LATERAL = ("phi", "v", "p", "r")


def _scaled(mode, result) -> np.ndarray:
    """The mode's lateral components in characteristic scales (equivalent speeds: U dphi, dv, l dp, l dr)."""
    scales = result.extras.get("state_scales", {})
    return np.array([complex(mode.shape[n]) / scales.get(n, 1.0) for n in _LATERAL])


def plot_lateral_modes(result, axes=None):
    """Lateral mode shapes: for each lateral mode, the magnitude of (phi, v, p, r) in characteristic scales
    (normalised to the largest, one shared 0-1 scale) and each component's phase relative to the roll angle.

    Parameters
    ----------
    result : FloquetResult
        A 6-DOF Floquet result (modes labelled with their plane).
    axes : sequence of Axes, optional
        One per lateral mode.

    Returns
    -------
    matplotlib.figure.Figure
    """
    modes = [m for m in result.modes if m.plane == "lateral"]
    n = max(1, len(modes))
    if axes is None:
        fig, axes = plt().subplots(1, n, figsize=(3.6 * n, 3.6), sharey=True, squeeze=False, layout="constrained")
        axes = axes[0]
    fig = axes[0].figure
    x = np.arange(len(_LATERAL))
    for ax, m in zip(axes, modes):
        c = _scaled(m, result)
        mag = np.abs(c) / max(np.abs(c).max(), 1e-300)
        ref = c[0] if abs(c[0]) > 1e-9 * np.abs(c).max() else c[int(np.argmax(np.abs(c)))]
        phase = [math.degrees(cmath.phase(v / ref)) if abs(v) > 1e-12 else 0.0 for v in c]
        ax.bar(x, mag, 0.6, color="tab:blue")
        for xi, (h, ph) in enumerate(zip(mag, phase)):
            ax.text(xi, h + 0.03, f"{round(ph) + 0:+d} deg", ha="center", fontsize=7)  # (a zero has no sign)
        per = f"period {m.period_s:.3f} s" if math.isfinite(m.period_s) else "real"
        t2 = (f"half in {m.time_to_half_s:.3g} s" if m.time_to_half_s else
              f"doubles in {m.time_to_double_s:.3g} s" if m.time_to_double_s else "")
        ax.set_title(f"{m.label}\n|mu| = {abs(m.multiplier):.4g}, {per}, {t2}", fontsize=8)
        ax.set_xticks(x)
        ax.set_xticklabels(["U dphi", "dv", "l dp", "l dr"])
        ax.set_ylim(0, 1.2)
        ax.grid(alpha=0.3, axis="y")
    axes[0].set_ylabel("magnitude, characteristic scales [-]")
    fig.suptitle("lateral Floquet modes (phase relative to the roll angle)", fontsize=9)
    return fig


def plot_lateral_flight(result, axes=None):
    """A 6-DOF flight's lateral motion: the ground track (x_E, y_E) and bank, sideslip and heading against time.

    Parameters
    ----------
    result : SimulationResult
        A flight of the 6-DOF model.
    axes : sequence of 4 Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    if axes is None:
        fig, axes = plt().subplots(2, 2, figsize=(10.0, 6.4))
        axes = axes.ravel()
    fig = axes[0].figure
    names = list(result.state_names)
    x = result.x
    axes[0].plot(x[:, names.index("y_E")], x[:, names.index("x_E")], lw=0.9)
    axes[0].set_xlabel("y_E, right [m]")
    axes[0].set_ylabel("x_E, forward [m]")
    axes[0].set_title("ground track", fontsize=9)
    for ax, y, lab in ((axes[1], np.degrees(x[:, names.index("phi")]), "bank phi [deg]"),
                       (axes[2], np.degrees(result.outputs["sideslip"]), "sideslip [deg]"),
                       (axes[3], np.degrees(x[:, names.index("psi")]), "heading psi [deg]")):
        ax.plot(result.t, y, lw=0.8)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(lab)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def plot_turn_branch(branch, axes=None):
    """The turn branch: bank angle, flapping frequency and the largest |multiplier| per wingbeat against the turn
    rate, with the tightest turn marked (and why the family ends there).

    Parameters
    ----------
    branch : TurnBranch
        From :func:`ornithopter_ocp.analysis.turn.turn_branch`.
    axes : sequence of 3 Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    if axes is None:
        fig, axes = plt().subplots(3, 1, figsize=(6.4, 7.6), sharex=True)
    fig = axes[0].figure
    pts = list(branch.points)
    rate = np.degrees([p["turn_rate_rad_s"] for p in pts])
    stable = np.array([p["stable"] for p in pts])
    for ax, y, lab in ((axes[0], np.degrees([p["bank_rad"] for p in pts]), "mean bank [deg]"),
                       (axes[1], [p["frequency_hz"] for p in pts], "flapping frequency [Hz]"),
                       (axes[2], [p["max_abs_multiplier"] for p in pts], "max |mu| per wingbeat [-]")):
        y = np.asarray(y, float)
        ax.plot(rate, y, "-", color="0.6", lw=0.8)
        ax.plot(rate[stable], y[stable], "o", ms=4, color="tab:blue", label="stable")
        ax.plot(rate[~stable], y[~stable], "o", ms=4, mfc="none", color="tab:red", label="unstable")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axes[2].axhline(1.0, color="k", lw=0.8, ls=":")
    t = branch.tightest
    if t.get("rate_hi_rad_s") is not None:
        why = f"{t['bound']} reaches its bound" if t.get("bound") else "no trim beyond (fold)" \
            if t["reason"] == "fold" else "end of the range"
        for ax in axes:
            ax.axvspan(math.degrees(t["rate_lo_rad_s"]), math.degrees(t["rate_hi_rad_s"]), color="tab:orange",
                       alpha=0.4, label=f"tightest turn ({why})" if ax is axes[0] else None)
    axes[0].legend(fontsize=7, loc="best")
    axes[0].set_title(f"steady level turns at {branch.speed_mps:g} m/s (coordinated)", fontsize=9)
    axes[2].set_xlabel("turn rate [deg/s]")
    return fig


def plot_six_dof_gusts(data, axes=None):
    """The 6-DOF law's gust responses: altitude, bank and sideslip deviation from the trim orbit, open loop against
    closed loop, for the vertical and the side gust (one column each; shared rows and scales); the altitude as flown
    (thin) under its wingbeat mean (bold).

    Parameters
    ----------
    data : dict
        The JSON of a :class:`~ornithopter_ocp.control.stabilize.six_dof.SixDofStabilization` (its ``flights``).
    axes : 3 x 2 array of Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    if axes is None:
        fig, axes = plt().subplots(3, 2, figsize=(10.0, 7.4), sharex=True, sharey="row")
    fig = axes[0][0].figure
    rows = (("z_E", "altitude deviation [m]", lambda x: -x), ("phi", "bank deviation [deg]", np.degrees),
            ("v", "side velocity [m/s]", lambda x: x))
    names = list(data["state_names"])
    law_t = np.asarray(data.get("law", {}).get("t_s", ()), float)
    period = float(law_t[-1] - law_t[0]) if law_t.size > 1 else None  # the periodic law's nodes span a wingbeat
    for col, gust in enumerate(("vertical", "side")):
        # the colours of the 3-DOF gust figure (stabilize_gust.png): open loop red, closed loop blue
        for mode, style, color in (("open", "--", "tab:red"), ("closed", "-", "tab:blue")):
            f = data["flights"][f"{gust}_{mode}"]
            t, x = np.asarray(f["t_s"]), np.asarray(f["x"])
            for r, (name, lab, conv) in enumerate(rows):
                i = names.index(name)
                y = conv(x[:, i] - x[0, i])
                if name == "z_E":  # the altitude swings within the wingbeat: its mean shows the trend
                    with_cycle_mean(axes[r][col], t, y, period, color, f"{mode} loop", ls=style)
                else:
                    axes[r][col].plot(t, y, style, color=color, lw=0.9, label=f"{mode} loop")
                axes[r][col].grid(alpha=0.3)
        axes[0][col].set_title(f"{gust} gust, 1-cosine" + (" (altitude: thin as flown, bold its wingbeat mean)"
                                                            if col == 0 else ""), fontsize=9)
        axes[2][col].set_xlabel("time [s]")
    for r, (_, lab, _) in enumerate(rows):
        axes[r][0].set_ylabel(lab)
    axes[0][0].legend(fontsize=8)
    axes[2][1].legend(fontsize=8)
    fig.tight_layout()
    return fig
