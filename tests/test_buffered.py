"""BufferedMap evaluates a Function over many points into NumPy arrays: the same numbers as the mapped
Function called the usual way, per-point and shared inputs, safe when threads share it, bad shapes named."""

from concurrent.futures import ThreadPoolExecutor

import casadi as ca
import numpy as np
import pytest

from ornithopter_ocp.core.buffered import BufferedFunction, BufferedMap


@pytest.fixture(scope="module")
def fn():
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 3), ca.SX.sym("p", 2)
    f = ca.vertcat(p[0] * x[0] * x[1] + ca.sin(t), x[2] ** 2 - p[1] * x[0], ca.exp(0.1 * x[1]) * t)
    return ca.Function("f", [t, x, p], [f, ca.densify(ca.jacobian(f, x))], ["t", "x", "p"], ["f", "A"])


@pytest.mark.parametrize("threads", [1, 2])
def test_same_numbers_as_the_mapped_function(fn, threads):
    n = 37
    rng = np.random.default_rng(0)
    t, X, p = rng.standard_normal(n), rng.standard_normal((n, 3)), np.array([0.7, -1.3])
    out = BufferedMap(fn, n, ["A", "f"], threads)(t, X, p)
    f_ref, A_ref = fn.map(n)(t[None, :], X.T, p)
    assert np.array_equal(out["f"], np.asarray(f_ref).T)
    # each point's A is stored column-major: rows of the (n, 9) array are A_k.T.ravel()
    A = out["A"].reshape(n, 3, 3).transpose(0, 2, 1)
    assert np.array_equal(A, np.asarray(A_ref).reshape(3, n, 3).transpose(1, 0, 2))


def test_results_are_copies_and_threads_may_share_it(fn):
    n = 50
    rng = np.random.default_rng(1)
    bm = BufferedMap(fn, n, ["f"], 2)
    cases = [(rng.standard_normal(n), rng.standard_normal((n, 3)), rng.standard_normal(2)) for _ in range(40)]
    expected = [np.asarray(fn.map(n)(t[None, :], X.T, p)[0]).T for t, X, p in cases]
    first = bm(*cases[0])["f"]
    bm(*cases[1])
    assert np.array_equal(first, expected[0])  # not overwritten by the next call
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda c: bm(*c)["f"], cases * 5))
    assert all(np.array_equal(g, e) for g, e in zip(got, expected * 5))


def test_bad_shapes_are_named(fn):
    bm = BufferedMap(fn, 10, ["f"])
    with pytest.raises(ValueError, match=r"input 'x' of 'f' has shape \(3, 10\); expected \(10, 3\)"):
        bm(np.zeros(10), np.zeros((3, 10)), np.zeros(2))
    with pytest.raises(ValueError, match="2 inputs"):
        bm(np.zeros(10), np.zeros((10, 3)))


def test_a_buffered_function_gives_the_nonzeros_of_a_direct_call_for_sparse_inputs_and_outputs():
    """BufferedFunction: inputs by their nonzeros (a sparse one too), outputs as their nonzeros, equal to the
    DM call to the last bit; a wrong number of values is refused."""
    x = ca.SX.sym("x", 3)
    d = ca.SX.sym("d", ca.Sparsity.diag(3))
    f = ca.Function("f", [x, d], [ca.sin(x) * 2, ca.mtimes(d, ca.jacobian(ca.sin(x) * x[0], x))])
    buffered = BufferedFunction(f)
    xv, dv = np.array([0.3, -1.2, 2.0]), np.array([1.5, -0.5, 2.5])
    value, jac = buffered(xv, dv)
    ref = f(xv, ca.DM(ca.Sparsity.diag(3), dv))
    assert np.array_equal(value, np.asarray(ref[0]).ravel())
    assert np.array_equal(jac, np.asarray(ref[1].nonzeros()))
    with pytest.raises(ValueError, match="has 2 values; expected 3"):
        buffered(xv, dv[:2])
