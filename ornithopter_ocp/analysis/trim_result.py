"""The result of a vehicle trim: a verified periodic orbit plus the trim's free quantities and cycle means."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Mapping

import numpy as np

from ..core.record import SolveRecord
from ..core.result import Result
from ..core.solver import SolverError
from ..periodic.collocation import Mesh
from ..periodic.orbit import PeriodicOrbit

__all__ = ["TrimResult", "TrimError", "TrimWarning", "MEAN_KEYS", "trim_advice", "orbit_means"]

#: cycle means every trim reports (name -> output of the model)
MEAN_KEYS = {"airspeed": "airspeed", "alpha": "alpha", "flight_path_angle": "flight_path_angle",
             "climb_rate": "climb_rate", "power": "power", "theta": "pitch"}


class TrimError(SolverError):
    """No verified trim was found (solver status, iterations, worst residuals, the failed result, advice).

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> try:
    ...     oo.trim(model, free=("tail_pitch", "frequency"), targets={"mean_airspeed": 60.0, "mean_climb_rate": 0.0},
    ...             guess_speed=60.0, search_others=False)         # no level trim at 60 m/s
    ... except oo.TrimError as error:
    ...     print(error)                                    # what failed, the residuals and advice
    """


class TrimWarning(UserWarning):
    """The trim returned is not the one nearest the caller's start (another trim exists).

    Examples
    --------
    >>> import math
    >>> import warnings
    >>> import ornithopter_ocp as oo
    >>> model = oo.build_model(oo.load_vehicle())
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always", oo.TrimWarning)
    ...     trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=11.0)
    >>> [str(w.message) for w in caught]                   # says when the start landed on another trim
    """


@dataclass(frozen=True, kw_only=True)
class TrimResult(Result):
    """A trimmed periodic orbit of the vehicle and its accuracy.

    Attributes
    ----------
    orbit : PeriodicOrbit
        The orbit; its parameters are the model's parameters followed by the tail pitch.
    free : tuple of str
        The quantities solved for.
    targets : dict
        ``"mean_<output>" -> value`` (SI).
    means : dict
        Cycle means over the orbit: ``airspeed`` [m/s], ``alpha`` [rad], ``flight_path_angle`` [rad],
        ``climb_rate`` [m/s], ``power`` [W], ``theta`` [rad].
    record : SolveRecord
        Status, iterations, residuals and the checks (periodicity under CVODES re-integration, each target
        re-integrated).
    other_trims : tuple of TrimResult
        Other trims of the same problem found within the bounds (see :func:`ornithopter_ocp.analysis.trim.trim`).
    notes : tuple of str
        Warnings about the result (for example that another trim lies nearer the start).
    start : dict
        The start the solve came from (``airspeed`` [m/s], ``alpha`` [rad], ``tail_pitch`` [rad]).
    model : Model or None
        The model it belongs to (not saved).
    param_names : tuple of str
        The model's parameter names.
    control_names : tuple of str
        The model's control names.
    method : str
        The solver that produced it (for example ``"newton"``).
    objective : str or None
        The mean minimised over the freedom the targets leave (more free quantities than targets), else None.
    z : ndarray or None
        The decision vector (warm starts; not compared).

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> trim.success, round(math.degrees(trim.tail_pitch), 2), round(trim.means["airspeed"], 2)
    (True, 9.6, 8.0)
    >>> trim.periodicity_residual < 1e-8
    True
    >>> data = trim.to_json()                               # JSON-ready: its type, schema_version and fields
    """

    orbit: PeriodicOrbit
    free: tuple
    targets: Mapping[str, float]
    means: Mapping[str, float]
    record: SolveRecord
    param_names: tuple
    control_names: tuple = ("tail_pitch",)
    other_trims: tuple = ()
    notes: tuple = ()
    start: Mapping[str, float] = field(default_factory=dict)
    method: str = "newton"
    objective: str | None = None
    model: Any = field(default=None, compare=False, repr=False)
    z: np.ndarray | None = field(default=None, compare=False, repr=False)  #: decision vector (warm starts)

    # ----------------------------------------------------------------- the orbit's quantities
    @property
    def message(self) -> str:
        """``"trimmed"`` or why not."""
        return "trimmed" if self.success else f"not trimmed: {self.record.describe()}"

    @property
    def p(self) -> np.ndarray:
        """The model's parameter vector at the trim."""
        return np.asarray(self.orbit.p[:len(self.param_names)])

    @property
    def u(self) -> np.ndarray:
        """The controls at the trim."""
        return np.asarray(self.orbit.p[len(self.param_names):])

    @property
    def params(self) -> dict[str, float]:
        """The model's parameters at the trim by name (SI): ``trim.params["frequency"]`` [Hz]."""
        return dict(zip(self.param_names, self.p.tolist()))

    @property
    def controls(self) -> dict[str, float]:
        """The controls at the trim by name [rad]."""
        return dict(zip(self.control_names, self.u.tolist()))

    @property
    def tail_pitch(self) -> float:
        """Tail pitch delta [rad]."""
        return float(self.u[self.control_names.index("tail_pitch")])

    @property
    def x0(self) -> np.ndarray:
        """State at t = 0 (mid-downstroke)."""
        return self.orbit.x0

    @property
    def period_s(self) -> float:
        """Period [s]."""
        return self.orbit.period_s

    @property
    def t(self) -> np.ndarray:
        """Node times [s]."""
        return self.orbit.t

    @property
    def X(self) -> np.ndarray:
        """States at the nodes (6 x n)."""
        return self.orbit.X

    @property
    def mesh(self) -> Mesh:
        """The collocation mesh of the orbit."""
        return self.orbit.mesh

    @property
    def periodicity_residual(self) -> float:
        """max |x(T) - x(0)| [SI] of the periodic states after CVODES re-integration."""
        return self.orbit.periodicity_residual

    @property
    def collocation_defect(self) -> float:
        """Largest collocation/continuity residual at the solution."""
        r = self.record.residuals
        return float(max(r.get("collocation", 0.0), r.get("continuity", 0.0)))

    @property
    def residuals(self) -> dict:
        """Worst residual per equation group."""
        return dict(self.record.residuals)

    @property
    def ipopt_iterations(self) -> int:
        """Iterations of the solver (Newton or IPOPT), kept under its earlier name."""
        return self.record.iterations

    @property
    def solve_time_s(self) -> float:
        """Solve wall time [s]."""
        return self.record.solve_time_s

    @property
    def build_time_s(self) -> float:
        """Problem build wall time [s]."""
        return self.record.build_time_s

    def replace(self, **changes) -> "TrimResult":
        """A copy with some fields changed."""
        return replace(self, **changes)

    # ----------------------------------------------------------------- JSON
    def json_fields(self, *, others: bool = True) -> dict:
        """Public JSON (``tail_pitch_rad``, ``mean_airspeed_mps``, ``x0``, ``p``, ``period_s``, ...; the keys of
        earlier versions are kept).

        Parameters
        ----------
        others : bool
            Include the other trims found.
        """
        m = self.means
        out = {
            "method": self.record.method,
            "free": list(self.free), "targets": dict(self.targets),
            "tail_pitch_deg": math.degrees(self.tail_pitch), "tail_pitch_rad": self.tail_pitch, "u": self.tail_pitch,
            "mean_airspeed_mps": m["airspeed"], "mean_alpha_deg": math.degrees(m["alpha"]),
            "mean_alpha_rad": m["alpha"], "mean_climb_rate_mps": m["climb_rate"],
            "mean_flight_path_angle_deg": math.degrees(m["flight_path_angle"]),
            "mean_theta_deg": math.degrees(m["theta"]), "mean_power_W": m["power"],
            "period_s": self.period_s, "frequency_hz": 1.0 / self.period_s,
            "x0": self.x0, "state_names": list(self.orbit.state_names), "p": self.p,
            "param_names": list(self.param_names), "parameters": dict(zip(self.param_names, self.p.tolist())),
            "controls": dict(zip(self.control_names, self.u.tolist())), "control_names": list(self.control_names),
            "periodicity_residual": self.periodicity_residual, "collocation_defect": self.collocation_defect,
            "residuals": dict(self.record.residuals), "ipopt_iterations": self.record.iterations,
            "iterations": self.record.iterations, "solve_time_s": self.solve_time_s,
            "build_time_s": self.build_time_s, "mesh": self.mesh.to_json(), "record": self.record.to_json(),
            "objective": self.objective, "means": dict(m), "start": dict(self.start), "notes": list(self.notes),
            "orbit": {"t_s": self.t, "X": self.X},
            "orbit_record": self.orbit.to_json(),
        }
        if others:
            out["other_trims"] = [o.to_json(others=False) for o in self.other_trims]
        return out

    @classmethod
    def from_json_fields(cls, d: Mapping[str, Any], model=None) -> "TrimResult":
        """The trim of :meth:`to_json`, its other trims too (read through :meth:`from_json`, which checks the type
        and schema).

        Parameters
        ----------
        d : dict
            A trim's JSON (``orbit_record``, ``free``, ``targets``, the means, ``record``, ...).
        model : Model, optional
            Attached, with its periodic system, so that the trim can be analysed or continued.
        """
        system = model.periodic_system() if model is not None else None
        orbit = PeriodicOrbit.from_json(d["orbit_record"], system)
        others = tuple(cls.from_json(o, model) for o in d.get("other_trims", ()))
        means = {"airspeed": d["mean_airspeed_mps"], "alpha": math.radians(d["mean_alpha_deg"]),
                 "flight_path_angle": math.radians(d["mean_flight_path_angle_deg"]),
                 "climb_rate": d["mean_climb_rate_mps"], "power": d["mean_power_W"],
                 "theta": math.radians(d["mean_theta_deg"])}
        if "mean_alpha_rad" in d:
            means["alpha"] = d["mean_alpha_rad"]
        means.update({k: float(v) for k, v in d.get("means", {}).items() if v is not None})  # SI, exact
        return cls(orbit=orbit, free=tuple(d["free"]), targets=dict(d["targets"]), means=means,
                   record=SolveRecord.from_json(d["record"]), param_names=tuple(d["param_names"]),
                   control_names=_control_names(d, model), other_trims=others,
                   notes=tuple(d.get("notes", ())), start=dict(d.get("start", {})), method=d.get("method", "newton"), objective=d.get("objective"),
                   model=model)


def _control_names(d: Mapping[str, Any], model) -> tuple:
    """The controls' order of a trim's JSON: ``control_names``; in files without it, the model's order when the
    model has the same controls (a file written with sorted keys lost the order of ``controls``)."""
    if "control_names" in d:
        return tuple(d["control_names"])
    names = tuple(d.get("controls", {"tail_pitch": 0.0}))
    if model is not None and set(model.control_names) == set(names):
        return tuple(model.control_names)
    return names


#: a residual at most this is met (the equations hold to rounding) [SI]
MET = 1e-8


def _finite_residuals(record) -> dict:
    out = {}
    for k, v in dict(record.residuals).items():
        try:
            v = float(v)
        except (TypeError, ValueError):
            continue
        if math.isfinite(v):
            out[k] = v
    return out


def trim_advice(result: TrimResult, *, start: str = "guess_speed, tail_pitch",
                mesh: tuple[str, str] = ("intervals", "degree")) -> str:
    """What to try after a failed trim, from what its residuals say: a finer mesh when the orbit converged but its
    re-integration check failed; that the equations are met (every residual tiny) when the solver stopped without
    reporting convergence; that the targets may be out of reach when the orbit is nearly periodic but the targets
    are missed; otherwise another start.

    Parameters
    ----------
    result : TrimResult
        The failed trim.
    start : str
        What sets the start, in the caller's terms (the arguments of :func:`~ornithopter_ocp.analysis.trim.trim`
        by default; the command line names the scenario's ``[trim]`` fields).
    mesh : (str, str)
        What sets the number of intervals and the degree, in the caller's terms.
    """
    rec = result.record
    failed = {c.name for c in rec.failed_checks}
    res = _finite_residuals(rec)
    worst = max(res.values(), default=math.nan)
    if rec.converged and failed == {"periodicity"}:  # the orbit is there; the mesh is too coarse
        m = result.mesh
        return (f"The collocation orbit converged, but its re-integration disagrees beyond the tolerance on the "
                f"finest mesh tried ({m.intervals} intervals of degree {m.degree}, after the automatic "
                f"refinements): give more {mesh[0]} (at least {2 * m.intervals}) or a higher {mesh[1]}")
    if rec.converged and failed:
        missed = ", ".join(f"{c.name} {c.value:.1e} > {c.tolerance:.0e}" for c in rec.failed_checks)
        return (f"Every residual is at most {worst:.0e}: the problem converged, but the CVODES re-integration "
                f"misses ({missed}): give more {mesh[0]} or a higher {mesh[1]}")
    if res and worst <= MET:
        return (f"Every residual is ~{worst:.0e}: the equations are met, but the solver stopped without reporting "
                f"convergence ({rec.status}): a free quantity may sit at its bound (see [limits] in the vehicle "
                f"file) or the objective is flat there; try another start or wider bounds")
    target = res.get("targets", 0.0)
    orbit = max((v for k, v in res.items() if k != "targets"), default=0.0)
    hint = f"Try another start ({start}) or check that the targets are reachable"
    if target > 10 * max(orbit, MET):  # nearly periodic, but the targets are far
        hint = (f"The orbit is nearly periodic (residual {orbit:.0e}) but the targets are missed by {target:.2g}: the "
                f"target may be outside reach of the free quantities {list(result.free)} within their bounds; try "
                f"another start or targets nearer the vehicle's cruise")
    elif res:
        worst_name = max(res, key=res.get)
        hint = (f"No periodic orbit was found from the start (worst residual: {worst_name} {worst:.1e}); "
                + hint[0].lower() + hint[1:])
    if "mean_airspeed" in result.targets and "outside reach" not in hint:
        hint = (f"The target mean airspeed {result.targets['mean_airspeed']:g} m/s may be outside what the free "
                f"quantities {list(result.free)} within their bounds can reach; " + hint[0].lower() + hint[1:])
    return hint


def orbit_means(system, orbit) -> dict:
    """Cycle means of every :data:`~ornithopter_ocp.analysis.trim_result.MEAN_KEYS` output over an orbit, by the
    collocation quadrature.

    Parameters
    ----------
    system : PeriodicSystem
        The vehicle's periodic system.
    orbit : PeriodicOrbit
        The orbit.
    """
    mesh = orbit.mesh
    idx = mesh.collocation_index()
    out = system.mapped_flow(idx.size)(orbit.t[idx][None, :], orbit.X[:, idx], orbit.p)
    Y = np.asarray(out[1], float)
    w = mesh.quadrature_weights()
    names = system.description.output_names
    return {k: float(Y[names.index(o)] @ w) for k, o in MEAN_KEYS.items()}
