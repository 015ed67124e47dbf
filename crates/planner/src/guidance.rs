//! Global guidance: the exact shortest-path distance to the goal around the
//! remembered static circles, used as the cost-to-go in place of the paper's
//! straight line so that the receding horizon stops walking into concavities.
//!
//! The shortest path from a point to the goal that avoids open discs is made
//! of straight segments tangent to the discs and arcs of their boundaries.
//! [`GuideMap`] builds that tangent graph once per map (goal-to-circle
//! tangents, the four bitangents of every pair, arcs between neighbouring
//! tangent points that no other disc covers) and runs Dijkstra from the goal,
//! so every tangent point knows its distance to go. A query from an arbitrary
//! point then only needs its own tangents: [`GuideMap::cost_to_go`].
//!
//! Turn radius and speed limits are ignored, so the distance is a lower
//! bound on what the aircraft can fly; moving obstacles are ignored, as they
//! will have moved by the time the aircraft gets there.

use crate::bezier::Vec2;
use serde::{Deserialize, Serialize};
use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::collections::VecDeque;
use std::f64::consts::{PI, TAU};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// How a window scores the way from its last point to the goal.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Guidance {
    /// The straight-line distance ℓ_f, exactly as the paper.
    Paper,
    /// The shortest-path distance around the remembered static obstacles:
    /// the default, as it arrives more often at a lower mean objective on
    /// the benchmark's sets (docs/benchmarks.md, study 8).
    #[default]
    ShortestPath,
}

impl Guidance {
    /// The guidance a document names (`paper`, `shortest_path`); `None` for
    /// any other name.
    pub fn parse(name: &str) -> Option<Guidance> {
        match name {
            "paper" => Some(Guidance::Paper),
            "shortest_path" => Some(Guidance::ShortestPath),
            _ => None,
        }
    }

    /// The document name, as `parse` takes it back.
    pub fn name(&self) -> &'static str {
        match self {
            Guidance::Paper => "paper",
            Guidance::ShortestPath => "shortest_path",
        }
    }
}

/// Penetration a tangent segment may have into a disc: it touches the disc
/// it is tangent to, and rounding must not cut that edge.
const TOUCH: f64 = 1e-7;

/// A disc the guide routes around: a remembered static obstacle grown by the
/// safety margin, or a corridor the stuck detector gave up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle {
    /// Centre [x, y], m.
    pub center: Vec2,
    /// m; a `GuideMap` drops circles whose radius is not positive.
    pub radius: f64,
}

/// Circles hashed into square cells, so that a segment is tested only
/// against the circles near it. Each circle is registered in every cell its
/// bounding box, grown by half a cell, overlaps; a segment is sampled at
/// most one cell apart, so each of its points lies within half a cell of a
/// sample and every circle it could enter is found from the samples' cells.
#[derive(Debug, Clone)]
struct Grid {
    origin: Vec2,
    cell: f64,
    nx: usize,
    ny: usize,
    cells: Vec<Vec<u32>>,
}

impl Grid {
    fn new(circles: &[Circle]) -> Grid {
        let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
        let mut hi = -lo;
        let mut mean_r = 0.0;
        for c in circles {
            lo = lo.inf(&(c.center - Vec2::repeat(c.radius)));
            hi = hi.sup(&(c.center + Vec2::repeat(c.radius)));
            mean_r += c.radius / circles.len().max(1) as f64;
        }
        if circles.is_empty() {
            return Grid {
                origin: Vec2::zeros(),
                cell: 1.0,
                nx: 0,
                ny: 0,
                cells: Vec::new(),
            };
        }
        let span = hi - lo;
        // About one circle per cell, but never a grid of more than 256² cells.
        let cell = (2.0 * mean_r).max(span.x.max(span.y) / 256.0).max(1e-6);
        let origin = lo - Vec2::repeat(cell);
        let nx = ((span.x / cell).ceil() as usize + 2).max(1);
        let ny = ((span.y / cell).ceil() as usize + 2).max(1);
        let mut grid = Grid {
            origin,
            cell,
            nx,
            ny,
            cells: vec![Vec::new(); nx * ny],
        };
        for (k, c) in circles.iter().enumerate() {
            let grow = c.radius + 0.5 * cell;
            let (i0, j0) = grid.clamped(c.center - Vec2::repeat(grow));
            let (i1, j1) = grid.clamped(c.center + Vec2::repeat(grow));
            for j in j0..=j1 {
                for i in i0..=i1 {
                    grid.cells[j * nx + i].push(k as u32);
                }
            }
        }
        grid
    }

    fn clamped(&self, p: Vec2) -> (usize, usize) {
        let q = (p - self.origin) / self.cell;
        (
            (q.x.floor().max(0.0) as usize).min(self.nx - 1),
            (q.y.floor().max(0.0) as usize).min(self.ny - 1),
        )
    }

    /// Every circle that may overlap `c`, in ascending order, each once:
    /// a circle overlapping it shares a point with its bounding box, and is
    /// registered in that point's cell.
    fn near(&self, c: &Circle) -> Vec<usize> {
        if self.cells.is_empty() {
            return Vec::new();
        }
        let (i0, j0) = self.clamped(c.center - Vec2::repeat(c.radius));
        let (i1, j1) = self.clamped(c.center + Vec2::repeat(c.radius));
        let mut out: Vec<usize> = (j0..=j1)
            .flat_map(|j| (i0..=i1).flat_map(move |i| &self.cells[j * self.nx + i]))
            .map(|&k| k as usize)
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    }

    /// The parameter range [t0, t1] of the segment from `a` to `b` that lies
    /// on the grid's rectangle (Liang–Barsky clipping); `None` when it
    /// misses it. Every circle lies well inside that rectangle.
    fn clip(&self, a: Vec2, b: Vec2) -> Option<(f64, f64)> {
        let lo = self.origin;
        let hi = self.origin + Vec2::new(self.nx as f64, self.ny as f64) * self.cell;
        let d = b - a;
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for axis in 0..2 {
            if d[axis] == 0.0 {
                if a[axis] < lo[axis] || a[axis] > hi[axis] {
                    return None;
                }
                continue;
            }
            let u = (lo[axis] - a[axis]) / d[axis];
            let v = (hi[axis] - a[axis]) / d[axis];
            t0 = t0.max(u.min(v));
            t1 = t1.min(u.max(v));
        }
        (t0 <= t1).then_some((t0, t1))
    }

    /// Circles registered in the cell of `p`, if `p` is on the grid.
    fn at(&self, p: Vec2) -> &[u32] {
        let q = (p - self.origin) / self.cell;
        if q.x < 0.0 || q.y < 0.0 || q.x >= self.nx as f64 || q.y >= self.ny as f64 {
            return &[];
        }
        &self.cells[q.y as usize * self.nx + q.x as usize]
    }
}

/// Angle of `v` in [0, 2π).
fn angle(v: Vec2) -> f64 {
    v.y.atan2(v.x).rem_euclid(TAU)
}

fn on_circle(c: &Circle, a: f64) -> Vec2 {
    c.center + Vec2::new(a.cos(), a.sin()) * c.radius
}

/// Angles of the two tangent points from `p` on `c`; `None` from inside.
fn point_tangents(p: Vec2, c: &Circle) -> Option<[f64; 2]> {
    let v = p - c.center;
    let d = v.norm();
    if d < c.radius - TOUCH {
        return None;
    }
    let base = v.y.atan2(v.x);
    let alpha = (c.radius / d.max(1e-300)).min(1.0).acos();
    Some([
        (base + alpha).rem_euclid(TAU),
        (base - alpha).rem_euclid(TAU),
    ])
}

/// Angular intervals (centre, half-width) of a circle's boundary that other
/// discs cover; a half-width of π means the whole circle is covered.
fn blocked_intervals(circles: &[Circle], grid: &Grid, i: usize) -> Vec<(f64, f64)> {
    let ci = circles[i];
    let mut out = Vec::new();
    for j in grid.near(&ci) {
        let cj = circles[j];
        if j == i {
            continue;
        }
        let d = (cj.center - ci.center).norm();
        if d >= ci.radius + cj.radius {
            continue;
        }
        // Of two coincident discs only the later one counts as covered, or
        // both would be and the boundary they share would vanish.
        let coincident = d < 1e-9 && (ci.radius - cj.radius).abs() < 1e-9;
        if d + ci.radius <= cj.radius && (!coincident || i > j) {
            out.push((0.0, PI));
            continue;
        }
        if coincident {
            continue;
        }
        if d + cj.radius <= ci.radius {
            continue;
        }
        let cos = (ci.radius * ci.radius + d * d - cj.radius * cj.radius) / (2.0 * ci.radius * d);
        out.push((angle(cj.center - ci.center), cos.clamp(-1.0, 1.0).acos()));
    }
    out
}

/// Whether the counter-clockwise arc from `from` by `sweep` ≥ 0 avoids every
/// open blocked interval.
fn arc_free(from: f64, sweep: f64, blocks: &[(f64, f64)]) -> bool {
    let tol = 1e-12;
    blocks.iter().all(|&(centre, half)| {
        if half >= PI {
            return false;
        }
        let lo = (centre - half - from).rem_euclid(TAU);
        !(lo < sweep - tol || lo + 2.0 * half > TAU + tol)
    })
}

/// The cost-to-go of a point: the straight leg to `waypoint`, then `rest`
/// metres along the guide from there. `|x − waypoint| + rest` bounds the
/// shortest-path distance from above for any x that sees the waypoint, and
/// equals it at the queried point: a convex model the SCP can use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToGo {
    /// The first point the guide heads for from the queried point, m: a
    /// tangent point on a circle, or the goal itself.
    pub waypoint: Vec2,
    /// Guide distance from `waypoint` on to the goal, m; 0 at the goal.
    pub rest: f64,
    /// The circle the waypoint lies on; `None` when it is the goal.
    pub circle: Option<usize>,
}

impl ToGo {
    /// The model's cost-to-go from `x`, m: exact at the queried point, an
    /// upper bound on the shortest path from any `x` that sees the waypoint.
    pub fn distance_from(&self, x: Vec2) -> f64 {
        (x - self.waypoint).norm() + self.rest
    }
}

#[derive(Clone, Copy)]
struct Queued(f64, usize);

impl PartialEq for Queued {
    fn eq(&self, o: &Self) -> bool {
        self.0 == o.0
    }
}
impl Eq for Queued {}
impl PartialOrd for Queued {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Queued {
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0)
    }
}

/// The tangent graph of a set of static circles, solved toward one goal.
#[derive(Debug, Clone)]
pub struct GuideMap {
    goal: Vec2,
    circles: Vec<Circle>,
    grid: Grid,
    blocks: Vec<Vec<(f64, f64)>>,
    /// Per circle, its reachable tangent points: (angle, distance to go),
    /// sorted by angle.
    rim: Vec<Vec<(f64, f64)>>,
    /// The goal lies inside a circle: no guide exists.
    goal_covered: bool,
    /// The straight edges and their end points, kept so that `extended` can
    /// reuse them.
    graph: TangentGraph,
}

/// Nodes of the tangent graph (node 0 is the goal, the others tangent points
/// as (circle, angle)) and its straight edges; arcs follow from the nodes.
#[derive(Debug, Clone)]
struct TangentGraph {
    nodes: Vec<(usize, f64)>,
    straight: Vec<(usize, usize, f64)>,
}

impl Default for TangentGraph {
    fn default() -> Self {
        TangentGraph {
            nodes: vec![(usize::MAX, 0.0)],
            straight: Vec::new(),
        }
    }
}

impl TangentGraph {
    fn add(&mut self, circle: usize, angle: f64) -> usize {
        self.nodes.push((circle, angle));
        self.nodes.len() - 1
    }
}

/// The segment a→b enters the interior of disc `c` (by more than `TOUCH`).
fn segment_enters(a: Vec2, b: Vec2, c: &Circle) -> bool {
    let d = b - a;
    let dd = d.dot(&d);
    let t = if dd > 0.0 {
        ((c.center - a).dot(&d) / dd).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + d * t - c.center).norm() < c.radius - TOUCH
}

impl GuideMap {
    /// Builds and solves the tangent graph toward `goal`, however long that
    /// takes (`build` bounds it by a deadline).
    pub fn new(goal: Vec2, circles: Vec<Circle>) -> GuideMap {
        Self::build(goal, circles, None).expect("no deadline to miss")
    }

    /// As `new`, but gives up (`None`) once `deadline` passes: the build is
    /// quadratic in the circles, so on a large map it can outlast a
    /// request's whole time budget, which must therefore bound it.
    pub fn build(goal: Vec2, circles: Vec<Circle>, deadline: Option<Instant>) -> Option<GuideMap> {
        let mut map = Self::unsolved(goal, circles);
        if !map.goal_covered && !map.solve(deadline) {
            return None;
        }
        Some(map)
    }

    /// The map's geometry (grid, covered arcs, whether the goal is covered)
    /// without its graph.
    fn unsolved(goal: Vec2, circles: Vec<Circle>) -> GuideMap {
        let circles: Vec<Circle> = circles.into_iter().filter(|c| c.radius > 0.0).collect();
        let grid = Grid::new(&circles);
        let blocks = (0..circles.len())
            .map(|i| blocked_intervals(&circles, &grid, i))
            .collect();
        let mut map = GuideMap {
            goal,
            goal_covered: false,
            rim: vec![Vec::new(); circles.len()],
            circles,
            grid,
            blocks,
            graph: TangentGraph::default(),
        };
        map.goal_covered = map.covering(goal).is_some();
        map
    }

    /// Memory the guide holds on the heap, bytes (its vectors' capacities): what a cache of
    /// guides is bounded by. It grows with the square of the circles (tangent points and
    /// straight edges between every pair).
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        fn nested<T>(v: &[Vec<T>]) -> usize {
            v.iter()
                .map(|inner| inner.capacity() * size_of::<T>())
                .sum::<usize>()
                + std::mem::size_of_val(v)
        }
        self.circles.capacity() * size_of::<Circle>()
            + nested(&self.grid.cells)
            + nested(&self.blocks)
            + nested(&self.rim)
            + self.graph.nodes.capacity() * size_of::<(usize, f64)>()
            + self.graph.straight.capacity() * size_of::<(usize, usize, f64)>()
    }

    /// The goal the graph was solved toward, m.
    pub fn goal(&self) -> Vec2 {
        self.goal
    }

    /// The circles routed around, those of non-positive radius dropped;
    /// `ToGo::circle` indexes this list.
    pub fn circles(&self) -> &[Circle] {
        &self.circles
    }

    /// A disc whose interior contains `p`.
    fn covering(&self, p: Vec2) -> Option<usize> {
        self.grid.at(p).iter().map(|&k| k as usize).find(|&k| {
            let c = &self.circles[k];
            (p - c.center).norm() < c.radius - TOUCH
        })
    }

    /// The segment a→b enters no disc's interior.
    pub fn segment_clear(&self, a: Vec2, b: Vec2) -> bool {
        if self.circles.is_empty() {
            return true;
        }
        // Only the part on the grid can meet a circle; sampling the whole of
        // a segment far longer than the map would take without bound.
        let Some((t0, t1)) = self.grid.clip(a, b) else {
            return true;
        };
        let d = b - a;
        let len = d.norm() * (t1 - t0);
        let n = (len / self.grid.cell).ceil().max(1.0) as usize;
        let mut last: &[u32] = &[];
        for s in 0..=n {
            let cell = self.grid.at(a + d * (t0 + (t1 - t0) * s as f64 / n as f64));
            if std::ptr::eq(cell, last) {
                continue;
            }
            last = cell;
            if cell
                .iter()
                .any(|&k| segment_enters(a, b, &self.circles[k as usize]))
            {
                return false;
            }
        }
        true
    }

    /// Builds the tangent graph and the distances; false if `deadline`
    /// passed, or as soon as the pairs done so far predict that the rest
    /// cannot be done by then: a build that cannot finish is given up at
    /// once, rather than after spending the whole budget.
    fn solve(&mut self, deadline: Option<Instant>) -> bool {
        let mut graph = TangentGraph::default();
        let n = self.circles.len();
        for i in 0..n {
            self.goal_edges(i, &mut graph);
        }
        let began = Instant::now();
        let pairs = n * n.saturating_sub(1) / 2;
        let mut done = 0;
        for i in 0..n {
            if deadline.is_some_and(|d| !can_finish(began, done, pairs, d)) {
                return false;
            }
            for j in i + 1..n {
                self.pair_edges(i, j, &mut graph);
            }
            done += n - 1 - i;
        }
        self.finish(graph);
        true
    }

    /// The same map with `added` circles as well, reusing this one's straight
    /// edges: only those the new circles block are dropped, and only edges
    /// touching a new circle are tested, so a few circles joining a
    /// remembered map cost a fraction of a rebuild. `None` if `deadline`
    /// passed. Equal to `build` on all the circles (tested).
    pub fn extended(&self, added: Vec<Circle>, deadline: Option<Instant>) -> Option<GuideMap> {
        let added: Vec<Circle> = added.into_iter().filter(|c| c.radius > 0.0).collect();
        if self.goal_covered {
            let mut all = self.circles.clone();
            all.extend(added);
            return GuideMap::build(self.goal, all, deadline);
        }
        let old = self.circles.len();
        let mut circles = self.circles.clone();
        circles.extend(added.iter().copied());
        let mut map = Self::unsolved(self.goal, circles);
        if map.goal_covered {
            return Some(map);
        }
        let mut graph = TangentGraph {
            nodes: self.graph.nodes.clone(),
            straight: Vec::with_capacity(self.graph.straight.len()),
        };
        for &(u, v, w) in &self.graph.straight {
            let (a, b) = (map.node_point(&graph, u), map.node_point(&graph, v));
            if added.iter().all(|c| !segment_enters(a, b, c)) {
                graph.straight.push((u, v, w));
            }
        }
        for i in old..map.circles.len() {
            if deadline.is_some_and(|d| Instant::now() >= d) {
                return None;
            }
            map.goal_edges(i, &mut graph);
            for j in 0..i {
                map.pair_edges(j, i, &mut graph);
            }
        }
        map.finish(graph);
        Some(map)
    }

    /// Where node `k` of `graph` lies: the goal, or a tangent point.
    fn node_point(&self, graph: &TangentGraph, k: usize) -> Vec2 {
        if k == 0 {
            return self.goal;
        }
        let (c, a) = graph.nodes[k];
        on_circle(&self.circles[c], a)
    }

    /// The goal's tangents to circle `i` that no disc blocks.
    fn goal_edges(&self, i: usize, graph: &mut TangentGraph) {
        let c = &self.circles[i];
        if let Some(angles) = point_tangents(self.goal, c) {
            for a in angles {
                let t = on_circle(c, a);
                if self.segment_clear(self.goal, t) {
                    let k = graph.add(i, a);
                    graph.straight.push((0, k, (t - self.goal).norm()));
                }
            }
        }
    }

    /// The bitangents of circles `i` and `j` that no disc blocks.
    fn pair_edges(&self, i: usize, j: usize, graph: &mut TangentGraph) {
        let (ci, cj) = (self.circles[i], self.circles[j]);
        let v = cj.center - ci.center;
        let d = v.norm();
        if d <= (ci.radius - cj.radius).abs() {
            return;
        }
        let phi = v.y.atan2(v.x);
        let outer = ((ci.radius - cj.radius) / d).clamp(-1.0, 1.0).acos();
        let mut pairs = vec![(phi + outer, phi + outer), (phi - outer, phi - outer)];
        if d > ci.radius + cj.radius {
            let inner = ((ci.radius + cj.radius) / d).acos();
            pairs.push((phi + inner, phi + inner + PI));
            pairs.push((phi - inner, phi - inner + PI));
        }
        for (ai, aj) in pairs {
            let (ai, aj) = (ai.rem_euclid(TAU), aj.rem_euclid(TAU));
            let (pi, pj) = (on_circle(&ci, ai), on_circle(&cj, aj));
            if self.segment_clear(pi, pj) {
                let u = graph.add(i, ai);
                let w = graph.add(j, aj);
                graph.straight.push((u, w, (pj - pi).norm()));
            }
        }
    }

    /// Arcs between neighbouring tangent points, Dijkstra from the goal, and
    /// each circle's reachable tangent points with their distances.
    fn finish(&mut self, graph: TangentGraph) {
        let circles = &self.circles;
        let mut by_circle: Vec<Vec<(f64, usize)>> = vec![Vec::new(); circles.len()];
        for (k, &(c, a)) in graph.nodes.iter().enumerate().skip(1) {
            by_circle[c].push((a, k));
        }
        let mut edges = graph.straight.clone();
        for (c, items) in by_circle.iter_mut().enumerate() {
            items.sort_by(|x, y| x.0.total_cmp(&y.0));
            let m = items.len();
            if m < 2 {
                continue;
            }
            for idx in 0..m {
                let (a0, k0) = items[idx];
                let (a1, k1) = items[(idx + 1) % m];
                let sweep = (a1 - a0).rem_euclid(TAU);
                if m == 2 && idx == 1 && sweep == 0.0 {
                    continue;
                }
                if arc_free(a0, sweep, &self.blocks[c]) {
                    edges.push((k0, k1, circles[c].radius * sweep));
                }
            }
        }
        let mut adjacency: Vec<Vec<(usize, f64)>> = vec![Vec::new(); graph.nodes.len()];
        for &(u, v, w) in &edges {
            adjacency[u].push((v, w));
            adjacency[v].push((u, w));
        }
        let mut dist = vec![f64::INFINITY; graph.nodes.len()];
        dist[0] = 0.0;
        let mut heap = BinaryHeap::from([Queued(0.0, 0)]);
        while let Some(Queued(du, u)) = heap.pop() {
            if du > dist[u] {
                continue;
            }
            for &(v, w) in &adjacency[u] {
                if du + w < dist[v] {
                    dist[v] = du + w;
                    heap.push(Queued(du + w, v));
                }
            }
        }
        for (items, rim) in by_circle.iter().zip(self.rim.iter_mut()) {
            rim.clear();
            rim.extend(
                items
                    .iter()
                    .filter(|(_, k)| dist[*k].is_finite())
                    .map(|&(a, k)| (a, dist[k])),
            );
        }
        self.graph = graph;
    }

    /// Distance to go from tangent point `a` on circle `c`, leaving along the
    /// arc to the nearest reachable tangent point on either side.
    fn along_rim(&self, c: usize, a: f64) -> f64 {
        let rim = &self.rim[c];
        if rim.is_empty() {
            return f64::INFINITY;
        }
        let r = self.circles[c].radius;
        let idx = rim.partition_point(|(x, _)| *x < a);
        let (a_next, d_next) = rim[idx % rim.len()];
        let (a_prev, d_prev) = rim[(idx + rim.len() - 1) % rim.len()];
        let mut best = f64::INFINITY;
        let ccw = (a_next - a).rem_euclid(TAU);
        if arc_free(a, ccw, &self.blocks[c]) {
            best = best.min(r * ccw + d_next);
        }
        let cw = (a - a_prev).rem_euclid(TAU);
        if arc_free(a_prev, cw, &self.blocks[c]) {
            best = best.min(r * cw + d_prev);
        }
        best
    }

    /// The shortest-path cost-to-go from `x`, with its first waypoint.
    /// From inside a disc, the way out is radial to its boundary. `None`
    /// when the goal cannot be reached around the circles.
    pub fn cost_to_go(&self, x: Vec2) -> Option<ToGo> {
        if self.goal_covered {
            return None;
        }
        match self.covering(x) {
            None => self.query_outside(x),
            Some(k) => {
                let p = self.escape(x, k)?;
                let from_p = self.query_outside(p)?;
                Some(ToGo {
                    waypoint: p,
                    rest: from_p.distance_from(p),
                    circle: Some(k),
                })
            }
        }
    }

    /// The first point outside every disc on the way out of disc `k` from
    /// `x`: radially out of each disc it lands in, at most `ESCAPE_STEPS`
    /// times. Overlapping discs (a zone's cover, clusters of obstacles) can
    /// catch the first step; `None` when the last one is still covered.
    fn escape(&self, mut x: Vec2, mut k: usize) -> Option<Vec2> {
        const ESCAPE_STEPS: usize = 8;
        for _ in 0..ESCAPE_STEPS {
            let c = &self.circles[k];
            let out = x - c.center;
            let dir = if out.norm() > 1e-12 {
                out / out.norm()
            } else {
                Vec2::new(1.0, 0.0)
            };
            x = c.center + dir * (c.radius + 2.0 * TOUCH);
            match self.covering(x) {
                None => return Some(x),
                Some(j) => k = j,
            }
        }
        None
    }

    fn query_outside(&self, x: Vec2) -> Option<ToGo> {
        if self.covering(x).is_some() {
            return None;
        }
        let mut candidates: Vec<(f64, ToGo)> = vec![(
            (self.goal - x).norm(),
            ToGo {
                waypoint: self.goal,
                rest: 0.0,
                circle: None,
            },
        )];
        for (k, c) in self.circles.iter().enumerate() {
            let Some(angles) = point_tangents(x, c) else {
                continue;
            };
            for a in angles {
                let rest = self.along_rim(k, a);
                if rest.is_finite() {
                    let t = on_circle(c, a);
                    candidates.push((
                        (t - x).norm() + rest,
                        ToGo {
                            waypoint: t,
                            rest,
                            circle: Some(k),
                        },
                    ));
                }
            }
        }
        // The cheapest candidate whose straight leg is clear is the answer:
        // test the legs in order of cost, usually only a few.
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
        candidates
            .into_iter()
            .find(|(_, to_go)| self.segment_clear(x, to_go.waypoint))
            .map(|(_, to_go)| to_go)
    }

    /// The point the guide heads for from `x`, held `clearance` off the
    /// waypoint's circle and at least `lookahead` ahead, for steering a guess.
    pub fn aim(&self, x: Vec2, lookahead: f64, clearance: f64) -> Option<Vec2> {
        let to_go = self.cost_to_go(x)?;
        let Some(k) = to_go.circle else {
            return Some(to_go.waypoint);
        };
        let c = &self.circles[k];
        let normal = (to_go.waypoint - c.center) / c.radius;
        let leg = to_go.waypoint - x;
        let ahead = if leg.norm() > 1e-9 {
            leg / leg.norm()
        } else {
            Vec2::new(-normal.y, normal.x)
        };
        let aim = to_go.waypoint + normal * clearance;
        let short = (lookahead - leg.norm()).max(0.0);
        Some(aim + ahead * short)
    }
}

/// Circle pairs after which their rate predicts the rest of a build:
/// before, the timing is mostly noise. A few rows of a large map, so that a
/// build that cannot finish is given up within milliseconds.
const PREDICT_AFTER: usize = 2000;

/// Slack on that prediction, as a factor on the time left: pairs differ in
/// cost, and a build given up wrongly loses the guide for nothing.
const PREDICTION_SLACK: f64 = 1.25;

/// Whether a build that began at `began` and has done `done` of `pairs`
/// circle pairs can still finish them by `deadline`, at the rate so far.
fn can_finish(began: Instant, done: usize, pairs: usize, deadline: Instant) -> bool {
    let now = Instant::now();
    if now >= deadline {
        return false;
    }
    if done < PREDICT_AFTER {
        return true;
    }
    let per_pair = (now - began).as_secs_f64() / done as f64;
    let rest = per_pair * (pairs - done) as f64;
    rest <= PREDICTION_SLACK * (deadline - now).as_secs_f64()
}

/// Guides recently built, by the exact goal and circles they were built
/// from. Fleet clients send the same map window after window, and building
/// its tangent graph costs about as much as planning the window. Bounded in
/// count and in bytes: a guide's size grows with the square of its circles,
/// so a count alone does not bound the memory.
pub struct GuideCache {
    capacity: usize,
    /// Larger maps are built but not kept: each guide holds O(n) tangent
    /// points per circle, and maps that large are rarely sent twice.
    max_circles: usize,
    /// The most the kept guides (and their keys) may hold, bytes.
    max_bytes: usize,
    entries: Mutex<Entries>,
}

/// The kept guides, newest first, and the bytes they hold.
#[derive(Default)]
struct Entries {
    guides: VecDeque<(Vec<u64>, Arc<GuideMap>, usize)>,
    bytes: usize,
}

impl std::fmt::Debug for GuideCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GuideCache")
            .field("capacity", &self.capacity)
            .field("max_circles", &self.max_circles)
            .field("max_bytes", &self.max_bytes)
            .field("held", &self.len())
            .field("bytes_held", &self.bytes_held())
            .finish()
    }
}

impl GuideCache {
    /// How many guides it keeps at most.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The largest map (static circles) whose guide it keeps.
    pub fn max_circles(&self) -> usize {
        self.max_circles
    }

    /// The most memory its guides may hold, bytes.
    pub fn max_bytes(&self) -> usize {
        self.max_bytes
    }

    /// How many guides it holds now.
    pub fn len(&self) -> usize {
        self.entries.lock().map_or(0, |e| e.guides.len())
    }

    /// The memory its guides (and their keys) hold now, bytes.
    pub fn bytes_held(&self) -> usize {
        self.entries.lock().map_or(0, |e| e.bytes)
    }

    /// Whether it holds no guide.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// An empty cache keeping the `capacity` most recent guides of maps
    /// with at most `max_circles` circles, of any size in bytes.
    pub const fn new(capacity: usize, max_circles: usize) -> Self {
        GuideCache {
            capacity,
            max_circles,
            max_bytes: usize::MAX,
            entries: Mutex::new(Entries {
                guides: VecDeque::new(),
                bytes: 0,
            }),
        }
    }

    /// The same cache holding at most `max_bytes` (guides and keys): the
    /// oldest guides go first, and a guide larger than that is not kept.
    pub const fn with_max_bytes(mut self, max_bytes: usize) -> Self {
        self.max_bytes = max_bytes;
        self
    }

    fn key(goal: Vec2, circles: &[Circle]) -> Vec<u64> {
        let mut key = Vec::with_capacity(2 + 3 * circles.len());
        key.extend([goal.x.to_bits(), goal.y.to_bits()]);
        for c in circles {
            key.extend([
                c.center.x.to_bits(),
                c.center.y.to_bits(),
                c.radius.to_bits(),
            ]);
        }
        key
    }

    /// The guide for this map, built (within `deadline`) unless it was
    /// built recently; `None` if the build ran out of time.
    pub fn get_or_build(
        &self,
        goal: Vec2,
        circles: Vec<Circle>,
        deadline: Option<Instant>,
    ) -> Option<Arc<GuideMap>> {
        let key = Self::key(goal, &circles);
        // A poisoned lock only means another thread panicked mid-update of a
        // cache of immutable guides; its entries are still whole.
        let lock = || self.entries.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, hit, _)) = lock().guides.iter().find(|(k, _, _)| *k == key) {
            return Some(Arc::clone(hit));
        }
        let keep = circles.len() <= self.max_circles && self.capacity > 0;
        let guide = Arc::new(GuideMap::build(goal, circles, deadline)?);
        let bytes = guide.heap_bytes() + key.capacity() * std::mem::size_of::<u64>();
        if keep && bytes <= self.max_bytes {
            let mut entries = lock();
            entries.bytes += bytes;
            entries.guides.push_front((key, Arc::clone(&guide), bytes));
            while entries.guides.len() > self.capacity || entries.bytes > self.max_bytes {
                let Some((_, _, freed)) = entries.guides.pop_back() else {
                    break;
                };
                entries.bytes -= freed;
            }
        }
        Some(guide)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn circle(x: f64, y: f64, r: f64) -> Circle {
        Circle {
            center: Vec2::new(x, y),
            radius: r,
        }
    }

    #[test]
    fn a_segment_far_longer_than_the_map_is_judged_by_its_part_on_the_map() {
        // One tiny circle makes the grid's cells tiny; a segment a thousand
        // kilometres long is sampled only where it crosses the grid.
        let map = GuideMap::new(Vec2::new(5.0, 5.0), vec![circle(0.0, 0.0, 1e-3)]);
        let far = 1e6;
        assert!(!map.segment_clear(Vec2::new(-far, 0.0), Vec2::new(far, 0.0)));
        assert!(!map.segment_clear(Vec2::new(-far, -far), Vec2::new(far, far)));
        assert!(map.segment_clear(Vec2::new(-far, 1.0), Vec2::new(far, 1.0)));
        assert!(map.segment_clear(Vec2::new(-far, 5.0), Vec2::new(-far, -5.0)));
        assert!(map.segment_clear(Vec2::new(3.0, -far), Vec2::new(3.0, far)));
        assert!(!map.segment_clear(Vec2::new(0.0, -far), Vec2::new(0.0, far)));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        #[test]
        fn an_extended_map_answers_as_a_fresh_build(
            first in proptest::collection::vec((5.0..95.0f64, 5.0..95.0f64, 2.0..7.0f64), 0..25),
            added in proptest::collection::vec((5.0..95.0f64, 5.0..95.0f64, 2.0..7.0f64), 1..6),
            queries in proptest::collection::vec((0.0..100.0f64, 0.0..100.0f64), 12),
        ) {
            // A remembered map grows a few circles at a time; extending the
            // old guide must give exactly the distances and waypoints of
            // building the whole map again.
            let goal = Vec2::new(100.0, 100.0);
            let to_circles = |v: &[(f64, f64, f64)]| -> Vec<Circle> {
                v.iter().map(|&(x, y, r)| circle(x, y, r)).collect()
            };
            let old = GuideMap::new(goal, to_circles(&first));
            let grown = old.extended(to_circles(&added), None).expect("no deadline");
            let mut all = to_circles(&first);
            all.extend(to_circles(&added));
            let fresh = GuideMap::new(goal, all);
            for &(x, y) in &queries {
                let p = Vec2::new(x, y);
                match (grown.cost_to_go(p), fresh.cost_to_go(p)) {
                    (Some(a), Some(b)) => {
                        let (da, db) = (a.distance_from(p), b.distance_from(p));
                        prop_assert!((da - db).abs() < 1e-9, "{da} vs {db} at {p:?}");
                    }
                    (None, None) => {}
                    (a, b) => prop_assert!(false, "{a:?} vs {b:?} at {p:?}"),
                }
            }
        }
    }

    #[test]
    fn free_space_is_the_straight_line() {
        let map = GuideMap::new(Vec2::new(10.0, 0.0), vec![circle(0.0, 20.0, 3.0)]);
        let to_go = map.cost_to_go(Vec2::zeros()).expect("reachable");
        assert_eq!(to_go.waypoint, Vec2::new(10.0, 0.0));
        assert!((to_go.distance_from(Vec2::zeros()) - 10.0).abs() < 1e-12);
    }

    #[test]
    fn one_circle_across_the_line_matches_the_closed_form() {
        // From (−d, 0) to (d, 0) around a circle of radius r at the origin:
        // two tangents of √(d² − r²) and an arc of r(π − 2 acos(r/d)).
        let (d, r) = (10.0, 4.0);
        let map = GuideMap::new(Vec2::new(d, 0.0), vec![circle(0.0, 0.0, r)]);
        let to_go = map.cost_to_go(Vec2::new(-d, 0.0)).expect("reachable");
        let want = 2.0 * (d * d - r * r).sqrt() + r * (PI - 2.0 * (r / d).acos());
        assert!((to_go.distance_from(Vec2::new(-d, 0.0)) - want).abs() < 1e-9);
        assert!(to_go.circle == Some(0));
    }

    #[test]
    fn a_wall_of_overlapping_circles_is_walked_around_its_end() {
        // Circles at x = 0, y = −20..20 step 4, radius 3: the way from
        // (−10, 1) to (10, 0) is tangent to the end cap at (0, ±20), over its
        // arc, and tangent back down.
        let wall: Vec<Circle> = (-5..=5).map(|k| circle(0.0, 4.0 * k as f64, 3.0)).collect();
        let map = GuideMap::new(Vec2::new(10.0, 0.0), wall);
        let (x, goal) = (Vec2::new(-10.0, 1.0), Vec2::new(10.0, 0.0));
        let to_go = map.cost_to_go(x).expect("reachable");
        let (cap, r) = (Vec2::new(0.0, 20.0), 3.0);
        let (dx, dg) = ((cap - x).norm(), (cap - goal).norm());
        let leave = angle(x - cap) - (r / dx).acos();
        let join = angle(goal - cap) + (r / dg).acos() - TAU;
        let want = (dx * dx - r * r).sqrt() + (dg * dg - r * r).sqrt() + r * (leave - join);
        assert!(
            (to_go.distance_from(x) - want).abs() < 1e-9,
            "{} vs {want}",
            to_go.distance_from(x)
        );
        assert!(map.segment_clear(x, to_go.waypoint));
        assert_eq!(to_go.circle, Some(10));
    }

    #[test]
    fn coincident_twins_keep_their_boundary() {
        let one = GuideMap::new(Vec2::new(10.0, 0.0), vec![circle(0.0, 0.0, 4.0)]);
        let twins = GuideMap::new(
            Vec2::new(10.0, 0.0),
            vec![circle(0.0, 0.0, 4.0), circle(0.0, 0.0, 4.0)],
        );
        let x = Vec2::new(-10.0, 0.0);
        let d1 = one.cost_to_go(x).expect("reachable").distance_from(x);
        let d2 = twins.cost_to_go(x).expect("reachable").distance_from(x);
        assert!((d1 - d2).abs() < 1e-9);
    }

    #[test]
    fn an_enclosed_goal_has_no_guide() {
        let ring: Vec<Circle> = (0..24)
            .map(|k| {
                let a = k as f64 * TAU / 24.0;
                circle(20.0 * a.cos(), 20.0 * a.sin(), 4.0)
            })
            .collect();
        let map = GuideMap::new(Vec2::zeros(), ring);
        assert!(map.cost_to_go(Vec2::new(40.0, 0.0)).is_none());
        assert!(map.cost_to_go(Vec2::new(3.0, 1.0)).is_some());
    }

    /// Brute force on a fine visibility grid gives an upper bound on the true
    /// geodesic, which the guide (exact) must not exceed.
    fn grid_geodesic(map: &GuideMap, from: Vec2, step: f64, lo: f64, hi: f64) -> f64 {
        let n = ((hi - lo) / step) as usize + 1;
        let pt = |i: usize, j: usize| Vec2::new(lo + i as f64 * step, lo + j as f64 * step);
        let mut pts: Vec<Vec2> = vec![from, map.goal];
        for j in 0..n {
            for i in 0..n {
                let p = pt(i, j);
                if map.covering(p).is_none() {
                    pts.push(p);
                }
            }
        }
        let mut dist = vec![f64::INFINITY; pts.len()];
        dist[0] = 0.0;
        let mut heap = BinaryHeap::from([Queued(0.0, 0)]);
        let reach = 3.0 * step;
        while let Some(Queued(du, u)) = heap.pop() {
            if du > dist[u] {
                continue;
            }
            for v in 0..pts.len() {
                let w = (pts[v] - pts[u]).norm();
                if (w <= reach || v == 1 || u == 0)
                    && du + w < dist[v]
                    && map.segment_clear(pts[u], pts[v])
                {
                    dist[v] = du + w;
                    heap.push(Queued(du + w, v));
                }
            }
        }
        dist[1]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(12))]
        /// The guide distance is a lower bound that a dense visibility grid
        /// approaches from above, and its first leg is clear.
        #[test]
        fn guide_distance_is_exact_against_a_grid(
            raw in proptest::collection::vec((5.0..35.0f64, 5.0..35.0f64, 2.0..5.0f64), 1..7),
        ) {
            let circles: Vec<Circle> = raw.iter().map(|&(x, y, r)| circle(x, y, r)).collect();
            // A 1 m grid cannot pass a gap narrower than about 2 m that the
            // exact guide threads (a 0.18 m one failed the bound below).
            prop_assume!(circles.iter().enumerate().all(|(i, a)| circles[i + 1..].iter().all(|b| {
                let gap = (a.center - b.center).norm() - a.radius - b.radius;
                gap <= 0.0 || gap >= 2.0
            })));
            let goal = Vec2::new(40.0, 40.0);
            let start = Vec2::new(0.0, 0.0);
            let map = GuideMap::new(goal, circles);
            let exact = map.cost_to_go(start).map(|t| {
                prop_assert!(map.segment_clear(start, t.waypoint));
                Ok(t.distance_from(start))
            });
            let brute = grid_geodesic(&map, start, 1.0, -6.0, 46.0);
            match exact {
                Some(e) => {
                    let e = e?;
                    prop_assert!(e <= brute + 1e-6, "guide {} above a real path {}", e, brute);
                    prop_assert!(brute <= e * 1.04 + 0.5, "guide {} far below grid path {}", e, brute);
                }
                None => prop_assert!(brute.is_infinite()),
            }
        }
    }

    #[test]
    fn the_cache_returns_the_guide_built_for_the_same_map_and_only_that() {
        let cache = GuideCache::new(2, 10);
        let map = |r: f64| vec![circle(0.0, 0.0, r), circle(12.0, 3.0, 2.0)];
        let goal = Vec2::new(20.0, 0.0);
        let a = cache.get_or_build(goal, map(4.0), None).expect("built");
        let again = cache.get_or_build(goal, map(4.0), None).expect("cached");
        assert!(Arc::ptr_eq(&a, &again));
        // Any change to a circle or the goal is another map.
        let b = cache.get_or_build(goal, map(4.5), None).expect("built");
        assert!(!Arc::ptr_eq(&a, &b));
        let moved = cache
            .get_or_build(Vec2::new(20.0, 1.0), map(4.0), None)
            .expect("built");
        assert!(!Arc::ptr_eq(&a, &moved));
        // Capacity 2: the oldest, `a`, is gone; what comes back is equal to it.
        let rebuilt = cache.get_or_build(goal, map(4.0), None).expect("built");
        assert!(!Arc::ptr_eq(&a, &rebuilt));
        let x = Vec2::new(-15.0, 1.0);
        let fresh = GuideMap::new(goal, map(4.0));
        let d = |g: &GuideMap| g.cost_to_go(x).expect("reachable").distance_from(x);
        assert_eq!(d(&rebuilt), d(&fresh));
        // Maps above the size limit are built but not kept.
        let big: Vec<Circle> = (0..11).map(|i| circle(3.0 * i as f64, 30.0, 1.0)).collect();
        let first = cache.get_or_build(goal, big.clone(), None).expect("built");
        let second = cache.get_or_build(goal, big, None).expect("built");
        assert!(!Arc::ptr_eq(&first, &second));
        // A build that runs out of time is not an answer and is not kept.
        let past = Instant::now() - std::time::Duration::from_millis(1);
        assert!(cache.get_or_build(goal, map(5.0), Some(past)).is_none());
    }

    #[test]
    fn the_cache_holds_no_more_bytes_than_its_bound() {
        // Rows of circles: a map of n circles; its guide grows with n squared.
        let row = |n: usize, y: f64| -> Vec<Circle> {
            (0..n).map(|i| circle(4.0 * i as f64, y, 1.0)).collect()
        };
        let goal = Vec2::new(-20.0, 0.0);
        let one = GuideCache::new(16, 1000)
            .get_or_build(goal, row(40, 0.0), None)
            .expect("built")
            .heap_bytes();
        assert!(one > 0);
        // Room for about two and a half such guides: never more than two are kept.
        let bound = one * 5 / 2;
        let cache = GuideCache::new(16, 1000).with_max_bytes(bound);
        for k in 0..6 {
            cache.get_or_build(goal, row(40, 10.0 * k as f64), None);
            assert!(
                cache.bytes_held() <= bound,
                "{} > {}",
                cache.bytes_held(),
                bound
            );
        }
        assert_eq!(cache.len(), 2);
        // The newest guide is the one kept: asking again returns it.
        let a = cache
            .get_or_build(goal, row(40, 50.0), None)
            .expect("cached");
        let b = cache
            .get_or_build(goal, row(40, 50.0), None)
            .expect("cached");
        assert!(Arc::ptr_eq(&a, &b));
        // A guide larger than the whole bound is built and answered, never kept.
        let small = GuideCache::new(16, 1000).with_max_bytes(one / 2);
        let x = small.get_or_build(goal, row(40, 0.0), None).expect("built");
        let y = small.get_or_build(goal, row(40, 0.0), None).expect("built");
        assert!(!Arc::ptr_eq(&x, &y));
        assert_eq!((small.len(), small.bytes_held()), (0, 0));
    }
}
