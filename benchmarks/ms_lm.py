"""A multiple-shooting Levenberg-Marquardt solver of forced (fixed-period) periodic orbits: the method of
multiflap (Ducci, Chatelain, Bhattacharya, "multiflap", ``ms_package/multiple_shooting.py`` and
``lma_solver.py``), re-implemented as a baseline for the benchmarks. Not library code (no ``bench_`` prefix).

The method, as multiflap has it:

* ``M = N + 1`` shooting points ``x_0 .. x_N`` at ``t_j = j tau``, ``tau = T / N`` (the last point is the
  image of the first after one period, tied to it by the last block of the scheme);
* the first guess spreads the points along the flight from a state guess (``get_initial_guess``);
* each segment is integrated over ``tau`` with the Jacobian of its flow map ``J_j = d phi(x_j) / d x_j``, the
  solution of the variational equations ``dJ/dt = A(t, x) J, J(t_j) = I``, ``A = df/dx``, integrated with the
  state (multiflap's analytical Jacobian, Seydel's (d + d^2) system; here by CVODES, Adams with functional
  iteration at the given tolerances, the right-hand side compiled to C, instead of multiflap's fixed-step RK2);
* the multiple-shooting matrix and the error vector::

      MS = [[J_0, -I,             ],        E = -[phi(x_0) - x_1,
            [     J_1, -I,        ],              phi(x_1) - x_2,
            [          ...        ],              ...,
            [-I,  ...,          I ]]              x_N - x_0      ]

* Levenberg-Marquardt steps ``(MS^T MS + lambda diag(MS^T MS)) dx = MS^T E``, every step taken, the damping
  divided by 10 when the error's max norm fell and multiplied by 10 when it rose (``lambda`` starts at 1);
  converged when ``max |E| < tol``.

One difference for speed, not for the iterates: multiflap evaluates the error at the new points once for the
damping update and once more, with the Jacobians, at the start of the next iteration; here the segments are
integrated once per iteration (flow and sensitivities together, all segments in one mapped call), which gives
both. The integrators are built once per solver (:class:`MultipleShooting`) and reused over a parameter scan.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass
class MsResult:
    """The outcome of :meth:`MultipleShooting.solve`.

    Attributes
    ----------
    points : ndarray (N + 1, nx)
        The shooting points (``points[0]`` is the orbit's state at t = 0).
    error : float
        max |E| at the last iterate.
    iterations : int
        Levenberg-Marquardt iterations (Jacobian evaluations after the first: steps taken).
    success : bool
        ``error < tol`` within the iteration limit.
    history : list of float
        max |E| at each iterate.
    time_s : float
        Wall time of the solve (guess, iterations) [s].
    """

    points: np.ndarray
    error: float
    iterations: int
    success: bool
    history: list
    time_s: float

    @property
    def x0(self) -> np.ndarray:
        """The orbit's state at t = 0."""
        return self.points[0].copy()


_COMPILED: dict = {}  # the compiled right-hand sides of this process, by content


def compile_rhs(fn: ca.Function, flags=("-O1",)) -> tuple[ca.Function, float]:
    """``fn`` generated as C, compiled with gcc and loaded (its derivatives by finite differences, which the
    Adams integration with functional iteration never evaluates), once per process and content;
    (function, compile time [s], 0 when already compiled)."""
    key = (fn.serialize(), tuple(flags))
    if key in _COMPILED:
        return _COMPILED[key], 0.0
    tic = time.perf_counter()
    folder = tempfile.mkdtemp(prefix="ms_lm_")
    gen = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False})
    gen.add(fn)
    gen.generate(folder + os.sep)
    src, lib = os.path.join(folder, f"{fn.name()}.c"), os.path.join(folder, f"{fn.name()}.so")
    subprocess.run(["gcc", *flags, "-fPIC", "-shared", src, "-o", lib, "-lm"], check=True, capture_output=True)
    _COMPILED[key] = ca.external(fn.name(), lib, {"enable_fd": True})
    return _COMPILED[key], time.perf_counter() - tic


class MultipleShooting:
    """Multiple shooting of ``ode(t, x, p) -> xdot`` over a fixed period with Levenberg-Marquardt iterations.

    Parameters
    ----------
    ode : casadi.Function
        ``(t, x, p) -> xdot``, callable on SX symbols (an SX Function).
    period : float
        The forced period T [s].
    segments : int
        N, the shooting segments per period (N + 1 points).
    rtol, atol : float
        CVODES tolerances of the segment integrations (flow and sensitivities).
    threads : int
        Threads of the mapped segment integrations.
    compiled : bool
        Compile the (d + d^2) right-hand side to C (gcc -O1, as the library compiles the vehicle's flow);
        otherwise the CasADi SX virtual machine evaluates it.
    """

    def __init__(self, ode: ca.Function, period: float, segments: int, *, rtol: float = 1e-10,
                 atol: float = 1e-10, threads: int = 1, compiled: bool = True):
        self.nx, self.np = ode.size1_in(1), ode.size1_in(2)
        self.period, self.segments = float(period), int(segments)
        self.tau = self.period / self.segments
        self.rtol, self.atol = rtol, atol
        tic = time.perf_counter()
        n = self.nx
        t, x, q = ca.SX.sym("t"), ca.SX.sym("x", n), ca.SX.sym("q", self.np + 1)  # q = (p, t_j)
        phi = ca.SX.sym("phi", n, n)
        f = ode(q[self.np] + t, x, q[:self.np])
        # the state and its variational equations d(phi)/dt = A phi (Seydel's (d + d^2) system)
        rhs = ca.Function("ms_variational", [t, ca.vertcat(x, ca.vec(phi)), q],
                          [ca.vertcat(f, ca.vec(ca.jacobian(f, x) @ phi))], {"cse": True})
        self.compile_time_s = 0.0
        if compiled:
            rhs, self.compile_time_s = compile_rhs(rhs)
        ts, xs, qs = ca.MX.sym("t"), ca.MX.sym("x", n * (n + 1)), ca.MX.sym("q", self.np + 1)
        # Adams with functional iteration: no Jacobian of the (d + d^2) system is evaluated
        opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 1_000_000, "show_eval_warnings": False,
                "linear_multistep_method": "adams", "nonlinear_solver_iteration": "functional"}
        seg = ca.integrator("ms_segment", "cvodes", {"x": xs, "t": ts, "p": qs, "ode": rhs(ts, xs, qs)}, 0.0,
                            [self.tau], opts)
        self._segments = seg.map(self.segments, "thread", threads) if threads > 1 else seg.map(self.segments)
        grid = [j * self.tau for j in range(1, self.segments + 1)]
        pp = ca.SX.sym("p", self.np)
        self._spread = ca.integrator("ms_spread", "cvodes", {"x": x, "t": t, "p": pp, "ode": ode(t, x, pp)}, 0.0,
                                     grid, dict(opts, linear_multistep_method="bdf",
                                                nonlinear_solver_iteration="newton"))
        self._ic = np.eye(n).ravel(order="F")
        self.build_time_s = time.perf_counter() - tic

    def initial_guess(self, x_guess, p) -> np.ndarray:
        """The N + 1 points spread along the flight from ``x_guess`` at t = 0 (multiflap's initial guess)."""
        X = np.asarray(self._spread(x0=np.asarray(x_guess, float), p=np.asarray(p, float))["xf"], float)
        return np.vstack([np.asarray(x_guess, float)[None, :], X.T])

    def evaluate(self, points: np.ndarray, p) -> tuple[np.ndarray, np.ndarray]:
        """(MS, E): the multiple-shooting matrix and the error vector at the points."""
        n, N = self.nx, self.segments
        q = np.vstack([np.tile(np.asarray(p, float)[:, None], (1, N)), self.tau * np.arange(N)[None, :]])
        x0 = np.vstack([points[:N].T, np.tile(self._ic[:, None], (1, N))])
        out = np.asarray(self._segments(x0=x0, p=q)["xf"], float)  # (n + n^2, N)
        xf = out[:n]
        MS = np.zeros((n * (N + 1), n * (N + 1)))
        E = np.empty(n * (N + 1))
        eye = np.eye(n)
        for j in range(N):
            r = slice(j * n, (j + 1) * n)
            MS[r, r] = out[n:, j].reshape(n, n, order="F")
            MS[r, (j + 1) * n:(j + 2) * n] = -eye
            E[r] = -(xf[:, j] - points[j + 1])
        MS[N * n:, :n] = -eye
        MS[N * n:, N * n:] = eye
        E[N * n:] = -(points[N] - points[0])
        return MS, E

    def solve(self, x_guess=None, p=(), *, points=None, tol: float = 1e-9, max_iterations: int = 100,
              damping: float = 1.0) -> MsResult:
        """Levenberg-Marquardt iterations from the points spread from ``x_guess`` (or from ``points``).

        Parameters
        ----------
        x_guess : array_like, optional
            A state at t = 0 (the points are spread along its flight).
        p : array_like
            Parameters of the ODE.
        points : ndarray (N + 1, nx), optional
            Shooting points to start from instead.
        tol : float
            Convergence: max |E| < tol.
        max_iterations : int
        damping : float
            The starting damping lambda.
        """
        tic = time.perf_counter()
        p = np.asarray(p, float).ravel()
        x = self.initial_guess(x_guess, p) if points is None else np.array(points, float)
        MS, E = self.evaluate(x, p)
        err = float(np.max(np.abs(E)))
        history, it = [err], 0
        while err >= tol and it < max_iterations:
            A0 = MS.T @ MS
            dx = np.linalg.solve(A0 + damping * np.diag(np.diag(A0)), MS.T @ E)
            x = x + dx.reshape(x.shape)
            it += 1
            MS, E = self.evaluate(x, p)
            new = float(np.max(np.abs(E)))
            damping = damping / 10.0 if new < err else damping * 10.0
            err = new
            history.append(err)
        return MsResult(points=x, error=err, iterations=it, success=bool(err < tol), history=history,
                        time_s=time.perf_counter() - tic)
