"""regroup.linear_sum_assignment and regroup.assign against scipy (and brute force)."""
from __future__ import annotations

import itertools

import numpy as np
import pytest
import scipy.optimize
from scipy.spatial.distance import cdist

import regroup

scipy_lsa = scipy.optimize.linear_sum_assignment


def check_assignment(cost, rows, cols, maximize=False):
    """(rows, cols) is an assignment of ``cost`` of scipy's form; returns its total."""
    r, c = cost.shape
    k = min(r, c)
    assert rows.dtype == np.int64 and cols.dtype == np.int64
    assert rows.shape == (k,) and cols.shape == (k,)
    assert np.all(np.diff(rows) > 0), "rows ascending, each once"
    assert len(set(cols.tolist())) == k, "each column at most once"
    assert (0 <= rows).all() and (rows < r).all() and (0 <= cols).all() and (cols < c).all()
    if r <= c:
        np.testing.assert_array_equal(rows, np.arange(r))
    total = cost[rows, cols].sum()
    forbidden = -np.inf if maximize else np.inf
    assert not np.any(cost[rows, cols] == forbidden), "a forbidden pair was chosen"
    return total


def assert_same_optimum(cost, maximize=False, rtol=1e-12, atol=1e-9):
    ours = regroup.linear_sum_assignment(cost, maximize=maximize)
    theirs = scipy_lsa(cost, maximize=maximize)
    cost = np.asarray(cost, dtype=np.float64)
    total = check_assignment(cost, *ours, maximize=maximize)
    assert ours[0].dtype == theirs[0].dtype and ours[1].dtype == theirs[1].dtype
    np.testing.assert_allclose(total, cost[theirs].sum(), rtol=rtol, atol=atol)
    return ours, theirs


SHAPES = [(1, 1), (2, 2), (5, 5), (30, 30), (100, 100), (7, 12), (12, 7), (1, 9), (9, 1),
          (50, 80), (80, 50), (200, 60)]


# --- linear_sum_assignment -----------------------------------------------------------------


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("maximize", [False, True])
def test_lsa_random_dense(shape, maximize):
    rng = np.random.default_rng(hash(shape) % 2**32)
    assert_same_optimum(rng.random(shape), maximize=maximize)
    assert_same_optimum(rng.normal(scale=1e6, size=shape), maximize=maximize)


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("values", [2, 4, 50])
def test_lsa_integer_ties(shape, values):
    # Many optimal assignments: the optimum must agree exactly (integer sums); the assignment
    # may differ from scipy's but must be a valid one with that optimum.
    rng = np.random.default_rng(values * 1000 + shape[0] * 7 + shape[1])
    cost = rng.integers(0, values, size=shape)
    for maximize in (False, True):
        ours, theirs = assert_same_optimum(cost, maximize=maximize, rtol=0, atol=0)
        assert cost[ours].sum() == cost[theirs].sum()


def test_lsa_all_equal_and_identity():
    for n, m in [(6, 6), (4, 9), (9, 4)]:
        ours = regroup.linear_sum_assignment(np.full((n, m), 3.0))
        assert check_assignment(np.full((n, m), 3.0), *ours) == 3.0 * min(n, m)
    rows, cols = regroup.linear_sum_assignment(1.0 - np.eye(8))
    np.testing.assert_array_equal(cols, np.arange(8))


@pytest.mark.parametrize("shape", [(6, 6), (25, 25), (8, 14), (14, 8), (60, 60)])
@pytest.mark.parametrize("fraction", [0.2, 0.5])
def test_lsa_inf_forbids_pairs(shape, fraction):
    rng = np.random.default_rng(int(fraction * 10) + shape[0] * 100 + shape[1])
    checked = 0
    for _ in range(20):
        cost = rng.random(shape) * 100
        cost[rng.random(shape) < fraction] = np.inf
        try:
            theirs = scipy_lsa(cost)
        except ValueError as e:
            with pytest.raises(ValueError) as ours:
                regroup.linear_sum_assignment(cost)
            assert str(ours.value) == str(e) == "cost matrix is infeasible"
            continue
        ours = regroup.linear_sum_assignment(cost)
        np.testing.assert_allclose(check_assignment(cost, *ours), cost[theirs].sum(),
                                   rtol=1e-12)
        checked += 1
    assert checked > 0


def test_lsa_maximize_with_minus_inf_forbidden():
    rng = np.random.default_rng(7)
    for shape in [(5, 5), (6, 9), (9, 6)]:
        cost = rng.random(shape)
        cost[0, :2] = -np.inf
        ours, _ = assert_same_optimum(cost, maximize=True)
        assert np.isfinite(cost[ours]).all()


def test_lsa_forced_by_inf():
    # The only finite assignment is the anti-diagonal.
    cost = np.full((5, 5), np.inf)
    cost[np.arange(5), 4 - np.arange(5)] = 1.0
    rows, cols = regroup.linear_sum_assignment(cost)
    np.testing.assert_array_equal(cols, 4 - np.arange(5))


@pytest.mark.parametrize("bad, maximize", [(np.nan, False), (np.nan, True), (-np.inf, False),
                                           (np.inf, True)])
@pytest.mark.parametrize("shape", [(3, 3), (2, 5), (5, 2), (1, 1)])
def test_lsa_invalid_entries_raise_like_scipy(bad, maximize, shape):
    cost = np.ones(shape)
    cost[-1, -1] = bad
    with pytest.raises(ValueError) as theirs:
        scipy_lsa(cost, maximize=maximize)
    with pytest.raises(ValueError) as ours:
        regroup.linear_sum_assignment(cost, maximize=maximize)
    assert str(ours.value) == str(theirs.value) == "matrix contains invalid numeric entries"


@pytest.mark.parametrize("cost", [
    np.full((3, 3), np.inf),
    np.array([[np.inf, 1.0], [np.inf, 2.0]]),          # column 0 unreachable
    np.array([[1.0, np.inf, 3.0], [np.inf, np.inf, np.inf]]),  # a row all forbidden
    np.array([[1.0, np.inf], [np.inf, np.inf], [np.inf, np.inf]]),  # tall: 2 columns, 1 row ok
])
def test_lsa_infeasible_raises_like_scipy(cost):
    with pytest.raises(ValueError) as theirs:
        scipy_lsa(cost)
    with pytest.raises(ValueError) as ours:
        regroup.linear_sum_assignment(cost)
    assert str(ours.value) == str(theirs.value) == "cost matrix is infeasible"


@pytest.mark.parametrize("shape", [(0, 0), (0, 4), (4, 0)])
def test_lsa_empty(shape):
    ours = regroup.linear_sum_assignment(np.zeros(shape))
    theirs = scipy_lsa(np.zeros(shape))
    for a, b in zip(ours, theirs):
        assert a.shape == b.shape == (0,)
        assert a.dtype == b.dtype == np.int64


def test_lsa_accepts_what_scipy_accepts():
    rng = np.random.default_rng(3)
    base = rng.random((7, 11))
    inputs = [
        base.tolist(),                             # nested lists
        (base * 100).astype(np.int32),             # integers
        (base * 100).astype(np.uint8),
        base.astype(np.float32),
        base > 0.5,                                # booleans
        np.asfortranarray(base),                   # column-major
        base[:, ::2],                              # strided view
        base.T,                                    # transposed view (tall)
        base[::-1, 1:],
    ]
    for cost in inputs:
        before = np.array(cost, copy=True)
        assert_same_optimum(cost)
        np.testing.assert_array_equal(np.asarray(cost), before)  # input untouched


@pytest.mark.parametrize("dtype", [np.complex128, object, "U1"])
def test_lsa_non_numeric_raises_like_scipy(dtype):
    cost = np.array([[1, 2], [3, 4]]).astype(dtype)
    with pytest.raises(TypeError) as theirs:
        scipy_lsa(cost)
    with pytest.raises(TypeError) as ours:
        regroup.linear_sum_assignment(cost)
    assert str(ours.value) == str(theirs.value)


@pytest.mark.parametrize("cost", [np.zeros(3), np.zeros((2, 2, 2)), 5.0])
def test_lsa_not_a_matrix(cost):
    with pytest.raises(ValueError):
        scipy_lsa(cost)
    with pytest.raises(ValueError, match="2-D"):
        regroup.linear_sum_assignment(cost)


def test_lsa_fuzz_mixed_entries():
    # Small matrices drawn from extreme and special values, both senses: the same optimum or
    # the same exception as scipy, every time.
    rng = np.random.default_rng(11)
    values = np.array([1e300, -1e300, 1e-300, 0.0, -0.0, 1.0, 2.0, 1e154, np.inf, -np.inf])
    for _ in range(1500):
        shape = tuple(rng.integers(1, 8, size=2))
        cost = rng.choice(values, size=shape)
        maximize = bool(rng.integers(2))
        try:
            theirs = scipy_lsa(cost, maximize=maximize)
        except ValueError as e:
            with pytest.raises(ValueError) as ours:
                regroup.linear_sum_assignment(cost, maximize=maximize)
            assert str(ours.value) == str(e)
            continue
        ours = regroup.linear_sum_assignment(cost, maximize=maximize)
        with np.errstate(over="ignore"):
            a, b = check_assignment(cost, *ours, maximize=maximize), cost[theirs].sum()
        # With entries from 1e-300 to 1e300 in one matrix, sums cancel: two totals within a
        # few rounding errors of the largest entry are ties for any floating-point solver
        # (e.g. 1e154 and 0 next to +-1e300).
        scale = np.abs(cost[np.isfinite(cost)]).max(initial=0.0)
        tolerance = 4 * max(shape) * np.finfo(float).eps * scale
        assert a == b or abs(a - b) <= tolerance, (cost, maximize, a, b)


# --- assign --------------------------------------------------------------------------------


def matrix(starts, targets, cost):
    return cdist(starts, targets, "sqeuclidean" if cost == "squared" else "euclidean")


def optimal_bottleneck(distances):
    """The least possible longest move: a binary search over the distinct distances, with scipy
    deciding whether the pairs within a threshold admit a full assignment."""
    values = np.unique(distances)
    lo, hi = 0, len(values) - 1
    while lo < hi:
        mid = (lo + hi) // 2
        try:
            scipy_lsa(np.where(distances <= values[mid], 0.0, np.inf))
            hi = mid
        except ValueError:
            lo = mid + 1
    return values[lo]


def brute_bottleneck(distances):
    n, m = distances.shape
    return min(max(distances[i, p[i]] for i in range(n))
               for p in itertools.permutations(range(m), n))


def check_points_assignment(starts, targets, rows, cols):
    n = len(starts)
    assert rows.dtype == np.int64 and cols.dtype == np.int64
    np.testing.assert_array_equal(rows, np.arange(n))
    assert cols.shape == (n,) and len(set(cols.tolist())) == n
    assert (0 <= cols).all() and (cols < len(targets)).all()


POINT_SIZES = [(1, 1), (2, 2), (6, 6), (25, 25), (150, 150), (5, 12), (40, 90), (1, 30)]


@pytest.mark.parametrize("cost", ["distance", "squared"])
@pytest.mark.parametrize("dims", [2, 3])
@pytest.mark.parametrize("n, m", POINT_SIZES)
def test_assign_matches_scipy(cost, dims, n, m):
    rng = np.random.default_rng(n * 1000 + m * 10 + dims)
    starts = rng.uniform(0, 1000, (n, dims))
    targets = rng.uniform(0, 1000, (m, dims))
    rows, cols = regroup.assign(starts, targets, cost)
    check_points_assignment(starts, targets, rows, cols)
    d = matrix(starts, targets, cost)
    np.testing.assert_allclose(d[rows, cols].sum(), d[scipy_lsa(d)].sum(), rtol=1e-10)


@pytest.mark.parametrize("cost", ["distance", "squared"])
@pytest.mark.parametrize("case", ["duplicate starts", "duplicate targets", "starts on targets",
                                  "integer lattice"])
def test_assign_coincident_points(cost, case):
    rng = np.random.default_rng(5)
    for trial in range(30):
        n = int(rng.integers(2, 12))
        m = n + int(rng.integers(0, 5))
        dims = 2 + trial % 2
        starts = rng.uniform(0, 50, (n, dims))
        targets = rng.uniform(0, 50, (m, dims))
        if case == "duplicate starts":
            starts[1:3 if n > 2 else 2] = starts[0]
        elif case == "duplicate targets":
            targets[: m // 2 + 1] = targets[0]
        elif case == "starts on targets":
            targets[rng.permutation(m)[:n]] = starts
        else:
            starts = rng.integers(0, 3, (n, dims)).astype(float)
            targets = rng.integers(0, 3, (m, dims)).astype(float)
        rows, cols = regroup.assign(starts, targets, cost)
        check_points_assignment(starts, targets, rows, cols)
        d = matrix(starts, targets, cost)
        np.testing.assert_allclose(d[rows, cols].sum(), d[scipy_lsa(d)].sum(), rtol=1e-10,
                                   atol=1e-12)
        if case == "starts on targets":
            assert d[rows, cols].sum() == 0.0


def test_assign_2d_is_3d_at_z0():
    rng = np.random.default_rng(8)
    s, t = rng.uniform(-100, 100, (30, 2)), rng.uniform(-100, 100, (45, 2))
    z = lambda a: np.column_stack([a, np.zeros(len(a))])  # noqa: E731
    for cost in ("distance", "squared", "bottleneck"):
        a, b = regroup.assign(s, t, cost), regroup.assign(z(s), z(t), cost)
        d = matrix(s, t, cost)
        np.testing.assert_allclose(d[a].sum(), d[b].sum(), rtol=1e-12)


@pytest.mark.parametrize("dims", [2, 3])
def test_assign_bottleneck_brute_force(dims):
    # n <= 7: every injection of the starts into the targets; and the tie-break (least sum of
    # squares among the bottleneck-optimal assignments) against scipy on the allowed pairs.
    rng = np.random.default_rng(dims)
    for trial in range(150):
        n = int(rng.integers(1, 7))
        m = n + int(rng.integers(0, 2 if n > 5 else 3))
        starts = rng.uniform(0, 100, (n, dims))
        targets = rng.uniform(0, 100, (m, dims))
        if trial % 4 == 0:
            targets[:n] = starts[rng.permutation(n)]  # some drones already on slots
        rows, cols = regroup.assign(starts, targets, "bottleneck")
        check_points_assignment(starts, targets, rows, cols)
        d = cdist(starts, targets)
        best = brute_bottleneck(d)
        assert d[rows, cols].max() == pytest.approx(best, rel=1e-12, abs=1e-12)
        squares = np.where(d <= best * (1 + 1e-12), d ** 2, np.inf)
        np.testing.assert_allclose((d[rows, cols] ** 2).sum(), squares[scipy_lsa(squares)].sum(),
                                   rtol=1e-9)


@pytest.mark.parametrize("n, m", [(30, 30), (100, 100), (60, 140), (250, 250)])
def test_assign_bottleneck_binary_search(n, m):
    rng = np.random.default_rng(n + m)
    starts = rng.uniform(0, 1000, (n, 3))
    targets = rng.uniform(0, 1000, (m, 3))
    rows, cols = regroup.assign(starts, targets, "bottleneck")
    check_points_assignment(starts, targets, rows, cols)
    d = cdist(starts, targets)
    assert d[rows, cols].max() == optimal_bottleneck(d)
    # and no worse in the sum of squares than scipy's least-squares assignment within it
    squares = np.where(d <= d[rows, cols].max(), d ** 2, np.inf)
    np.testing.assert_allclose((d[rows, cols] ** 2).sum(), squares[scipy_lsa(squares)].sum(),
                               rtol=1e-9)


@pytest.mark.parametrize("cost", ["distance", "squared", "bottleneck"])
def test_assign_empty_starts(cost):
    for m in (0, 4):
        rows, cols = regroup.assign(np.zeros((0, 2)), np.ones((m, 2)) * np.arange(m)[:, None],
                                    cost)
        assert rows.shape == cols.shape == (0,)
        assert rows.dtype == cols.dtype == np.int64


def test_assign_bottleneck_coincident_points():
    starts = np.array([[0.0, 0.0], [0.0, 0.0], [5.0, 5.0]])
    targets = np.array([[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]])
    rows, cols = regroup.assign(starts, targets, "bottleneck")
    d = cdist(starts, targets)
    assert d[rows, cols].max() == pytest.approx(brute_bottleneck(d))


def test_assign_bottleneck_large_coordinates():
    starts = np.array([[2e7, 0.0], [0.0, 0.0]])
    targets = np.array([[0.0, 1.0], [2e7, 1.0]])
    rows, cols = regroup.assign(starts, targets, "bottleneck")
    np.testing.assert_array_equal(cols, [1, 0])


def test_assign_large_coordinates_distance():
    starts = np.array([[2e7, 0.0], [0.0, 0.0]])
    targets = np.array([[0.0, 1.0], [2e7, 1.0]])
    for cost in ("distance", "squared"):
        np.testing.assert_array_equal(regroup.assign(starts, targets, cost)[1], [1, 0])
