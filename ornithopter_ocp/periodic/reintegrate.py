"""Independent re-integration of one period with CVODES: the accuracy check of every periodic result.

The orbit's start state is integrated over one period with CVODES (Adams, rtol = atol = 1e-12 by
default) in normalised time, with the cycle means of the requested outputs as quadratures; the
periodicity residual is ``max |x(T) - x(0)|`` over the periodic states (SI, absolute:
the states are O(1) in SI here), and the re-integrated means are compared with the targets.

The integrator is built once per system and list of outputs (:class:`Reintegrator`) and reused.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..core.interrupts import interruptible, native_output_held

__all__ = ["Reintegrator"]


class Reintegrator:
    """CVODES over one period of a :class:`~ornithopter_ocp.core.system.PeriodicSystem`.

    Parameters
    ----------
    system : PeriodicSystem
    outputs : sequence of str
        Outputs whose cycle means are integrated alongside.
    rtol, atol : float
        CVODES tolerances.
    method : {"adams", "bdf"}
        Linear multistep method: Adams with functional (fixed-point) iteration for the non-stiff systems
        here (no Jacobian evaluations: measured 12.3 -> 7.9 ms per period of the reference vehicle at
        rtol 1e-12, the end states agreeing to 1e-10); BDF with Newton iteration for stiff ones.
    """

    def __init__(self, system, outputs=(), *, rtol: float = 1e-12, atol: float = 1e-12, method: str = "adams"):
        desc = system.description
        flow = system.flow
        nx, npar = system.nx, len(desc.params)
        self.outputs = tuple(outputs)
        idx = [desc.index("outputs", n) for n in self.outputs]
        sym = ca.SX.sym if system.expandable else ca.MX.sym
        s, x, q = sym("s"), sym("x", nx), sym("q", len(idx))
        p = sym("p", npar + 1)  # parameters and the period
        T = p[npar]
        # the flow inlined into the integrator's right-hand side (one call level less per evaluation: 8 %)
        out = flow.call([s * T, x, p[:npar]], not system.expandable, False)
        xdot, y = (out[0], None) if flow.n_out() == 1 else (out[0], out[1])
        dae = {"x": ca.vertcat(x, q), "t": s, "p": p, "ode": T * ca.vertcat(xdot, *[y[i] for i in idx])}
        opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 2_000_000, "linear_multistep_method": method,
                "nonlinear_solver_iteration": "functional" if method == "adams" else "newton"}
        self.integrator = ca.integrator(f"reintegrate_{system.name}", "cvodes", dae, 0.0, [1.0], opts)
        self.nx = nx
        self.rtol, self.atol, self.method = rtol, atol, method

    def __call__(self, x0, p, period: float) -> tuple[np.ndarray, dict]:
        """State after one period and the cycle means of the outputs.

        Returns
        -------
        (x_end, means) : ndarray (nx,), dict name -> mean
        """
        x0 = np.asarray(x0, float).ravel()
        xa0 = np.concatenate([x0, np.zeros(len(self.outputs))])
        with interruptible() as guard, native_output_held(guard):  # a Ctrl-C: no CVODES dump, just the interrupt
            xf = np.asarray(self.integrator(x0=xa0, p=np.concatenate([np.asarray(p, float).ravel(), [period]]))["xf"],
                            float).ravel()
        return xf[:self.nx], dict(zip(self.outputs, (xf[self.nx:] / period).tolist()))

    def describe(self) -> str:
        """How the check integrates, for result files."""
        it = "functional iteration" if self.method == "adams" else "Newton iteration"
        return f"CVODES ({self.method}, {it}, rtol {self.rtol:g}, atol {self.atol:g}) over one period from x0"
