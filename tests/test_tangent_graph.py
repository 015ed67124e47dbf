import math

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from bench.tangent_graph import scenario_bound, shortest_path


def tangent_arc_tangent(d, r):
    """Start and goal 2d apart, one circle of radius r centred midway."""
    return 2 * math.sqrt(d * d - r * r) + r * (math.pi - 2 * math.acos(r / d))


def polyline_length(p):
    return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))


def polyline_clearance(p, circles, per_edge=50):
    """Dense min clearance of a polyline to the circles."""
    t = np.linspace(0, 1, per_edge)[None, :, None]
    pts = (p[:-1, None] * (1 - t) + p[1:, None] * t).reshape(-1, 2)
    c, r = circles[:, :2], circles[:, 2]
    return float(np.min(np.linalg.norm(pts[:, None] - c[None], axis=2) - r))


def grid_path(start, goal, circles, cell=1.0, lo=-20.0, hi=120.0):
    """A collision-free 8-connected grid polyline (any free path is an upper
    bound for the shortest one). Cells are free when their centre clears every
    circle by more than half a diagonal step, so each edge is collision-free."""
    xs = np.arange(lo, hi + cell / 2, cell)
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
    c, r = circles[:, :2], circles[:, 2]
    if len(circles):
        clear = np.min(np.linalg.norm(pts[:, None] - c[None], axis=2) - r, axis=1)
    else:
        clear = np.full(len(pts), np.inf)
    free = clear > cell * math.sqrt(2) / 2 + 1e-9
    n = len(xs)
    idx = np.arange(n * n).reshape(n, n)
    rows, cols, w = [], [], []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
        a = idx[max(0, -di) : n - max(0, di), max(0, -dj) : n - max(0, dj)]
        b = idx[max(0, di) : n + min(0, di) or None, max(0, dj) : n + min(0, dj) or None]
        a, b = a.ravel(), b.ravel()
        ok = free[a] & free[b]
        rows += [a[ok]]
        cols += [b[ok]]
        w += [np.full(ok.sum(), cell * math.hypot(di, dj))]
    rows, cols, w = map(np.concatenate, (rows, cols, w))
    graph = coo_matrix((w, (rows, cols)), shape=(n * n, n * n)).tocsr()

    def nearest_free(p):
        d = np.linalg.norm(pts - p, axis=1)
        d[~free] = np.inf
        return int(np.argmin(d))

    s, g = nearest_free(np.asarray(start)), nearest_free(np.asarray(goal))
    dist, pred = dijkstra(graph, directed=False, indices=s, return_predecessors=True)
    if not np.isfinite(dist[g]):
        return None
    chain = [g]
    while chain[-1] != s:
        chain.append(pred[chain[-1]])
    poly = np.vstack([start, pts[chain[::-1]], goal])
    return poly


def shortcut(poly, circles):
    """Greedy string pulling: jump to the farthest vertex in straight sight."""
    out = [poly[0]]
    i = 0
    while i < len(poly) - 1:
        j = len(poly) - 1
        while j > i + 1 and polyline_clearance(np.array([poly[i], poly[j]]), circles, 400) < 0:
            j -= 1
        out.append(poly[j])
        i = j
    return np.array(out)


def test_no_obstacles_straight_line():
    res = shortest_path((0, 0), (100, 100), [])
    assert res.found
    assert res.length == pytest.approx(math.hypot(100, 100), rel=1e-15)
    assert len(res.polyline) == 2


def test_obstacle_off_the_line_is_ignored():
    res = shortest_path((0, 0), (100, 0), np.array([[50.0, 20.0, 10.0]]))
    assert res.length == pytest.approx(100.0)


@pytest.mark.parametrize(("d", "r"), [(50.0, 10.0), (20.0, 7.0), (10.0, 9.9)])
def test_single_circle_on_the_line(d, r):
    res = shortest_path((0, 0), (2 * d, 0), np.array([[d, 0.0, r]]))
    assert res.found
    assert res.length == pytest.approx(tangent_arc_tangent(d, r), rel=1e-12)
    assert polyline_length(res.polyline) == pytest.approx(res.length, rel=1e-4)
    kinds = [k for k, _ in res.waypoints]
    assert kinds == ["point", "point", "arc", "point"]


def test_scenario_dicts_and_inflate():
    doc = {
        "start": [0, 0],
        "goal": [100, 0],
        "static_obstacles": [{"center": [50, 0], "radius": 8.0}],
    }
    res = scenario_bound(doc, inflate=2.0)
    assert res.length == pytest.approx(tangent_arc_tangent(50, 10), rel=1e-12)


def test_two_overlapping_circles_union_boundary():
    # Circles at (42, 0) and (58, 0), radius 10, overlap by 4 m: the path hugs
    # the top of the union: tangent, arc, the outer bitangent y = 10, arc,
    # tangent. Any straight line through the lens is invalid.
    circles = np.array([[42.0, 0.0, 10.0], [58.0, 0.0, 10.0]])
    res = shortest_path((0, 0), (100, 0), circles)
    expect = 2 * math.sqrt(42**2 - 100) + 2 * 10 * (math.pi / 2 - math.acos(10 / 42))
    expect += 16.0
    assert res.length == pytest.approx(expect, rel=1e-12)
    assert polyline_clearance(res.polyline, circles) > -1e-3


def test_circle_inside_another_is_irrelevant():
    big = [50.0, 0.0, 10.0]
    inner = [52.0, 1.0, 3.0]
    res = shortest_path((0, 0), (100, 0), np.array([big, inner]))
    assert res.length == pytest.approx(tangent_arc_tangent(50, 10), rel=1e-12)


def test_blocked_arc_goes_round_the_union():
    # A small circle overlapping the top of a big one: the arc over the top
    # of the big circle is covered, so the path must go round both (or below).
    circles = np.array([[50.0, 0.0, 10.0], [50.0, 11.0, 3.0], [50.0, -11.0, 3.0]])
    res = shortest_path((0, 0), (100, 0), circles)
    assert res.found
    assert res.length > tangent_arc_tangent(50, 10) + 1e-3
    assert polyline_clearance(res.polyline, circles) > -1e-3
    grid = grid_path((0, 0), (100, 0), circles, cell=0.5)
    assert res.length <= polyline_length(grid) + 1e-9


def test_unreachable_and_inside_start():
    assert not shortest_path((50, 0), (100, 0), np.array([[50.0, 0.0, 5.0]])).found
    ring = np.array(
        [[100 + 12 * math.cos(a), 100 + 12 * math.sin(a), 3.0] for a in np.arange(24) * (math.pi / 12)]
    )
    res = shortest_path((0, 0), (100, 100), ring)
    assert not res.found and math.isinf(res.length)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_random_fields_shorter_than_any_free_polyline(seed):
    rng = np.random.default_rng(seed)
    n = 30
    circles = np.column_stack([rng.uniform(10, 90, (n, 2)), rng.uniform(3, 8, n)])  # overlaps allowed
    start, goal = np.array([0.0, 0.0]), np.array([100.0, 100.0])
    keep = (
        np.min(
            np.linalg.norm(circles[:, None, :2] - np.array([start, goal])[None], axis=2),
            axis=1,
        )
        > circles[:, 2] + 1
    )
    circles = circles[keep]
    res = shortest_path(start, goal, circles)
    assert res.found
    # The returned path is real: collision-free (up to arc chords) and as long
    # as reported.
    assert polyline_clearance(res.polyline, circles) > -2e-3
    assert polyline_length(res.polyline) == pytest.approx(res.length, rel=1e-4)
    assert np.allclose(res.polyline[0], start) and np.allclose(res.polyline[-1], goal)
    # And no other collision-free path found is shorter.
    grid = grid_path(start, goal, circles, cell=1.0)
    assert grid is not None
    assert polyline_clearance(grid, circles) >= 0
    assert res.length <= polyline_length(grid) + 1e-9
    pulled = shortcut(grid, circles)
    assert polyline_clearance(pulled, circles, 400) >= 0
    assert res.length <= polyline_length(pulled) + 1e-9
    assert res.length >= math.hypot(100, 100) - 1e-9
    # Inflating the obstacles can only make the path longer.
    assert shortest_path(start, goal, circles, inflate=0.5).length >= res.length
