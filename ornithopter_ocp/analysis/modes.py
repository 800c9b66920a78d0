"""Floquet modes of a vehicle trim: the generic analysis plus the vehicle's labels and cross-checks.

* Labels: among oscillatory modes, one whose eigenvector has ``|du/U| > |dw/U|`` is a speed/attitude
  exchange (phugoid), otherwise an angle-of-attack/pitch-rate mode (short period); real modes are
  aperiodic (the labels do not apply). The slowest phugoid-like and the fastest short-period-like
  modes keep the names; further ones are called ``oscillatory (...-like)``.
* Branch: from the eigenfunction's harmonic content (:mod:`~ornithopter_ocp.periodic.harmonics`); with
  ``verify`` cross-checked by a continuation of the exponents from zero flapping amplitude (where the
  orbit is an equilibrium of a time-invariant system) and flagged ``branch_ambiguous`` when the two
  disagree.
* Growth check (``verify``): the trim perturbed along each mode and flown a few periods with CVODES;
  the modal component (projection on the left eigenvector) must grow per period as |mu|.
* The cycle-averaged linear model of the periodic states is reported beside.

``df/dx`` along the orbit, the integrated monodromy of the ``method_agreement`` check and the branch
continuation are in :mod:`~ornithopter_ocp.analysis.mode_checks` (each built once per model).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from ..core.record import Check, SolveRecord
from ..periodic.floquet import (  # noqa: F401  (generic_floquet, jacobian_at_nodes, with_modes: the old module's)
    FLOQUET_TOL, FloquetError, FloquetResult, Mode, analyse_orbit, averaged_eigenvalues, generic_floquet,
    jacobian_at_nodes, match_nearest, mesh_change_check, sensitivity_check, with_modes)
from ..periodic.floquet import floquet as orbit_floquet
from .lateral import label_modes_6, lateral_checks, other_controls
from .mode_checks import (  # noqa: F401  (VARIATIONAL_REFINEMENT, exponent_continuation: public here too)
    CONTINUATION_STEPS, VARIATIONAL_REFINEMENT, compiled_monodromy, cross_check_branches, exponent_continuation,
    variational_jacobians)
from .notes import floquet_notes
from .simulate import simulate_cvodes
from .trim import TrimProblem
from .trim_result import TrimResult
from .trim_start import planar_twin

__all__ = ["floquet", "vehicle_floquet", "exponent_continuation", "label_modes"]


def _label(mode: Mode, speed: float) -> tuple[str, str]:
    sh = mode.shape
    du, dw = abs(sh.get("u", 0.0)) / speed, abs(sh.get("w", 0.0)) / speed
    if not math.isfinite(mode.period_s):
        return (f"aperiodic ({'speed' if du > dw else 'angle-of-attack'} dominated; phugoid/short-period labels do "
                "not apply)", f"real exponent; |du/U| = {du:.3g}, |dw/U| = {dw:.3g}")
    if du > dw:
        return "phugoid", f"|du/U| = {du:.3g} > |dw/U| = {dw:.3g}: speed/attitude exchange"
    return "short period", f"|dw/U| = {dw:.3g} >= |du/U| = {du:.3g}: angle of attack and pitch rate"


def label_modes(modes, speed: float) -> list[Mode]:
    """Modes with the vehicle's labels (see the module docstring).

    Parameters
    ----------
    modes : sequence of Mode
        The modes of a trim.
    speed : float
        The trim's mean airspeed [m/s] (the scale of ``u`` and ``w`` in the eigenvectors).
    """
    out = [replace(m, label=_label(m, speed)[0], label_reason=_label(m, speed)[1]) for m in modes]
    seen = set()
    for i, m in sorted(enumerate(out), key=lambda im: abs(im[1].exponent)):
        if math.isfinite(m.period_s):
            if m.label in seen:
                out[i] = replace(m, label=f"oscillatory ({m.label}-like)")
            seen.add(m.label)
    return out


def _simulated_growth(model, trim, mode: Mode, phi_red: np.ndarray, periods: int, eps: float = 1e-5):
    """Growth per period of the mode's component in a nonlinear flight from the perturbed orbit (over fewer
    periods for a mode that decays by more than 1e-6 sooner: below that its component is integration noise)."""
    mu = abs(mode.multiplier)
    if 0.0 < mu < 1.0 and mu**periods < 1e-6:
        periods = max(1, int(math.log(1e-6) / math.log(mu)))
    d = model.description
    per = d.indices("states", d.periodic_states)
    vals, vl = np.linalg.eig(phi_red.T)  # left eigenvectors
    w = vl[:, int(np.argmin(np.abs(vals - mode.multiplier)))]
    v = np.real(mode.shape_vector)
    scale = d.scales("states")[per]
    x0 = trim.x0.copy()
    x0[per] += eps * v / np.max(np.abs(v / scale))
    T = trim.period_s
    sim = simulate_cvodes(model, x0, periods * T, trim.tail_pitch, trim.p, t_out=np.arange(periods + 1) * T,
                          rtol=1e-12, atol=1e-14, controls=other_controls(model, trim))
    c = np.array([w @ (sim.x[k, per] - trim.x0[per]) for k in range(periods + 1)])
    return float(np.abs(c[-1] / c[0]) ** (1.0 / periods)), tuple((np.abs(c) / abs(c[0])).tolist())


def vehicle_floquet(model, trim, *, verify: bool = False, continuation_steps: int = CONTINUATION_STEPS, refine: bool | None = None,
                    confirm: bool | None = None, confirm_periods: int = 4,
                    lateral: bool | None = None) -> FloquetResult:
    """Floquet analysis of a vehicle trim (see :func:`ornithopter_ocp.analysis.modes.floquet`).

    Parameters
    ----------
    model : Model
    trim : TrimResult
        A verified trim.
    verify : bool
        Run every cross-check: the integrated (CVODES) monodromy, refined mesh, exponent continuation, growth check.
    continuation_steps : int
        Steps of the amplitude homotopy of the branch cross-check to begin with (doubled while a step moves an
        exponent too far, :func:`~ornithopter_ocp.analysis.mode_checks.exponent_continuation`).
    refine, confirm : bool, optional
        Run the refined-mesh check / the growth check (default: ``verify``).
    confirm_periods : int
        Periods of nonlinear flight per mode for the growth check.
    lateral : bool, optional
        A 6-DOF model's lateral cross-checks (finite-difference monodromy, cycle-averaged lateral model,
        simulated decay, the planar model's multipliers; default: ``verify``).
    """
    if not trim.success:
        raise ValueError("trim did not converge or was not verified (success=False); expected a verified trim")
    if model is None:
        raise ValueError("the trim has no model attached; call floquet(model, trim)")
    refine = verify if refine is None else refine
    confirm = verify if confirm is None else confirm
    lateral = verify if lateral is None else lateral
    system = model.periodic_system()
    d = model.description
    timings = {}
    t0 = time.perf_counter()
    vmesh, A_nodes = variational_jacobians(model, trim)
    phi, mults, trivial, modes, checks, _ = analyse_orbit(
        system, t=None, X=None, p=trim.orbit.p, period=trim.period_s, mesh=vmesh,
        periodic_states=d.periodic_states, autonomous=False, A_nodes=A_nodes)
    timings["collocation"] = time.perf_counter() - t0
    speed = trim.means["airspeed"]
    if model.dof == 6:
        modes = label_modes_6(modes, d, lambda ms: label_modes(ms, speed))
        extras_6 = {"state_scales": dict(zip(d.state_names, d.scales("states").tolist())),
                    "cyclic_states": list(d.cyclic), "dof": 6}
    else:
        modes = label_modes(modes, speed)
        extras_6 = {}
    extras: dict = {"averaged_eigenvalues": averaged_eigenvalues(system, vmesh, A_nodes),
                    "variational_mesh": vmesh.to_json(), **extras_6}
    diagnostics: dict = {}
    phi_s = None
    if verify:
        t0 = time.perf_counter()
        check, diagnostics["multiplier_agreement"], phi_s = sensitivity_check(
            system, trim.x0, trim.orbit.p, trim.period_s, phi, mults, trivial, d.periodic_states,
            integrator=compiled_monodromy(model))
        checks.append(check)
        timings["sensitivity"] = time.perf_counter() - t0
    if refine:
        t0 = time.perf_counter()
        fine = _refined_trim(model, trim)
        fmesh, A_fine = variational_jacobians(model, fine, refinement=1)  # at its own collocation points
        _, mults_f, *_ = analyse_orbit(system, t=None, X=None, p=fine.orbit.p, period=fine.period_s, mesh=fmesh,
                                       periodic_states=d.periodic_states, autonomous=False, A_nodes=A_fine)
        checks.append(mesh_change_check(mults, mults_f, trivial, trim.mesh))
        timings["refinement"] = time.perf_counter() - t0
    if verify:
        t0 = time.perf_counter()
        modes, cont = cross_check_branches(model, trim, modes, continuation_steps)
        extras["continuation"] = cont
        timings["continuation"] = time.perf_counter() - t0
    if confirm and confirm_periods > 0:
        t0 = time.perf_counter()
        per = d.indices("states", d.periodic_states)
        grown = []
        for m in modes:
            g, amp = _simulated_growth(model, trim, m, phi[np.ix_(per, per)], confirm_periods)
            grown.append(replace(m, growth_per_period_simulated=g, simulated_amplitude=amp))
        modes = grown
        worst = max(abs(m.growth_per_period_simulated - abs(m.multiplier)) for m in modes) if modes else 0.0
        checks.append(Check(name="growth", value=worst, tolerance=1e-3,
                            description=f"max | simulated growth per period - |mu| | over {confirm_periods} periods "
                                        "of CVODES flight from the perturbed orbit (perturbation 1e-5, nonlinear; "
                                        "fewer periods for a mode that decays below 1e-6 sooner)"))
        timings["confirmation"] = time.perf_counter() - t0
    record = SolveRecord(converged=True, status="condensation", method="collocation condensation",
                         checks=tuple(checks), diagnostics=diagnostics, solve_time_s=sum(timings.values()))
    result = FloquetResult(orbit=trim, multipliers=mults, trivial=trivial, monodromy=phi, modes=tuple(modes),
                           record=record, monodromy_sensitivity=phi_s, extras=extras, timings=timings)
    if model.dof == 6 and lateral:
        t0 = time.perf_counter()
        lat_checks, extras["lateral"] = lateral_checks(model, trim, result, vmesh, A_nodes,
                                                       planar=_planar_floquet(model, trim))
        timings["lateral"] = time.perf_counter() - t0
        record = replace(record, checks=tuple(checks) + tuple(lat_checks), solve_time_s=sum(timings.values()))
        result = replace(result, record=record, extras=extras, timings=timings)
    return replace(result, notes=floquet_notes(result))


def _planar_floquet(model, trim):
    """The longitudinal model's Floquet result at a symmetric 6-DOF trim (None when the trim is not symmetric or
    the planar trim fails)."""
    d = model.description
    if any(abs(v) > 1e-12 for v in other_controls(model, trim).values()) or np.abs(
            trim.X[d.indices("states", ("y_E", "phi", "psi", "v", "p", "r"))]).max() > 1e-9:
        return None
    twin = planar_twin(model)
    names = (*twin.description.control_names, *twin.description.param_names)
    if any(f not in names for f in trim.free) or any(
            g[len("mean_"):] not in twin.description.output_names for g in trim.targets):
        return None  # a lateral quantity free or targeted: no planar counterpart
    prob = TrimProblem(twin, free=trim.free, targets=tuple(trim.targets), mesh=trim.mesh,
                       objective=getattr(trim, "objective", None))
    t3 = prob.solve(tuple(trim.targets.values()), p=trim.p, tail_pitch=trim.tail_pitch,
                    altitude=float(model.altitude_of(trim.x0)), raise_on_failure=False)
    return vehicle_floquet(twin, t3) if t3.success else None


def _refined_trim(model, trim):
    prob = TrimProblem(model, free=trim.free, targets=tuple(trim.targets), mesh=trim.mesh.refined(),
                       objective=getattr(trim, "objective", None))
    return prob.solve(tuple(trim.targets.values()), p=trim.p, tail_pitch=trim.tail_pitch,
                      altitude=float(model.altitude_of(trim.x0)), guess=trim)


__all__ += ["FLOQUET_TOL"]


def floquet(*args, verify: bool = False, **kwargs) -> FloquetResult:
    """Floquet analysis of a periodic orbit.

    ``floquet(orbit)`` for any :class:`~ornithopter_ocp.periodic.orbit.PeriodicOrbit`; ``floquet(trim)`` or
    ``floquet(model, trim)`` for a vehicle trim (mode labels and the vehicle's cross-checks, see
    :func:`vehicle_floquet` for its options).

    Parameters
    ----------
    *args : (PeriodicOrbit,) or (TrimResult,) or (Model, TrimResult)
        The orbit: a verified :class:`~ornithopter_ocp.periodic.orbit.PeriodicOrbit` (``success``, its ``system``
        attached), or a verified vehicle trim, optionally after its model.
    verify : bool
        Also the integrated (CVODES) monodromy (``method_agreement``) and the refined-mesh multipliers
        (``mesh_change``); the vehicle path adds the continuation cross-check and the growth check.
    **kwargs
        Options of :func:`vehicle_floquet` (a vehicle trim only).

    Returns
    -------
    FloquetResult

    Raises
    ------
    ValueError
        If the orbit was not verified (``success`` False) or has no system attached.

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> modes = oo.floquet(model, trim)                     # a vehicle trim: labelled modes
    >>> [(m.label, round(abs(m.multiplier), 3)) for m in modes.modes]
    [('phugoid', 0.964), ('short period', 0.305)]
    >>> checked = oo.floquet(model, trim, verify=True)      # plus CVODES, a finer mesh and flown perturbations
    """
    if len(args) == 2:
        model, orbit = args
    elif len(args) == 1:
        model, orbit = None, args[0]
    else:
        raise TypeError("floquet(orbit) or floquet(model, trim)")
    if isinstance(orbit, TrimResult):
        return vehicle_floquet(model or orbit.model, orbit, verify=verify, **kwargs)
    if kwargs:
        raise TypeError(f"floquet(orbit) got unexpected options {sorted(kwargs)}")
    return orbit_floquet(orbit, verify=verify)
