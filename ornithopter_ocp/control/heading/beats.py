"""Wingbeat maps of a flight with scheduled commands, and their exact first derivatives, for multiple shooting.

Over wingbeat k the commands are linear in time between their knots ``c_k`` and ``c_{k+1}``. The map
``s_{k+1} = F(s_k, c_k, c_{k+1})`` is fixed-step RK4 on the model's compiled flow; its Jacobians with respect to
the start state and both knots are propagated through every RK4 stage from the compiled Jacobian
``flow_jac_xu`` (the discrete derivative of the discrete map, exact to rounding; tested against finite
differences). All beats of a horizon are independent given their start states, so each stage is one mapped call
over the beats, split across the cores. Only the planned states enter (the model's cyclic positions x_E, y_E enter
nothing and are left out).
"""

from __future__ import annotations

import numpy as np

from ...core.parallel import SplitMap

__all__ = ["BeatShooting"]

#: RK4 stage offsets within a step [-] and their weights
_STAGE_OFFSET = (0.0, 0.5, 0.5, 1.0)
_STAGE_WEIGHT = (1.0, 2.0, 2.0, 1.0)


class BeatShooting:
    """The maps of ``beats`` wingbeats evaluated together (see the module docstring).

    Parameters
    ----------
    model : Model
        The vehicle model (usually with servos: the commands drive the servo states).
    p : array_like
        Model parameters (the frequency fixes the wingbeat).
    u_base : array_like
        The model's controls where not scheduled.
    states : sequence of int
        Indices of the planned states.
    controls : sequence of int
        Indices of the scheduled controls.
    beats : int
        Wingbeats evaluated per call.
    steps_per_beat : int
        RK4 steps per wingbeat.
    """

    def __init__(self, model, p, u_base, states, controls, beats: int, steps_per_beat: int):
        if isinstance(steps_per_beat, bool) or not isinstance(steps_per_beat, (int, np.integer)) or steps_per_beat < 8:
            raise ValueError(f"steps_per_beat = {steps_per_beat!r}; expected an integer >= 8")
        self.p = np.asarray(p, float)
        self.period = float(model.period_of(self.p))
        self.beats, self.steps = int(beats), int(steps_per_beat)
        self.h = self.period / self.steps
        self.st, self.ci = np.asarray(states, int), list(controls)
        self.nx_full = model.nx
        self.u_base = np.asarray(u_base, float)
        self.jac = SplitMap(model.compiled_jacobian().function, self.beats)
        self.flow = SplitMap(model.compiled_flow().function, self.beats)

    def _controls(self, c0, c1, a):
        U = np.repeat(self.u_base[:, None], self.beats, 1)
        U[self.ci] = (1.0 - a) * c0 + a * c1
        return U

    def __call__(self, S, C0, C1, *, derivatives: bool = True):
        """The beat maps.

        Parameters
        ----------
        S : ndarray (n_states, beats)
            Planned states at the start of each beat (SI).
        C0, C1 : ndarray (n_controls, beats)
            Command knots at each beat's start and end [rad].
        derivatives : bool
            Also the Jacobians.

        Returns
        -------
        ndarray (n_states, beats)
            The states at each beat's end; with ``derivatives``, also ``dS`` (beats, n, n), ``dC0`` and ``dC1``
            (beats, n, n_controls).
        """
        B, h, st = self.beats, self.h, self.st
        n, nc = st.size, len(self.ci)
        x = np.zeros((self.nx_full, B))
        x[st] = S
        if derivatives:
            P = [np.repeat(np.eye(n)[None], B, 0), np.zeros((B, n, nc)), np.zeros((B, n, nc))]
        for j in range(self.steps):
            ks, dks = [], []
            for s, off in enumerate(_STAGE_OFFSET):
                xs = x if s == 0 else x + off * h * ks[-1]
                a = (j + off) / self.steps
                U = self._controls(C0, C1, a)
                t = np.full((1, B), (j + off) * h)
                if derivatives:
                    f, A, Bu = self.jac(t, xs, U, self.p)
                    A = np.asarray(A).reshape(self.nx_full, B, self.nx_full).transpose(1, 0, 2)[:, st][:, :, st]
                    Bu = np.asarray(Bu).reshape(self.nx_full, B, -1).transpose(1, 0, 2)[:, st][:, :, self.ci]
                    inp = P if s == 0 else [Pi + off * h * di for Pi, di in zip(P, dks[-1])]
                    dks.append([A @ inp[0], A @ inp[1] + Bu * (1.0 - a), A @ inp[2] + Bu * a])
                else:
                    f = self.flow(t, xs, U, self.p)[0]
                ks.append(np.asarray(f, float))
            x = x + h / 6.0 * sum(w * k for w, k in zip(_STAGE_WEIGHT, ks))
            if derivatives:
                P = [Pi + h / 6.0 * sum(w * dk[i] for w, dk in zip(_STAGE_WEIGHT, dks)) for i, Pi in enumerate(P)]
        return (x[st], *P) if derivatives else x[st]
