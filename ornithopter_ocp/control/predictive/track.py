"""A planned manoeuvre tracked on perturbed vehicles by either controller, with the same cases for both: the
time-varying LQR (:func:`~ornithopter_ocp.control.stabilize.track.tracking_law`, flown by RK4 with the law at
every stage) or the predictive controller (:class:`PredictiveController`, its commands held over each update,
the plant flown by CVODES). The cases are the tracking study's (nominal, total mass +/-, body mass centre +/-,
a gust); the controller always uses the nominal model.

Per case: the final altitude error (at the plan's end), the largest deviation from the planned altitude, and the
largest tail rate asked of the servo, ``|command - deflection| / tau`` (what the servo's lag would move at; the
servo itself never exceeds its rate limit).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ...core.interrupts import interruptible
from ...core.record import Check, SolveRecord
from ...core.result import Result
from ...vehicle.actuated import wind_twin
from ..stabilize.law import Gust, fly
from ..stabilize.track import TrackingCase, default_cases, scaled_mass, tracking_law
from .plant import plant_interval
from .setup import STEPS_PER_PERIOD, PredictiveSetup

__all__ = ["CONTROLLERS", "CaseFlight", "ControllerTracking", "track_controller"]

#: the tracking controllers
CONTROLLERS = ("lqr", "mpc")


@dataclass(frozen=True, kw_only=True)
class CaseFlight:
    """One case flown by one controller (SI units, radians).

    Attributes
    ----------
    case : TrackingCase
    t : ndarray
        Times [s]; ``altitude`` [m], ``command`` and ``deflection`` [rad] of the tail there.
    altitude_reference : ndarray
        The planned altitude at ``t`` [m].
    tail_rate : ndarray
        ``|command - deflection| / tau`` at ``t`` [rad/s].
    """

    case: TrackingCase
    t: np.ndarray
    altitude: np.ndarray
    altitude_reference: np.ndarray
    command: np.ndarray
    deflection: np.ndarray
    tail_rate: np.ndarray

    def row(self, target_altitude: float) -> dict:
        """``case``, ``final_altitude_error_m``, ``max_altitude_deviation_m``, ``max_tail_rate_rad_s`` and the case.

        Parameters
        ----------
        target_altitude : float
            [m].
        """
        return {"case": self.case.name, "final_altitude_error_m": float(self.altitude[-1] - target_altitude),
                "max_altitude_deviation_m": float(np.abs(self.altitude - self.altitude_reference).max()),
                "max_tail_rate_rad_s": float(self.tail_rate.max()), **self.case.to_json()}


@dataclass(frozen=True, kw_only=True)
class ControllerTracking(Result):
    """The plan tracked on every case by one controller.

    Attributes
    ----------
    controller : str
        ``lqr`` or ``mpc``.
    flights : tuple of CaseFlight
    solve_times : ndarray
        Time of each control update [s] (the predictive controller's linearisation, QP and shift; the LQR's
        evaluation of its tabulated law for one state).
    target_altitude, duration : float
        [m], [s].
    rate_limit : float
        The tail servo's rate limit [rad/s].
    servo_time_constant : float
        Its lag [s].
    qp_failures : int
        Updates whose QP failed (the shifted plan was kept).
    settings : dict
        The controller's settings.

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> from ornithopter_ocp.control.predictive import predictive_setup, track_controller
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> setup = predictive_setup(model, trim, target_altitude=11.0, duration=5.0)
    >>> mpc = track_controller(setup, "mpc")
    >>> mpc.solve_time_s["median"] < 0.125                  # faster than a wingbeat
    True
    """

    controller: str
    flights: tuple
    solve_times: np.ndarray
    target_altitude: float
    duration: float
    rate_limit: float
    servo_time_constant: float
    qp_failures: int = 0
    settings: dict | None = None

    PLOT = "plot_tracking"

    @property
    def solve_time_s(self) -> dict:
        """``median``, ``p95``, ``max`` of the update times [s]."""
        t = np.asarray(self.solve_times, float)
        return {"median": float(np.median(t)), "p95": float(np.percentile(t, 95)), "max": float(t.max())}

    @property
    def record(self) -> SolveRecord:
        """Every flight finite; the commanded rates within the servo's limit (the predictive controller's
        constraint; reported for the LQR, which has none); no QP failure."""
        bad = sum(int(np.count_nonzero(~np.isfinite(f.altitude))) for f in self.flights)
        worst = max(float(f.tail_rate.max()) for f in self.flights)
        checks = [Check(name="finite", value=float(bad), tolerance=0.0,
                        description="non-finite altitude samples over the flights")]
        if self.controller == "mpc":
            checks += [Check(name="rate_within_servo_limit", value=worst / self.rate_limit, tolerance=1.0 + 1e-6,
                             description="largest commanded tail rate / the servo's rate limit"),
                       Check(name="qp_failures", value=float(self.qp_failures), tolerance=0.0,
                             description="updates whose QP failed")]
        return SolveRecord(converged=True, status="tracked", method=f"{self.controller} tracking flights",
                           checks=tuple(checks))

    def rows(self) -> list[dict]:
        """The per-case table."""
        return [f.row(self.target_altitude) for f in self.flights]

    def json_fields(self, *, histories: bool = False) -> dict:
        """``controller``, ``solve_time_s``, ``rate_limit_rad_s``, ``cases`` (and the flights with ``histories``).

        Parameters
        ----------
        histories : bool
            Include each flight's altitude and tail every 1/8 wingbeat.
        """
        d = {"controller": self.controller, "solve_time_s": self.solve_time_s, "rate_limit_rad_s": self.rate_limit,
             "cases": self.rows(), "target_altitude_m": self.target_altitude, "duration_s": self.duration,
             "qp_failures": self.qp_failures, "settings": self.settings or {}, "updates": int(np.size(self.solve_times)),
             "servo_time_constant_s": self.servo_time_constant}
        if histories:
            d["flights"] = [{"case": f.case.name, "t_s": f.t, "altitude_m": f.altitude,
                             "altitude_reference_m": f.altitude_reference, "tail_command_rad": f.command,
                             "tail_deflection_rad": f.deflection} for f in self.flights]
        return d


def _plant(setup: PredictiveSetup, case: TrackingCase, plants: dict):
    if case.mass_factor not in plants:
        plants[case.mass_factor] = wind_twin(setup.model, scaled_mass(setup.model.vehicle, case.mass_factor))
    p = np.array(setup.trim.p, float)
    p[setup.model.description.index("params", "mass_centre_x")] += case.mass_centre_shift_m
    return plants[case.mass_factor], p


def _fly_mpc(setup: PredictiveSetup, case: TrackingCase, plants: dict):
    plant, p = _plant(setup, case, plants)
    ctrl = setup.controller()
    F = plant_interval(plant, dt=ctrl.dt)
    g = case.gust
    gust = [g.amplitude, g.duration, g.start] if g is not None else [0.0, 1.0, 0.0]
    K = int(round(setup.duration / ctrl.dt))
    iz, js = setup.model.description.index("states", "z_E"), ctrl.servo_row
    zref = setup.riccati.X[::ctrl.stride, iz]
    x = setup.start_state()
    xs, us = [x], []
    with interruptible() as guard:
        for k in range(K):
            u = ctrl.update(k, x)
            x = np.asarray(F(x, u, k * ctrl.dt, zref[k:k + 2], p, gust), float).ravel()
            xs.append(x)
            us.append(u)
            guard.check()
    X, u = np.array(xs), np.array(us + us[-1:])  # the last command held to the end (no update after it)
    t = ctrl.dt * np.arange(K + 1)
    rate = np.abs(u - X[:, js]) / setup.servo.time_constant
    flight = CaseFlight(case=case, t=t, altitude=-X[:, iz], altitude_reference=setup.reference_altitude(t),
                        command=u, deflection=X[:, js], tail_rate=rate)
    return flight, ctrl.times, ctrl.failures


def _fly_lqr(setup: PredictiveSetup, law, case: TrackingCase, plants: dict):
    plant, p = _plant(setup, case, plants)
    f = fly(plant, law, setup.trim.x0, setup.duration, p=p, wind=case.gust, steps_per_period=STEPS_PER_PERIOD,
            name=f"{case.name}, {law.name}")
    js = list(f.state_names).index("tail_pitch_servo")
    defl = f.x[:, js]
    return CaseFlight(case=case, t=f.t, altitude=f.altitude, altitude_reference=setup.reference_altitude(f.t),
                      command=f.tail_pitch, deflection=defl,
                      tail_rate=np.abs(f.tail_pitch - defl) / setup.servo.time_constant)


def _law_times(law, setup: PredictiveSetup, samples: int = 200) -> list[float]:
    """Time of the LQR's evaluation for one state, at ``samples`` times of the plan."""
    out, x = [], np.asarray(setup.trim.x0, float)[None, :]
    for t in np.linspace(0.0, setup.duration, samples):
        tic = time.perf_counter()
        law.command(np.array([t]), x, np.zeros(1))
        out.append(time.perf_counter() - tic)
    return out


def track_controller(setup: PredictiveSetup, controller: str, *, cases=None, progress=None) -> ControllerTracking:
    """Fly the plan of ``setup`` on every case under ``controller``.

    Parameters
    ----------
    setup : PredictiveSetup
        From :func:`~ornithopter_ocp.control.predictive.setup.predictive_setup`.
    controller : {"lqr", "mpc"}
        The time-varying LQR or the predictive controller.
    cases : sequence of TrackingCase, optional
        Default: nominal, mass +/- 10 %, mass centre +/- 5 mm, a 1 m/s gust at 1 s for 0.5 s.
    progress : callable, optional
        ``progress(case_name)`` after each case.

    Returns
    -------
    ControllerTracking

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> from ornithopter_ocp.control.predictive import predictive_setup, track_controller
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> setup = predictive_setup(model, trim, target_altitude=11.0, duration=5.0)
    >>> lqr = track_controller(setup, "lqr")
    >>> [round(r["final_altitude_error_m"], 2) for r in lqr.rows()][:1]   # the nominal case
    [-0.0]
    """
    if controller not in CONTROLLERS:
        raise ValueError(f"controller = {controller!r}; expected one of {list(CONTROLLERS)}")
    if cases is None:
        cases = default_cases(0.10, 0.005, Gust(1.0, 0.5, 1.0))
    cases = tuple(cases)
    if not cases or not all(isinstance(c, TrackingCase) for c in cases):
        raise ValueError(f"cases = {cases!r}; expected one or more TrackingCase")
    plants: dict = {}
    flights, times, failures = [], [], 0
    law = None
    if controller == "lqr":
        law = tracking_law(setup.model, setup.trim, setup.schedule, setup.terminal, weights=setup.weights,
                           steps_per_period=STEPS_PER_PERIOD, states=setup.tracked_states,
                           integral=setup.terminal.integral)
        times = _law_times(law, setup)
    for c in cases:
        if controller == "mpc":
            f, dt, nf = _fly_mpc(setup, c, plants)
            times += list(dt)
            failures += nf
        else:
            f = _fly_lqr(setup, law, c, plants)
        flights.append(f)
        if progress is not None:
            progress(c.name)
    settings = setup.settings.to_json() if controller == "mpc" else {
        "method": "time-varying LQR about the plan, the law at every RK4 stage", "steps_per_period": STEPS_PER_PERIOD}
    return ControllerTracking(controller=controller, flights=tuple(flights), solve_times=np.asarray(times, float),
                              target_altitude=setup.target_altitude, duration=setup.duration,
                              rate_limit=setup.servo.rate_limit, servo_time_constant=setup.servo.time_constant,
                              qp_failures=failures, settings=settings)
