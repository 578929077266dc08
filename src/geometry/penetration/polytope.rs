//! The inner polytope of `M = A - B`: a closed triangulated surface whose vertices are support
//! points `a - b` (vertices of A minus vertices of B), grown at its facet of least offset until
//! that facet lies on `M`'s support plane (the expanding-polytope idea of EPA).
//!
//! Why the result is a proof, whatever rounding does to the bookkeeping: at the end the surface is
//! checked to be closed (every edge has its opposite) and every facet to lie at an offset `d > 0`
//! from the origin (each point `x` of the triangle has `|x| >= n · x >= d` for the unit `n` used,
//! and `d > 0` makes the triangle's solid angle seen from the origin positive). The surface then
//! winds around every point of the ball of radius `min d` at least once, so that ball lies in the
//! convex hull of the vertices, hence in `M`: the depth is at least `min d`. The support overlap
//! along the nearest facet's normal bounds it from above. Two differences from textbook EPA make
//! it robust where EPA fails (origin "outside the polytope" near touching): the start does not
//! have to enclose the origin (a facet the origin lies beyond has a negative offset and is
//! expanded first; each expansion adds a vertex of `M` beyond the facet, so the loop ends), and
//! any broken step (a support point already on the surface, an inverted new facet, a horizon that
//! is not a loop) stops with an error the caller answers with the exact candidate scan.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use nalgebra::{Point3, Vector3};

use super::{deepest_points, inexact, minkowski_support, seed_from, MinkowskiSupport, Penetration};
use crate::geometry::pair::PairFrame;
use crate::geometry::polyhedron::VertexId;
use crate::geometry::result::{DepthBounds, DepthExit, DepthSeed, QueryStats, DEPTH_SEED_FACETS, DEPTH_SEED_PAIRS};

/// Bound on support queries in one growth (each adds one vertex of `M`).
pub(crate) const MAX_SUPPORTS: u32 = 1024;

const NONE: u32 = u32::MAX;

#[derive(Clone, Copy, Debug)]
struct Vertex {
    va: VertexId,
    vb: VertexId,
    /// `a - b`, A frame.
    w: Vector3<f64>,
}

#[derive(Clone, Copy, Debug)]
struct Facet {
    /// Vertices, counter-clockwise seen from outside.
    v: [u32; 3],
    /// `adj[k]`: the facet across the edge `v[k] -> v[k + 1]`.
    adj: [u32; 3],
    /// Unit normal (zero when the triangle has no area).
    n: Vector3<f64>,
    /// `min_i n · w_i`: the facet's offset from the origin (infinite when degenerate).
    d: f64,
    alive: bool,
}

struct Polytope {
    verts: Vec<Vertex>,
    facets: Vec<Facet>,
    /// A point inside the start tetrahedron, hence inside the polytope as it grows: new facets
    /// must face away from it.
    inside: Vector3<f64>,
    /// Per-facet visit marks for the horizon search.
    mark: Vec<u32>,
    epoch: u32,
    /// Scratch of [`Polytope::insert`], kept to avoid allocating per insertion.
    visible: Vec<u32>,
    horizon: Vec<(u32, u32, u32)>,
    /// Facets by offset, least first (removed ones are dropped when they reach the head).
    queue: BinaryHeap<Queued>,
}

/// A facet queued by its offset; ordered so that [`BinaryHeap`] yields the least offset first.
#[derive(Clone, Copy, Debug)]
struct Queued {
    d: f64,
    f: u32,
}

impl PartialEq for Queued {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Queued {}

impl PartialOrd for Queued {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Queued {
    fn cmp(&self, other: &Self) -> Ordering {
        other.d.total_cmp(&self.d).then(other.f.cmp(&self.f))
    }
}

/// Why a growth stopped short of a proof.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Broken {
    /// The start points span no tetrahedron.
    Flat,
    /// A new facet faced inwards, or the horizon was not a closed loop.
    Surface,
    /// The support point along the nearest facet's normal was already a vertex.
    NoProgress,
    /// [`MAX_SUPPORTS`] reached.
    Limit,
}

/// Grows the inner polytope from `seed` (or from supports along the axes) to a certified depth;
/// `Err` carries the best unproven answer (a separating translation and a lower bound) when the
/// polytope could not prove one.
// Both variants are a `Penetration` (about 1 KB with its seed), returned once per depth query.
#[allow(clippy::result_large_err)]
pub(crate) fn grow(
    frame: &PairFrame<'_>,
    seed: Option<DepthSeed>,
    stats: &mut QueryStats,
) -> Result<Penetration, Penetration> {
    let mut g = Growth { frame, supports: 0, best: None, stats };
    // Warm: the previous surface re-evaluated at this pose, or the previous nearest vertex pairs;
    // cold (or when the warm surface breaks): the axis supports.
    if let Some(seed) = seed {
        let warm = if seed.facets().is_empty() {
            Polytope::start(g.seed_vertices(&seed), frame.tol())
        } else {
            Polytope::from_surface(&seed, &g)
        };
        if let Ok(mut p) = warm {
            if let Ok(r) = g.run(&mut p) {
                return Ok(r);
            }
        }
    }
    let starts = g.axis_vertices();
    match Polytope::start(starts, frame.tol()) {
        Ok(mut p) => match g.run(&mut p) {
            Ok(r) => Ok(r),
            Err(_) => Err(g.partial(Some(&p))),
        },
        Err(_) => Err(g.partial(None)),
    }
}

struct Growth<'f, 'a, 's> {
    frame: &'f PairFrame<'a>,
    supports: u32,
    /// The least support overlap seen, with its direction and support.
    best: Option<(Vector3<f64>, MinkowskiSupport)>,
    stats: &'s mut QueryStats,
}

impl Growth<'_, '_, '_> {
    fn support(&mut self, u: &Vector3<f64>, start: Option<(VertexId, VertexId)>) -> Vertex {
        let s = minkowski_support(self.frame, u, start, self.stats);
        self.supports += 1;
        if self.best.is_none_or(|(_, b)| s.value < b.value) {
            self.best = Some((*u, s));
        }
        Vertex { va: s.va, vb: s.vb, w: s.point }
    }

    fn vertex(&self, va: VertexId, vb: VertexId) -> Vertex {
        let (a, b) = (self.frame.a(), self.frame.b());
        Vertex { va, vb, w: a.vertex(va).coords - self.frame.to_a(b.vertex(vb)).coords }
    }

    fn seed_vertices(&self, seed: &DepthSeed) -> Vec<Vertex> {
        let (na, nb) = (self.frame.a().num_vertices() as u32, self.frame.b().num_vertices() as u32);
        seed.pairs().iter().filter(|[va, vb]| *va < na && *vb < nb).map(|&[va, vb]| self.vertex(va, vb)).collect()
    }

    /// Supports of `M` along the six axis directions of A's frame: they span `M` in every axis
    /// (its width along each is at least twice the depth).
    fn axis_vertices(&mut self) -> Vec<Vertex> {
        let mut out = Vec::with_capacity(6);
        for k in 0..3 {
            let mut u = Vector3::zeros();
            u[k] = 1.0;
            out.push(self.support(&u, None));
            out.push(self.support(&(-u), None));
        }
        out
    }

    fn run(&mut self, poly: &mut Polytope) -> Result<Penetration, Broken> {
        let conv = self.frame.touching_tol();
        let eps_vis = self.frame.tol();
        loop {
            let Some(f) = poly.nearest() else { return Err(Broken::Surface) };
            let facet = poly.facets[f as usize];
            if self.supports >= MAX_SUPPORTS {
                return Err(Broken::Limit);
            }
            let hint = poly.verts[facet.v[0] as usize];
            let s = self.support(&facet.n, Some((hint.va, hint.vb)));
            let value = facet.n.dot(&s.w);
            if value - facet.d <= conv {
                return self.converged(poly, f, value);
            }
            if poly.verts.iter().any(|v| v.va == s.va && v.vb == s.vb) {
                return Err(Broken::NoProgress);
            }
            poly.verts.push(s);
            poly.insert(poly.verts.len() as u32 - 1, f, eps_vis)?;
        }
    }

    /// The nearest facet `f` meets its support plane (`value` is the support overlap along its
    /// normal): check the surface's lower bound and assemble the answer.
    fn converged(&mut self, poly: &Polytope, f: u32, value: f64) -> Result<Penetration, Broken> {
        let facet = poly.facets[f as usize];
        let n = facet.n;
        let seed = poly.seed();
        if value <= self.frame.touching_tol() {
            // The depth is at rounding level (the origin is within the touching tolerance of the
            // boundary): 0 is a lower bound for overlapping bodies, `value` an upper one.
            let hint = poly.verts[facet.v[0] as usize];
            let s = minkowski_support(self.frame, &n, Some((hint.va, hint.vb)), self.stats);
            let depth = value.max(0.0);
            let (point_a, point_b) = deepest_points(self.frame, &n, depth, s.va, s.vb);
            let bounds =
                DepthBounds { lower: 0.0, upper: depth, exit: DepthExit::PolytopeConverged, supports: self.supports };
            return Ok(Penetration { bounds, normal: n, point_a, point_b, seed });
        }
        let lower = poly.lower_bound().ok_or(Broken::Surface)?;
        // The deepest points: the origin's foot `d · n` on the facet in barycentric coordinates
        // of the facet's vertices, applied to their A vertices (each within the convergence
        // tolerance of A's support plane along `n`, since `d <= n · (a_i - b_i) <= value`).
        let depth = value;
        let point_a = match poly.foot(f, self.frame.touching_tol()) {
            Some((g, lambda)) => {
                let a = self.frame.a();
                let v = poly.facets[g as usize].v;
                Point3::from(
                    (0..3).fold(Vector3::zeros(), |s, i| s + a.vertex(poly.verts[v[i] as usize].va).coords * lambda[i]),
                )
            }
            None => {
                let hint = poly.verts[facet.v[0] as usize];
                let s = minkowski_support(self.frame, &n, Some((hint.va, hint.vb)), self.stats);
                deepest_points(self.frame, &n, depth, s.va, s.vb).0
            }
        };
        let bounds = DepthBounds {
            lower: lower.min(depth),
            upper: depth,
            exit: DepthExit::PolytopeConverged,
            supports: self.supports,
        };
        Ok(Penetration { bounds, normal: n, point_a, point_b: point_a - n * depth, seed })
    }

    /// The best unproven answer: the least support overlap seen, the surface's lower bound if it
    /// holds.
    fn partial(&mut self, poly: Option<&Polytope>) -> Penetration {
        let (n, s) = match self.best {
            Some(b) => b,
            None => {
                let u = Vector3::x();
                self.support(&u, None);
                self.best.expect("a support was just evaluated")
            }
        };
        let lower = poly.and_then(|p| p.lower_bound()).unwrap_or(0.0);
        let depth = s.value.max(0.0);
        let (point_a, point_b) = deepest_points(self.frame, &n, depth, s.va, s.vb);
        let seed = poly.map_or_else(DepthSeed::default, |p| p.seed());
        Penetration { bounds: inexact(lower, depth, self.supports), normal: n, point_a, point_b, seed }
    }
}

impl Polytope {
    /// A polytope on `verts` with no facets yet; `inside` is the vertices' mean.
    fn on(verts: impl Iterator<Item = Vertex>) -> Polytope {
        let mut v: Vec<Vertex> = Vec::with_capacity(64);
        v.extend(verts);
        let inside = v.iter().fold(Vector3::zeros(), |s, x| s + x.w) / v.len().max(1) as f64;
        Polytope {
            verts: v,
            facets: Vec::with_capacity(256),
            inside,
            mark: Vec::with_capacity(256),
            epoch: 0,
            visible: Vec::with_capacity(32),
            horizon: Vec::with_capacity(32),
            queue: BinaryHeap::with_capacity(256),
        }
    }

    /// A tetrahedron of four of `points` (the widest found greedily), then the rest inserted.
    fn start(points: Vec<Vertex>, tol: f64) -> Result<Polytope, Broken> {
        if points.len() < 4 {
            return Err(Broken::Flat);
        }
        let min_extent = 16.0 * tol;
        let p = |i: usize| points[i].w;
        let i0 = 0;
        let i1 = farthest(&points, |w| (w - p(i0)).norm());
        if (p(i1) - p(i0)).norm() <= min_extent {
            return Err(Broken::Flat);
        }
        let line = (p(i1) - p(i0)).normalize();
        let i2 = farthest(&points, |w| (w - p(i0)).cross(&line).norm());
        if (p(i2) - p(i0)).cross(&line).norm() <= min_extent {
            return Err(Broken::Flat);
        }
        let plane = (p(i1) - p(i0)).cross(&(p(i2) - p(i0))).normalize();
        let i3 = farthest(&points, |w| (w - p(i0)).dot(&plane).abs());
        let height = (p(i3) - p(i0)).dot(&plane);
        if height.abs() <= min_extent {
            return Err(Broken::Flat);
        }
        let (i1, i2) = if height > 0.0 { (i2, i1) } else { (i1, i2) };
        let order = [i0, i1, i2, i3];
        let mut poly = Polytope::on(order.iter().map(|&i| points[i]));
        // With vertex 3 below the plane of (0, 1, 2) (normal (1-0)x(2-0)), these face outwards.
        for v in [[0, 1, 2], [0, 3, 1], [1, 3, 2], [0, 2, 3]] {
            let facet = poly.facet(v);
            poly.push(facet);
        }
        poly.link_all()?;
        if poly.facets.iter().any(|f| f.n.dot(&(poly.verts[f.v[0] as usize].w - poly.inside)) <= 0.0) {
            return Err(Broken::Surface);
        }
        for (i, v) in points.iter().enumerate() {
            if order.contains(&i) || poly.verts.iter().any(|u| u.va == v.va && u.vb == v.vb) {
                continue;
            }
            let beyond = poly.live().max_by(|&f, &g| {
                poly.height(f, &v.w).partial_cmp(&poly.height(g, &v.w)).unwrap_or(std::cmp::Ordering::Equal)
            });
            if let Some(f) = beyond.filter(|&f| poly.height(f, &v.w) > tol) {
                poly.verts.push(*v);
                poly.insert(poly.verts.len() as u32 - 1, f, tol)?;
            }
        }
        Ok(poly)
    }

    /// The surface a [`DepthSeed`] kept, at the current pose. The vertices' mean is inside it (it
    /// was convex up to rounding and the motion since is small); a facet facing inwards, an index
    /// out of range or an unmatched edge refuses the seed.
    fn from_surface(seed: &DepthSeed, g: &Growth<'_, '_, '_>) -> Result<Polytope, Broken> {
        let (na, nb) = (g.frame.a().num_vertices() as u32, g.frame.b().num_vertices() as u32);
        let pairs = seed.pairs();
        if pairs.len() < 4 || pairs.iter().any(|&[va, vb]| va >= na || vb >= nb) {
            return Err(Broken::Flat);
        }
        let mut poly = Polytope::on(pairs.iter().map(|&[va, vb]| g.vertex(va, vb)));
        let inside = poly.inside;
        let (nv, nf) = (pairs.len(), seed.facets().len());
        for f in seed.facets() {
            if f[..3].iter().any(|&i| i as usize >= nv) || f[3..].iter().any(|&i| i as usize >= nf) {
                return Err(Broken::Surface);
            }
            let mut facet = poly.facet([f[0] as u32, f[1] as u32, f[2] as u32]);
            facet.adj = [f[3] as u32, f[4] as u32, f[5] as u32];
            if !facet.d.is_finite() || facet.n.dot(&(poly.verts[f[0] as usize].w - inside)) <= 0.0 {
                return Err(Broken::Surface);
            }
            poly.push(facet);
        }
        for f in 0..nf as u32 {
            let facet = poly.facets[f as usize];
            for k in 0..3 {
                if poly.edge_slot(facet.adj[k], facet.v[(k + 1) % 3], facet.v[k]).is_none() {
                    return Err(Broken::Surface);
                }
            }
        }
        Ok(poly)
    }

    fn facet(&self, v: [u32; 3]) -> Facet {
        let w = v.map(|i| self.verts[i as usize].w);
        let cross = (w[1] - w[0]).cross(&(w[2] - w[0]));
        let len = cross.norm();
        if !(len > 0.0 && len.is_finite()) {
            return Facet { v, adj: [NONE; 3], n: Vector3::zeros(), d: f64::INFINITY, alive: true };
        }
        let n = cross / len;
        let d = w.iter().map(|x| n.dot(x)).fold(f64::INFINITY, f64::min);
        Facet { v, adj: [NONE; 3], n, d, alive: true }
    }

    fn live(&self) -> impl Iterator<Item = u32> + '_ {
        (0..self.facets.len() as u32).filter(|&f| self.facets[f as usize].alive)
    }

    /// Height of `w` above facet `f`'s plane (degenerate facets: infinitely high, so that they are
    /// always replaced when reached).
    fn height(&self, f: u32, w: &Vector3<f64>) -> f64 {
        let facet = &self.facets[f as usize];
        if facet.d.is_infinite() {
            return f64::INFINITY;
        }
        facet.n.dot(w) - facet.d
    }

    /// Adds a facet (and, with a finite offset, queues it by offset).
    fn push(&mut self, facet: Facet) -> u32 {
        let id = self.facets.len() as u32;
        if facet.d.is_finite() {
            self.queue.push(Queued { d: facet.d, f: id });
        }
        self.facets.push(facet);
        id
    }

    /// The live facet of least offset (degenerate ones excluded): the queue's head once the
    /// facets removed since they were queued are dropped (each is dropped once).
    fn nearest(&mut self) -> Option<u32> {
        while let Some(q) = self.queue.peek() {
            if self.facets[q.f as usize].alive {
                return Some(q.f);
            }
            self.queue.pop();
        }
        None
    }

    /// Links every live facet to its neighbours by matching opposite edges (start tetrahedron).
    fn link_all(&mut self) -> Result<(), Broken> {
        let live: Vec<u32> = self.live().collect();
        for &f in &live {
            for k in 0..3 {
                let (u, v) = (self.facets[f as usize].v[k], self.facets[f as usize].v[(k + 1) % 3]);
                let g = live.iter().copied().find(|&g| g != f && self.edge_slot(g, v, u).is_some());
                self.facets[f as usize].adj[k] = g.ok_or(Broken::Surface)?;
            }
        }
        Ok(())
    }

    /// The slot `k` of facet `g` whose edge is `u -> v`.
    fn edge_slot(&self, g: u32, u: u32, v: u32) -> Option<usize> {
        let fv = self.facets[g as usize].v;
        (0..3).find(|&k| fv[k] == u && fv[(k + 1) % 3] == v)
    }

    /// Adds vertex `w` (already in `verts`), seen from facet `start`: removes the facets it lies
    /// above (a connected region from `start`) and fans new facets from its horizon to `w`.
    fn insert(&mut self, w: u32, start: u32, eps_vis: f64) -> Result<(), Broken> {
        let point = self.verts[w as usize].w;
        self.epoch += 1;
        self.mark.resize(self.facets.len(), 0);
        let epoch = self.epoch;
        let mut visible = std::mem::take(&mut self.visible);
        let mut horizon = std::mem::take(&mut self.horizon);
        visible.clear();
        horizon.clear();
        visible.push(start);
        self.mark[start as usize] = epoch;
        let mut i = 0;
        while i < visible.len() {
            let f = visible[i];
            i += 1;
            for k in 0..3 {
                let g = self.facets[f as usize].adj[k];
                if self.mark[g as usize] != epoch && self.height(g, &point) > eps_vis {
                    self.mark[g as usize] = epoch;
                    visible.push(g);
                }
            }
        }
        // Horizon edges, in the removed facets' orientation, with the facet kept beyond each.
        for &f in &visible {
            let facet = self.facets[f as usize];
            for k in 0..3 {
                let g = facet.adj[k];
                if self.mark[g as usize] != epoch {
                    horizon.push((facet.v[k], facet.v[(k + 1) % 3], g));
                }
            }
        }
        for &f in &visible {
            self.facets[f as usize].alive = false;
        }
        let result = self.fan(w, &horizon);
        self.visible = visible;
        self.horizon = horizon;
        result
    }

    /// Fans new facets from the horizon edges `(u, v, facet beyond)` to vertex `w`.
    fn fan(&mut self, w: u32, horizon: &[(u32, u32, u32)]) -> Result<(), Broken> {
        let first = self.facets.len() as u32;
        for &(u, v, beyond) in horizon {
            let mut facet = self.facet([u, v, w]);
            if facet.d.is_finite() && facet.n.dot(&(self.verts[u as usize].w - self.inside)) <= 0.0 {
                return Err(Broken::Surface);
            }
            let id = self.facets.len() as u32;
            facet.adj[0] = beyond;
            let slot = self.edge_slot(beyond, v, u).ok_or(Broken::Surface)?;
            self.facets[beyond as usize].adj[slot] = id;
            self.push(facet);
        }
        // Facet (u, v, w) meets the new facet starting at v across its edge v -> w.
        for (i, &(_, v, _)) in horizon.iter().enumerate() {
            let mut next = horizon.iter().enumerate().filter(|(_, &(u2, _, _))| u2 == v);
            let (Some((j, _)), None) = (next.next(), next.next()) else { return Err(Broken::Surface) };
            let (fi, fj) = (first + i as u32, first + j as u32);
            self.facets[fi as usize].adj[1] = fj;
            self.facets[fj as usize].adj[2] = fi;
        }
        Ok(())
    }

    /// The proven lower bound on the depth: `min d` over a closed surface whose every facet has
    /// `d > 0` (see the module notes); `None` when the surface fails either check.
    fn lower_bound(&self) -> Option<f64> {
        let mut lower = f64::INFINITY;
        for f in self.live() {
            let facet = &self.facets[f as usize];
            if !(facet.d.is_finite() && facet.d > 0.0) {
                return None;
            }
            for k in 0..3 {
                let g = facet.adj[k];
                let (u, v) = (facet.v[k], facet.v[(k + 1) % 3]);
                if g == NONE || !self.facets[g as usize].alive || self.edge_slot(g, v, u).is_none() {
                    return None;
                }
            }
            lower = lower.min(facet.d);
        }
        lower.is_finite().then_some(lower)
    }

    /// The facet containing the origin's foot `d · n` on the nearest facet `f`'s plane, with the
    /// foot's barycentric coordinates. The foot lies in `f` when the facet is alone in its plane;
    /// a face of `M` split into coplanar triangles can put it in a neighbour, reached by stepping
    /// across the edge of a negative coordinate while the foot stays within `tol` of the
    /// neighbour's plane. Bounded by the facet count; `None` when the walk leaves the plane.
    fn foot(&self, f: u32, tol: f64) -> Option<(u32, [f64; 3])> {
        let facet = &self.facets[f as usize];
        let q = facet.n * facet.d;
        let mut g = f;
        for _ in 0..self.facets.len() {
            let cur = &self.facets[g as usize];
            let w = cur.v.map(|i| self.verts[i as usize].w);
            let mut lambda = [0.0; 3];
            for (i, l) in lambda.iter_mut().enumerate() {
                *l = (w[(i + 1) % 3] - q).cross(&(w[(i + 2) % 3] - q)).dot(&cur.n);
            }
            let total: f64 = lambda.iter().sum();
            if !(total > 0.0 && total.is_finite()) {
                return None;
            }
            let worst = (0..3).min_by(|&i, &j| lambda[i].total_cmp(&lambda[j])).unwrap_or(0);
            // Rounding-level negative coordinates put the foot on an edge.
            if lambda[worst] >= -1e-12 * total {
                return Some((g, lambda.map(|l| l.max(0.0) / total)));
            }
            let next = cur.adj[(worst + 1) % 3];
            let nf = &self.facets[next as usize];
            if !nf.alive || !nf.d.is_finite() || (nf.n.dot(&q) - nf.d).abs() > tol {
                return None;
            }
            g = next;
        }
        None
    }

    /// What the next computation starts from: the whole surface when it fits a [`DepthSeed`],
    /// else the vertex pairs of the facets nearest the origin, nearest first.
    fn seed(&self) -> DepthSeed {
        let live: Vec<u32> = self.live().collect();
        if live.len() <= DEPTH_SEED_FACETS {
            if let Some(seed) = self.surface_seed(&live) {
                return seed;
            }
        }
        let mut near: Vec<(f64, u32)> =
            live.iter().map(|&f| (self.facets[f as usize].d, f)).filter(|(d, _)| d.is_finite()).collect();
        // Neighbouring facets share vertices: the nearest facets fill the seed.
        let keep = DEPTH_SEED_PAIRS.min(near.len());
        if keep < near.len() {
            near.select_nth_unstable_by(keep, |x, y| x.0.total_cmp(&y.0));
            near.truncate(keep);
        }
        near.sort_by(|x, y| x.0.total_cmp(&y.0));
        seed_from(near.iter().flat_map(|&(_, f)| self.facets[f as usize].v).map(|i| {
            let v = &self.verts[i as usize];
            (v.va, v.vb)
        }))
    }

    /// The live surface, renumbered compactly, when its vertices fit.
    fn surface_seed(&self, live: &[u32]) -> Option<DepthSeed> {
        const UNUSED: u16 = u16::MAX;
        let mut vmap = vec![UNUSED; self.verts.len()];
        let mut fmap = vec![UNUSED; self.facets.len()];
        let mut seed = DepthSeed::default();
        for (i, &f) in live.iter().enumerate() {
            fmap[f as usize] = i as u16;
        }
        for (i, &f) in live.iter().enumerate() {
            let facet = &self.facets[f as usize];
            let mut out = [0u8; 6];
            for k in 0..3 {
                let v = facet.v[k] as usize;
                if vmap[v] == UNUSED {
                    let n = seed.len as usize;
                    if n == DEPTH_SEED_PAIRS {
                        return None;
                    }
                    seed.pairs[n] = [self.verts[v].va, self.verts[v].vb];
                    seed.len += 1;
                    vmap[v] = n as u16;
                }
                out[k] = vmap[v] as u8;
                let adj = fmap[facet.adj[k] as usize];
                if adj == UNUSED {
                    return None;
                }
                out[3 + k] = adj as u8;
            }
            seed.facets[i] = out;
        }
        seed.num_facets = live.len() as u8;
        Some(seed)
    }
}

fn farthest(points: &[Vertex], key: impl Fn(&Vector3<f64>) -> f64) -> usize {
    let mut best = (0, f64::NEG_INFINITY);
    for (i, p) in points.iter().enumerate() {
        let k = key(&p.w);
        if k > best.1 {
            best = (i, k);
        }
    }
    best.0
}
