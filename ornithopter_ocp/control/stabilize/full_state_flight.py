"""Nonlinear flights of the 6-DOF model with its servos under a full-state law (or open loop), with gusts.

RK4 at a fixed step (64 per wingbeat by default); the law, the servo commands and the wind are evaluated at every
stage: ``command = clip(u_trim + K(t) (x_red - x*_red(t)), travel)``, the servo states follow their commands
through the servo model, the wind enters as the model's ``wind_x, wind_y, wind_z`` controls. Reported per flight:
the largest rate the law asks of each servo, ``|command - deflection| / tau`` (the rate a linear servo would move
at), the largest rate the servos moved at (never above their limit: it is in the model), and the largest deviations
from the trim orbit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...core.interrupts import interruptible
from ...periodic.collocation import interpolate_nodes
from .law import Gust

__all__ = ["SideGust", "VerticalGust", "FullStateFlight", "fly_full_state"]


class _Gust(Gust):
    """A 1-cosine gust (the planar law's :class:`~ornithopter_ocp.control.stabilize.law.Gust`: its fields and
    checks), in three components."""

    def shape(self, t) -> np.ndarray:
        s = (np.asarray(t, float) - self.start) / self.duration
        return np.where((s >= 0) & (s <= 1), 0.5 * self.amplitude * (1.0 - np.cos(2 * np.pi * s)), 0.0)


class VerticalGust(_Gust):
    """A 1-cosine updraft of peak ``amplitude`` [m/s] (up +) over ``duration`` [s] from ``start`` [s]."""

    def __call__(self, t) -> np.ndarray:
        """Inertial wind (x, y, z; z down +) [m/s] at times t, shape (3, len(t))."""
        w = self.shape(t)
        return np.vstack([np.zeros_like(w), np.zeros_like(w), -w])

    def to_json(self) -> dict:
        """Shape, direction, amplitude, duration, start."""
        return {"shape": "1-cosine", "direction": "vertical, upward positive", "amplitude_mps": self.amplitude,
                "duration_s": self.duration, "start_s": self.start}


class SideGust(_Gust):
    """A 1-cosine side gust of peak ``amplitude`` [m/s] along +y_E (air moving to the right: from the left)."""

    def __call__(self, t) -> np.ndarray:
        """Inertial wind (x, y, z) [m/s] at times t, shape (3, len(t))."""
        w = self.shape(t)
        return np.vstack([np.zeros_like(w), w, np.zeros_like(w)])

    def to_json(self) -> dict:
        """Shape, direction, amplitude, duration, start."""
        return {"shape": "1-cosine", "direction": "lateral, towards +y_E (from the left)",
                "amplitude_mps": self.amplitude, "duration_s": self.duration, "start_s": self.start}


@dataclass(frozen=True, kw_only=True)
class FullStateFlight:
    """A 6-DOF flight with servos (SI units, radians).

    Attributes
    ----------
    name : str
        The flight's name.
    t : ndarray (n,)
        Times [s]; ``x`` (n, nx) the states (servo deflections last), ``command`` (n, nu) the servo commands.
    controls : tuple of str
        The commanded controls.
    max_commanded_rate : dict
        Per control: the largest ``|command - deflection| / tau`` over the RK4 stages [rad/s].
    max_servo_rate : dict
        Per control: the largest rate the servo moved at [rad/s].
    deviations : dict
        Largest |deviation| from the trim orbit: ``altitude_m``, ``bank_rad``, ``sideslip_rad``, ``pitch_rad``,
        ``heading_rad`` (heading change from the start), ``airspeed_mps``.
    final : dict
        The same deviations at the end.
    info : dict
        The gust and the law.
    """

    name: str
    t: np.ndarray
    x: np.ndarray
    command: np.ndarray
    controls: tuple
    max_commanded_rate: dict
    max_servo_rate: dict
    deviations: dict
    final: dict
    info: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        """Time histories (thinned to every wingbeat's 8th step) and the summary numbers."""
        step = max(1, self.t.size // 400)
        return {"name": self.name, "controls": list(self.controls), "max_commanded_rate_rad_s": self.max_commanded_rate,
                "max_servo_rate_rad_s": self.max_servo_rate, "max_deviation": self.deviations,
                "final_deviation": self.final, "t_s": self.t[::step], "x": self.x[::step],
                "command_rad": self.command[::step], **self.info}


def _flow_function(model):
    return model.compiled_flow().function  # the original flow when it is not compiled


def fly_full_state(model, trim, law, duration: float, *, wind=None, x0=None, steps_per_period: int = 64,
                   name: str = "closed loop") -> FullStateFlight:
    """Fly the model with servos from the trim orbit (or ``x0``) under ``law`` (None: open loop, the trim's
    commands held).

    Parameters
    ----------
    model : Model
        The 6-DOF model with servos and wind controls (``with_servos(build_model(v, dof=6, wind=True))``).
    trim : TrimResult
        The trim of the model with servos (without wind) the flight starts on and deviates from.
    law : FullStateLqr or None
        The law; None for the open loop.
    duration : float
        [s], rounded up to whole steps.
    wind : callable, optional
        ``wind(t) -> (3, len(t))`` inertial wind [m/s] (:class:`VerticalGust`, :class:`SideGust`).
    x0 : array_like, optional
        Start state (the trim's x0 by default; the servo states at the trim's commands).
    steps_per_period : int
        RK4 steps per wingbeat (>= 8).
    name : str
        The flight's name.
    """
    d = model.description
    if "wind_y" not in d.control_names:
        raise ValueError("the model has no wind inputs; expected with_servos(build_model(..., dof=6, wind=True))")
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration = {duration!r}; expected a finite time > 0 [s]")
    if isinstance(steps_per_period, bool) or not isinstance(steps_per_period, (int, np.integer)) or \
            steps_per_period < 8:
        raise ValueError(f"steps_per_period = {steps_per_period!r}; expected an integer >= 8")
    servos = model.options["servos"]
    controls = tuple(s.control for s in servos)
    T = trim.period_s
    h = T / steps_per_period
    n = int(math.ceil(duration / h - 1e-9))
    th = 0.5 * h * np.arange(2 * n + 1)  # the stage times
    x_start = np.asarray(trim.x0 if x0 is None else x0, float).copy()
    ui = [d.index("controls", c) for c in controls]
    iw = [d.index("controls", f"wind_{c}") for c in "xyz"]
    u_trim = np.array([trim.u[trim.control_names.index(c)] for c in controls])
    lo, hi = np.array([s.lower for s in servos]), np.array([s.upper for s in servos])
    tau = np.array([s.time_constant for s in servos])
    pos_idx = [d.index("states", f"{c}_servo") for c in controls]
    if law is not None:
        fb = d.indices("states", law.states)
        red = trim.orbit.state_names
        rows = [list(red).index(s) for s in law.states]
        xr = interpolate_nodes(trim.mesh, trim.X[rows], np.mod(th, T) / T)  # (n_fb, stages)
        K = law.gains(th)
    W = wind(th) if wind is not None else np.zeros((3, th.size))
    f = _flow_function(model)
    p = np.asarray(trim.p, float)
    u_full = np.zeros(len(d.controls))

    def stage(k, x):
        cmd = u_trim if law is None else np.clip(u_trim + K[k] @ (x[fb] - xr[:, k]), lo, hi)
        u_full[ui] = cmd
        u_full[iw] = W[:, k]
        return np.asarray(f(th[k], x, u_full, p)[0], float).ravel(), cmd

    X = np.empty((n + 1, x_start.size))
    C = np.empty((n + 1, len(controls)))
    X[0] = x_start
    max_cmd_rate = np.zeros(len(controls))
    max_servo_rate = np.zeros(len(controls))
    with interruptible():
        x = x_start
        for i in range(n):
            k0, k1, k2 = 2 * i, 2 * i + 1, 2 * i + 2
            f1, c1 = stage(k0, x)
            f2, c2 = stage(k1, x + 0.5 * h * f1)
            f3, c3 = stage(k1, x + 0.5 * h * f2)
            f4, c4 = stage(k2, x + h * f3)
            C[i] = c1
            for cc, xx, ff in ((c1, x, f1), (c2, x + 0.5 * h * f1, f2), (c3, x + 0.5 * h * f2, f3),
                               (c4, x + h * f3, f4)):
                max_cmd_rate = np.maximum(max_cmd_rate, np.abs(cc - xx[pos_idx]) / tau)
                max_servo_rate = np.maximum(max_servo_rate, np.abs(ff[pos_idx]))
            x = x + h / 6.0 * (f1 + 2 * f2 + 2 * f3 + f4)
            X[i + 1] = x
        C[n] = stage(2 * n, x)[1]
    t = h * np.arange(n + 1)
    dev, final = _deviations(model, trim, t, X, W[:, ::2])
    info = {"gust": wind.to_json() if hasattr(wind, "to_json") else None,
            "law": "full-state periodic LQR" if law is not None else "open loop (trim commands held)",
            "method": f"RK4, {steps_per_period} steps per wingbeat, law, servos and wind at every stage"}
    return FullStateFlight(name=name, t=t, x=X, command=C, controls=controls,
                           max_commanded_rate=dict(zip(controls, max_cmd_rate.tolist())),
                           max_servo_rate=dict(zip(controls, max_servo_rate.tolist())), deviations=dev,
                           final=final, info=info)


def _dcm(phi, theta, psi) -> np.ndarray:
    """Body -> inertial rotation of Euler 3-2-1 angles (numbers)."""
    cf, sf, ct, st, cp, sp = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    return np.array([[ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
                     [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
                     [-st, sf * ct, cf * ct]])


def _deviations(model, trim, t, X, wind) -> tuple[dict, dict]:
    """Largest and final deviations from the trim orbit (the reference at the same phase; the trim is level, so its
    altitude repeats every beat). Airspeed and sideslip are relative to the air (the wind (3, n) at the samples)."""
    d = model.description
    names = list(trim.orbit.state_names)
    ref = interpolate_nodes(trim.mesh, trim.X, np.mod(t, trim.period_s) / trim.period_s)  # (nx, n)
    ix = {n: d.index("states", n) for n in ("z_E", "phi", "theta", "psi", "u", "v", "w")}
    ir = {n: names.index(n) for n in ix}
    air = np.stack([X[:, ix["u"]], X[:, ix["v"]], X[:, ix["w"]]])
    for k in range(t.size):  # body-axis velocity through the air: v - C^T wind
        if np.any(wind[:, k]):
            air[:, k] -= _dcm(X[k, ix["phi"]], X[k, ix["theta"]], X[k, ix["psi"]]).T @ wind[:, k]
    V = np.sqrt((air**2).sum(axis=0))
    Vr = np.sqrt(ref[ir["u"]] ** 2 + ref[ir["v"]] ** 2 + ref[ir["w"]] ** 2)
    series = {"altitude_m": -(X[:, ix["z_E"]] - ref[ir["z_E"]]), "bank_rad": X[:, ix["phi"]] - ref[ir["phi"]],
              "pitch_rad": X[:, ix["theta"]] - ref[ir["theta"]],
              "heading_rad": X[:, ix["psi"]] - X[0, ix["psi"]],
              "sideslip_rad": np.arcsin(np.clip(air[1] / V, -1, 1)) - np.arcsin(np.clip(ref[ir["v"]] / Vr, -1, 1)),
              "airspeed_mps": V - Vr}
    dev = {k: float(np.max(np.abs(v))) for k, v in series.items()}
    final = {k: float(v[-1]) for k, v in series.items()}
    return dev, final
