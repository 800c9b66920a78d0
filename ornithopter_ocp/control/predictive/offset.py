"""Offset-free predictive control: the model error estimated from the controller's own one-step predictions, and
its cost-to-go.

Under a model error (a heavier vehicle, a shifted mass centre) the nominal model mispredicts every interval. At
update ``k`` the prediction error of the last interval is

``e_k = x_k - f(x_{k-1}, u_{k-1})``

(``x`` measured, ``f`` the controller's nonlinear interval map with the command it applied). On a flapping
vehicle it is periodic within the wingbeat, so it is estimated phase by phase (:class:`DisturbanceEstimate`): one
estimate ``d_i`` per control interval of the beat, the running median of the errors at that phase over the last
wingbeats, filtered. A model error persists and is followed; a gust, shorter than half the window, is not taken
for one (it is left to the feedback, as the LQR leaves it).

The estimate enters the controller twice, as a disturbance that persists: in the prediction over the horizon,
``x_{j+1} = f(x_j, u_j) + d_{phase(j)}``, and beyond it in the terminal cost, the tracking LQR's cost-to-go of the
disturbed linearisation, ``x' P x + 2 s' x`` with ``-ds/dt = (A + B K)' s + P w`` (:func:`disturbance_gains`). The
cost is still the LQR's, the altitude error's integral with it: the controller is the LQ-optimal one for the
disturbed model, which anticipates the disturbance instead of waiting for the integral to build up against it, and
has no mean altitude offset once the estimate is right (a persistent disturbance with an offset would make the
integral, and the cost, grow without bound).
"""

from __future__ import annotations

import numpy as np

__all__ = ["DisturbanceEstimate", "disturbance_gains"]


class DisturbanceEstimate:
    """The model's prediction error over each control interval of the wingbeat: at each phase, the running median
    of its errors over the last ``window`` wingbeats, then a first-order filter beat to beat.

    Parameters
    ----------
    nx : int
        States (the altitude error's integral included).
    phases : int
        Control intervals per wingbeat.
    window : int
        Wingbeats of the running median (a transient shorter than half of it does not move the median; before
        ``window`` beats, the median of those flown).
    gain : float
        The filter's gain per wingbeat, in (0, 1] (its time constant about ``1 / gain`` wingbeats; 1: the median
        itself).

    Examples
    --------
    A constant error with a one-beat spike: the median ignores the spike.

    >>> import numpy as np
    >>> from ornithopter_ocp.control.predictive.offset import DisturbanceEstimate
    >>> est = DisturbanceEstimate(nx=1, phases=2, window=5, gain=1.0)
    >>> for k, e in enumerate([0.1, 0.1, 0.1, 0.1, 5.0, 5.0, 0.1, 0.1]):    # four wingbeats of two phases
    ...     est.add(k, np.array([e]))
    >>> est.horizon(0, 3).ravel()
    array([0.1, 0.1, 0.1])
    """

    def __init__(self, *, nx: int, phases: int, window: int, gain: float) -> None:
        self.phases, self.window, self.gain = int(phases), int(window), float(gain)
        self.d = np.zeros((self.phases, int(nx)))
        self._errors = np.zeros((self.phases, self.window, int(nx)))
        self._count = np.zeros(self.phases, int)

    def reset(self) -> None:
        """Forget the estimate and the errors (a new flight)."""
        self.d[:] = 0.0
        self._count[:] = 0

    def add(self, k: int, error) -> None:
        """Take in the prediction error ``error`` of interval ``k`` (from update k to k + 1).

        Parameters
        ----------
        k : int
            The interval's index (its phase ``k mod phases``).
        error : array_like (nx,)
            Measured minus predicted state at the interval's end (SI, radians; the integral in m s).
        """
        i = int(k) % self.phases
        self._errors[i, self._count[i] % self.window] = np.asarray(error, float)
        self._count[i] += 1
        median = np.median(self._errors[i, :min(self._count[i], self.window)], axis=0)
        self.d[i] += self.gain * (median - self.d[i])

    def horizon(self, k: int, intervals: int) -> np.ndarray:
        """The estimates (intervals, nx) of intervals ``k, k + 1, ...`` (their phases; SI, radians, m s).

        Parameters
        ----------
        k : int
            The first interval.
        intervals : int
            How many.
        """
        return self.d[(int(k) + np.arange(int(intervals))) % self.phases]


def disturbance_gains(riccati, *, phases: int, stride: int, dt: float) -> np.ndarray:
    """The linear term of the tracking LQR's cost-to-go under a periodic disturbance, per unit disturbance.

    With a forcing ``w(t)`` added to the linearised dynamics along the reference, the cost-to-go of the tracking
    LQR becomes ``x' P x + 2 s' x`` (+ a constant), ``-ds/dt = (A + B K)' s + P w``. A disturbance ``d_i`` per
    control interval at phase ``i`` of the wingbeat (the forcing ``d_i / dt`` over that interval of every
    wingbeat, for ever) gives ``s(t) = sum_i G_i(t) d_i``; ``G`` is integrated backwards by RK4 on the Riccati
    equation's grid, from its periodic solution on the trim orbit at the end of the reference (the last wingbeat).

    Parameters
    ----------
    riccati : TrackingRiccati
        The reference, ``P``, ``K`` and the linearisation ``A``, ``B`` (in the cost's states).
    phases : int
        Control intervals per wingbeat.
    stride : int
        Points of the Riccati grid (half RK4 steps) per control interval (even).
    dt : float
        The control interval [s].

    Returns
    -------
    ndarray (M, phases, n, n)
        ``G_i`` at the control updates ``t = 0, dt, 2 dt, ...`` of the reference (``n`` the cost's states; ``s``
        in the cost's units per SI unit of the disturbance).

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> from ornithopter_ocp.control.predictive.offset import disturbance_gains
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> setup = oo.predictive_setup(model, trim, target_altitude=11.0, duration=5.0)
    >>> G = disturbance_gains(setup.riccati, phases=16, stride=8, dt=trim.period_s / 16)
    >>> G.shape[1:]                                         # 16 phases, the altitude's integral and six states
    (16, 7, 7)
    """
    if riccati.A is None or riccati.B is None:
        raise ValueError("riccati has no linearisation (A, B); expected tracking_riccati's result")
    A, B, P, K = (np.asarray(a, float) for a in (riccati.A, riccati.B, riccati.P, riccati.K))
    if stride % 2 or stride < 2:
        raise ValueError(f"stride = {stride!r}; expected an even number of half steps per control interval")
    Acl_t = np.swapaxes(A + B @ K[:, None, :], 1, 2)  # (A + B K)'
    L, n = P.shape[0], P.shape[1]
    steps, per = (L - 1) // 2, stride // 2
    h = 2.0 * float(riccati.t[1] - riccati.t[0])

    def rhs(Y, j, phase):  # -dY/dt at half-step index j; Y = [Psi | G_0 ... G_{phases-1}]
        out = Acl_t[j] @ Y
        out[:, n * (1 + phase):n * (2 + phase)] += P[j] / dt
        return out

    def back(Y, first, last):  # RK4 from step ``last`` back to step ``first`` (full-step indices)
        saved = {}
        for k in range(last - 1, first - 1, -1):
            ph = (k // per) % phases
            k1 = rhs(Y, 2 * k + 2, ph)
            k2 = rhs(Y + h / 2 * k1, 2 * k + 1, ph)
            k3 = rhs(Y + h / 2 * k2, 2 * k + 1, ph)
            k4 = rhs(Y + h * k3, 2 * k, ph)
            Y = Y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            if k % per == 0:
                saved[k // per] = Y[:, n:]
        return Y, saved

    beat = per * phases
    Y0 = np.zeros((n, n * (1 + phases)))
    Y0[:, :n] = np.eye(n)
    Y, _ = back(Y0, steps - beat, steps)  # the last wingbeat: s(t_0) = Psi' s(t_end) + particular
    G_end = np.linalg.solve(np.eye(n) - Y[:, :n], Y[:, n:])  # periodic: s(t_0) = s(t_end)
    Y0[:, n:] = G_end
    _, saved = back(Y0, 0, steps)
    M = steps // per + 1
    G = np.empty((M, phases, n, n))
    G[M - 1] = G_end.reshape(n, phases, n).transpose(1, 0, 2)
    for m, Gm in saved.items():
        G[m] = Gm.reshape(n, phases, n).transpose(1, 0, 2)
    return G
