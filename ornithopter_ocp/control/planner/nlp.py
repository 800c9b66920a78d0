"""The transcription of the altitude-change planner: one NLP per (model, trim, number of wingbeats, mesh).

The flight is written as the trim orbit plus a deviation, ``x(t) = x*(t) + y(t)``, and the deviation is
collocated: ``y' = f(x* + y, delta) - f(x*, delta_trim)`` on ``intervals_per_beat`` Legendre intervals of
``degree`` points per wingbeat. This is an exact rewriting of the equations of motion; it only moves
the large 8 Hz forced oscillation of the trim (known to 1e-10 from the trim's own collocation
polynomial) out of what the mesh has to resolve. The intervals within a beat are placed where the
trim's Jacobian changes fastest (:func:`adapted_breaks`), so 10 intervals of degree 4 per beat re-fly to
within a few millimetres (measured in ``benchmarks/bench_levelup.py``). The tail pitch is piecewise linear per wingbeat (one value per beat
boundary, so it cannot chatter within a beat); its first and last values are the trim's.

Unknowns: the deviation at every node, the tail pitch at the beat boundaries, one overshoot slack per
beat. Equations: collocation, continuity, start (y(0) = 0), end (periodic states back on the trim orbit,
the altitude at the target), overshoot ``s_k >= sign (h_k - h_target)``; bounds on the tail pitch, its
rate per beat and the envelope states. The objective is of order 1 (every term divided by its scale):

    J = mean((delta - delta_trim)^2) / tail_range^2 + rate_weight * mean(delta')^2 / rate_scale^2
        + overshoot_weight * mean(s^2) / altitude_scale^2

Its Hessian is constant (the Gauss-Newton Hessian of the Lagrangian: the constraints' curvature is
left out, the compiled dynamics having first derivatives only).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np
import scipy.sparse as sps

from ...periodic.collocation import Mesh, coefficients, collocation_points, interpolate_nodes
from ...vehicle.servo import servo_of

__all__ = ["PlannerSettings", "PlannerNlp", "DEFAULT_RATE_SCALE"]

#: the default rate scale of the objective [rad/s]
DEFAULT_RATE_SCALE = math.radians(30.0)


@dataclass(frozen=True, kw_only=True)
class PlannerSettings:
    """Mesh, bounds and weights of the planner (SI, radians).

    Parameters
    ----------
    intervals_per_beat, degree : int
        Collocation mesh of the deviation per wingbeat.
    tail_range : float
        Largest |delta - delta_trim| [rad] (also the effort scale).
    rate_limit : float, optional
        Largest |d delta / dt| [rad/s]; by default the vehicle's tail servo's (``[servo]``, one actuator model for
        every controller: :mod:`~ornithopter_ocp.vehicle.servo`).
    rate_scale : float, optional
        The rate the objective's rate term counts as one [rad/s]; by default an explicit ``rate_limit`` (the
        behaviour of earlier versions), else 30 deg/s.
    altitude_scale : float
        Overshoot scale [m].
    rate_weight, overshoot_weight : float
        Weights of the rate and overshoot terms relative to the effort term [-].

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> settings = oo.PlannerSettings(tail_range=math.radians(5.0), rate_weight=10.0)
    >>> plan = oo.plan_altitude_change(model, trim, target_altitude=11.0, duration=5.0, settings=settings,
    ...                                progress=None)
    """

    intervals_per_beat: int = 10
    degree: int = 4
    tail_range: float = math.radians(10.0)
    rate_limit: float | None = None
    rate_scale: float | None = None
    altitude_scale: float = 0.1
    rate_weight: float = 3.0
    overshoot_weight: float = 1.0

    def __post_init__(self) -> None:
        for name in ("intervals_per_beat", "degree"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v <= 64:
                raise ValueError(f"PlannerSettings.{name} = {v!r}; expected an integer in [1, 64]")
        for name in ("tail_range", "rate_limit", "rate_scale", "altitude_scale"):
            v = getattr(self, name)
            if v is None and name in ("rate_limit", "rate_scale"):
                continue
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"PlannerSettings.{name} = {v!r}; expected a finite number > 0")
        for name in ("rate_weight", "overshoot_weight"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"PlannerSettings.{name} = {v!r}; expected a finite number >= 0")

    @property
    def mesh(self) -> Mesh:
        """The per-beat mesh."""
        return Mesh(self.intervals_per_beat, self.degree)

    def for_vehicle(self, vehicle) -> "PlannerSettings":
        """These settings with the rate limit and scale resolved for a vehicle (see the parameters).

        Parameters
        ----------
        vehicle : Vehicle
            Its tail servo gives the default rate limit.
        """
        limit = self.rate_limit if self.rate_limit is not None else servo_of(vehicle, "tail_pitch").rate_limit
        scale = self.rate_scale if self.rate_scale is not None else (
            self.rate_limit if self.rate_limit is not None else DEFAULT_RATE_SCALE)
        return replace(self, rate_limit=float(limit), rate_scale=float(scale))


def _node_matrices(n_int: int, degree: int, scheme: str = "legendre"):
    """Sparse maps from the node values to (derivatives at the collocation points, interval ends)."""
    cf = coefficients(degree, scheme)
    d = degree
    npts = n_int * (d + 1) + 1
    rows, cols, vals = [], [], []
    erows, ecols, evals = [], [], []
    for k in range(n_int):
        base = k * (d + 1)
        for r in range(d):
            for j in range(d + 1):
                rows.append(base + j)
                cols.append(k * d + r)
                vals.append(cf.C[j, r + 1])
        for j in range(d + 1):
            erows.append(base + j)
            ecols.append(k)
            evals.append(cf.D[j])
    deriv = sps.csc_matrix((vals, (rows, cols)), shape=(npts, n_int * d))
    ends = sps.csc_matrix((evals, (erows, ecols)), shape=(npts, n_int))
    return _dm(deriv), _dm(ends)


def _dm(m: sps.spmatrix) -> ca.DM:
    m = sps.csc_matrix(m)
    return ca.DM(ca.Sparsity(m.shape[0], m.shape[1], m.indptr.tolist(), m.indices.tolist()), m.data.tolist())


#: floor of the mesh density relative to its mean (keeps intervals where the trim is smooth)
DENSITY_FLOOR = 0.3


def adapted_breaks(model, trim, intervals: int, degree: int, samples: int = 960) -> np.ndarray:
    """Interval boundaries within a wingbeat that equidistribute ``|A''|^(1/degree)`` along the trim orbit.

    ``A = df/d(x, u)`` (rows scaled by the states' scales) varies sharply where strips stall and reattach
    during the stroke; the deviation from the trim is driven through A, so the collocation error
    concentrates there. The density is the norm of the second phase derivative of A (central
    differences on ``samples`` phases of the trim's collocation polynomial), raised to 1/degree, plus
    :data:`DENSITY_FLOOR` times its mean. Measured on the reference vehicle (a 3.8 m climb over 160
    wingbeats, re-flown by CVODES): 8 intervals of degree 4 per beat miss the final altitude by 13 mm on a
    uniform mesh and by 3 mm on this one; 6 x 4 by 158 mm and 30 mm. At 8 x 4 the error still varies by
    +/- 15 mm with the schedule (the stall events are barely resolved); 10 x 4 stays within 8 mm for climbs
    and descents of 10-40 s, hence the default.

    Parameters
    ----------
    model : Model
        The vehicle model (its flow and compiled Jacobian are collocated).
    trim : TrimResult
        The trim orbit the plan deviates from (start and end of the manoeuvre).
    intervals : int
        Intervals per wingbeat.
    degree : int
        Collocation degree.
    samples : int
        Phases at which the density is evaluated.
    """
    T = trim.period_s
    ph = np.arange(samples) / samples
    X = interpolate_nodes(trim.mesh, trim.X, ph)
    t, x, u, p = ca.SX.sym("t"), ca.SX.sym("x", model.nx), ca.SX.sym("u"), ca.SX.sym("p", len(model.param_names))
    xdot, _ = model.flow(t, x, u, p)
    jac = ca.Function("flow_jac_xu", [t, x, u, p], [ca.jacobian(xdot, ca.vertcat(x, u))]).map(samples)
    A = np.asarray(jac(ph * T, X, trim.tail_pitch, trim.p), float).reshape(model.nx, samples, model.nx + 1)
    A = A / model.description.scales("states")[:, None, None]
    d2 = (np.roll(A, -1, axis=1) - 2 * A + np.roll(A, 1, axis=1)) * samples**2
    rho = np.sqrt((d2**2).sum(axis=(0, 2))) ** (1.0 / degree)
    rho = rho / rho.mean() + DENSITY_FLOOR
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (rho + np.roll(rho, -1)))])
    cum /= cum[-1]
    b = np.interp(np.linspace(0.0, 1.0, intervals + 1), cum, np.concatenate([ph, [1.0]]))
    b[0], b[-1] = 0.0, 1.0
    return b


class PlannerNlp:
    """The NLP of one horizon (see the module docstring).

    Parameters
    ----------
    model : Model
    trim : TrimResult
        The orbit the manoeuvre starts and ends on.
    beats : int
        Wingbeats of the horizon.
    settings : PlannerSettings
    """

    def __init__(self, model, trim, beats: int, settings: PlannerSettings, breaks=None):
        t0 = time.perf_counter()
        settings = settings.for_vehicle(model.vehicle)
        self.model, self.trim, self.beats, self.settings = model, trim, int(beats), settings
        self.T, self.dtrim = trim.period_s, trim.tail_pitch
        self._node_maps = None
        self._grid(breaks)
        self._constraints()
        self._objective()
        self.build_time_s = time.perf_counter() - t0

    def _grid(self, breaks) -> None:
        """The planned states, the mesh (breaks adapted to the wing stroke), node times and the trim orbit
        along them (its cyclic states drifting beat by beat)."""
        model, trim, settings = self.model, self.trim, self.settings
        d = model.description
        # the planned states: the periodic ones and the altitude's; the other cyclic states (x_E) enter nothing
        self.states = np.array(sorted(d.indices("states", (*d.periodic_states, model.altitude_state))))
        self.nx = self.states.size
        self.nx_full = model.nx
        T = self.T
        ipb = settings.intervals_per_beat
        n_int = self.beats * ipb
        deg = settings.degree
        self.mesh = Mesh(n_int, deg)
        self.breaks = adapted_breaks(model, trim, ipb, deg) if breaks is None else np.asarray(breaks, float)
        if self.breaks.size != ipb + 1 or self.breaks[0] != 0.0 or self.breaks[-1] != 1.0 or \
                np.any(np.diff(self.breaks) <= 0):
            raise ValueError(f"breaks = {self.breaks.tolist()}; expected {ipb + 1} increasing phases from 0 to 1")
        tau = np.concatenate([[0.0], collocation_points(deg, "legendre")])
        widths = np.diff(self.breaks)
        per_beat = np.concatenate([self.breaks[k] + widths[k] * tau for k in range(ipb)])
        self.t = np.concatenate([(b + per_beat) for b in range(self.beats)] + [[self.beats]]) * T
        self.h_col = np.repeat(np.tile(widths, self.beats) * T, deg)  # interval length at each collocation point
        self.col = self.mesh.collocation_index()
        phase = np.mod(self.t / T, 1.0)
        phase[np.isclose(phase, 1.0)] = 0.0
        X_ref = interpolate_nodes(trim.mesh, trim.X, phase)
        # the cyclic states of the trim are not periodic in general (x_E grows, z_E with any mean climb)
        beat = np.floor(self.t / T + 1e-12)
        drift = trim.orbit.X[:, -1] - trim.orbit.X[:, 0]
        for i in d.indices("states", d.cyclic):
            X_ref[i] += beat * drift[i]
        self.X_ref = X_ref

    def _constraints(self) -> None:
        """Unknowns (state deviations at the nodes, tail-pitch knots per beat, overshoot slacks) and the
        constraint groups with their bounds."""
        model, trim, settings = self.model, self.trim, self.settings
        d = model.description
        nx, T, X_ref, col = self.nx, self.T, self.X_ref, self.col
        deg = settings.degree
        iz_full = d.index("states", model.altitude_state)
        iz = int(np.nonzero(self.states == iz_full)[0][0])
        comp = model.compiled_flow()
        flow = comp.function if comp.compiled else model.flow
        self.compile_message = comp.message
        p = trim.p
        dtrim = self.dtrim
        tc = self.t[col]
        f_ref = np.asarray(flow.map(col.size)(tc[None, :], X_ref[:, col], dtrim, p)[0], float)
        # unknowns
        Y = ca.MX.sym("y", nx, self.mesh.points)
        knots = ca.MX.sym("tail_pitch", self.beats + 1)
        slack = ca.MX.sym("overshoot", self.beats)
        self.z = ca.vertcat(ca.vec(Y), knots, slack)
        self.ny, self.nk = Y.numel(), self.beats + 1
        # tail pitch at the collocation points: linear in its beat's two knots
        beat_of = np.minimum(np.floor(tc / T).astype(int), self.beats - 1)
        frac = tc / T - beat_of
        interp = sps.csc_matrix((np.concatenate([1 - frac, frac]),
                                 (np.concatenate([beat_of, beat_of + 1]), np.tile(np.arange(col.size), 2))),
                                shape=(self.beats + 1, col.size))
        delta_col = ca.mtimes(knots.T, _dm(interp))
        yd, yv = ca.MX.sym("y", nx), ca.MX.sym("delta")
        tt, xr, fr = ca.MX.sym("t"), ca.MX.sym("x_ref", self.nx_full), ca.MX.sym("f_ref", nx)
        embed = _dm(sps.csc_matrix((np.ones(nx), (self.states, np.arange(nx))), shape=(self.nx_full, nx)))
        xdot = flow(tt, xr + ca.mtimes(embed, yd), yv, ca.DM(p))[0]
        dev = ca.Function("deviation_ode", [tt, yd, yv, xr, fr], [xdot[self.states.tolist()] - fr],
                          ["t", "y", "delta", "x_ref", "f_ref"], ["ydot"])
        F = dev.map(col.size, "thread", 2)(tc[None, :], Y[:, col], delta_col, X_ref[:, col], f_ref[self.states])
        self.dev, self.f_ref = dev, f_ref[self.states]
        self.Y, self.knots_sym, self.slack_sym = Y, knots, slack
        self.iz, self.iz_full = iz, iz_full
        self.per = [int(np.nonzero(self.states == i)[0][0]) for i in d.indices("states", d.periodic_states)]
        self.target = ca.MX.sym("target_altitude")
        self.sign = ca.MX.sym("direction")
        self.beat_nodes = np.arange(1, self.beats + 1) * settings.intervals_per_beat * (deg + 1)
        parts = self.constraint_parts(F)
        self.groups, off = {}, 0
        for name, e in parts:
            self.groups[name] = slice(off, off + e.numel())
            off += e.numel()
        self.g = ca.vertcat(*[e for _, e in parts])
        self.lbg = np.zeros(self.g.numel())
        self.ubg = np.zeros(self.g.numel())
        self.lbg[self.groups["overshoot"]] = -np.inf
        lim = settings.rate_limit * T
        self.lbg[self.groups["rate"]], self.ubg[self.groups["rate"]] = -lim, lim
        self.beat_of, self.frac = beat_of, frac
        self.per_full = d.indices("states", d.periodic_states)

    def constraint_parts(self, F) -> list[tuple[str, ca.MX]]:
        """The constraint groups (name, expression) for the deviation's right-hand side ``F`` at the collocation
        points (nx x points): the planned flow, or a free symbol for the constraints' linear part.

        Parameters
        ----------
        F : casadi.MX
            ``f(x* + y, delta) - f*`` at the collocation points (planned states x points).
        """
        Y, knots, slack = self.Y, self.knots_sym, self.slack_sym
        deg = self.settings.degree
        if self._node_maps is None:
            self._node_maps = _node_matrices(self.mesh.intervals, deg), _dm(sps.diags(self.h_col).tocsc())
        (D, E), Hd = self._node_maps
        defects = ca.mtimes(F, Hd) - ca.mtimes(Y, D)
        starts = Y[:, :-1][:, ::deg + 1]
        nexts = ca.horzcat(starts[:, 1:], Y[:, -1])
        continuity = ca.mtimes(Y, E) - nexts
        iz, iz_full, X_ref = self.iz, self.iz_full, self.X_ref
        h_beats = -(ca.DM(X_ref[iz_full, self.beat_nodes]) + Y[iz, self.beat_nodes].T)
        end_alt = -(X_ref[iz_full, -1] + Y[iz, -1]) - self.target
        return [("collocation", ca.vec(defects)), ("continuity", ca.vec(continuity)), ("start", Y[:, 0]),
                ("terminal", ca.vertcat(Y[self.per, -1], end_alt, knots[-1] - self.dtrim, knots[0] - self.dtrim)),
                ("overshoot", (self.sign * (ca.vec(h_beats) - self.target) - slack)),
                ("rate", knots[1:] - knots[:-1])]

    def _objective(self) -> None:
        """The objective (tail effort, rate, overshoot; order 1) and its scale parameter."""
        sg, T, dtrim = self.settings, self.T, self.dtrim
        knots, slack = self.knots_sym, self.slack_sym
        dk = knots - dtrim
        effort = sum(dk[k] ** 2 + dk[k] * dk[k + 1] + dk[k + 1] ** 2 for k in range(self.beats)) / (3 * self.beats)
        rate = ca.sumsqr((knots[1:] - knots[:-1]) / T) / self.beats
        over = ca.sumsqr(slack) / self.beats
        self.f = (effort / sg.tail_range**2 + sg.rate_weight * rate / sg.rate_scale**2
                  + sg.overshoot_weight * over / sg.altitude_scale**2)
        # the objective's scale is a parameter: each solve divides J by its value at the start, so that IPOPT
        # sees an objective of order 1 (measured: 9-10 iterations against 14-16 unscaled)
        self.objective_scale = ca.MX.sym("objective_scale")
        self.f_scaled = self.objective_scale * self.f
        self.par = ca.vertcat(self.target, self.sign, self.objective_scale)
        self.f_fun = ca.Function("planner_objective", [self.z], [self.f])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds: envelope states at the nodes, the tail range, the rate is a constraint of the knots."""
        s = self.settings
        lo = np.full(self.z.numel(), -np.inf)
        hi = np.full(self.z.numel(), np.inf)
        d = self.model.description
        for k, i in enumerate(self.states):
            v = d.states[i]
            if math.isfinite(v.lower) or math.isfinite(v.upper):
                lo[k:self.ny:self.nx] = v.lower - self.X_ref[i]
                hi[k:self.ny:self.nx] = v.upper - self.X_ref[i]
        tl, th = d.controls[d.index("controls", "tail_pitch")].lower, d.controls[d.index("controls", "tail_pitch")].upper
        lo[self.ny:self.ny + self.nk] = max(self.dtrim - s.tail_range, tl)
        hi[self.ny:self.ny + self.nk] = min(self.dtrim + s.tail_range, th)
        lo[self.ny + self.nk:] = 0.0
        return lo, hi
