"""CasADi Functions evaluated straight from and into NumPy arrays: one mapped over many points
(:class:`BufferedMap`) and any Function by its nonzeros (:class:`BufferedFunction`).

Calling a mapped Function from Python converts every input to a ``DM`` and every output back; for the
vehicle's compiled Jacobian at 576 points that is about 2 ms of a 6 ms call (20 736 output numbers).
CasADi's ``Function.buffer()`` evaluates into memory it is given instead: here, NumPy arrays owned by
the :class:`BufferedMap`, laid out point by point (each point's inputs and outputs contiguous, CasADi's
column-major order within a point).
"""

from __future__ import annotations

import threading

import casadi as ca
import numpy as np

__all__ = ["BufferedMap", "BufferedFunction"]


class BufferedMap:
    """``fn`` mapped over ``n`` points on threads, evaluated into owned arrays.

    Parameters
    ----------
    fn : casadi.Function
        The per-point Function (dense inputs and requested outputs).
    n : int
        Points.
    outputs : sequence of str
        The outputs computed (the others are not written).
    threads : int
        Threads of the map.
    """

    def __init__(self, fn: ca.Function, n: int, outputs, threads: int = 1):
        self.n = int(n)
        self.function = fn.map(self.n, "thread", int(threads))
        self._buffer, self._eval = self.function.buffer()
        self._args = []
        for i in range(fn.n_in()):
            if not fn.sparsity_in(i).is_dense():
                raise ValueError(f"input {fn.name_in(i)!r} of {fn.name()!r} is sparse; expected dense inputs")
            a = np.zeros((self.n, fn.nnz_in(i)))
            self._buffer.set_arg(i, memoryview(a))
            self._args.append(a)
        self._res = {}
        for name in outputs:
            i = fn.index_out(name)
            if not fn.sparsity_out(i).is_dense():
                raise ValueError(f"output {name!r} of {fn.name()!r} is sparse; expected a dense output")
            r = np.zeros((self.n, fn.nnz_out(i)))
            self._buffer.set_res(i, memoryview(r))
            self._res[name] = r
        self._fn = fn
        self._lock = threading.Lock()

    def __call__(self, *args) -> dict:
        """Evaluate at the points; returns name -> (n, nnz) arrays (copies: the buffers are reused, and one
        evaluation runs at a time, so several threads may share a BufferedMap).

        Parameters
        ----------
        *args : array_like
            One per input: (n, nnz) rows per point (or (n,) for a scalar input), or (nnz,) shared by every
            point.
        """
        if len(args) != len(self._args):
            raise ValueError(f"{len(args)} inputs for {self._fn.name()!r}; expected {len(self._args)}")
        values = []
        for i, (a, v) in enumerate(zip(self._args, args)):
            v = np.asarray(v, float)
            if v.size == a.shape[1]:
                values.append(v.reshape(1, -1))  # shared by every point
            elif v.shape == a.shape or (a.shape[1] == 1 and v.shape == (self.n,)):
                values.append(v.reshape(a.shape))
            else:
                raise ValueError(f"input {self._fn.name_in(i)!r} of {self._fn.name()!r} has shape {v.shape}; "
                                 f"expected ({self.n}, {a.shape[1]}) (one row per point) or ({a.shape[1]},)")
        with self._lock:
            for a, v in zip(self._args, values):
                a[...] = v
            self._eval()
            if self._buffer.ret() != 0:
                raise RuntimeError(f"evaluation of {self.function.name()!r} failed (return code {self._buffer.ret()})")
            return {name: r.copy() for name, r in self._res.items()}


class BufferedFunction:
    """A CasADi Function evaluated straight from and into NumPy arrays of nonzeros.

    Each input is given by its nonzeros (a dense input: its entries, column-major) and each output comes back
    as its nonzeros, with no ``DM`` on the way: measured 0.12-0.2 ms less per residual of a 284-1124 unknown
    collocation problem (0.6 -> 0.48 and 2.06 -> 1.86 ms), about 0.3-0.9 ms less per Jacobian.

    Parameters
    ----------
    fn : casadi.Function
        Any Function (inputs and outputs of any sparsity).

    Examples
    --------
    >>> import casadi as ca
    >>> x = ca.SX.sym("x", 2)
    >>> f = BufferedFunction(ca.Function("f", [x], [ca.sin(x), ca.jacobian(ca.sin(x), x)]))
    >>> value, jac_nonzeros = f([0.0, 1.0])
    >>> jac_nonzeros.size                                  # the diagonal's two nonzeros
    2
    """

    def __init__(self, fn: ca.Function):
        self.function = fn
        self._buffer, self._eval = fn.buffer()
        self._args = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self._res = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        for i, a in enumerate(self._args):
            self._buffer.set_arg(i, memoryview(a))
        for i, r in enumerate(self._res):
            self._buffer.set_res(i, memoryview(r))
        self._lock = threading.Lock()

    def __call__(self, *args) -> list[np.ndarray]:
        """The outputs' nonzeros (copies) at the inputs' nonzeros ``args`` (one array_like per input)."""
        if len(args) != len(self._args):
            raise ValueError(f"{len(args)} inputs for {self.function.name()!r}; expected {len(self._args)}")
        with self._lock:
            for i, (a, v) in enumerate(zip(self._args, args)):
                v = np.asarray(v, float).ravel()
                if v.size != a.size:
                    raise ValueError(f"input {self.function.name_in(i)!r} of {self.function.name()!r} has "
                                     f"{v.size} values; expected {a.size}")
                a[...] = v
            self._eval()
            if self._buffer.ret() != 0:
                raise RuntimeError(f"evaluation of {self.function.name()!r} failed (return code {self._buffer.ret()})")
            return [r.copy() for r in self._res]
