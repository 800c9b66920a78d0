"""Floquet modes in six degrees of freedom: each mode's plane and name, and the lateral cross-checks.

* Plane: the share of the mode's energy (its eigenvector in the description's characteristic scales, an
  equivalent speed per state) in the longitudinal states (theta, u, w, q) or the lateral ones (phi, v, p, r).
  (psi too when it is periodic, with a wind); a mode of a model with servos whose energy lies in the servo
  states is an ``actuator`` mode (``servo lag``). In symmetric flight the two sets decouple exactly, so the share is 1
  to round-off; a share below
  :data:`PLANE_SHARE` is reported as ``coupled``.
* Names: longitudinal modes as in the planar analysis (phugoid, short period); lateral oscillatory: Dutch roll
  (the least damped one; further ones ``oscillatory (lateral)``); lateral real: the fastest-decaying is the roll
  subsidence, the least stable (slowest decay or growth) the spiral (with one real lateral mode: roll subsidence when its roll-rate share is
  the largest, spiral otherwise).
* Cross-checks (``verify``): the monodromy of the reduced state by central finite differences of independent
  CVODES re-integrations (its lateral multipliers against the collocation ones); the cycle-averaged linear
  lateral model (its eigenvalues, each exponent as a fraction of the flapping frequency); the decay of a
  simulated lateral disturbance per mode against its Floquet exponent; the longitudinal multipliers against the
  planar model's.
"""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca
import numpy as np

from ..core.record import Check
from ..periodic.floquet import match_nearest

__all__ = ["PLANES", "PLANE_SHARE", "mode_plane", "label_modes_6", "fd_monodromy", "lateral_checks",
           "other_controls"]

#: the periodic states of each plane
PLANES = {"longitudinal": ("theta", "u", "w", "q"), "lateral": ("phi", "psi", "v", "p", "r")}
#: below this energy share in one plane a mode is ``coupled``
PLANE_SHARE = 0.9
#: multipliers computed two independent ways must agree to this
FD_TOL = 1e-6


def _energy(mode, description) -> dict:
    scales = dict(zip(description.state_names, description.scales("states")))
    return {n: abs(complex(v) / scales[n]) ** 2 for n, v in mode.shape.items()}


def mode_plane(mode, description) -> tuple[str, float]:
    """``(plane, share)``: the plane holding the larger share of the mode's energy, and that share.

    Parameters
    ----------
    mode : Mode
        A Floquet mode of the 6-DOF periodic states.
    description : ModelDescription
        The model's description (state scales).
    """
    e = _energy(mode, description)
    total = sum(e.values()) or 1.0
    planes = dict(PLANES, actuator=tuple(n for n in e if n.endswith("_servo")))
    shares = {k: sum(e.get(n, 0.0) for n in names) / total for k, names in planes.items()}
    plane = max(shares, key=shares.get)
    return (plane if shares[plane] >= PLANE_SHARE else "coupled"), shares[plane]


def _rate(mode) -> float:
    """ln |mu| per period: negative decays, positive grows."""
    return math.log(max(abs(mode.multiplier), 1e-300))


def label_modes_6(modes, description, longitudinal_labeller) -> list:
    """Modes with their plane and name (see the module docstring).

    Parameters
    ----------
    modes : sequence of Mode
        The modes of a 6-DOF trim.
    description : ModelDescription
        The model's description.
    longitudinal_labeller : callable
        ``modes -> labelled modes`` for the longitudinal ones (the planar labels).
    """
    planes = [mode_plane(m, description) for m in modes]
    out = list(modes)
    lon = [i for i, (pl, _) in enumerate(planes) if pl == "longitudinal"]
    for i, m in zip(lon, longitudinal_labeller([modes[i] for i in lon])):
        out[i] = m
    lat = [i for i, (pl, _) in enumerate(planes) if pl == "lateral"]
    # oscillatory: the least damped first; real: the fastest-decaying first, the least stable last
    osc = sorted((i for i in lat if math.isfinite(modes[i].period_s)), key=lambda i: -_rate(modes[i]))
    real = sorted((i for i in lat if not math.isfinite(modes[i].period_s)), key=lambda i: _rate(modes[i]))
    e = {i: _energy(modes[i], description) for i in lat}
    for k, i in enumerate(osc):
        share_vr = (e[i]["v"] + e[i]["r"]) / (sum(e[i].values()) or 1.0)
        out[i] = replace(modes[i], label="Dutch roll" if k == 0 else "oscillatory (lateral)",
                         label_reason=f"lateral oscillation; sideslip and yaw-rate energy share {share_vr:.3g}")
    for k, i in enumerate(real):
        p_share = e[i]["p"] / (sum(e[i].values()) or 1.0)
        if len(real) == 1:
            name = "roll subsidence" if p_share >= max(e[i].values()) / (sum(e[i].values()) or 1.0) else "spiral"
        else:
            name = "roll subsidence" if k == 0 else "spiral" if k == len(real) - 1 else "aperiodic (lateral)"
        out[i] = replace(modes[i], label=name,
                         label_reason=f"lateral, real; ln |mu| = {_rate(modes[i]):.3g} per period, roll-rate energy "
                                      f"share {p_share:.3g}")
    for i, (pl, share) in enumerate(planes):
        out[i] = replace(out[i], plane=pl)
        if pl == "actuator":
            e_i = _energy(modes[i], description)
            top = max((n for n in e_i if n.endswith("_servo")), key=e_i.get)
            out[i] = replace(out[i], label=f"servo lag ({top[:-len('_servo')]})",
                             label_reason=f"actuator state energy share {share:.3g}")
        if pl == "coupled":
            out[i] = replace(out[i], label="coupled", label_reason=f"largest plane energy share {share:.3g} < "
                                                                   f"{PLANE_SHARE}")
    return out


def other_controls(model, trim) -> dict:
    """The trim's controls other than the tail pitch, by name (what a flight from it holds constant).

    Parameters
    ----------
    model : Model
        The model.
    trim : TrimResult
        The trim.
    """
    return {n: float(v) for n, v in zip(model.control_names, trim.u) if n != "tail_pitch"}


def fd_monodromy(model, trim, *, step: float = 1e-4, rtol: float = 1e-13, atol: float = 1e-13) -> np.ndarray:
    """Monodromy of the periodic states by central finite differences of one-period CVODES flights (BDF on the
    model's SX right-hand side: independent of the collocation and of the sensitivity equations).

    Parameters
    ----------
    model : Model
        The model.
    trim : TrimResult
        The trim (start state, controls, parameters, period).
    step : float
        Perturbation in the description's characteristic scales (m/s equivalents).
    rtol, atol : float
        CVODES tolerances.

    Returns
    -------
    ndarray (n, n)
        ``d x_per(T) / d x_per(0)`` over the periodic states.
    """
    d = model.description
    per = d.indices("states", d.periodic_states)
    scale = d.scales("states")[per]
    t, x = ca.SX.sym("t"), ca.SX.sym("x", model.nx)
    ode = model.rhs(t, x, ca.DM(trim.u), ca.DM(trim.p))
    integ = ca.integrator("fd_monodromy", "cvodes", {"x": x, "t": t, "ode": ode}, 0.0, [trim.period_s],
                          {"abstol": atol, "reltol": rtol, "max_num_steps": 1_000_000})
    cols = []
    for k, i in enumerate(per):
        h = step * scale[k]
        x0 = np.tile(trim.x0[:, None], (1, 2))
        x0[i, 0] += h
        x0[i, 1] -= h
        xf = np.array(integ(x0=x0)["xf"])
        cols.append((xf[per, 0] - xf[per, 1]) / (2 * h))
    return np.array(cols).T


def _averaged_lateral(vmesh, A_nodes, description, frequency: float) -> dict:
    names = tuple(n for n in PLANES["lateral"] if n in description.periodic_states)  # psi only with a wind
    idx = description.indices("states", names)
    A = A_nodes[vmesh.collocation_index()]
    avg = np.tensordot(vmesh.quadrature_weights(), A, axes=1)[np.ix_(idx, idx)]
    lam = np.linalg.eigvals(avg)
    w = 2 * math.pi * frequency
    return {"states": list(names), "eigenvalues": [[v.real, v.imag] for v in lam],
            "over_flapping_frequency": [[v.real / w, v.imag / w] for v in lam]}


def lateral_checks(model, trim, result, vmesh, A_nodes, *, planar=None) -> tuple[list, dict]:
    """The lateral cross-checks of a 6-DOF Floquet result: ``(checks, report)``.

    Parameters
    ----------
    model : Model6
        The model.
    trim : TrimResult
        Its trim.
    result : FloquetResult
        The collocation Floquet result (labelled modes).
    vmesh, A_nodes :
        The variational mesh and ``df/dx`` on it (the cycle average).
    planar : FloquetResult, optional
        The planar model's result at the same trim (its multipliers against the longitudinal ones).
    """
    d = model.description
    T = trim.period_s
    f = 1.0 / T
    per = d.indices("states", d.periodic_states)
    phi_fd = fd_monodromy(model, trim)
    mu_col = np.array([m.multiplier for m in result.modes])
    mu_fd = match_nearest(mu_col, np.linalg.eigvals(phi_fd))
    lateral = [k for k, m in enumerate(result.modes) if m.plane == "lateral"]
    lat_err = float(np.abs(mu_col[lateral] - mu_fd[lateral]).max()) if lateral else 0.0
    checks = [Check(name="fd_monodromy", value=lat_err, tolerance=FD_TOL,
                    description="max |mu_collocation - mu_FD| over the lateral modes; FD: central differences of "
                                "one-period CVODES flights (rtol 1e-13, step 1e-4 in scaled units)")]
    phi_col = np.asarray(result.monodromy)[np.ix_(per, per)]
    avg = _averaged_lateral(vmesh, A_nodes, d, f)
    lam_avg = np.array([complex(*v) for v in avg["eigenvalues"]])
    modes_report = []
    for k, m in enumerate(result.modes):
        entry = {"label": m.label, "plane": m.plane, "multiplier": [m.multiplier.real, m.multiplier.imag],
                 "fd_multiplier": [mu_fd[k].real, mu_fd[k].imag], "fd_difference": abs(mu_fd[k] - m.multiplier),
                 "exponent": [m.exponent.real, m.exponent.imag],
                 "exponent_over_flapping_frequency": [m.exponent.real / (2 * math.pi * f),
                                                      m.exponent.imag / (2 * math.pi * f)]}
        if m.plane == "lateral" and lam_avg.size:
            j = int(np.argmin(np.abs(lam_avg - m.exponent)))
            entry["averaged_exponent"] = [lam_avg[j].real, lam_avg[j].imag]
            entry["averaged_over_flapping_frequency"] = avg["over_flapping_frequency"][j]
        if m.growth_per_period_simulated is not None:
            entry["simulated_decay_rate_per_s"] = math.log(max(m.growth_per_period_simulated, 1e-300)) / T
            entry["floquet_decay_rate_per_s"] = m.exponent.real
        modes_report.append(entry)
    report = {"fd_monodromy_difference": float(np.abs(phi_fd - phi_col).max()), "fd_lateral_multiplier_error": lat_err,
              "averaged_lateral_model": avg, "modes": modes_report}
    if planar is not None:
        lon = [m.multiplier for m in result.modes if m.plane == "longitudinal"]
        ref = np.array([m.multiplier for m in planar.modes])
        err = float(np.abs(np.array(lon) - match_nearest(np.array(lon), ref)).max()) if lon and ref.size else 0.0
        checks.append(Check(name="planar_agreement", value=err, tolerance=1e-8,
                            description="max |mu_longitudinal(6-DOF) - mu(planar model)| at the same trim"))
        report["planar_multipliers"] = [[m.real, m.imag] for m in ref]
    return checks, report
