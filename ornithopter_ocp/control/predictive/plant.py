"""The plant the predictive controller flies: the (perturbed) vehicle with its servos and a wind, integrated
by CVODES over each control interval with the command held, independently of the controller's RK4 model.

The integral of the altitude error, ``zeta' = z_E - z_ref(t)``, is integrated with the flight (``z_ref``
linear over the interval, as in the controller's model), so the controller measures it exactly.
"""

from __future__ import annotations

import casadi as ca

from ..stabilize.law import Gust

__all__ = ["plant_interval", "PLANT_TOLERANCE"]

#: CVODES' relative and absolute tolerance of the plant
PLANT_TOLERANCE = 1e-10


def _gust_function() -> ca.Function:
    """``gust_wind_z(t, gust) -> wind_z``: :meth:`Gust.symbolic_wind_z` as a Function (SX inside)."""
    t, g = ca.SX.sym("t"), ca.SX.sym("gust", 3)
    return ca.Function("gust_wind_z", [t, g], [Gust.symbolic_wind_z(t, g[0], g[1], g[2])], ["t", "gust"], ["wind_z"])


def plant_interval(model, *, dt: float, control: str = "tail_pitch") -> ca.Function:
    """``plant_interval(x, u, t0, zr, p, gust) -> x_next``: CVODES over one interval of ``dt`` [s].

    Parameters
    ----------
    model : Model
        The plant (servo states; wind inputs ``wind_x``, ``wind_z``).
    dt : float
        Interval [s].
    control : str
        The commanded control (the others zero).

    Returns
    -------
    ca.Function
        Inputs ``x`` (nx + 1: the states and the altitude error's integral), ``u`` [rad], ``t0`` [s], ``zr``
        (2: reference ``z_E`` at the interval's ends [m]), ``p``, ``gust`` (3: amplitude [m/s, up +], duration
        [s], start [s]); output ``x_next``.

    Examples
    --------
    >>> import ornithopter_ocp as oo
    >>> from ornithopter_ocp.vehicle.actuated import with_servos
    >>> from ornithopter_ocp.control.predictive.plant import plant_interval
    >>> plant = with_servos(oo.build_model(oo.load_vehicle(), wind=True))
    >>> F = plant_interval(plant, dt=0.125 / 8)
    >>> F.name_in()
    ['x', 'u', 't0', 'zr', 'p', 'gust']
    """
    if not (dt > 0):
        raise ValueError(f"dt = {dt!r}; expected an interval > 0 [s]")
    d = model.description
    if "wind_z" not in d.control_names:
        raise ValueError("the plant has no wind inputs; expected build_model(..., wind=True) (with servos)")
    key = ("plant_interval", float(dt), control)
    if key in model.cache:
        return model.cache[key]
    nx, nu = model.nx, len(d.controls)
    iz = d.index("states", "z_E")
    comp = model.compiled_flow()  # the CasADi VM's flow without a compiler (compiled False)
    sym = ca.MX.sym if comp.compiled else ca.SX.sym
    s, xa = sym("s"), sym("x", nx + 1)
    u, t0, zr = sym("u"), sym("t0"), sym("zr", 2)
    p, gust = sym("p", len(d.params)), sym("gust", 3)
    t = t0 + s
    gust_fn = _gust_function()
    controls = [0] * nu
    controls[d.index("controls", control)] = u
    controls[d.index("controls", "wind_z")] = gust_fn(t, gust)
    xdot = comp.function(t, xa[:nx], ca.vertcat(*controls), p)[0]
    zeta_dot = xa[iz] - (zr[0] + (zr[1] - zr[0]) * s / dt)
    par = ca.vertcat(u, t0, zr, p, gust)
    integ = ca.integrator("plant_cvodes", "cvodes", {"x": xa, "p": par, "t": s, "ode": ca.vertcat(xdot, zeta_dot)},
                          0.0, float(dt), {"abstol": PLANT_TOLERANCE, "reltol": PLANT_TOLERANCE,
                                           "max_num_steps": 100000, "linear_multistep_method": "adams",
                                           "nonlinear_solver_iteration": "functional"})
    X, U, T0, ZR, P, G = (ca.MX.sym(n, *shape) for n, shape in
                          (("x", (nx + 1, 1)), ("u", (1, 1)), ("t0", (1, 1)), ("zr", (2, 1)), ("p", (len(d.params), 1)),
                           ("gust", (3, 1))))
    out = integ(x0=X, p=ca.vertcat(U, T0, ZR, P, G))["xf"]
    fn = ca.Function("plant_interval", [X, U, T0, ZR, P, G], [out], ["x", "u", "t0", "zr", "p", "gust"], ["x_next"])
    model.cache[key] = fn
    return fn
