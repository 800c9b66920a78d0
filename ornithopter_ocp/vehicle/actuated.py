"""A model with its servos: each actuated control's deflection becomes a state driven by its command.

``with_servos(model)`` appends one state per actuated control (``<control>_servo``, the actual deflection) and
keeps the control names for the commands, so trims, free quantities and targets read as before: at a trim the
servo state equals its command. The servo dynamics are :func:`~ornithopter_ocp.vehicle.servo.servo_rate` (one
model for every controller). Wind controls, when the model has them, pass through unactuated.
"""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np

from ..core.codegen import function_key
from ..core.model import ModelDescription, Variable
from .dynamics import build_model
from .servo import SERVO_CONTROLS, servo_of, servo_rate

__all__ = ["with_servos", "servo_states", "actuated_controls", "augment_trim_guess", "model_servo_states",
           "wind_twin"]


def actuated_controls(model) -> tuple[str, ...]:
    """The model's controls that a servo moves (in the model's order).

    Parameters
    ----------
    model : Model
    """
    return tuple(c for c in model.control_names if c in SERVO_CONTROLS)


def servo_states(model) -> tuple[str, ...]:
    """The names of the servo states of :func:`with_servos` (``<control>_servo``).

    Parameters
    ----------
    model : Model
        The model without servos.
    """
    return tuple(f"{c}_servo" for c in actuated_controls(model))


def with_servos(model):
    """The model with a servo on each actuated control (see the module docstring).

    Parameters
    ----------
    model : Model
        A vehicle model (3 or 6 degrees of freedom), without servos.

    Returns
    -------
    Model
        Of the same class; ``options["servos"]`` holds the :class:`~ornithopter_ocp.vehicle.servo.Servo` of each
        actuated control.
    """
    if model.options.get("servos"):
        raise ValueError("the model already has servos")
    act = actuated_controls(model)
    servos = tuple(servo_of(model.vehicle, c) for c in act)
    d = model.description
    nx, nu, npar = model.nx, len(d.controls), len(d.params)
    t, xa, u, p = ca.SX.sym("t"), ca.SX.sym("x", nx + len(act)), ca.SX.sym("u", nu), ca.SX.sym("p", npar)
    x, pos = xa[:nx], xa[nx:]
    cols = [d.index("controls", c) for c in act]
    u_eff = [u[i] for i in range(nu)]
    for k, i in enumerate(cols):
        u_eff[i] = pos[k]
    u_eff = ca.vertcat(*u_eff)
    xdot, y = model.flow(t, x, u_eff, p)
    rates = ca.vertcat(*[servo_rate(u[i], pos[k], servos[k]) for k, i in enumerate(cols)])
    names_in = ["t", "x", "u", "p"]
    flow = ca.Function("flow_servo", [t, xa, u, p], [ca.vertcat(xdot, rates), y], names_in, ["xdot", "y"],
                       {"cse": True})
    rhs = ca.Function("rhs_servo", [t, xa, u, p], [ca.vertcat(xdot, rates)], names_in, ["xdot"], {"cse": True})
    aero_out = model.aero(t, x, u_eff, p)
    aero = ca.Function("aero_servo", [t, xa, u, p], list(aero_out), names_in, list(model.aero.name_out()))
    outs = model.outputs(t, x, u_eff, p)
    outputs = ca.Function("outputs_servo", [t, xa, u, p], list(outs), names_in, list(model.outputs.name_out()))
    extra = tuple(Variable(name=f"{s.control}_servo", unit="rad", description=f"{s.control} deflection (servo)",
                           scale=0.1, lower=s.lower, upper=s.upper) for s in servos)
    desc = ModelDescription(states=d.states + extra, controls=d.controls, params=d.params, outputs=d.outputs,
                            cyclic=d.cyclic, period=d.period)
    return replace(model, rhs=rhs, aero=aero, outputs=outputs, flow=flow, description=desc,
                   state_names=tuple(model.state_names) + tuple(v.name for v in extra),
                   state_units=tuple(model.state_units) + ("rad",) * len(extra),
                   options=dict(model.options, servos=servos), cache={"keys": {"flow_servo": function_key(flow)}})


def augment_trim_guess(trim, model_servo):
    """A trim of the model without servos as a warm start of the model with them (servo states at the trim's
    controls, constant over the orbit).

    Parameters
    ----------
    trim : TrimResult
        A trim of the model without servos.
    model_servo : Model
        :func:`with_servos` of that model.
    """
    act = [c for c in trim.control_names if c in SERVO_CONTROLS]
    pos = np.array([trim.u[trim.control_names.index(c)] for c in act])
    X = np.vstack([trim.X, np.repeat(pos[:, None], trim.X.shape[1], axis=1)])
    d = model_servo.description
    orbit = replace(trim.orbit, X=X, x0=X[:, 0], state_names=tuple(model_servo.state_names),
                    periodic_states=tuple(d.periodic_states), system=None)
    return trim.replace(orbit=orbit, z=None, model=model_servo)


def model_servo_states(model) -> tuple[str, ...]:
    """The servo states of a model (``<control>_servo``; none for a model without servos).

    Parameters
    ----------
    model : Model
    """
    return tuple(f"{s.control}_servo" for s in model.options.get("servos", ()))


def wind_twin(model, vehicle=None):
    """The same kind of model with wind inputs: same degrees of freedom, and servos when ``model`` has them.

    Parameters
    ----------
    model : Model
        A vehicle model (with or without servos).
    vehicle : Vehicle, optional
        Another vehicle (a perturbed one); ``model.vehicle`` by default.
    """
    m = build_model(vehicle if vehicle is not None else model.vehicle, dof=model.dof, wind=True)
    return with_servos(m) if model.options.get("servos") else m
