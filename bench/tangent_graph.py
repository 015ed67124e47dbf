"""Exact shortest collision-free path among static circles (tangent graph).

The shortest path from a point to a point that avoids the interiors of a set of
discs consists of straight segments tangent to the discs (or ending at start or
goal) and arcs of the discs' boundaries. We build that graph and run Dijkstra:

* nodes: start, goal and every tangent point;
* segment edges: start-goal, start/goal to each circle (two tangents each),
  and every pair of circles (two outer bitangents, and two inner ones when the
  circles are disjoint); an edge is kept when it enters no disc's interior;
* arc edges: consecutive tangent points on the same circle (both ways round),
  kept when no other disc covers any part of the arc.

Overlapping circles are handled: a tangent point inside another disc is dropped
(its edges would enter that disc) and an arc is kept only when it avoids the
angular intervals other discs cut out of the circle, so paths run along the
boundary of the union. The corners where two circles meet are concave for the
obstacle and never on a shortest path, so they need no nodes.

Turn radius and speed limits are ignored: the result is a lower bound on the
length of any admissible path through the static field. Dynamic obstacles are
ignored.

Independent of the core on purpose, as an oracle: the core has its own circle
tangent graph (``crates/planner/src/guidance.rs``, the shortest-path guidance
and the dense generator's corridor check), and this one, sharing no code with
it, checks both the planner's paths and the generated fields' corridors.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["TangentPath", "circles_from_scenario", "scenario_bound", "shortest_path"]

_EPS = 1e-9  # penetration allowed when testing a segment against a disc


@dataclass
class TangentPath:
    """Result of :func:`shortest_path`."""

    found: bool
    length: float
    polyline: np.ndarray  # (K, 2) points; arcs sampled, for plotting/checking
    waypoints: list[tuple[str, Any]] = field(default_factory=list)
    # [("point", (x, y)) | ("arc", (circle, theta_from, theta_to)), ...]


def circles_from_scenario(
    obstacles: Sequence[Mapping[str, Any]] | np.ndarray | None,
) -> np.ndarray:
    """``(n, 3)`` array ``[cx, cy, r]`` from scenario obstacle dicts or array."""
    if obstacles is None:
        return np.zeros((0, 3))
    if isinstance(obstacles, np.ndarray):
        return np.asarray(obstacles, float).reshape(-1, 3)
    rows = []
    for o in obstacles:
        if isinstance(o, Mapping):
            rows.append([o["center"][0], o["center"][1], o["radius"]])
        else:
            rows.append(list(o))
    return np.asarray(rows, float).reshape(-1, 3)


def _segments_clear(a: np.ndarray, b: np.ndarray, circles: np.ndarray, chunk: int = 4096) -> np.ndarray:
    """For segments ``a[i] -> b[i]`` (N, 2), whether each misses every disc."""
    n = len(a)
    ok = np.ones(n, dtype=bool)
    if len(circles) == 0 or n == 0:
        return ok
    c = circles[:, :2]
    r = circles[:, 2]
    for s in range(0, n, chunk):
        aa, bb = a[s : s + chunk, None, :], b[s : s + chunk, None, :]
        d = bb - aa
        dd = np.einsum("ijk,ijk->ij", d, d)
        ac = c[None] - aa
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(dd > 0, np.einsum("ijk,ijk->ij", ac, d) / dd, 0.0)
        t = np.clip(t, 0.0, 1.0)
        p = aa + t[..., None] * d
        dist = np.linalg.norm(p - c[None], axis=-1)
        ok[s : s + chunk] = np.all(dist >= r[None] - _EPS, axis=1)
    return ok


def _blocked_intervals(circles: np.ndarray) -> list[list[tuple[float, float]]]:
    """Per circle, the angular intervals (centre, half-width) covered by others.

    A circle wholly inside another gets ``(0, pi)``: fully covered.
    """
    out: list[list[tuple[float, float]]] = [[] for _ in range(len(circles))]
    for i, (xi, yi, ri) in enumerate(circles):
        for j, (xj, yj, rj) in enumerate(circles):
            if i == j:
                continue
            d = math.hypot(xj - xi, yj - yi)
            if d >= ri + rj:
                continue  # disjoint or touching
            coincident = d < 1e-9 and abs(ri - rj) < 1e-9
            if d + ri <= rj and (not coincident or i > j):
                out[i].append((0.0, math.pi))  # i inside j (of twins, the later)
                continue
            if coincident:
                continue
            if d + rj <= ri:
                continue  # j inside i: does not reach i's boundary
            cosa = (ri * ri + d * d - rj * rj) / (2 * ri * d)
            half = math.acos(max(-1.0, min(1.0, cosa)))
            out[i].append((math.atan2(yj - yi, xj - xi), half))
    return out


def _arc_free(theta0: float, sweep: float, blocks: list[tuple[float, float]]) -> bool:
    """Whether the arc from ``theta0`` counter-clockwise by ``sweep`` (>= 0)
    avoids every open blocked interval ``(centre - half, centre + half)``."""
    tol = 1e-12
    for centre, half in blocks:
        if half >= math.pi:
            return False
        # Blocked interval start, measured counter-clockwise from theta0.
        lo = (centre - half - theta0) % (2 * math.pi)
        # Overlap if the blocked interval starts before the arc ends, or the arc
        # start lies inside the blocked interval (lo + 2 half wraps past 2 pi).
        if lo < sweep - tol or lo + 2 * half > 2 * math.pi + tol:
            return False
    return True


def _xy(p: np.ndarray) -> tuple[float, float]:
    return float(p[0]), float(p[1])


def _point_tangents(p: np.ndarray, c: np.ndarray, r: float):
    """Angles (about ``c``) of the tangent points from ``p``; None if inside."""
    v = p - c
    d = math.hypot(v[0], v[1])
    if d < r - _EPS:
        return None
    base = math.atan2(v[1], v[0])
    alpha = math.acos(min(1.0, r / d)) if d > 0 else 0.0
    return (base + alpha, base - alpha)


def shortest_path(
    start: Sequence[float],
    goal: Sequence[float],
    circles: Any,
    inflate: float = 0.0,
    arc_step: float = 0.01,
) -> TangentPath:
    """Shortest path from ``start`` to ``goal`` avoiding the given discs.

    ``circles``: ``(n, 3)`` array ``[cx, cy, r]`` or scenario obstacle dicts;
    ``inflate`` is added to every radius. Returns ``found=False`` and
    ``length=inf`` when the start or goal is inside a disc or no path exists.
    The polyline samples arcs every ``arc_step`` radians (its chords cut into
    a circle by at most ``r (1 - cos(arc_step / 2))``).
    """
    circ = circles_from_scenario(circles).copy()
    circ[:, 2] += inflate
    circ = circ[circ[:, 2] > 0]
    s = np.asarray(start, float)
    g = np.asarray(goal, float)
    nc = len(circ)
    for p in (s, g):
        if nc and np.any(np.linalg.norm(circ[:, :2] - p, axis=1) < circ[:, 2] - _EPS):
            return TangentPath(False, math.inf, np.zeros((0, 2)))

    # Node 0 = start, 1 = goal; others are tangent points (circle, angle).
    node_xy: list[np.ndarray] = [s, g]
    node_circle: list[int] = [-1, -1]
    node_angle: list[float] = [0.0, 0.0]
    seg_a: list[int] = []
    seg_b: list[int] = []

    def add_node(ci: int, ang: float) -> int:
        x, y, r = circ[ci]
        node_xy.append(np.array([x + r * math.cos(ang), y + r * math.sin(ang)]))
        node_circle.append(ci)
        node_angle.append(ang)
        return len(node_xy) - 1

    seg_a.append(0)
    seg_b.append(1)
    for ci in range(nc):
        c, r = circ[ci, :2], circ[ci, 2]
        for pid, p in ((0, s), (1, g)):
            angs = _point_tangents(p, c, r)
            if angs is None:
                continue
            for ang in angs:
                seg_a.append(pid)
                seg_b.append(add_node(ci, ang))
    for i in range(nc):
        xi, yi, ri = circ[i]
        for j in range(i + 1, nc):
            xj, yj, rj = circ[j]
            d = math.hypot(xj - xi, yj - yi)
            if d <= abs(ri - rj):
                continue  # one inside the other: no tangents
            phi = math.atan2(yj - yi, xj - xi)
            beta = math.acos(max(-1.0, min(1.0, (ri - rj) / d)))
            for sgn in (1.0, -1.0):  # outer: same normal on both circles
                n_ang = phi + sgn * beta
                seg_a.append(add_node(i, n_ang))
                seg_b.append(add_node(j, n_ang))
            if d > ri + rj:  # inner: opposite normals
                beta = math.acos((ri + rj) / d)
                for sgn in (1.0, -1.0):
                    n_ang = phi + sgn * beta
                    seg_a.append(add_node(i, n_ang))
                    seg_b.append(add_node(j, n_ang + math.pi))

    xy = np.array(node_xy)
    sa, sb = np.array(seg_a), np.array(seg_b)
    ok = _segments_clear(xy[sa], xy[sb], circ)
    # A tangent point inside another disc is unusable (its segment test above
    # already fails for a disc containing the end point; the arcs check it too).
    adj: dict[int, list[tuple[int, float, Any]]] = {}

    def add_edge(u: int, v: int, w: float, info: Any) -> None:
        adj.setdefault(u, []).append((v, w, info))
        adj.setdefault(v, []).append((u, w, info))

    for u, v in zip(sa[ok], sb[ok], strict=True):
        add_edge(int(u), int(v), float(np.linalg.norm(xy[u] - xy[v])), None)

    blocks = _blocked_intervals(circ)
    used = {int(x) for x in sa[ok]} | {int(x) for x in sb[ok]}
    by_circle: dict[int, list[tuple[float, int]]] = {}
    for k in used:
        ci = node_circle[k]
        if ci >= 0:
            by_circle.setdefault(ci, []).append((node_angle[k] % (2 * math.pi), k))
    for ci, items in by_circle.items():
        items.sort()
        r = circ[ci, 2]
        m = len(items)
        if m < 2:
            continue
        for idx in range(m):
            a0, k0 = items[idx]
            a1, k1 = items[(idx + 1) % m]
            sweep = (a1 - a0) % (2 * math.pi)
            if m == 2 and idx == 1 and sweep == 0.0:
                continue
            if _arc_free(a0, sweep, blocks[ci]):
                add_edge(k0, k1, r * sweep, (ci, a0, sweep))

    # Dijkstra.
    dist = {0: 0.0}
    prev: dict[int, tuple[int, Any]] = {}
    heap = [(0.0, 0)]
    done = set()
    while heap:
        du, u = heapq.heappop(heap)
        if u in done:
            continue
        done.add(u)
        if u == 1:
            break
        for v, w, info in adj.get(u, ()):
            nd = du + w
            if nd < dist.get(v, math.inf):
                dist[v] = nd
                prev[v] = (u, info)
                heapq.heappush(heap, (nd, v))
    if 1 not in done:
        return TangentPath(False, math.inf, np.zeros((0, 2)))

    chain = [1]
    infos = []
    while chain[-1] != 0:
        u, info = prev[chain[-1]]
        infos.append(info)
        chain.append(u)
    chain.reverse()
    infos.reverse()
    pts = [xy[chain[0]]]
    waypoints: list[tuple[str, Any]] = [("point", _xy(xy[chain[0]]))]
    for step, info in enumerate(infos):
        k_from, k_to = chain[step], chain[step + 1]
        if info is None:
            pts.append(xy[k_to])
            waypoints.append(("point", _xy(xy[k_to])))
            continue
        ci, a0, sweep = info
        x, y, r = circ[ci]
        # The arc edge is stored counter-clockwise from a0; orient it from k_from.
        off = (node_angle[k_from] - a0) % (2 * math.pi)
        if min(off, 2 * math.pi - off) < 1e-9:
            a_from, direction = a0, 1.0
        else:
            a_from, direction = a0 + sweep, -1.0
        nstep = max(1, math.ceil(sweep / arc_step))
        for q in range(1, nstep + 1):
            ang = a_from + direction * sweep * q / nstep
            pts.append(np.array([x + r * math.cos(ang), y + r * math.sin(ang)]))
        pts[-1] = xy[k_to]
        waypoints.append(("arc", (int(ci), a_from, a_from + direction * sweep)))
    return TangentPath(True, float(dist[1]), np.array(pts), waypoints)


def scenario_bound(scenario: Mapping[str, Any], inflate: float = 0.0) -> TangentPath:
    """Shortest path for a scenario document's static obstacles."""
    return shortest_path(
        scenario.get("start", (0.0, 0.0)),
        scenario.get("goal", (100.0, 100.0)),
        scenario.get("static_obstacles", []),
        inflate=inflate,
    )
