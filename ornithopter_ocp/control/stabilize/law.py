"""Tail-pitch feedback laws and their closed-loop flight (fixed-step RK4, the law evaluated at every stage).

A :class:`FeedbackLaw` is ``delta(t, x) = clip(delta_ref(t) + K(t) (x_s - x_ref(t)), lower, upper)`` with
``x_s`` some of the states (by name), ``K`` tabulated and linear between its samples, the reference
either one period of a trim orbit (the collocation polynomial of its mesh, periodic) or a table (a planned
manoeuvre). The same object with ``K = 0`` is the open-loop schedule ``delta_ref(t)``.

:func:`fly` integrates a model (optionally with a wind: :class:`Gust`) under a law with RK4; the law and
the wind are evaluated at each stage's time and state, the tail pitch is clipped at every stage (the
limits hold in every closed-loop simulation; :attr:`Flight.limit_violation` records it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np

from ...core.interrupts import interruptible
from ...periodic.collocation import interpolate_nodes
from ...vehicle.dynamics import STATE_NAMES
from .gust import Gust

__all__ = ["FeedbackLaw", "Gust", "Flight", "fly"]


@dataclass(frozen=True, kw_only=True)
class FeedbackLaw:
    """``delta = clip(delta_ref(t) + K(t) (x[states] - x_ref(t)), tail_lower, tail_upper)`` [rad].

    Attributes
    ----------
    states : tuple of str
        The fed-back states; ``state_index`` their positions in the model's state vector.
    t_gain : ndarray (M,)
        Gain grid [s]; ``K`` (M, n) the gains there, linear between them (held outside a finite table).
    t_ref : ndarray (L,)
        Reference grid [s]; ``x_ref`` (n, L) the fed-back states and ``delta_ref`` (L,) the tail pitch there.
    period : float or None
        Periodic law (times taken modulo the period) or a finite horizon.
    mesh : Mesh or None
        When set, ``x_ref`` holds the nodes of a collocation solution on this mesh over one period, and the
        reference is its polynomial (otherwise linear between the samples).
    tail_lower, tail_upper : float
        Saturation [rad].
    state_index : tuple of int
        Positions of ``states`` in the model's state vector.
    K : ndarray (M, n)
        The gains at ``t_gain``.
    x_ref : ndarray (n, L)
        The reference of the fed-back states at ``t_ref``.
    delta_ref : ndarray (L,)
        The reference tail pitch at ``t_ref`` [rad].
    integral_of : str or None
        The state whose integral is fed back.
    K_integral : ndarray (M,) or None
        The integral action's gain at ``t_gain``.
    name : str
        The law's name.

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> lqr = oo.periodic_lqr(model, trim)
    >>> law = lqr.law(model)                                # the phase-scheduled tail feedback
    >>> flight = oo.fly(model, law, trim.x0, 2.0, p=trim.p)
    """

    states: tuple
    state_index: tuple
    t_gain: np.ndarray
    K: np.ndarray
    t_ref: np.ndarray
    x_ref: np.ndarray
    delta_ref: np.ndarray
    period: float | None
    tail_lower: float
    tail_upper: float
    mesh: Any = None
    integral_of: str | None = None
    K_integral: np.ndarray | None = None
    name: str = "feedback"

    def __post_init__(self) -> None:
        n = len(self.states)
        K, xr = np.asarray(self.K, float), np.asarray(self.x_ref, float)
        if K.ndim != 2 or K.shape != (np.size(self.t_gain), n) or not np.all(np.isfinite(K)):
            raise ValueError(f"K has shape {K.shape}; expected ({np.size(self.t_gain)}, {n}) finite gains")
        if xr.shape != (n, np.size(self.t_ref)) or np.size(self.delta_ref) != np.size(self.t_ref):
            raise ValueError(f"x_ref {xr.shape} / delta_ref {np.shape(self.delta_ref)}; expected ({n}, "
                             f"{np.size(self.t_ref)}) and ({np.size(self.t_ref)},)")
        if (self.integral_of is None) != (self.K_integral is None) or \
                (self.integral_of is not None and (self.integral_of not in self.states
                                                   or np.shape(self.K_integral) != (np.size(self.t_gain),))):
            raise ValueError(f"integral_of = {self.integral_of!r} with K_integral of shape "
                             f"{np.shape(self.K_integral)}; expected both None, or one of {list(self.states)} "
                             f"and {np.size(self.t_gain)} gains")
        if not self.tail_lower < self.tail_upper:
            raise ValueError(f"tail limits [{self.tail_lower!r}, {self.tail_upper!r}]; expected lower < upper [rad]")
        if self.period is not None and not (math.isfinite(self.period) and self.period > 0):
            raise ValueError(f"period = {self.period!r}; expected a time > 0 [s] or None")

    def _time(self, t) -> np.ndarray:
        t = np.asarray(t, float).ravel()
        return np.mod(t, self.period) if self.period is not None else t

    def gains(self, t) -> np.ndarray:
        """K at times t, shape (len(t), n).

        Parameters
        ----------
        t : array_like
            Times [s].
        """
        s = self._time(t)
        return np.stack([np.interp(s, self.t_gain, self.K[:, i]) for i in range(len(self.states))], axis=1)

    def reference(self, t) -> tuple[np.ndarray, np.ndarray]:
        """``x_ref`` (n, len(t)) and ``delta_ref`` (len(t),) at times t.

        Parameters
        ----------
        t : array_like
            Times [s].
        """
        s = self._time(t)
        if self.mesh is not None and self.period is not None:
            xr = interpolate_nodes(self.mesh, self.x_ref, s / self.period)
        else:
            xr = np.stack([np.interp(s, self.t_ref, row) for row in self.x_ref])
        return xr, np.interp(s, self.t_ref, self.delta_ref)

    def integral_gains(self, t) -> np.ndarray:
        """The integral action's gain at times t (zeros without one).

        Parameters
        ----------
        t : array_like
            Times [s].
        """
        if self.K_integral is None:
            return np.zeros(np.size(t))
        return np.interp(self._time(t), self.t_gain, self.K_integral)

    def command(self, t, X, integral=None) -> tuple[np.ndarray, np.ndarray]:
        """Unsaturated and saturated tail pitch [rad] at times t, states X (len(t) x nx) and, with an
        integral action, its state (len(t),).

        Parameters
        ----------
        t : array_like
            Times [s].
        X : ndarray (len(t), nx)
            States.
        integral : ndarray (len(t),), optional
            The integral action's state.
        """
        X = np.atleast_2d(np.asarray(X, float))
        xr, dr = self.reference(t)
        raw = dr + np.einsum("ki,ik->k", self.gains(t), X[:, list(self.state_index)].T - xr)
        if self.K_integral is not None:
            raw = raw + self.integral_gains(t) * np.asarray(integral if integral is not None else 0.0, float)
        return raw, np.clip(raw, self.tail_lower, self.tail_upper)

    def open_loop(self) -> "FeedbackLaw":
        """The same reference with no feedback (the open-loop schedule)."""
        return replace(self, K=np.zeros_like(np.asarray(self.K, float)), integral_of=None, K_integral=None,
                       name="open loop")

    def to_json(self) -> dict:
        """``states``, ``t_s``/``K`` (the gain table), ``interpolation``, ``period_s``, saturation."""
        return {"name": self.name, "states": list(self.states), "t_s": self.t_gain, "K": self.K,
                "integral_of": self.integral_of, "K_integral": self.K_integral,
                "interpolation": "linear", "period_s": self.period,
                "saturation_rad": [self.tail_lower, self.tail_upper]}


@dataclass(frozen=True, kw_only=True)
class Flight:
    """A flight under a law (SI units, radians).

    Attributes
    ----------
    t : ndarray (n,)
        Times [s]; ``x`` (n, 6) the states there.
    tail_pitch, tail_command : ndarray (n,)
        Applied (saturated) and commanded (unsaturated) tail pitch [rad].
    wind_z : ndarray (n,)
        Vertical wind [m/s, down +].
    altitude : ndarray (n,)
    limit_violation : float
        Largest excursion of the applied tail pitch beyond its limits at any RK4 stage [rad] (0 when held).
    saturated_fraction : float
        Share of the RK4 stages at which the command was clipped.
    name : str
        The flight's name.
    x : ndarray (n, 6)
        The states at ``t``.
    tail_lower, tail_upper : float
        The law's saturation [rad].
    steps_per_period : int
        RK4 steps per wingbeat.
    info : dict
        Additions.
    state_names : tuple of str
        Names of the columns of ``x`` (the model's states).

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> lqr = oo.periodic_lqr(model, trim)
    >>> flight = oo.fly(model, lqr.law(model), trim.x0, 2.0, p=trim.p)
    >>> flight.limit_violation                              # the tail never leaves its travel
    0.0
    """

    name: str
    t: np.ndarray
    x: np.ndarray
    tail_pitch: np.ndarray
    tail_command: np.ndarray
    wind_z: np.ndarray
    altitude: np.ndarray
    tail_lower: float
    tail_upper: float
    limit_violation: float
    saturated_fraction: float
    steps_per_period: int
    info: dict = field(default_factory=dict)
    state_names: tuple = STATE_NAMES

    @property
    def theta(self) -> np.ndarray:
        """Pitch attitude [rad] over time."""
        return self.x[:, self.state_names.index("theta")]

    def __repr__(self) -> str:
        """One line: the flight's name, length, final altitude and the tail's saturation (no arrays)."""
        end = float(self.t[-1]) if np.size(self.t) else 0.0
        alt = float(self.altitude[-1]) if np.size(self.altitude) else float("nan")
        return (f"<Flight {self.name!r}: {end:g} s, final altitude {alt:.3f} m, tail saturated "
                f"{100 * self.saturated_fraction:.1f} % of the time>")

    def to_json(self) -> dict:
        """Public JSON (time histories and the limit bookkeeping)."""
        return {"name": self.name, "t_s": self.t, "x": self.x, "altitude_m": self.altitude,
                "theta_rad": self.theta, "tail_pitch_rad": self.tail_pitch, "tail_command_rad": self.tail_command,
                "wind_z_mps": self.wind_z, "tail_limits_rad": [self.tail_lower, self.tail_upper],
                "limit_violation_rad": self.limit_violation, "saturated_fraction": self.saturated_fraction,
                "method": f"RK4, {self.steps_per_period} steps per wingbeat, law and wind at every stage",
                **self.info}


def _step_function(model, law_size: int) -> ca.Function:
    """``cl_rk4(x, t, h, data, sel, lo, hi, p) -> x_next, delta[3], raw[3]``: one RK4 step with the law
    evaluated at the three stage times (start, middle, end). ``x`` is the state with the integral action's
    state appended; ``data`` holds per stage ``delta_ref, K (n), x_ref (n), wind_z, K_integral``; ``sel``
    (n+1 x nx) selects the fed-back states and (last row) the integrated one."""
    d = model.description
    key = ("closed_loop_rk4", law_size)
    if key in model.cache:
        return model.cache[key]
    comp = model.compiled_flow()
    flow = comp.function if comp.compiled else model.flow
    sym = ca.MX.sym if comp.compiled else ca.SX.sym
    nu = len(d.controls)
    n = law_size
    xa, t, h = sym("x", model.nx + 1), sym("t"), sym("h")
    m = 3 + 2 * n  # data per stage
    data = sym("data", 3 * m)
    sel = sym("sel", n + 1, model.nx)
    lo, hi, p = sym("lo"), sym("hi"), sym("p", len(d.params))
    itail = d.index("controls", "tail_pitch")
    iwind = d.index("controls", "wind_z") if "wind_z" in d.control_names else None

    def stage_rhs(stage, tt, xs):
        blk = data[stage * m:(stage + 1) * m]
        x, zeta = xs[:model.nx], xs[model.nx]
        xf = sel[:n, :] @ x
        raw = blk[0] + ca.dot(blk[1:1 + n], xf - blk[1 + n:1 + 2 * n]) + blk[2 + 2 * n] * zeta
        delta = ca.fmin(ca.fmax(raw, lo), hi)
        u = [0.0] * nu
        u[itail] = delta
        if iwind is not None:
            u[iwind] = blk[1 + 2 * n]
        err = sel[n, :] @ x - sel[n, :] @ sel[:n, :].T @ blk[1 + n:1 + 2 * n]
        return ca.vertcat(flow(tt, x, ca.vertcat(*u), p)[0], err), delta, raw

    k1, d1, r1 = stage_rhs(0, t, xa)
    k2, d2, r2 = stage_rhs(1, t + h / 2, xa + h / 2 * k1)
    k3, _, _ = stage_rhs(1, t + h / 2, xa + h / 2 * k2)
    k4, d4, r4 = stage_rhs(2, t + h, xa + h * k3)
    x_next = xa + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    fn = ca.Function("cl_rk4", [xa, t, h, data, sel, lo, hi, p],
                     [x_next, ca.vertcat(d1, d2, d4), ca.vertcat(r1, r2, r4)],
                     ["x", "t", "h", "data", "sel", "lo", "hi", "p"], ["x_next", "delta", "raw"])
    model.cache[key] = fn
    return fn


def fly(model, law: FeedbackLaw, x0, duration: float, *, p=None, wind=None, steps_per_period: int = 64,
        name: str | None = None) -> Flight:
    """Fly ``model`` under ``law`` from ``x0`` at t = 0 for ``duration`` [s] (RK4, law at every stage).

    Parameters
    ----------
    model : Model
        Built with ``wind=True`` when ``wind`` is given.
    law : FeedbackLaw
    x0 : array_like (6,)
    duration : float
        [s], rounded up to whole steps.
    p : array_like, optional
        Model parameters (the model's defaults).
    wind : callable, optional
        ``wind(t) -> (wind_x, wind_z)`` [m/s] (for example a :class:`Gust`).
    steps_per_period : int
        RK4 steps per wingbeat (>= 8).
    name : str, optional
        The flight's name (the law's when omitted).

    Returns
    -------
    Flight
        Times [s], states, applied and commanded tail pitch [rad], wind, altitude [m] and saturation.

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> lqr = oo.periodic_lqr(model, trim)
    >>> x0 = trim.x0.copy()
    >>> x0[model.description.index("states", "theta")] += 0.1     # a 0.1 rad pitch upset
    >>> flight = oo.fly(model, lqr.law(model), x0, 3.0, p=trim.p)
    """
    d = model.description
    x0 = np.asarray(x0, float).ravel()
    if x0.size != model.nx or not np.all(np.isfinite(x0)):
        raise ValueError(f"x0 = {x0.tolist()}; expected {model.nx} finite states {list(d.state_names)}")
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration = {duration!r}; expected a finite time > 0 [s]")
    if isinstance(steps_per_period, bool) or not isinstance(steps_per_period, (int, np.integer)) or steps_per_period < 8:
        raise ValueError(f"steps_per_period = {steps_per_period!r}; expected an integer >= 8")
    if wind is not None and "wind_z" not in d.control_names:
        raise ValueError("wind given but the model has no wind inputs; expected build_model(..., wind=True)")
    if not isinstance(law, FeedbackLaw):
        raise ValueError(f"law is a {type(law).__name__}; expected a FeedbackLaw")
    p = model.default_p if p is None else np.asarray(p, float).ravel()
    h = model.period_of(p) / steps_per_period
    n = int(math.ceil(duration / h - 1e-9))
    t = h * np.arange(n + 1)
    th = 0.5 * h * np.arange(2 * n + 1)  # the stage times
    xr, dr = law.reference(th)
    K = law.gains(th)
    wz = np.asarray(wind(th)[1], float) if wind is not None else np.zeros(th.size)
    blocks = np.vstack([dr, K.T, xr, wz, law.integral_gains(th)])  # (3 + 2 n_law, 2 n + 1) at the stage times
    data = np.vstack([blocks[:, 0:-1:2], blocks[:, 1::2], blocks[:, 2::2]])
    ns = len(law.states)
    sel = np.zeros((ns + 1, model.nx))
    sel[np.arange(ns), list(law.state_index)] = 1.0
    if law.integral_of is not None:
        sel[ns, law.state_index[law.states.index(law.integral_of)]] = 1.0
    step = _step_function(model, ns)
    acc = step.mapaccum("cl_rk4_horizon", n, [0], [0])
    with interruptible():
        Xa, dl, raw = acc(np.append(x0, 0.0), t[:-1], h, data, sel, law.tail_lower, law.tail_upper, p)
    Xa = np.hstack([np.append(x0, 0.0)[:, None], np.asarray(Xa, float)]).T
    X, zeta = Xa[:, :model.nx], Xa[:, model.nx]
    dl, raw = np.asarray(dl, float), np.asarray(raw, float)
    last_raw, last = law.command(t[-1:], X[-1:], zeta[-1:])
    applied = np.concatenate([dl[0], last])
    command = np.concatenate([raw[0], last_raw])
    viol = float(np.max(np.maximum(np.maximum(dl - law.tail_upper, law.tail_lower - dl), 0.0)))
    clipped = float(np.mean((raw > law.tail_upper) | (raw < law.tail_lower)))
    return Flight(name=name or law.name, t=t, x=X, tail_pitch=applied, tail_command=command, wind_z=wz[::2],
                  altitude=-X[:, d.index("states", "z_E")], tail_lower=law.tail_lower, tail_upper=law.tail_upper,
                  limit_violation=viol, saturated_fraction=clipped, steps_per_period=int(steps_per_period),
                  info={"integral_state": zeta} if law.integral_of is not None else {},
                  state_names=tuple(d.state_names))
