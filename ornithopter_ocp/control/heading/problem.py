"""The heading-change problem by multiple shooting over wingbeats: unknowns, objective, constraints, start.

From the straight trim's start state ``s_0`` the planned states at the beat boundaries ``s_1..s_N`` and the
command knots ``c_1..c_{N-1}`` are the unknowns (``c_0 = c_N`` are the trim's commands: the manoeuvre starts and
ends on the straight trim with its servos at rest). Constraints: every beat's map
(:class:`~ornithopter_ocp.control.heading.beats.BeatShooting`) lands on the next boundary state, and the last one is
the trim's start state with the heading turned by ``H`` (same altitude, same body velocities and rates, same
servo deflections: straight flight on the new heading from there on). All rows are divided by the states' scales.
The objective is of order one:

    J = sum_k |(c_k - c*) / c_scale|^2 / (N + 1) + w_rate sum_k |(c_{k+1} - c_k) / (T rate_scale)|^2 / N
        + w_alt sum_k ((z_k - z_0) / altitude_scale)^2 / N

(effort, command rate, altitude held on the way). It is quadratic, so its Hessian is constant.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps

from .beats import BeatShooting

__all__ = ["HeadingProblem", "PLANNED_EXCLUDED"]

#: states nothing depends on, left out of the plan (integrated by the re-flight)
PLANNED_EXCLUDED = ("x_E", "y_E")


class HeadingProblem:
    """One heading change over ``beats`` wingbeats (see the module docstring).

    Parameters
    ----------
    model : Model
        The 6-DOF model with servos.
    trim : TrimResult
        The straight, level trim of that model.
    heading_change : float
        [rad], right turn +.
    beats : int
        Wingbeats of the manoeuvre.
    settings : HeadingSettings
    """

    def __init__(self, model, trim, heading_change: float, beats: int, settings):
        d = model.description
        self.controls = tuple(s.control for s in model.options["servos"])
        self.names = tuple(n for n in model.state_names if n not in PLANNED_EXCLUDED)
        self.st = np.array(d.indices("states", self.names))
        self.ci = d.indices("controls", self.controls)
        self.N, self.ns, self.nc = int(beats), self.st.size, len(self.controls)
        self.T = trim.period_s
        self.x0 = np.asarray(trim.x0, float)[self.st]
        self.c_trim = np.asarray(trim.u, float)[self.ci]
        self.ipsi, self.iz = self.names.index("psi"), self.names.index("z_E")
        self.heading_change = float(heading_change)
        self.target = self.x0.copy()
        self.target[self.ipsi] += self.heading_change
        self.scale = d.scales("states")[self.st]
        self.row_scale = np.tile(self.scale, self.N + 1)
        self.nS, self.nC = self.ns * self.N, self.nc * (self.N - 1)
        self.nz = self.nS + self.nC
        self.shoot = BeatShooting(model, trim.p, trim.u, self.st, self.ci, self.N, settings.steps_per_beat)
        self._objective_matrices(settings)
        self._jacobian_pattern()

    # ------------------------------------------------------------------ unknowns
    def unpack(self, z):
        """(states at the N + 1 boundaries (ns, N + 1), knots (nc, N + 1))."""
        S = np.concatenate([self.x0[:, None], z[:self.nS].reshape(self.N, self.ns).T], 1)
        C = np.concatenate([self.c_trim[:, None], z[self.nS:].reshape(self.N - 1, self.nc).T, self.c_trim[:, None]], 1)
        return S, C

    def guess(self) -> np.ndarray:
        """The trim's state at every boundary with the heading ramped linearly to the target; the trim's commands."""
        S = np.repeat(self.x0[:, None], self.N, 1)
        S[self.ipsi] = self.x0[self.ipsi] + self.heading_change * np.arange(1, self.N + 1) / self.N
        return np.concatenate([S.T.ravel(), np.tile(self.c_trim, self.N - 1)])

    def knot_mask(self) -> np.ndarray:
        """True on the command knots of ``z``."""
        m = np.zeros(self.nz, bool)
        m[self.nS:] = True
        return m

    # ------------------------------------------------------------------ objective
    def _objective_matrices(self, s) -> None:
        N, nc = self.N, self.nc
        cs = np.array([s.command_scale(c) for c in self.controls])
        eff = sps.kron(sps.identity(N + 1), sps.diags(1.0 / cs)) / np.sqrt(N + 1)
        diff = sps.diags([-np.ones(N), np.ones(N)], [0, 1], shape=(N, N + 1))
        rate = sps.kron(diff, sps.identity(nc)) * (np.sqrt(s.rate_weight / N) / (self.T * s.rate_scale))
        E = sps.vstack([eff, rate]).tocsc()
        WK = (2.0 * E.T @ E).tocsc()
        free = np.arange(nc, nc * N)
        self.WK, self.free = WK, free
        self.alt_w = 2.0 * s.altitude_weight / s.altitude_scale**2 / N
        H = sps.lil_matrix((self.nz, self.nz))
        H[self.nS:, self.nS:] = WK[free][:, free]
        iz = np.arange(N) * self.ns + self.iz
        H[iz, iz] = self.alt_w
        self.hessian = H.tocsc()

    def objective(self, z):
        """``(J, dJ/dz)``."""
        S, C = self.unpack(z)
        K = (C - self.c_trim[:, None]).T.ravel()
        gK = self.WK @ K
        dz = S[self.iz, 1:] - self.x0[self.iz]
        g = np.zeros(self.nz)
        g[self.nS:] = gK[self.free]
        g[np.arange(self.N) * self.ns + self.iz] += self.alt_w * dz
        return 0.5 * float(K @ gK) + 0.5 * self.alt_w * float(dz @ dz), g

    # ------------------------------------------------------------------ constraints
    def _jacobian_pattern(self) -> None:
        """Rows and columns of the Jacobian's blocks, in the order :meth:`constraints` fills them."""
        N, ns, nc, nS = self.N, self.ns, self.nc, self.nS
        rows, cols, self.blocks = [], [], []
        def block(r0, c0, nr, ncol, kind, k):
            r, c = np.meshgrid(np.arange(nr), np.arange(ncol), indexing="ij")
            rows.append((r0 + r).ravel())
            cols.append((c0 + c).ravel())
            self.blocks.append((kind, k))
        for k in range(N):
            block(k * ns, k * ns, ns, ns, "I", k)
            if k >= 1:
                block(k * ns, (k - 1) * ns, ns, ns, "S", k)
                block(k * ns, nS + (k - 1) * nc, ns, nc, "C0", k)
            if k <= N - 2:
                block(k * ns, nS + k * nc, ns, nc, "C1", k)
        block(N * ns, (N - 1) * ns, ns, ns, "I", N)
        self.j_rows, self.j_cols = np.concatenate(rows), np.concatenate(cols)

    def constraints(self, z, derivatives: bool = True):
        """Scaled ``(c, dc/dz)`` (the Jacobian None without ``derivatives``)."""
        S, C = self.unpack(z)
        out = self.shoot(S[:, :-1], C[:, :-1], C[:, 1:], derivatives=derivatives)
        end = out[0] if derivatives else out
        c = np.concatenate([(S[:, 1:] - end).T.ravel(), S[:, -1] - self.target]) / self.row_scale
        if not derivatives:
            return c, None
        _, dS, dC0, dC1 = out
        eye = np.eye(self.ns)
        parts = {"I": lambda k: eye, "S": lambda k: -dS[k], "C0": lambda k: -dC0[k], "C1": lambda k: -dC1[k]}
        vals = np.concatenate([parts[kind](k).ravel() for kind, k in self.blocks])
        J = sps.csc_matrix((vals, (self.j_rows, self.j_cols)), shape=(c.size, self.nz))
        return c, sps.diags(1.0 / self.row_scale) @ J
