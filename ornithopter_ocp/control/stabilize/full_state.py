"""Full-state periodic LQR in six degrees of freedom, with the servos in the model.

The plant is the 6-DOF model with a servo on every actuated control
(:func:`~ornithopter_ocp.vehicle.actuated.with_servos`): its reduced state is (phi, theta, u, v, w, p, q, r) and the
servo deflections, its inputs the servo commands. The law is phase-scheduled on the trim orbit::

    command(t) = clip(u_trim + K(t) (x_red - x*_red(t)), travel)

with ``K`` the periodic Riccati gain of the sampled system (the input held over each interval of the trim's mesh,
48 per wingbeat by default), held over each interval: a digital law at the mesh rate (384 Hz at 8 Hz). The
continuous-time Riccati collocation of the planar law is left out here: its Newton matrix has (n^2)^2 blocks per
node, 16 s a solve for the 11 states. Cross-check: the closed loop's multipliers with the state fed back
continuously and with it sampled at the interval starts (the same gains) agree to O(h). Bryson weights: :data:`FULL_STATE_MAX_DEVIATIONS` for the
states, :data:`MAX_COMMAND` for the commands. Because the servos are states, a law that keeps its command error
below ``tau * rate_limit`` never asks a servo for more than its rate limit; the flights report the largest
rate the law asks for, ``|command - deflection| / tau``, against the limit.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...core.record import Check, SolveRecord
from ...core.result import Result
from ...periodic.riccati import condensed_monodromy, periodic_riccati_discrete, sampled_system
from .linear import match_distance

__all__ = ["FULL_STATE_MAX_DEVIATIONS", "MAX_COMMAND", "FullStateLqr", "full_state_lqr", "reduced_jacobians"]

#: Bryson's largest acceptable deviations of the fed-back states (SI, radians)
FULL_STATE_MAX_DEVIATIONS = {"phi": 0.15, "theta": 0.15, "u": 0.5, "v": 0.5, "w": 1.0, "p": 3.0, "q": 3.0,
                             "r": 1.0, "psi": 0.15}
#: Bryson's largest acceptable command deviations [rad] (and of the servo states)
MAX_COMMAND = {"tail_pitch": math.radians(10.0), "rudder": math.radians(10.0),
               "flap_differential": math.radians(5.0)}


@dataclass(frozen=True, kw_only=True)
class FullStateLqr(Result):
    """A periodic full-state LQR of the servo commands on a trim orbit of the model with servos.

    Attributes
    ----------
    states : tuple of str
        The fed-back states (the reduced periodic states, servo deflections included).
    controls : tuple of str
        The commanded controls.
    t_s : ndarray (N + 1,)
        Gain grid [s] (the trim mesh's interval boundaries).
    K : ndarray (N + 1, nu, n)
        Gains held from ``t_s[k]`` to ``t_s[k + 1]`` (the last row repeats the first): ``command = u_trim +
        K (x - x*)``.
    Q, R : ndarray
        Weights.
    u_trim : ndarray (nu,)
        The trim's commands [rad].
    lower, upper : ndarray (nu,)
        The servos' travel [rad].
    servos : tuple
        The :class:`~ornithopter_ocp.vehicle.servo.Servo` of each control.
    open_loop_multipliers, closed_loop_multipliers, sampled_closed_loop_multipliers : ndarray (complex)
        Of the linearisation: no feedback, the law as tabulated, the sampled law.
    record : SolveRecord
        ``riccati_periodicity``, ``multiplier_agreement``.
    trim : TrimResult
        The trim of the model with servos the law was designed on (not compared).
    """

    states: tuple
    controls: tuple
    t_s: np.ndarray
    K: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    u_trim: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    servos: tuple
    open_loop_multipliers: np.ndarray
    closed_loop_multipliers: np.ndarray
    sampled_closed_loop_multipliers: np.ndarray
    record: SolveRecord
    trim: Any = field(default=None, compare=False, repr=False)

    @property
    def max_abs_closed_loop(self) -> float:
        """Largest |multiplier| of the closed loop (linearisation)."""
        return float(np.abs(self.closed_loop_multipliers).max())

    def gains(self, t) -> np.ndarray:
        """K at times t (periodic; held over each interval), shape (len(t), nu, n).

        Parameters
        ----------
        t : array_like
            Times [s].
        """
        s = np.mod(np.asarray(t, float).ravel(), self.t_s[-1])
        k = np.clip(np.searchsorted(self.t_s, s, side="right") - 1, 0, self.K.shape[0] - 2)
        return self.K[k]

    def json_fields(self) -> dict:
        """Gains, weights, servos and the multipliers ([re, im])."""
        c = lambda z: [[complex(v).real, complex(v).imag] for v in z]  # noqa: E731
        return {"states": list(self.states), "controls": list(self.controls), "t_s": self.t_s, "K": self.K,
                "Q_diagonal": np.diag(self.Q), "R_diagonal": np.diag(self.R), "u_trim": self.u_trim,
                "travel_rad": [[lo, hi] for lo, hi in zip(self.lower, self.upper)],
                "servos": [s.to_json() for s in self.servos],
                "open_loop_multipliers": c(self.open_loop_multipliers),
                "closed_loop_multipliers": c(self.closed_loop_multipliers),
                "sampled_closed_loop_multipliers": c(self.sampled_closed_loop_multipliers),
                "max_abs_closed_loop_multiplier": self.max_abs_closed_loop, "record": self.record.to_json()}


def reduced_jacobians(model, trim, states, controls) -> tuple[np.ndarray, np.ndarray]:
    """``df/dx`` (rows and columns ``states``) and ``df/du`` (columns ``controls``) at every node of the orbit.

    Parameters
    ----------
    model : Model
        The model (its compiled Jacobian).
    trim : TrimResult
        The orbit.
    states, controls : sequence of str
        The rows/columns kept.
    """
    d = model.description
    n = trim.t.size
    comp = model.compiled_jacobian()
    _, A, B = comp.function.map(n)(trim.t, trim.X, trim.u, trim.p)
    nx, nu = model.nx, len(d.controls)
    A = np.asarray(A, float).reshape(nx, n, nx).transpose(1, 0, 2)
    B = np.asarray(B, float).reshape(nx, n, nu).transpose(1, 0, 2)
    rows, cols = d.indices("states", states), d.indices("controls", controls)
    return A[:, rows][:, :, rows], B[:, rows][:, :, cols]


def _sweep_change(Phi, G, W, P0) -> float:
    """Relative change of P(0) over one more backward period of the sampled Riccati recursion from P(T) = P(0):
    how periodic the solution is."""
    nx = Phi.shape[1]
    P = P0.copy()
    for k in range(Phi.shape[0] - 1, -1, -1):
        Qk, Sk, Rk = W[k][:nx, :nx], W[k][:nx, nx:], W[k][nx:, nx:]
        PG = P @ G[k]
        L = np.linalg.solve(Rk + G[k].T @ PG, PG.T @ Phi[k] + Sk.T)
        P = Qk + Phi[k].T @ P @ Phi[k] - (Phi[k].T @ PG + Sk) @ L
        P = 0.5 * (P + P.T)
    return float(np.abs(P - P0).max() / np.abs(P0).max())


def _weights(states, controls, max_deviation, max_command):
    dev = dict(FULL_STATE_MAX_DEVIATIONS, **dict(max_deviation or {}))
    cmd = dict(MAX_COMMAND, **dict(max_command or {}))
    for name, v in list(dev.items()) + list(cmd.items()):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"max deviation of {name!r} = {v!r}; expected a finite deviation > 0 (SI)")
    q = []
    for s in states:
        key = s[:-len("_servo")] if s.endswith("_servo") else s
        src = cmd if s.endswith("_servo") else dev
        if key not in src:
            raise ValueError(f"no Bryson deviation for state {s!r}; give it in max_deviation")
        q.append(1.0 / src[key] ** 2)
    return np.diag(q), np.diag([1.0 / cmd[c] ** 2 for c in controls])


def full_state_lqr(model, trim, *, max_deviation=None, max_command=None) -> FullStateLqr:
    """The periodic full-state LQR of a model with servos on a verified trim of it.

    Parameters
    ----------
    model : Model
        A model with servos (:func:`~ornithopter_ocp.vehicle.actuated.with_servos`).
    trim : TrimResult
        A verified trim of it (its mesh is the law's mesh).
    max_deviation : mapping of str to float, optional
        Bryson deviations replacing those of :data:`FULL_STATE_MAX_DEVIATIONS` (SI).
    max_command : mapping of str to float, optional
        Bryson command deviations replacing those of :data:`MAX_COMMAND` [rad].

    Returns
    -------
    FullStateLqr
    """
    servos = model.options.get("servos")
    if not servos:
        raise ValueError("the model has no servos; expected with_servos(model)")
    if not trim.success:
        raise ValueError("trim not verified (success=False); expected a verified trim")
    t0 = time.perf_counter()
    d = model.description
    states = tuple(d.periodic_states)
    controls = tuple(s.control for s in servos)
    Q, R = _weights(states, controls, max_deviation, max_command)
    A, B = reduced_jacobians(model, trim, states, controls)
    mesh, T = trim.mesh, trim.period_s
    Phi, G, W = sampled_system(A, B, Q, R, mesh=mesh, period=T)
    Pd, Kd, sweeps, d_conv = periodic_riccati_discrete(Phi, G, W)
    n, dg = mesh.intervals, mesh.degree
    bnd = np.arange(n + 1) * (dg + 1)
    # the law: the sampled gains held over each interval, the state fed back continuously
    Kb = np.concatenate([Kd, Kd[:1]])  # (N + 1, nu, n), periodic
    Ki = Kd[np.minimum(np.arange(trim.t.size) // (dg + 1), n - 1)]  # at every node: its interval's gain
    mo = np.linalg.eigvals(condensed_monodromy(A, mesh=mesh, period=T))
    mc = np.linalg.eigvals(condensed_monodromy(A + B @ Ki, mesh=mesh, period=T))
    Md = np.eye(len(states))
    for k in range(n):
        Md = (Phi[k] + G[k] @ Kd[k]) @ Md
    ms = np.linalg.eigvals(Md)
    periodicity = _sweep_change(Phi, G, W, Pd[0])
    checks = (Check(name="riccati_periodicity", value=periodicity if d_conv else math.nan, tolerance=1e-9,
                    description=f"max |P(0) after one more backward period - P(0)| / max |P(0)| of the sampled "
                                f"system's periodic Riccati solution (converged in {sweeps} backward periods)"),
              Check(name="multiplier_agreement", value=match_distance(mc, ms), tolerance=2e-2,
                    description="max |mu(state fed back continuously) - mu(state sampled at the interval starts)| "
                                "of the closed loop (the same held gains; O(h))"))
    record = SolveRecord(converged=bool(d_conv), status="converged" if d_conv else "not converged",
                         method="periodic Riccati of the sampled system (input held over each mesh interval), "
                         "backward iteration", iterations=int(sweeps), solve_time_s=time.perf_counter() - t0,
                         residuals={"riccati_periodicity": periodicity}, checks=checks)
    ui = d.indices("controls", controls)
    return FullStateLqr(states=states, controls=controls, t_s=trim.t[bnd], K=Kb, Q=Q, R=R,
                        u_trim=np.asarray(trim.u)[ui], lower=np.array([s.lower for s in servos]),
                        upper=np.array([s.upper for s in servos]), servos=tuple(servos), open_loop_multipliers=mo,
                        closed_loop_multipliers=mc, sampled_closed_loop_multipliers=ms, record=record, trim=trim)
