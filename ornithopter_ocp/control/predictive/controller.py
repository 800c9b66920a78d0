"""Nonlinear model predictive control of the tail: a receding-horizon optimal-control problem re-solved at
every control update, as a real-time iteration (one SQP step per update, as acados does).

At each update the horizon's ``N`` intervals of the nonlinear model (RK4, :mod:`~ornithopter_ocp.control.predictive.
prediction`) are evaluated along the previous solution shifted by one interval, and linearised there with their
exact Jacobians either along the planned flight (the default: computed once before the flight, a multi-level
iteration with frozen sensitivities) or at that iterate (the full Gauss-Newton step); the structured QP
(:mod:`~ornithopter_ocp.control.predictive.qp`, HPIPM) with the measured state as its start gives the new
trajectory, and its first command is applied, held over the interval. ``iterations > 1`` takes more SQP steps per
update. The cost is the tracking LQR's: the Bryson weights on the fed-back states and the altitude error's
integral, the command's deviation from the plan, and the time-varying LQR's cost-to-go ``P(t_N)`` at the end of the
horizon (:mod:`~ornithopter_ocp.control.stabilize.tracking_riccati`); where no constraint is active the controller
is that LQR held over each update, to first order in the update interval. What it adds are the constraints, which
the LQR can only clip: the tail's band within the servo's travel, and the servo's rate ``|u - s| / tau <=
rate_limit`` (the servo's own model, :mod:`~ornithopter_ocp.vehicle.servo`), and the nonlinear prediction.

Offset-free (the default, ``disturbance_window``): the controller's own one-step prediction error, estimated phase
by phase of the wingbeat, is added to the prediction as a persistent disturbance, and its cost-to-go beyond the
horizon to the terminal cost (:mod:`~ornithopter_ocp.control.predictive.offset`): under a model error the
controller anticipates the error instead of waiting for the altitude's integral to build up against it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .offset import DisturbanceEstimate, disturbance_gains
from .prediction import horizon_function, interval_function, interval_value_function
from .qp import HorizonQp, QpFailure

__all__ = ["MpcSettings", "PredictiveController", "JACOBIANS", "MPC_MINIMA", "plan_jacobians"]

#: where the QP's dynamics are linearised: along the planned flight (frozen, the map's value at the iterate), or
#: at the iterate itself (the full Gauss-Newton step)
JACOBIANS = ("plan", "iterate")
#: the smallest value of each of the settings' counts (an integer at least this)
MPC_MINIMA = {"updates_per_beat": 2, "horizon_beats": 1, "substeps": 1, "iterations": 1}


@dataclass(frozen=True)
class MpcSettings:
    """The predictive controller's discretisation and iterations.

    Attributes
    ----------
    updates_per_beat : int
        Control updates (and horizon intervals) per wingbeat.
    horizon_beats : int
        Wingbeats ahead.
    substeps : int
        RK4 steps of the controller's model per interval.
    iterations : int
        SQP steps per update (1: the real-time iteration).
    max_commanded_rate : float or None
        Bryson weight of the rate asked of the servo, ``(u - s) / tau`` [rad/s] (None: no such cost, the tracking
        LQR's cost alone).
    jacobians : {"plan", "iterate"}
        The dynamics' Jacobians in the QP: along the planned flight (computed once; the nonlinear map is evaluated
        at the iterate, so a fixed point of the iterations satisfies the nonlinear model's dynamics, its optimality
        that of the plan's linearisation: a multi-level iteration with frozen sensitivities), or at the iterate
        (the full Gauss-Newton step).
    disturbance_window : int or None
        Wingbeats of the running median of the prediction errors, phase by phase, that estimates the model error
        (the offset-free controller; a transient shorter than half the window, such as a gust, is left to the
        feedback). Default 16 (2 s on the Cybird-P1). None: no estimate (the tracking LQR's cost and the nominal
        model alone, whose altitude's integral removes an offset over tens of seconds).
    disturbance_gain : float
        Gain per wingbeat, in (0, 1], of the first-order filter after the median (its time constant about
        ``1 / gain`` wingbeats). Default 0.3.

    Examples
    --------
    >>> from ornithopter_ocp.control.predictive.controller import MpcSettings
    >>> MpcSettings().intervals                             # 16 updates per wingbeat, one wingbeat ahead
    16
    """

    updates_per_beat: int = 16
    horizon_beats: int = 1
    substeps: int = 2
    iterations: int = 1
    max_commanded_rate: float | None = None
    jacobians: str = "plan"
    disturbance_window: int | None = 16
    disturbance_gain: float = 0.3

    def __post_init__(self) -> None:
        if self.jacobians not in JACOBIANS:
            raise ValueError(f"MpcSettings.jacobians = {self.jacobians!r}; expected one of {list(JACOBIANS)}")
        g = self.disturbance_gain
        if isinstance(g, bool) or not isinstance(g, (int, float)) or not math.isfinite(g) or not 0 < g <= 1:
            raise ValueError(f"MpcSettings.disturbance_gain = {g!r}; expected a gain in (0, 1] per wingbeat")
        w = self.disturbance_window
        if w is not None and (isinstance(w, bool) or not isinstance(w, (int, np.integer)) or w < 1):
            raise ValueError(f"MpcSettings.disturbance_window = {w!r}; expected an integer >= 1 [wingbeats] or None")
        r = self.max_commanded_rate
        if r is not None and (isinstance(r, bool) or not isinstance(r, (int, float)) or not math.isfinite(r) or r <= 0):
            raise ValueError(f"MpcSettings.max_commanded_rate = {r!r}; expected a rate > 0 [rad/s] or None")
        for name, low in MPC_MINIMA.items():
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
                raise ValueError(f"MpcSettings.{name} = {v!r}; expected an integer >= {low}")

    @property
    def intervals(self) -> int:
        """Intervals of the horizon."""
        return self.updates_per_beat * self.horizon_beats

    def to_json(self) -> dict:
        """The settings, and the method in words."""
        return {"updates_per_beat": self.updates_per_beat, "horizon_beats": self.horizon_beats,
                "intervals": self.intervals, "substeps": self.substeps, "sqp_iterations_per_update": self.iterations,
                "max_commanded_rate_rad_s": self.max_commanded_rate, "jacobians": self.jacobians,
                "disturbance_window_beats": self.disturbance_window, "disturbance_gain_per_beat": self.disturbance_gain,
                "method": ("real-time iteration: one Gauss-Newton SQP step per update" if self.iterations == 1 else
                           f"{self.iterations} Gauss-Newton SQP steps per update") +
                ", structured QP by HPIPM, linearised about the shifted solution" +
                ("" if self.disturbance_window is None else
                 "; offset-free: the prediction error estimated per phase, in the prediction and the cost-to-go")}


def plan_jacobians(model, p, riccati, settings: MpcSettings):
    """The Jacobians ``A`` (K, nx + 1, nx + 1) and ``B`` (K, nx + 1, 1) of every control interval's map along the
    planned flight of ``riccati`` (K intervals; one mapped evaluation, before the flight).

    Parameters
    ----------
    model : Model
        The controller's model.
    p : array_like
        Its parameters.
    riccati : TrackingRiccati
        The reference flight.
    settings : MpcSettings
        The discretisation.

    Returns
    -------
    tuple of ndarray
        ``(A, B)``.

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> from ornithopter_ocp.control.predictive.controller import plan_jacobians
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> setup = oo.predictive_setup(model, trim, target_altitude=11.0, duration=5.0)
    >>> A, B = plan_jacobians(setup.model, setup.trim.p, setup.riccati, setup.settings)
    """
    p = np.asarray(p, float)
    dt = float(model.period_of(p)) / settings.updates_per_beat
    stride = int(round(dt / float(riccati.t[1] - riccati.t[0])))
    K = (riccati.t.size - 1) // stride
    iz = model.description.index("states", "z_E")
    idx = np.arange(K) * stride
    X = np.zeros((K, model.nx + 1))
    X[:, :-1] = riccati.X[idx]
    z = riccati.X[np.arange(K + 1) * stride, iz]
    F = interval_function(model, dt=dt, substeps=settings.substeps).map("mpc_plan", "thread", K, [4], [])
    _, A, B = F(X.T, riccati.tail_pitch[idx][None, :], np.arange(K) * dt, np.vstack([z[:-1], z[1:]]), p)
    n = model.nx + 1
    return np.asarray(A, float).reshape(n, K, n).transpose(1, 0, 2), np.asarray(B, float).T[:, :, None]


class PredictiveController:
    """The receding-horizon tail controller about a reference flight.

    Parameters
    ----------
    model : Model
        The controller's (nominal) model, with servos.
    p : array_like
        Its parameters.
    riccati : TrackingRiccati
        The reference flight and the cost (weights ``Q``, ``R``, cost-to-go ``P``) on its grid; it must cover the
        flight plus the horizon.
    servo : Servo
        The tail servo (travel and rate limit).
    settings : MpcSettings
        Discretisation and iterations.
    tail_range : (float, float), optional
        The band the command stays in [rad] (within the servo's travel; default the travel).
    jacobians : tuple of ndarray, optional
        :func:`plan_jacobians` of the same reference and settings (computed at the first update when absent).
    gains : ndarray, optional
        :func:`~ornithopter_ocp.control.predictive.offset.disturbance_gains` of the same reference and settings
        (computed at the first update when absent; unused without a disturbance estimate).

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> from ornithopter_ocp.control.predictive.setup import predictive_setup
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> setup = predictive_setup(model, trim, target_altitude=11.0, duration=5.0)
    >>> ctrl = setup.controller()
    >>> u = ctrl.update(0, setup.start_state())            # the first tail command [rad]
    """

    def __init__(self, model, p, riccati, servo, settings: MpcSettings, tail_range=None, jacobians=None,
                 gains=None) -> None:
        d = model.description
        if "tail_pitch_servo" not in d.state_names:
            raise ValueError("model has no tail servo state; expected with_servos(model) (the controller commands "
                             "the servo)")
        if not isinstance(settings, MpcSettings):
            raise ValueError(f"settings is a {type(settings).__name__}; expected MpcSettings")
        if riccati.integral != "z_E" or np.shape(riccati.X)[1:] != (model.nx,):
            raise ValueError(f"riccati: integral {riccati.integral!r}, states {np.shape(riccati.X)[1:]}; expected the "
                             f"altitude's integral 'z_E' and the model's {model.nx} states")
        self.model, self.p, self.ric, self.servo, self.s = model, np.asarray(p, float), riccati, servo, settings
        self.nx = model.nx + 1
        self.T = float(model.period_of(self.p))
        self.dt = self.T / settings.updates_per_beat
        half = float(riccati.t[1] - riccati.t[0])
        stride = self.dt / half
        if abs(stride - round(stride)) > 1e-9:
            raise ValueError(f"the reference grid ({half:g} s) does not divide the control interval ({self.dt:g} s); "
                             "expected 2 steps_per_period of the reference a multiple of updates_per_beat")
        self.stride = int(round(stride))
        self.last_nodes = (riccati.t.size - 1) // self.stride
        N = settings.intervals
        self.F = horizon_function(model, dt=self.dt, substeps=settings.substeps, intervals=N)
        self.values = interval_value_function(model, dt=self.dt, substeps=settings.substeps, intervals=N)
        if jacobians is not None and (np.shape(jacobians[0]) != (self.last_nodes, self.nx, self.nx)
                                      or np.shape(jacobians[1]) != (self.last_nodes, self.nx, 1)):
            raise ValueError(f"jacobians of shapes {np.shape(jacobians[0])}, {np.shape(jacobians[1])}; expected "
                             f"plan_jacobians of this reference and settings ({self.last_nodes} intervals)")
        self._plan_jac = jacobians
        self._next = 0
        self.servo_row = d.index("states", "tail_pitch_servo")
        self.iz = d.index("states", "z_E")
        self.qp = HorizonQp(nx=self.nx, intervals=N, servo_row=self.servo_row)
        S = np.zeros((len(riccati.names), self.nx))
        for i, name in enumerate(riccati.names):
            S[i, self.nx - 1 if name.startswith("int_") else d.index("states", name)] = 1.0
        self.S = S
        self.W = S.T @ riccati.Q @ S
        self.R = float(np.asarray(riccati.R).ravel()[0])
        mr = settings.max_commanded_rate  # Bryson: (u - s) / tau at its largest acceptable value costs as much as
        self.rate_weight = 0.0 if mr is None else 1.0 / (mr * servo.time_constant) ** 2  # a unit error
        lo, hi = (servo.lower, servo.upper) if tail_range is None else tail_range
        self.u_bounds = (max(lo, servo.lower), min(hi, servo.upper))
        self.xbar = self.ubar = None
        self.times: list[float] = []
        self.failures = 0
        self.estimate = None if settings.disturbance_window is None else DisturbanceEstimate(
            nx=self.nx, phases=settings.updates_per_beat, window=settings.disturbance_window,
            gain=settings.disturbance_gain)
        self.predict = interval_value_function(model, dt=self.dt, substeps=settings.substeps, intervals=1)
        n = len(riccati.names)
        if gains is not None and np.shape(gains) != (self.last_nodes + 1, settings.updates_per_beat, n, n):
            raise ValueError(f"gains of shape {np.shape(gains)}; expected disturbance_gains of this reference and "
                             f"settings ({(self.last_nodes + 1, settings.updates_per_beat, n, n)})")
        self._gains, self._last = gains, None

    def _refs(self, k: int):
        """Reference states (N + 1, nx), commands (N,), terminal weight and z_ref (2, N) from update k."""
        N = self.s.intervals
        if k + N > self.last_nodes:
            raise ValueError(f"update {k}: the reference ends at update {self.last_nodes}; expected it to cover the "
                             f"flight and the horizon ({N} intervals)")
        idx = (k + np.arange(N + 1)) * self.stride
        r = np.zeros((N + 1, self.nx))
        r[:, :-1] = self.ric.X[idx]
        z = r[:, self.iz]
        PN = self.S.T @ self.ric.P[idx[-1]] @ self.S
        return r, self.ric.tail_pitch[idx[:-1]], PN, np.vstack([z[:-1], z[1:]])

    def _plan_jacobians(self):
        """The interval maps' Jacobians along the planned flight (computed once per controller unless given)."""
        if self._plan_jac is None:
            self._plan_jac = plan_jacobians(self.model, self.p, self.ric, self.s)
        return self._plan_jac

    def _linearised(self, k: int, t0, zr):
        """The horizon's maps at the current iterate and their Jacobians (at the iterate, or along the plan)."""
        N = self.s.intervals
        if self.s.jacobians == "plan":
            xn = np.asarray(self.values(self.xbar[:-1].T, self.ubar[None, :], t0, zr, self.p), float).T
            A, B = self._plan_jacobians()
            return xn, A[k:k + N], B[k:k + N]
        xn, A, B = self.F(self.xbar[:-1].T, self.ubar[None, :], t0, zr, self.p)
        return (np.asarray(xn, float).T, np.asarray(A, float).reshape(self.nx, N, self.nx).transpose(1, 0, 2),
                np.asarray(B, float).T[:, :, None])

    def disturbance_gains(self) -> np.ndarray:
        """The disturbance's cost-to-go gains along the reference (computed once per controller unless given)."""
        if self._gains is None:
            self._gains = disturbance_gains(self.ric, phases=self.s.updates_per_beat, stride=self.stride, dt=self.dt)
        return self._gains

    def _disturbance(self, k: int, x):
        """The estimate over the horizon (N, nx) and the terminal cost's linear term (nx,) at update ``k``, the
        last interval's prediction error taken in first (``x`` measured)."""
        N = self.s.intervals
        if self.estimate is None:
            return np.zeros((N, self.nx)), None
        if self._last is not None:
            xp, up, zp = self._last
            self.estimate.add(k - 1, x - np.asarray(self.predict(xp, up, (k - 1) * self.dt, zp, self.p), float).ravel())
        s_N = np.einsum("inm,im->n", self.disturbance_gains()[k + N], self.estimate.d @ self.S.T)  # the cost's states
        return self.estimate.horizon(k, N), 2.0 * self.S.T @ s_N

    def start(self, x0, k: int = 0) -> None:
        """Initialise the trajectory guess at the reference from update ``k``, its start at ``x0``.

        Parameters
        ----------
        x0 : array_like (nx,)
            The state (SI, radians; the altitude error's integral last [m s]) at update ``k``.
        k : int
            The update.
        """
        r, v, _, _ = self._refs(k)
        self.xbar, self.ubar = r.copy(), v.copy()
        self.xbar[0] = np.asarray(x0, float)
        self._last = None
        if self.estimate is not None:
            self.estimate.reset()

    def update(self, k: int, x) -> float:
        """The command to hold over update ``k`` (from t = k dt) given the measured state ``x``.

        Parameters
        ----------
        k : int
            The update's index.
        x : array_like (nx,)
            The measured state (SI, radians: the model's states with the servo deflection), the altitude error's
            integral last [m s].

        Returns
        -------
        float
            The tail command [rad].
        """
        tic = time.perf_counter()
        x = np.asarray(x, float).ravel()
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0:
            raise ValueError(f"k = {k!r}; expected an update index >= 0")
        if x.size != self.nx or not np.all(np.isfinite(x)):
            raise ValueError(f"x has {x.size} values; expected {self.nx} finite values (the states and the integral)")
        if self.xbar is None or k != self._next:  # a new flight, or a jump: the guess restarts at the reference
            self.start(x, k)
        self._next = k + 1
        r, v, PN, zr = self._refs(k)
        N = self.s.intervals
        t0 = (k + np.arange(N)) * self.dt
        dh, qN = self._disturbance(k, x)
        for _ in range(self.s.iterations):
            xn, A, B = self._linearised(k, t0, zr)
            c = xn - np.einsum("kij,kj->ki", A, self.xbar[:-1]) - B[:, :, 0] * self.ubar[:, None] + dh
            try:
                X, U = self.qp.solve(x0=x, A=A, B=B, c=c, W=np.broadcast_to(self.W, (N,) + self.W.shape), R=self.R,
                                     PN=PN, r=r, v=v, dt=self.dt, u_bounds=self.u_bounds,
                                     e_max=self.servo.linear_error, rate_weight=self.rate_weight, qN=qN)
            except QpFailure:
                self.failures += 1  # keep the shifted plan: its first command is still admissible
                break
            self.xbar, self.ubar = X, U
        e = self.servo.linear_error  # a kept plan still asks no more than the servo's rate of the measured deflection
        s = x[self.servo_row]
        u0 = float(np.clip(self.ubar[0], max(self.u_bounds[0], s - e), min(self.u_bounds[1], s + e)))
        self.xbar = np.vstack([self.xbar[1:], self.xbar[-1:]])  # shifted: the next update's guess
        self.ubar = np.append(self.ubar[1:], self.ubar[-1])
        self._last = (x.copy(), u0, zr[:, 0])
        self.times.append(time.perf_counter() - tic)
        return u0

    def solve_time_summary(self) -> dict:
        """Median, 95th percentile and largest update time [s] (linearisation, QP and shift)."""
        t = np.asarray(self.times, float)
        if t.size == 0:
            return {"median": math.nan, "p95": math.nan, "max": math.nan, "updates": 0}
        return {"median": float(np.median(t)), "p95": float(np.percentile(t, 95)), "max": float(t.max()),
                "updates": int(t.size)}
