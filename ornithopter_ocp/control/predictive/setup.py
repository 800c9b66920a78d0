"""What both trackers of a planned manoeuvre share: the vehicle with its servos and its trim, the plan, the
tracking weights, the trim's periodic LQR that ends the Riccati equation, and the reference flight with the
cost-to-go along it (extended past the plan by the horizon, on the trim orbit at the target altitude).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...analysis.servo_trim import servo_trim
from ...vehicle.actuated import model_servo_states
from ...vehicle.servo import servo_of
from ...vehicle.tail_schedule import TailSchedule
from ..planner.planner import plan_altitude_change
from ..stabilize.lqr import periodic_lqr
from ..stabilize.stabilization import tracking_weights, with_servo_weights
from ..stabilize.track import TRACKING_INTEGRAL, TRACKING_STATES
from ..stabilize.tracking_riccati import check_schedule, tracking_riccati
from .controller import MpcSettings, PredictiveController, plan_jacobians

__all__ = ["PredictiveSetup", "predictive_setup", "STEPS_PER_PERIOD"]

#: RK4 steps per wingbeat of the reference grid (and of the LQR's flights)
STEPS_PER_PERIOD = 64


@dataclass(frozen=True, kw_only=True)
class PredictiveSetup:
    """The shared pieces of the tracking comparison (SI units, radians).

    Attributes
    ----------
    model : Model
        The nominal vehicle with servos.
    trim : TrimResult
        Its trim (the start and the end orbit).
    schedule : TailSchedule
        The plan (linear, whole wingbeats).
    target_altitude, duration : float
        [m], [s].
    weights : LqrWeights
        The tracking weights (servo deflection included).
    terminal : PeriodicLqr
        The trim's periodic LQR of the tracked states and the altitude's integral.
    riccati : TrackingRiccati
        The reference and the cost-to-go over the plan and ``settings.horizon_beats + 1`` wingbeats after it.
    servo : Servo
        The tail servo.
    settings : MpcSettings
        The predictive controller's settings.
    plan : Any
        The plan result (None when a schedule was given).
    cache : dict
        What the controllers share (the plan's Jacobians).

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> from ornithopter_ocp.control.predictive.setup import predictive_setup
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> setup = predictive_setup(model, trim, target_altitude=11.0, duration=5.0)
    >>> round(setup.servo.rate_limit, 2)                   # the tail servo's rate limit [rad/s]
    10.47
    """

    model: Any
    trim: Any
    schedule: TailSchedule
    target_altitude: float
    duration: float
    weights: Any
    terminal: Any
    riccati: Any
    servo: Any
    settings: MpcSettings
    plan: Any = None
    cache: dict = field(default_factory=dict, compare=False, repr=False)

    def controller(self) -> PredictiveController:
        """A fresh predictive controller on the nominal model (the plan's Jacobians and the disturbance's
        cost-to-go gains computed once per setup)."""
        jac = None
        if self.settings.jacobians == "plan":
            if "plan_jacobians" not in self.cache:
                self.cache["plan_jacobians"] = plan_jacobians(self.model, self.trim.p, self.riccati, self.settings)
            jac = self.cache["plan_jacobians"]
        ctrl = PredictiveController(self.model, self.trim.p, self.riccati, self.servo, self.settings,
                                    tail_range=(self.terminal.tail_lower, self.terminal.tail_upper), jacobians=jac,
                                    gains=self.cache.get("disturbance_gains"))
        if ctrl.estimate is not None and "disturbance_gains" not in self.cache:
            self.cache["disturbance_gains"] = ctrl.disturbance_gains()
        return ctrl

    def start_state(self) -> np.ndarray:
        """The trim's start with the altitude error's integral (zero) appended."""
        return np.append(np.asarray(self.trim.x0, float), 0.0)

    @property
    def tracked_states(self) -> tuple:
        """The fed-back states (the servo deflection included)."""
        return TRACKING_STATES + model_servo_states(self.model)

    def reference_altitude(self, t) -> np.ndarray:
        """The planned flight's altitude at times ``t`` [m] (linear between the reference's samples).

        Parameters
        ----------
        t : array_like
            Times [s].
        """
        iz = self.model.description.index("states", "z_E")
        return -np.interp(np.asarray(t, float), self.riccati.t, self.riccati.X[:, iz])


def _extended(schedule: TailSchedule, period: float, beats: int, tail: float) -> TailSchedule:
    """The schedule followed by ``beats`` wingbeats at the trim's tail pitch."""
    H = float(schedule.times[-1])
    extra = H + period * np.arange(1, beats + 1)
    return TailSchedule.linear(np.concatenate([schedule.times, extra]),
                               np.concatenate([schedule.values, np.full(beats, tail)]))


def predictive_setup(model, trim, *, target_altitude: float, duration: float, schedule=None,
                     settings: MpcSettings | None = None, weights=None, progress=None) -> PredictiveSetup:
    """The servo model and trim, the plan (planned here unless ``schedule``), the weights and the reference.

    Parameters
    ----------
    model : Model
        The vehicle model, with or without servos (without: the trim is re-solved with them).
    trim : TrimResult
        A verified trim of ``model`` (the start).
    target_altitude : float
        The plan's final altitude [m].
    duration : float
        The plan's length [s] (whole wingbeats).
    schedule : TailSchedule, optional
        A plan of the servo model from the trim (planned by :func:`plan_altitude_change` when absent).
    settings : MpcSettings, optional
        The predictive controller's settings.
    weights : LqrWeights, optional
        The tracking weights (default :func:`tracking_weights`).
    progress : optional
        The planner's progress (None: quiet).

    Returns
    -------
    PredictiveSetup

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> from ornithopter_ocp.control.predictive.setup import predictive_setup
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> setup = predictive_setup(model, trim, target_altitude=11.0, duration=5.0)
    """
    for name, v in (("target_altitude", target_altitude), ("duration", duration)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{name} = {v!r}; expected a finite number (SI)")
    settings = settings if settings is not None else MpcSettings()
    if not isinstance(settings, MpcSettings):
        raise ValueError(f"settings is a {type(settings).__name__}; expected MpcSettings")
    if STEPS_PER_PERIOD % settings.updates_per_beat:
        raise ValueError(f"MpcSettings.updates_per_beat = {settings.updates_per_beat}; expected a divisor of "
                         f"{STEPS_PER_PERIOD}")
    if not model.options.get("servos"):
        model, trim = servo_trim(model, trim)
    plan = None
    if schedule is not None:
        H = check_schedule(schedule, trim.period_s)
        if abs(H - duration) > 1e-9 * max(1.0, duration):
            raise ValueError(f"duration = {duration!r} s with a schedule of {H:g} s; expected the schedule's length")
    else:
        plan = plan_altitude_change(model, trim, target_altitude=target_altitude, duration=duration,
                                    progress=progress)
        schedule = plan.schedule()
    servo_states = model_servo_states(model)
    w = with_servo_weights(weights if weights is not None else tracking_weights(), model)
    states = TRACKING_STATES + servo_states
    terminal = periodic_lqr(model, trim, weights=w, states=states, integral=TRACKING_INTEGRAL)
    ext = _extended(schedule, trim.period_s, settings.horizon_beats + 1, trim.tail_pitch)
    ric = tracking_riccati(model, trim, ext, terminal, weights=w, steps_per_period=STEPS_PER_PERIOD, states=states,
                           integral=TRACKING_INTEGRAL)
    return PredictiveSetup(model=model, trim=trim, schedule=schedule, target_altitude=float(target_altitude),
                           duration=float(schedule.times[-1]), weights=w, terminal=terminal, riccati=ric,
                           servo=servo_of(model.vehicle, "tail_pitch"), settings=settings, plan=plan)
