"""The Riccati differential equation of a planned flight: the reference flight, its linearisation and the
cost-to-go ``P(t)`` that both tracking controllers use (the time-varying LQR as its gains, the predictive
controller as its terminal cost).

The reference is the plan's tail-pitch schedule flown by CVODES on the nominal model from the trim's start, at
every RK4 stage time of ``steps_per_period`` steps per wingbeat. Along it the Riccati equation
``-dP/dt = A'P + PA - P B R^-1 B' P + Q`` of the fed-back states (with, optionally, the integral of one of
them first) is integrated backwards by RK4 from the periodic LQR solution of the trim orbit at the flight's end
(the plan ends back on the orbit at the start's flapping phase).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...analysis.simulate import simulate_cvodes
from .linear import augment_lqr

__all__ = ["TrackingRiccati", "tracking_riccati", "check_schedule"]


@dataclass(frozen=True, kw_only=True)
class TrackingRiccati:
    """The reference flight and the Riccati solution along it (SI units, radians).

    Attributes
    ----------
    t : ndarray (L,)
        The RK4 stage times [s] (half steps), from 0 to the schedule's end.
    X : ndarray (L, nx)
        The reference flight's states there (every state of the model).
    tail_pitch : ndarray (L,)
        The planned tail pitch there [rad].
    names : tuple of str
        The cost's states (``int_<state>`` first when an integral is fed back).
    rows : tuple of int
        The positions of the fed-back states in the model's state vector.
    P : ndarray (L, n, n)
        The cost-to-go at ``t``.
    K : ndarray (L, n)
        The LQR gains ``-R^-1 B' P`` at ``t`` [rad per SI unit].
    Q, R : ndarray
        The weights.
    integral : str or None
        The integrated state.
    A, B : ndarray (L, n, n), (L, n, 1)
        The linearisation of the cost's states at ``t`` (``d/dt dx = A dx + B du``; SI, per rad).

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> from ornithopter_ocp.control.stabilize.stabilization import TRACKING_STATES, tracking_weights
    >>> from ornithopter_ocp.control.stabilize.tracking_riccati import tracking_riccati
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> plan = oo.plan_altitude_change(model, trim, target_altitude=11.0, duration=5.0, progress=None)
    >>> w = tracking_weights()
    >>> terminal = oo.periodic_lqr(model, trim, weights=w, states=TRACKING_STATES, integral="z_E")
    >>> ric = tracking_riccati(model, trim, oo.TailSchedule.linear(plan.t_s, plan.tail_pitch), terminal, weights=w,
    ...                        states=TRACKING_STATES, integral="z_E")
    >>> ric.P.shape[1:]                                     # the altitude's integral and five states
    (6, 6)
    """

    t: np.ndarray
    X: np.ndarray
    tail_pitch: np.ndarray
    names: tuple
    rows: tuple
    P: np.ndarray
    K: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    integral: str | None
    A: np.ndarray | None = None
    B: np.ndarray | None = None


def check_schedule(schedule, period: float) -> float:
    """The length [s] of a linear tail schedule over whole wingbeats from t = 0 (else a ValueError).

    Parameters
    ----------
    schedule : TailSchedule
        The plan.
    period : float
        The wingbeat [s].

    Examples
    --------
    >>> import ornithopter_ocp as oo
    >>> from ornithopter_ocp.control.stabilize.tracking_riccati import check_schedule
    >>> check_schedule(oo.TailSchedule.linear([0.0, 0.25], [0.16, 0.16]), 0.125)
    0.25
    """
    H = float(schedule.times[-1]) if getattr(schedule, "kind", None) == "linear" else None
    if H is None or abs(H / period - round(H / period)) > 1e-9 or round(H / period) < 1:
        raise ValueError("schedule: expected a linear tail schedule over whole wingbeats from t = 0 "
                         f"(got kind {schedule.kind!r}, end {H!r} s, wingbeat {period:g} s)")
    return H


def _linearisation(model, trim, th, X, dl, rows, ic):
    d = model.description
    u = np.zeros((len(d.controls), th.size))
    u[ic] = dl
    jac = model.compiled_jacobian().function.map("tracking_jacobians", "serial", th.size, [3], [])
    _, A, B = jac(th, X.T, u, trim.p)
    A = np.asarray(A, float).reshape(model.nx, th.size, model.nx).transpose(1, 0, 2)[:, rows][:, :, rows]
    B = np.asarray(B, float).reshape(model.nx, th.size, len(d.controls)).transpose(1, 0, 2)[:, rows][:, :, [ic]]
    return A, B


def tracking_riccati(model, trim, schedule, terminal, *, weights, steps_per_period: int = 64, states,
                     integral: str | None) -> TrackingRiccati:
    """The reference flight of ``schedule`` from ``trim.x0`` and the Riccati solution along it.

    Parameters
    ----------
    model : Model
        The nominal model.
    trim : TrimResult
        The start (and end) orbit.
    schedule : TailSchedule
        The planned tail pitch, linear over whole wingbeats from t = 0.
    terminal : PeriodicLqr
        The trim's periodic LQR with the same ``states`` and ``integral``: its P at phase 0 ends the equation.
    weights : LqrWeights
        Bryson weights.
    steps_per_period : int
        RK4 steps per wingbeat.
    states : sequence of str
        The fed-back states.
    integral : str or None
        A state whose error is integrated too.

    Returns
    -------
    TrackingRiccati
        The reference and ``P``, ``K`` at every RK4 stage time.

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> from ornithopter_ocp.control.stabilize.stabilization import TRACKING_STATES, tracking_weights
    >>> from ornithopter_ocp.control.stabilize.tracking_riccati import tracking_riccati
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> plan = oo.plan_altitude_change(model, trim, target_altitude=11.0, duration=5.0, progress=None)
    >>> w = tracking_weights()
    >>> terminal = oo.periodic_lqr(model, trim, weights=w, states=TRACKING_STATES, integral="z_E")
    >>> ric = tracking_riccati(model, trim, oo.TailSchedule.linear(plan.t_s, plan.tail_pitch), terminal, weights=w,
    ...                        states=TRACKING_STATES, integral="z_E")
    """
    d = model.description
    H = check_schedule(schedule, trim.period_s)
    if tuple(terminal.states) != tuple(states) or terminal.integral != integral:
        raise ValueError(f"terminal LQR states {list(terminal.states)} (integral {terminal.integral!r}); expected "
                         f"{list(states)} (integral {integral!r})")
    rows = d.indices("states", states)
    h = trim.period_s / steps_per_period
    n = int(round(H / h))
    th = 0.5 * h * np.arange(2 * n + 1)
    X = simulate_cvodes(model, trim.x0, H, schedule, trim.p, t_out=th, rtol=1e-10, atol=1e-10).x
    dl = schedule.value(th)
    ic = d.index("controls", "tail_pitch")
    A, B = _linearisation(model, trim, th, X, dl, rows, ic)
    names = tuple(states)
    if integral is not None:
        A, B = augment_lqr(A, B, tuple(states).index(integral))
        names = (f"int_{integral}",) + names
    Q, R = weights.Q(names), weights.R()
    Ri = np.linalg.inv(R)

    def rde(P, k):  # -dP/dt at half-step index k
        Ak, Bk = A[k], B[k]
        return Ak.T @ P + P @ Ak - P @ Bk @ Ri @ Bk.T @ P + Q

    P = np.empty((th.size,) + Q.shape)
    P[-1] = terminal.P[0]
    for k in range(n - 1, -1, -1):  # backwards from t_{k+1} to t_k (stage indices 2k + 2, 2k + 1, 2k)
        Pe = P[2 * k + 2]
        k1 = rde(Pe, 2 * k + 2)
        k2 = rde(Pe + h / 2 * k1, 2 * k + 1)
        k3 = rde(Pe + h / 2 * k2, 2 * k + 1)
        k4 = rde(Pe + h * k3, 2 * k)
        Pk = Pe + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        P[2 * k] = 0.5 * (Pk + Pk.T)
        P[2 * k + 1] = 0.5 * (P[2 * k] + Pe)
    K = -(Ri @ np.swapaxes(B, -1, -2) @ P)[:, 0, :]
    return TrackingRiccati(t=th, X=X, tail_pitch=dl, names=names, rows=tuple(rows), P=P, K=K, Q=Q, R=R,
                           integral=integral, A=A, B=B)
