"""Cold starts of a trim: start (airspeed, angle of attack) pairs and one period of simulated flight from
level flight as the first guess of the periodic orbit."""

from __future__ import annotations

import math
import numbers

import numpy as np

from ..periodic.bvp import NodeGuess
from ..periodic.collocation import Mesh
from ..vehicle.dynamics import build_model
from ..vehicle.dynamics6 import embed_planar
from .simulate import rk4_horizon_function, simulate

__all__ = ["COARSE_MESH", "START_SPEED_FACTORS", "MAX_GUESS_SPEED", "cold_starts", "cold_guess", "planar_twin", "check_start_guesses"]

#: the mesh of the first solve from a cold start (mesh continuation)
COARSE_MESH = Mesh(12, 4)

#: start speeds of the cold starts, as multiples of the vehicle's reference speed
START_SPEED_FACTORS = (1.0, 0.8, 1.35, 0.65, 1.7, 0.5, 2.2)


def _lift_alpha(model, speed: float) -> float:
    v = model.vehicle
    ar = v.wing.aspect_ratio
    cl = 2.0 * v.weight / (v.air.density * v.wing.area * speed**2)
    return float(np.clip(cl / (2 * math.pi * ar / (ar + 2)), math.radians(1.0), math.radians(25.0)))


def cold_starts(model, speed: float | None = None, alpha: float | None = None) -> list[tuple[float, float]]:
    """Start (airspeed [m/s], angle of attack [rad]) pairs: the caller's first, then multiples of the
    reference speed with the angle of attack that carries the weight at the wing's lift slope.

    Parameters
    ----------
    model : Model
        The model (its reference speed and wing).
    speed : float, optional
        The caller's start airspeed [m/s].
    alpha : float, optional
        The caller's start angle of attack [rad] (derived from the speed when omitted).
    """
    ref = model.reference_speed
    out = []
    if speed is not None:
        out.append((float(speed), float(alpha) if alpha is not None else _lift_alpha(model, speed)))
    for f in START_SPEED_FACTORS:
        v = f * ref
        if all(abs(v - s) > 0.05 * ref for s, _ in out):
            out.append((v, _lift_alpha(model, v)))
    return out


def planar_twin(model):
    """The longitudinal model of a 6-DOF model's vehicle (same strips, schedule and backend), built once per model.

    Symmetric flight of the 6-DOF model is the longitudinal model's flight with the lateral states zero (a
    test), so the longitudinal model's simulation is the 6-DOF cold start.

    Parameters
    ----------
    model : Model6
        The 6-DOF model.
    """
    if "planar_twin" not in model.cache:
        o = model.options
        model.cache["planar_twin"] = build_model(model.vehicle, strips=o.get("strips"), schedule=model.schedule,
                                                 backend=o.get("backend", "compiled"),
                                                 background_compile=o.get("background_compile"))
    return model.cache["planar_twin"]


def cold_guess(model, theta: np.ndarray, speed: float, alpha: float, altitude: float) -> NodeGuess:
    """One period of RK4 flight from level flight (the second of two, so that the flapping-locked
    oscillation has settled), moved back to the start position. For a 6-DOF model: the longitudinal model's
    flight (:func:`planar_twin`) with the lateral states zero.

    Parameters
    ----------
    model : Model
        The model.
    theta : ndarray
        Parameters followed by the controls.
    speed : float
        Start airspeed [m/s].
    alpha : float
        Start angle of attack [rad].
    altitude : float
        [m].
    """
    npar = len(model.param_names)
    p, u = theta[:npar], theta[npar:]
    if model.dof == 6:
        twin = planar_twin(model)
        tail = u[model.control_names.index("tail_pitch")]
        g = cold_guess(twin, np.concatenate([p, [tail]]), speed, alpha, altitude)
        return NodeGuess(s=g.s, X=embed_planar(g.X, model), p=theta, period=g.period)
    x0 = model.start_state(airspeed=speed, alpha=alpha, altitude=altitude)
    T = model.period_of(p)
    n = 64
    key = ("cold_guess_rk4", n)
    if key not in model.cache:  # two periods of n steps, built once per model
        model.cache[key] = rk4_horizon_function(model, 2 * n, n, compiled=True)
    sim = simulate(model, x0, 2 * T, float(u[0]), p, steps_per_period=n, compiled=True, horizon_fn=model.cache[key],
                   outputs=False)
    xs = sim.x[n:].copy()
    d = model.description
    for name, value in model.position_start(altitude).items():
        i = d.index("states", name)
        xs[:, i] += value - xs[0, i]
    return NodeGuess(s=(sim.t[n:] - T) / T, X=xs.T, p=theta, period=T)


#: the largest start airspeed a trim accepts [m/s] (a guess, not a constraint: far beyond any flapping flyer)
MAX_GUESS_SPEED = 1000.0


def check_start_guesses(guess_speed, guess_alpha, tol) -> None:
    """Refuse start guesses and tolerances that would divide by zero, overflow or never be met, before solving.

    Parameters
    ----------
    guess_speed : float or None
        Start airspeed [m/s].
    guess_alpha : float or None
        Start angle of attack [rad].
    tol : float
        Periodicity tolerance [SI].
    """
    def real(v) -> bool:  # a number (numpy's too), not a bool
        return isinstance(v, numbers.Real) and not isinstance(v, bool)

    if guess_speed is not None and not (real(guess_speed) and math.isfinite(guess_speed)
                                        and 0 < guess_speed <= MAX_GUESS_SPEED):
        raise ValueError(f"guess_speed = {guess_speed!r}; expected a start airspeed in (0, {MAX_GUESS_SPEED:g}] m/s")
    if guess_alpha is not None and not (real(guess_alpha) and math.isfinite(guess_alpha)
                                        and abs(guess_alpha) < math.pi / 2):
        raise ValueError(f"guess_alpha = {guess_alpha!r}; expected a start angle of attack in (-pi/2, pi/2) rad")
    if not (real(tol) and math.isfinite(tol) and 0 < tol < 1):
        raise ValueError(f"tol = {tol!r}; expected a periodicity tolerance in (0, 1) [SI]")
