"""The independent re-flight of a command schedule: CVODES (Adams, rtol 1e-10) beat by beat on the whole state,
the commands linear between their beat knots and the servos in the model, from the trim's start state.

It shares nothing with the plan's fixed-step RK4 but the model's flow: an adaptive multistep integrator, the
positions x_E, y_E integrated too. Besides the states at ``samples_per_beat`` points per beat it returns the
commands there and the rate each servo was asked for, ``|command - deflection| / tau`` (what a linear servo of
that lag would move at; the servo model itself never exceeds its rate limit).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ...core.interrupts import interruptible

__all__ = ["Reflight", "BeatFlyer", "reflight"]


@dataclass(frozen=True)
class Reflight:
    """A re-flown schedule: times [s], states (samples, nx), commands (samples, n_controls) [rad]."""

    t: np.ndarray
    x: np.ndarray
    commands: np.ndarray
    controls: tuple
    commanded_rate: np.ndarray
    method: str


def _integrator(model, controls, u_base, period: float, samples: int, rtol: float, atol: float):
    """CVODES over one wingbeat; parameters: the knots at the beat's start and end, then the model's p."""
    d = model.description
    nc, npar = len(controls), len(d.params)
    comp = model.compiled_flow()
    sym = ca.MX.sym if comp.compiled else ca.SX.sym
    flow = comp.function if comp.compiled else model.flow
    t, x, q = sym("t"), sym("x", model.nx), sym("q", 2 * nc + npar)
    c0, c1, p = q[:nc], q[nc:2 * nc], q[2 * nc:]
    u = (ca.MX if comp.compiled else ca.SX)(ca.DM([float(v) for v in u_base]))
    cmd = c0 + (c1 - c0) * (t / period)
    for k, i in enumerate(d.indices("controls", controls)):
        u[i] = cmd[k]
    ode = flow(t, x, u, p)[0]
    grid = np.linspace(0.0, period, samples + 1)[1:]
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 1_000_000, "linear_multistep_method": "adams",
            "nonlinear_solver_iteration": "functional"}
    return ca.integrator("reflight_beat", "cvodes", {"x": x, "t": t, "p": q, "ode": ode}, 0.0, grid, opts)


class BeatFlyer:
    """CVODES over one wingbeat at a time, the commands linear between the beat's two knots (see the module
    docstring).

    Parameters
    ----------
    model : Model
        The model with servos.
    p : array_like
        Model parameters.
    u_base : array_like
        The model's controls where not scheduled.
    controls : sequence of str
        The scheduled controls.
    samples_per_beat : int
        Output samples per wingbeat.
    rtol, atol : float
        CVODES tolerances.
    """

    def __init__(self, model, p, u_base, controls, *, samples_per_beat: int = 8, rtol: float = 1e-10,
                 atol: float = 1e-10):
        self.p = np.asarray(p, float)
        self.period = float(model.period_of(self.p))
        self.controls, self.samples = tuple(controls), int(samples_per_beat)
        self.integ = _integrator(model, self.controls, u_base, self.period, self.samples, rtol, atol)
        servos = {s.control: s for s in model.options.get("servos", ())}
        self.pos = model.description.indices("states", [f"{c}_servo" for c in self.controls])
        self.tau = np.array([servos[c].time_constant for c in self.controls])
        self.frac = np.arange(1, self.samples + 1) / self.samples
        self.method = (f"CVODES (Adams, rtol {rtol:g}) beat by beat, commands linear between the beat knots, servos "
                       "in the model")

    def beat(self, x, c0, c1) -> tuple[np.ndarray, np.ndarray]:
        """The states (samples, nx) and commands (samples, n_controls) at the beat's samples after its start.

        Parameters
        ----------
        x : array_like (nx,)
            State at the beat's start.
        c0, c1 : array_like (n_controls,)
            Commands at its start and end [rad].
        """
        c0, c1 = np.asarray(c0, float), np.asarray(c1, float)
        X = np.asarray(self.integ(x0=x, p=np.concatenate([c0, c1, self.p]))["xf"], float).T
        return X, c0 + (c1 - c0) * self.frac[:, None]

    def flight(self, t, xs, cs) -> Reflight:
        """A :class:`Reflight` of the stacked samples."""
        X, C = np.array(xs), np.array(cs)
        return Reflight(t=np.asarray(t, float), x=X, commands=C, controls=self.controls,
                        commanded_rate=np.abs(C - X[:, self.pos]) / self.tau, method=self.method)


def reflight(model, x0, p, u_base, controls, knots, *, samples_per_beat: int = 8, rtol: float = 1e-10,
             atol: float = 1e-10) -> Reflight:
    """Re-fly a command schedule (see the module docstring).

    Parameters
    ----------
    model : Model
        The model with servos.
    x0 : array_like (nx,)
        Start state (SI).
    p : array_like
        Model parameters.
    u_base : array_like
        The model's controls where not scheduled.
    controls : sequence of str
        The scheduled controls.
    knots : ndarray (beats + 1, n_controls)
        Commands at the beat boundaries [rad].
    samples_per_beat : int
        Output samples per wingbeat.
    rtol, atol : float
        CVODES tolerances.
    """
    knots = np.asarray(knots, float)
    fly = BeatFlyer(model, p, u_base, controls, samples_per_beat=samples_per_beat, rtol=rtol, atol=atol)
    xs, ts, cs = [np.asarray(x0, float)], [0.0], [knots[0]]
    with interruptible() as guard:
        for k in range(knots.shape[0] - 1):
            X, C = fly.beat(xs[-1], knots[k], knots[k + 1])
            xs.extend(X)
            cs.extend(C)
            ts.extend((k + fly.frac) * fly.period)
            guard.check()
    return fly.flight(ts, xs, cs)
