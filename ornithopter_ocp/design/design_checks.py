"""The checks of a design study: its exact gradients against central differences of re-solved trims, and a fresh,
independently verified trim at the design found (:mod:`~ornithopter_ocp.design.optimize`)."""

from __future__ import annotations

import numpy as np

from ..analysis.modes import floquet
from ..analysis.trim import TrimProblem

__all__ = ["LEVEL_FREE", "LEVEL_TARGETS", "abs_mults", "gradient_check", "verify_design"]

#: the level trim case: free quantities and targets
LEVEL_FREE = ("tail_pitch", "frequency")
LEVEL_TARGETS = ("mean_airspeed", "mean_climb_rate")


def abs_mults(mu) -> list:
    """Multipliers as JSON rows: ``{"multiplier": [re, im], "abs": |mu|}``.

    Parameters
    ----------
    mu : sequence of complex
        Floquet multipliers.
    """
    return [{"multiplier": [complex(m).real, complex(m).imag], "abs": abs(complex(m))} for m in mu]


def gradient_check(ev, x0, step: float = 1e-3) -> dict:
    """Exact gradients of the power and of max |mu| against central differences of re-solved trims.

    Parameters
    ----------
    ev : object
        ``ev.at(x) -> (trim, TrimSensitivity)`` at scaled design points and ``ev.vars`` (the
        :class:`~ornithopter_ocp.design.optimize.DesignVariable` of each column).
    x0 : ndarray
        Scaled design point.
    step : float
        Difference step in scaled units (``step * scale`` in SI).
    """
    _, s0 = ev.at(x0)
    rows, worst = [], 0.0
    for j, v in enumerate(ev.vars):
        e = np.zeros(len(ev.vars))
        e[j] = step
        sp, sm = ev.at(x0 + e)[1], ev.at(x0 - e)[1]
        h = 2 * step * v.scale
        fd_p, fd_mu = (sp.power - sm.power) / h, (sp.abs_multipliers[0] - sm.abs_multipliers[0]) / h
        ex_p, ex_mu = float(s0.dpower[j]), float(s0.dabs_multipliers[0, j])
        err_p = abs(ex_p - fd_p) / max(abs(fd_p), 1e-8)
        err_mu = abs(ex_mu - fd_mu) / max(abs(fd_mu), 1e-8)
        worst = max(worst, err_p, err_mu)
        rows.append({"key": v.key.key, "step_si": step * v.scale, "dpower_exact": ex_p, "dpower_fd": fd_p,
                     "dpower_rel_error": err_p, "dmax_abs_mu_exact": ex_mu, "dmax_abs_mu_fd": fd_mu,
                     "dmax_abs_mu_rel_error": err_mu})
    return {"method": "central differences of re-solved trims (warm-started Newton)", "keys": rows,
            "max_rel_error": worst}


def verify_design(model, p, *, speed, altitude, tail_pitch, alpha, bound, expected_power) -> tuple[dict, object]:
    """A fresh level trim at a design (a new :class:`TrimProblem`, cold start, CVODES-verified) and its
    Floquet analysis; returns (the verification record, the trim).

    Parameters
    ----------
    model : Model
        The design model.
    p : array_like
        Parameters of the design.
    speed : float
        Target mean airspeed [m/s].
    altitude : float
        [m].
    tail_pitch : float
        Start tail pitch [rad].
    alpha : float
        Start angle of attack [rad].
    bound : float
        The bound on every |mu|.
    expected_power : float
        The optimiser's mean power at the design [W] (the fresh trim must agree).
    """
    prob = TrimProblem(model, free=LEVEL_FREE, targets=LEVEL_TARGETS)
    r = prob.solve([speed, 0.0], p=p, tail_pitch=tail_pitch, altitude=altitude, guess_speed=speed, guess_alpha=alpha,
                   raise_on_failure=False)
    out = {"method": "new TrimProblem, cold start from the scenario's start, CVODES re-integration; Floquet "
                     "analysis of that trim", "trim_success": bool(r.success), "trim_status": r.record.describe()}
    if not r.success:
        return dict(out, success=False, reason=f"fresh trim failed: {r.record.describe()}"), r
    fl = floquet(model, r)
    mu = fl.multipliers[fl.trivial:]
    dp = abs(r.means["power"] - expected_power) / abs(expected_power)
    out.update(power_W=r.means["power"], power_rel_difference=dp, tail_pitch_rad=r.tail_pitch,
               frequency_hz=1.0 / r.period_s, mean_airspeed_mps=r.means["airspeed"],
               mean_climb_rate_mps=r.means["climb_rate"], periodicity_residual=r.periodicity_residual,
               mesh_intervals=r.mesh.intervals, floquet_success=bool(fl.success), multipliers=abs_mults(mu),
               max_abs_multiplier=fl.max_abs_multiplier, modes=[m.to_json() for m in fl.modes])
    fails = []
    if not fl.success:
        fails.append(f"Floquet checks failed: {fl.record.describe()}")
    if not fl.max_abs_multiplier <= bound + 1e-9:
        fails.append(f"max |mu| {fl.max_abs_multiplier:.6g} > {bound:g}")
    if dp > 1e-5:
        fails.append(f"fresh power {r.means['power']:.6g} W differs from the optimiser's {expected_power:.6g} W "
                     f"by {dp:.2e} (another trim branch?)")
    return dict(out, success=not fails, reason="; ".join(fails) or "verified"), r
