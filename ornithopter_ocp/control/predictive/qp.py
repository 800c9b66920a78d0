"""The receding-horizon quadratic program, in the stage-wise structure of an optimal-control QP, solved by
HPIPM (a Riccati-based interior point: cost linear in the horizon).

Unknowns, stage by stage: ``w = (x_0, u_0, x_1, u_1, ..., x_N)``. Constraints, stage by stage (HPIPM's
order): the linearised dynamics ``x_{k+1} - A_k x_k - B_k u_k = c_k``, then the stage's general constraint
``-e_max <= u_k - s_k <= e_max`` (``s`` the servo deflection: the rate the servo is asked for, ``(u - s) / tau``,
stays within its rate limit); bounds: ``x_0`` fixed at the measured state, ``u_k`` within the servo's travel.
Cost: ``sum_k dt [(x_k - r_k)' W (x_k - r_k) + R (u_k - v_k)^2] + (x_N - r_N)' P_N (x_N - r_N)``, with optionally a
linear term ``q_N' (x_N - r_N)`` at the end.
"""

from __future__ import annotations

from types import MappingProxyType

import casadi as ca
import numpy as np

__all__ = ["HorizonQp", "QpFailure"]

#: HPIPM's options (its "balance" mode; tolerances below the controller's resolution)
HPIPM_OPTIONS = MappingProxyType({"mode": "balance", "iter_max": 40, "res_g_max": 1e-5, "res_b_max": 1e-7,
                                  "res_d_max": 1e-7, "res_m_max": 1e-7})


class QpFailure(RuntimeError):
    """HPIPM did not solve the step's QP (its status and iterations in the message)."""


class HorizonQp:
    """The structured QP of a horizon of ``intervals`` stages, ``nx`` states, one command (HPIPM).

    Parameters
    ----------
    nx : int
        States per stage (the integral included).
    intervals : int
        Stages N.
    servo_row : int
        The servo deflection's position in the state.
    regularisation : float
        Added to the Hessian's diagonal (the states no cost weighs, such as ``x_E``).

    Examples
    --------
    >>> import numpy as np
    >>> from ornithopter_ocp.control.predictive.qp import HorizonQp
    >>> qp = HorizonQp(nx=2, intervals=3, servo_row=1)
    >>> A, B, c = np.tile(np.eye(2), (3, 1, 1)), np.tile([[0.0], [0.5]], (3, 1, 1)), np.zeros((3, 2))
    >>> x, u = qp.solve(x0=[1.0, 0.0], A=A, B=B, c=c, W=np.tile(np.eye(2), (3, 1, 1)), R=0.1, PN=np.eye(2),
    ...                 r=np.zeros((4, 2)), v=np.zeros(3), dt=0.1, u_bounds=(-1.0, 1.0), e_max=0.5)
    >>> x.shape, u.shape
    ((4, 2), (3,))
    """

    def __init__(self, *, nx: int, intervals: int, servo_row: int, regularisation: float = 1e-9) -> None:
        self.nx, self.N, self.servo_row, self.reg = int(nx), int(intervals), int(servo_row), float(regularisation)
        n, N = self.nx, self.N
        self.nv = (N + 1) * n + N
        self._xi = np.array([k * (n + 1) for k in range(N + 1)])
        rows, cols = [], []
        r = 0
        for k in range(N):
            xk, uk, xn = self._xi[k], self._xi[k] + n, self._xi[k + 1]
            for i in range(n):  # x_{k+1,i} - A_k[i] x_k - B_k[i] u_k
                rows += [r + i] * (n + 2)
                cols += list(range(xk, xk + n)) + [uk, xn + i]
            r += n
            rows += [r, r]
            cols += [uk, xk + self.servo_row]
            r += 1
        self.nc = r
        self._a_rows, self._a_cols = np.array(rows), np.array(cols)
        sp_a = ca.Sparsity.triplet(self.nc, self.nv, rows, cols)
        self._a_map = self._triplet_order(sp_a, rows, cols)
        hr, hc = [], []
        for k in range(N + 1):
            size = n + 1 if k < N else n
            for i in range(size):
                for j in range(size):
                    hr.append(self._xi[k] + i)
                    hc.append(self._xi[k] + j)
        sp_h = ca.Sparsity.triplet(self.nv, self.nv, hr, hc)
        self._h_rows, self._h_cols = np.array(hr), np.array(hc)
        self._h_map = self._triplet_order(sp_h, hr, hc)
        self.sp_a, self.sp_h = sp_a, sp_h
        self.solver = ca.conic("mpc_qp", "hpipm", {"h": sp_h, "a": sp_a}, {
            "N": N, "nx": [n] * (N + 1), "nu": [1] * N + [0], "ng": [1] * N + [0], "hpipm": dict(HPIPM_OPTIONS),
            "error_on_fail": False, "print_problem": False})

    @staticmethod
    def _triplet_order(sp: ca.Sparsity, rows, cols) -> np.ndarray:
        """Position in the sparsity's nonzeros of each (row, col) triplet."""
        lookup = {}
        colind, row = sp.colind(), sp.row()
        for j in range(sp.size2()):
            for k in range(colind[j], colind[j + 1]):
                lookup[(row[k], j)] = k
        return np.array([lookup[(r, c)] for r, c in zip(rows, cols)])

    def solve(self, *, x0, A, B, c, W, R, PN, r, v, dt, u_bounds, e_max, rate_weight: float = 0.0, qN=None):
        """Solve the QP; returns the states (N + 1, nx) and commands (N,) of the solution.

        Parameters
        ----------
        x0 : array_like (nx,)
            The measured state (SI units, radians).
        A, B, c : ndarray (N, nx, nx), (N, nx, 1), (N, nx)
            Linearised dynamics ``x_{k+1} = A_k x_k + B_k u_k + c_k`` (SI; B per radian).
        W : ndarray (N, nx, nx)
            Stage weights of the state error per second [1 / (SI unit^2 s)].
        R : float
            Weight of the command error per second [1 / (rad^2 s)].
        PN : ndarray (nx, nx)
            Terminal weight [1 / SI unit^2].
        r : ndarray (N + 1, nx)
            State reference; ``v`` (N,) the command reference [rad].
        dt : float
            Stage length [s].
        u_bounds : (float, float)
            The command's travel [rad].
        e_max : float
            Largest ``|u - servo|`` [rad] (the servo's rate limit times its time constant).
        rate_weight : float
            Weight of ``(u - servo)^2`` per second [1 / (rad^2 s)] (the rate asked of the servo; 0: none).
        qN : array_like (nx,), optional
            A linear term ``qN' (x_N - r_N)`` of the terminal cost [1 / SI unit] (the cost-to-go of a disturbance).

        Raises
        ------
        QpFailure
            When HPIPM reports a failure.
        """
        A, B, r, v = (np.asarray(a, float) for a in (A, B, r, v))
        # in deviations from the reference (d = x - r, e = u - v): the QP's numbers are of the order of the errors
        c = np.asarray(c, float) + np.einsum("kij,kj->ki", A, r[:-1]) + B[:, :, 0] * v[:, None] - r[1:]
        off = v - r[:-1, self.servo_row]  # the reference's own command - deflection
        a_vals = self._a_values(A, B)
        h_vals, g = self._cost(W, R, PN, dt, rate_weight, off)
        if qN is not None:
            g[self._xi[self.N]:] += np.asarray(qN, float)
        lba, uba, lbx, ubx = self._bounds(c, off, e_max, np.asarray(x0, float) - r[0], u_bounds, v)
        ui = self._xi[:self.N] + self.nx
        sol = self.solver(h=ca.DM(self.sp_h, h_vals), g=g, a=ca.DM(self.sp_a, a_vals), lba=lba, uba=uba, lbx=lbx,
                          ubx=ubx)
        st = self.solver.stats()
        w = np.asarray(sol["x"], float).ravel()
        if not st.get("success") or not np.all(np.isfinite(w)):
            raise QpFailure(f"HPIPM status {st.get('return_status')!r} ({st.get('unified_return_status')}) after "
                            f"{st.get('iter_count')} iterations")
        X = np.stack([w[self._xi[k]:self._xi[k] + self.nx] for k in range(self.N + 1)]) + r
        return X, w[ui] + v

    def _a_values(self, A, B) -> np.ndarray:
        """The constraint matrix's nonzeros: each stage's dynamics rows, then its ``u - s`` row."""
        n, N = self.nx, self.N
        a_nz = np.empty(self._a_rows.size)
        blk = np.concatenate([-A, -B, np.ones((N, n, 1))], axis=2)
        per = n * (n + 2) + 2
        for k in range(N):
            a_nz[k * per:k * per + n * (n + 2)] = blk[k].ravel()
            a_nz[k * per + n * (n + 2):(k + 1) * per] = (1.0, -1.0)
        a_vals = np.empty_like(a_nz)
        a_vals[self._a_map] = a_nz
        return a_vals

    def _cost(self, W, R, PN, dt, rate_weight, off):
        """The Hessian's nonzeros and the gradient (in deviations: only the rate cost has a linear term)."""
        n, N = self.nx, self.N
        g = np.zeros(self.nv)
        h_blocks = []
        for k in range(N + 1):
            Wk = 2.0 * (dt * np.asarray(W[k], float) if k < N else np.asarray(PN, float)) + self.reg * np.eye(n)
            if k == N:
                h_blocks.append(Wk.ravel())
                continue
            blkh = np.zeros((n + 1, n + 1))
            blkh[:n, :n] = Wk
            blkh[n, n] = 2.0 * dt * R
            if rate_weight:  # (e - d_s + off)^2: the commanded servo error
                js, wr = self.servo_row, 2.0 * dt * rate_weight
                blkh[n, n] += wr
                blkh[js, js] += wr
                blkh[n, js] -= wr
                blkh[js, n] -= wr
                g[self._xi[k] + n] += wr * off[k]
                g[self._xi[k] + js] -= wr * off[k]
            h_blocks.append(blkh.ravel())
        h_vals = np.empty(self._h_rows.size)
        h_vals[self._h_map] = np.concatenate(h_blocks)
        return h_vals, g

    def _bounds(self, c, off, e_max, d0, u_bounds, v):
        """The dynamics' right-hand sides, the rate rows' bounds, the start and the command's travel."""
        n, N = self.nx, self.N
        lba, uba = np.zeros(self.nc), np.zeros(self.nc)
        for k in range(N):
            o = k * (n + 1)
            lba[o:o + n] = uba[o:o + n] = c[k]
            lba[o + n], uba[o + n] = -e_max - off[k], e_max - off[k]
        lbx, ubx = np.full(self.nv, -np.inf), np.full(self.nv, np.inf)
        lbx[:n] = ubx[:n] = d0
        ui = self._xi[:N] + n
        lbx[ui], ubx[ui] = u_bounds[0] - v, u_bounds[1] - v
        return lba, uba, lbx, ubx
