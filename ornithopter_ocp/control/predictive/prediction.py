"""The predictive controller's model of one control interval: fixed-step RK4 over the interval with the tail
command held, and its exact derivatives.

The state is the model's (servo deflections included) with the integral of the altitude error appended,
``zeta' = z_E - z_ref(t)`` (``z_ref`` linear over the interval). Each RK4 stage calls the model's compiled
``flow_jac_xu`` once and propagates the sensitivities with it, so the map and its Jacobians are the exact
derivatives of the discrete map (not a finite difference, not a second integration):

``dk_i = A_i (S + c_i h dk_{i-1}) + B_i E_u``,  ``S+ = S + h/6 (dk_1 + 2 dk_2 + 2 dk_3 + dk_4)``

with ``S`` the sensitivity of the state to (state at the interval's start, command). One Function per (model,
interval, substeps), kept in the model's cache, mapped over the horizon on two threads.
"""

from __future__ import annotations

import casadi as ca

__all__ = ["interval_function", "horizon_function", "interval_value_function"]


def _stage(jac, t, xa, u_full, p, iz: int, zref):
    """Augmented right-hand side and Jacobians at one RK4 stage: (f, A, B) of (state, integral)."""
    n = xa.shape[0] - 1
    f, A, B = jac(t, xa[:n], u_full, p)
    fa = ca.vertcat(f, xa[iz] - zref)
    ez = ca.DM.zeros(1, n + 1)
    ez[iz] = 1.0
    Aa = ca.vertcat(ca.horzcat(A, ca.MX.zeros(n, 1)), ez)
    return fa, Aa, ca.vertcat(B, 0)


def interval_function(model, *, dt: float, substeps: int, control: str = "tail_pitch") -> ca.Function:
    """``mpc_interval(x, u, t0, zr, p) -> x_next, A, B``: one control interval of ``dt`` [s] by ``substeps``
    RK4 steps, the ``control`` held at ``u`` (the model's other controls zero), and the Jacobians of the map.

    Parameters
    ----------
    model : Model
        The controller's model (servo states included; its ``compiled_jacobian``).
    dt : float
        Interval [s].
    substeps : int
        RK4 steps per interval (>= 1).
    control : str
        The commanded control.

    Returns
    -------
    ca.Function
        Inputs ``x`` (nx + 1: the states, SI and radians, and the altitude error's integral [m s]), ``u`` (1: the
        command [rad]), ``t0`` [s], ``zr`` (2:
        the reference ``z_E`` at the interval's ends [m]), ``p``; outputs ``x_next``, ``A`` (nx + 1 square),
        ``B`` (nx + 1, 1).

    Examples
    --------
    >>> import ornithopter_ocp as oo
    >>> from ornithopter_ocp.vehicle.actuated import with_servos
    >>> from ornithopter_ocp.control.predictive.prediction import interval_function
    >>> model = with_servos(oo.build_model(oo.load_vehicle()))
    >>> F = interval_function(model, dt=0.125 / 8, substeps=4)
    >>> F.name_out()
    ['x_next', 'A', 'B']
    """
    if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
        raise ValueError(f"substeps = {substeps!r}; expected an integer >= 1")
    if not (dt > 0):
        raise ValueError(f"dt = {dt!r}; expected an interval > 0 [s]")
    key = ("mpc_interval", float(dt), int(substeps), control)
    if key in model.cache:
        return model.cache[key]
    d = model.description
    nx, nu = model.nx, len(d.controls)
    jac = model.compiled_jacobian().function
    iz, ic = d.index("states", "z_E"), d.index("controls", control)
    x0, u, t0 = ca.MX.sym("x", nx + 1), ca.MX.sym("u"), ca.MX.sym("t0")
    zr, p = ca.MX.sym("zr", 2), ca.MX.sym("p", len(d.params))
    u_full = ca.vertcat(*[u if i == ic else ca.MX(0) for i in range(nu)])
    h = dt / substeps
    x = x0
    S = ca.MX.eye(nx + 1)
    Su = ca.MX.zeros(nx + 1, 1)
    for j in range(substeps):
        ts = t0 + j * h
        zs = [zr[0] + (zr[1] - zr[0]) * (j * h + c * h) / dt for c in (0.0, 0.5, 1.0)]
        k1, A1, B1 = _stage(jac, ts, x, u_full, p, iz, zs[0])
        s1, su1 = A1 @ S, A1 @ Su + B1[:, ic]
        k2, A2, B2 = _stage(jac, ts + h / 2, x + h / 2 * k1, u_full, p, iz, zs[1])
        s2, su2 = A2 @ (S + h / 2 * s1), A2 @ (Su + h / 2 * su1) + B2[:, ic]
        k3, A3, B3 = _stage(jac, ts + h / 2, x + h / 2 * k2, u_full, p, iz, zs[1])
        s3, su3 = A3 @ (S + h / 2 * s2), A3 @ (Su + h / 2 * su2) + B3[:, ic]
        k4, A4, B4 = _stage(jac, ts + h, x + h * k3, u_full, p, iz, zs[2])
        s4, su4 = A4 @ (S + h * s3), A4 @ (Su + h * su3) + B4[:, ic]
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        S = S + h / 6 * (s1 + 2 * s2 + 2 * s3 + s4)
        Su = Su + h / 6 * (su1 + 2 * su2 + 2 * su3 + su4)
    fn = ca.Function("mpc_interval", [x0, u, t0, zr, p], [x, S, Su], ["x", "u", "t0", "zr", "p"],
                     ["x_next", "A", "B"])
    model.cache[key] = fn
    return fn


def horizon_function(model, *, dt: float, substeps: int, intervals: int, control: str = "tail_pitch") -> ca.Function:
    """:func:`interval_function` mapped over ``intervals`` intervals on two threads (``mpc_horizon``: inputs and
    outputs side by side, one column per interval; ``A`` and ``B`` stacked horizontally).

    Parameters
    ----------
    model : Model
        The controller's model.
    dt : float
        Interval [s].
    substeps : int
        RK4 steps per interval.
    intervals : int
        Intervals of the horizon.
    control : str
        The commanded control.

    Returns
    -------
    ca.Function
        ``mpc_horizon(x, u, t0, zr, p)``.

    Examples
    --------
    >>> import ornithopter_ocp as oo
    >>> from ornithopter_ocp.vehicle.actuated import with_servos
    >>> from ornithopter_ocp.control.predictive.prediction import horizon_function
    >>> model = with_servos(oo.build_model(oo.load_vehicle()))
    >>> F = horizon_function(model, dt=0.125 / 8, substeps=4, intervals=16)
    >>> F.size_in("x")                                       # the states and the integral, per interval
    (8, 16)
    """
    key = ("mpc_horizon", float(dt), int(substeps), int(intervals), control)
    if key not in model.cache:
        model.cache[key] = interval_function(model, dt=dt, substeps=substeps, control=control).map(
            "mpc_horizon", "thread", int(intervals), [4], [])
    return model.cache[key]


def interval_value_function(model, *, dt: float, substeps: int, intervals: int,
                            control: str = "tail_pitch") -> ca.Function:
    """``mpc_values(x, u, t0, zr, p) -> x_next``: :func:`interval_function`'s map without its derivatives (the
    compiled ``flow`` only), mapped over ``intervals`` intervals on two threads.

    Parameters
    ----------
    model : Model
        The controller's model.
    dt : float
        Interval [s].
    substeps : int
        RK4 steps per interval.
    intervals : int
        Intervals mapped.
    control : str
        The commanded control.

    Returns
    -------
    ca.Function
        Inputs as :func:`horizon_function`'s; output ``x_next`` (nx + 1, intervals).

    Examples
    --------
    >>> import ornithopter_ocp as oo
    >>> from ornithopter_ocp.vehicle.actuated import with_servos
    >>> from ornithopter_ocp.control.predictive.prediction import interval_value_function
    >>> model = with_servos(oo.build_model(oo.load_vehicle()))
    >>> F = interval_value_function(model, dt=0.125 / 8, substeps=4, intervals=16)
    >>> F.name_out()
    ['x_next']
    """
    key = ("mpc_values", float(dt), int(substeps), int(intervals), control)
    if key in model.cache:
        return model.cache[key]
    d = model.description
    nx, nu = model.nx, len(d.controls)
    comp = model.compiled_flow()
    flow = comp.function
    sym = ca.MX.sym if comp.compiled else ca.SX.sym
    iz, ic = d.index("states", "z_E"), d.index("controls", control)
    x0, u, t0, zr, p = sym("x", nx + 1), sym("u"), sym("t0"), sym("zr", 2), sym("p", len(d.params))
    u_full = ca.vertcat(*[u if i == ic else 0 for i in range(nu)])

    def f(t, xa, zref):
        return ca.vertcat(flow(t, xa[:nx], u_full, p)[0], xa[iz] - zref)

    h = dt / substeps
    x = x0
    for j in range(substeps):
        ts = t0 + j * h
        zs = [zr[0] + (zr[1] - zr[0]) * (j * h + c * h) / dt for c in (0.0, 0.5, 1.0)]
        k1 = f(ts, x, zs[0])
        k2 = f(ts + h / 2, x + h / 2 * k1, zs[1])
        k3 = f(ts + h / 2, x + h / 2 * k2, zs[1])
        k4 = f(ts + h, x + h * k3, zs[2])
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    one = ca.Function("mpc_value", [x0, u, t0, zr, p], [x], ["x", "u", "t0", "zr", "p"], ["x_next"])
    fn = one.map("mpc_values", "thread", int(intervals), [4], [])
    model.cache[key] = fn
    return fn
