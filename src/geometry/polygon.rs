//! Exact distance between two convex polygons in 3D (the inner loop of QLDPA), the nearest point
//! of a convex polygon to a point, and closest points between two segments.
//!
//! # What is computed
//!
//! A *polygon* is a vertex loop with 1 vertex (a point), 2 (a segment) or `k >= 3` (a convex
//! polygon lying in its plane, within rounding, together with its interior). The distance is the
//! Euclidean distance between the two closed sets, with a nearest pair of points. "Exact" means
//! correct to floating-point rounding relative to the magnitude of the coordinates (`scale`, the
//! largest absolute coordinate); on randomized and near-degenerate tests (parallel faces at gaps
//! down to `1e-15`, tilts down to `1e-15`, offsets of `1e6`, slivers, duplicate and
//! near-duplicate vertices) the distance agrees with an independent reference to within about
//! `4 ε · scale`, and exact contacts come out at under `3 ε · scale`.
//!
//! # Why the enumeration is complete (disjoint polygons)
//!
//! Let `A`, `B` be disjoint and `(x*, y*)` a nearest pair, `v = y* - x*`. For a strictly convex norm
//! every nearest pair has the same difference `v`, so the nearest pairs are `(x, x + v)` with
//! `x ∈ A ∩ (B - v)`. If some nearest pair has `x` on the relative boundary of `A` or `y` on that of
//! `B`, a boundary point of one polygon is nearest to the other polygon. Otherwise both are
//! relative-interior points, so `v` is orthogonal to both planes: the planes are parallel and
//! `A ∩ (B - v)` is an intersection of two *coplanar* convex polygons, whose extreme points are
//! vertices of `A`, vertices of `B - v`, or crossings of an edge of `A` with an edge of `B - v`;
//! all of those are again boundary points. Hence `d(A, B) = min(d(∂A, B), d(A, ∂B))`. For one edge
//! `e` of `A` that does not meet `B`, the same argument one dimension lower gives
//! `d(e, B) = min(d(endpoints of e, B), d(e, ∂B))`. So for disjoint polygons it suffices to take the
//! minimum over the *members*
//! * each vertex of one polygon against the *interior* of the other (its orthogonal projection
//!   when that falls inside; when it falls outside, the vertex's nearest point is on an edge and
//!   the pair is covered by the next item),
//! * each edge of one polygon against each edge of the other (segment–segment).
//!
//! For *intersecting* polygons this enumeration is not complete (an edge of `A` can pierce the
//! interior of `B` with every vertex and edge pair far apart), hence the intersection test.
//!
//! # Intersection test
//!
//! Heights of `A`'s vertices above `B`'s plane are computed (and vice versa). If all are strictly
//! positive or all strictly negative, `A` misses `B`: exact signs, no tolerance, so a polygon
//! `1e-12` above another (or a vertex `1e-12` above a face) is never reported as touching and its
//! distance is returned accurately. Otherwise, if every vertex of one polygon lies within
//! `64 ε · scale` of the other's plane, the pair is *coplanar within rounding*: the polygons
//! intersect iff they overlap in the common plane, decided by the distance itself (the
//! enumeration is complete for coplanar polygons, overlapping or not) compared with
//! `2 · 64 ε · scale`. Otherwise each polygon crosses the other's plane transversally;
//! `A ∩ plane(B)` is the segment between the extreme crossing points of `A`'s edges (interpolated
//! at the sign changes of the heights, extremes taken along `n_A × n_B`), and the polygons
//! intersect iff one of those (at most four) endpoints lies inside the other polygon. Each such
//! endpoint is computed on an edge of its polygon and has height `O(ε · scale)` above the other
//! plane, so when the in-plane test accepts it, it *is* a common point to rounding, whatever the
//! conditioning of the intersection line: it is returned as the witness. O(k_A + k_B).
//!
//! Rounding can only make that test miss an intersection when a crossing point is misplaced
//! along its edge, which requires the edge to be nearly parallel to the other plane; the edge
//! then stays within `O(ε · scale)` of that plane over the misplacement, so the edge–edge member
//! found by the enumeration is at rounding-level distance (checked by the near-coplanar tests).
//! On the large-polygon path GJK may also detect the intersection first: a simplex enclosing the
//! origin gives barycentric weights with `Σλ a_i = Σλ b_i`, a common point, accepted when the two
//! sides agree within `64 ε · scale`.
//!
//! **Touching configurations** (shared edge, vertex on a face or an edge, crossing edges) are at
//! distance zero to rounding: they are returned either as `intersecting = true` with
//! `dist_sq = 0` and one common point (when one of the tests above finds a common point, or the
//! computed distance is exactly zero), or as `intersecting = false` with a rounding-level distance
//! (measured: below `3 ε · scale`). Points and segments have no plane (their `Plane` is
//! ignored): a segment against a polygon is tested by piercing as above; point–point,
//! point–segment and segment–segment pairs report `intersecting` iff the computed distance is
//! exactly zero.
//!
//! # Robustness choices
//!
//! * Heights are measured from a vertex of the polygon, `n · (p - o)`, not as `n · p - offset`,
//!   so their error scales with the polygons' size rather than with their distance from the
//!   origin (the caller's plane supplies the normal; its offset is not needed).
//! * Point-in-polygon tests drop the dominant normal axis and accept a point iff the edge cross
//!   products do not take both signs: independent of the orientation of the loop; zero-length
//!   edges are neutral, and so are edges of rounding length (near-duplicate vertices), whose
//!   direction is meaningless and could otherwise reject half the plane.
//! * [`segment_segment`] projects out one direction before solving (see there), which keeps its
//!   error at `O(ε · length)` for nearly parallel segments, and handles exactly parallel and
//!   zero-length segments by clamp-and-reproject. Distances are computed from local difference
//!   vectors, not from the absolute points.
//! * Certificates use the exact optimal direction when it is known (the face normal for a point
//!   against a face, the common normal `d1 × d2` for two edges meeting at interior points), since
//!   the direction of two nearly coincident points is inaccurate, and evaluate the support
//!   values relative to a local origin.
//! * No division is unguarded; every loop has a bounded trip count; there is no allocation.
//!
//! # Small loops (triangles, quads: up to [`SMALL_PAIRS`] edge pairs)
//!
//! The complete enumeration, made cheap by certificates: if one polygon lies strictly on one side
//! of the other's plane and its lowest vertex projects inside the other, that pair is optimal
//! (`d >= dist(A, plane(B)) = |h_min|`) and nothing else is done. Otherwise edge pairs are visited
//! from the support features along the centroid direction, each skipped when a lower bound
//! (distance to the other plane, separation along the current direction) reaches the best
//! distance; after every improvement the duality gap along the new direction is computed
//! (`k_A + k_B` dot products) and ends the search when within tolerance. The vertex–face members
//! come last, when the bounds are tight. Typically one `segment_segment` and one or two
//! point-in-polygon tests per call.
//!
//! # Large loops: GJK candidate, certificate, exact members, pruned enumeration
//!
//! 1. GJK on the Minkowski difference `B - A` (supports by hill climbing along the loops) gives a
//!    candidate pair of points of `A` and `B` (convex combinations of vertices); its simplex
//!    identifies the features, whose closest points are recomputed in closed form ("polish": GJK
//!    certifies distances, not the position of points along directions where the distance is
//!    flat).
//! 2. Weak duality gives, for any unit `u`, a lower bound valid for every pair:
//!    `|q - p| >= u·(q - p) >= min_B u·q - max_A u·p`. One exact O(k) scan along the candidate's
//!    direction; if the gap is within `4 ε · scale` and the separation positive, the polygons are
//!    disjoint and the candidate optimal: done (the common case; no heights pass is needed).
//! 3. Otherwise: the heights scans and the intersection test; then exact members: the lowest
//!    vertex of a one-sided polygon against the other (optimal when it projects inside), and the
//!    members at the two supports along `u` (vertex–face, edges around them), re-certified along
//!    their exact direction. This settles nearly parallel faces, where GJK stalls on a face–face
//!    pair whose optimum is an extreme vertex.
//! 4. Last resort: the enumeration, each member pruned by its own lower bound
//!    `D + slack_A(f) + slack_B(g)` (`slack_A(f) = max_A u·p - max_f u·p`) and its distance to the
//!    other plane, against the best distance minus the tolerance. With a good direction only the
//!    features at the support planes survive; with a bad one it degrades gracefully to the full
//!    brute force. Correctness never depends on GJK converging.
//!
//! Everything runs on the stack; there is no allocation.

// `!(x > t)` is used on purpose throughout: a NaN (which finite inputs do not produce, but
// garbage inputs might) then takes the conservative branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use nalgebra::{Point3, Vector3};

use super::polyhedron::Plane;

type P3 = Point3<f64>;
type V3 = Vector3<f64>;

const EPS: f64 = f64::EPSILON;
/// "Within rounding of the other plane" for the coplanar case, in units of `ε · scale`.
const COPLANAR_FACTOR: f64 = 64.0;
/// Accepted duality gap of a certified answer, in units of `ε · scale`.
const CERT_FACTOR: f64 = 4.0;
/// GJK's own stopping gap, in units of `ε · scale`. GJK only supplies a candidate (polished and
/// certified afterwards); iterating it to the certificate's precision wastes time in near-tie
/// directions (parallel faces), where its progress is pure rounding.
const GJK_FACTOR: f64 = 8.0;
/// Largest loop handled by the brute-force path (heights are kept in stack arrays of this size).
pub const SMALL_MAX: usize = 8;
/// Largest number of edge pairs handled by the brute-force path.
pub const SMALL_PAIRS: usize = 16;
/// GJK iteration cap; the certificate and pruned enumeration make the answer exact regardless.
const GJK_MAX_ITER: usize = 64;
/// Capacity of the stack buffer of surviving edges in the pruned enumeration (beyond it the
/// enumeration streams over all edges, still without allocating).
const SURVIVOR_CAP: usize = 64;
/// Edges shorter than this times the coordinates' magnitude are neutral in point-in-polygon tests.
const TINY_EDGE: f64 = 64.0 * EPS;
/// Below this squared length a segment is a point (only guards divisions; any larger value is
/// handled by the formulas).
const TINY: f64 = f64::MIN_POSITIVE;

/// Nearest pair between two convex polygons in a common frame.
#[derive(Clone, Copy, Debug)]
pub struct PolygonDistance {
    /// Squared distance; exactly `0.0` when they intersect.
    pub dist_sq: f64,
    /// Nearest point on A.
    pub point_a: Point3<f64>,
    /// Nearest point on B (`== point_a` when intersecting).
    pub point_b: Point3<f64>,
    /// The polygons cross or touch (share a point). See the module docs for touching cases.
    pub intersecting: bool,
}

impl PolygonDistance {
    /// A computed nearest pair; an exactly zero distance is reported as intersecting, at one
    /// common point (the two points then agree to rounding).
    #[inline]
    fn separated(point_a: P3, point_b: P3, dist_sq: f64) -> Self {
        if dist_sq == 0.0 {
            return Self::common(nalgebra::center(&point_a, &point_b));
        }
        PolygonDistance { dist_sq, point_a, point_b, intersecting: false }
    }
    #[inline]
    fn common(p: P3) -> Self {
        PolygonDistance { dist_sq: 0.0, point_a: p, point_b: p, intersecting: true }
    }
}

/// Counters for tests and tuning (which path ran, how much work the fallback did).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Stats {
    /// The GJK path ran (not the small-loop enumeration).
    pub large_path: bool,
    pub gjk_iters: u32,
    /// The pruned exact enumeration ran (no certificate was found).
    pub refine_ran: bool,
    /// Members it evaluated.
    pub refined_pairs: u32,
    /// The exact polishing of the GJK pair did not apply.
    pub polish_failed: bool,
    /// Large path: the stage that settled the query (1: certificate after GJK, 2: after the
    /// intersection test, 3: exact members, 4: pruned enumeration).
    pub stage: u8,
}

/// A polygon's plane as used here: unit normal, an anchor point (a vertex of the polygon), and
/// the coordinate axis dropped for 2D point-in-polygon tests (the dominant normal component, so
/// the projection never degenerates).
///
/// Heights are measured from the anchor, `n · (p - o)`, not as `n · p - offset`: the difference
/// of two nearby points is exact or nearly so, so the error of a height scales with the size of
/// the polygons rather than with the magnitude of their coordinates (at an offset of `1e6`,
/// `n · p - offset` cancels two numbers of size `1e6` and loses ~10 ε·1e6). The caller's plane
/// supplies the normal; its offset agrees with the vertices to rounding and is not needed.
#[derive(Clone, Copy, Debug)]
struct Face {
    n: V3,
    o: P3,
    drop: u8,
}

impl Face {
    #[inline(always)]
    fn height(&self, p: &P3) -> f64 {
        self.n.dot(&(p - self.o))
    }
}

/// The plane of a loop with `>= 3` vertices. The caller's normal is used when it is (close to)
/// unit; a non-unit normal is normalized; a zero or non-finite one is replaced by Newell's
/// normal of the loop. `None` for points, segments and loops without area.
fn face_of(poly: &[P3], plane: &Plane) -> Option<Face> {
    if poly.len() < 3 {
        return None;
    }
    let n2 = plane.normal.norm_squared();
    let n = if n2.is_finite() && (n2 - 1.0).abs() <= 1e-9 {
        plane.normal
    } else if n2.is_finite() && n2 > 1e-200 {
        plane.normal / n2.sqrt()
    } else {
        newell(poly)?
    };
    let (ax, ay, az) = (n.x.abs(), n.y.abs(), n.z.abs());
    let drop = if ax >= ay && ax >= az {
        0
    } else if ay >= az {
        1
    } else {
        2
    };
    Some(Face { n, o: poly[0], drop })
}

/// Newell's normal (relative to the first vertex, for accuracy far from the origin).
fn newell(poly: &[P3]) -> Option<V3> {
    let o = poly[0];
    let mut n = V3::zeros();
    let k = poly.len();
    for i in 0..k {
        let p = poly[i] - o;
        let q = poly[if i + 1 == k { 0 } else { i + 1 }] - o;
        n.x += (p.y - q.y) * (p.z + q.z);
        n.y += (p.z - q.z) * (p.x + q.x);
        n.z += (p.x - q.x) * (p.y + q.y);
    }
    let l = n.norm();
    if !(l > 0.0 && l.is_finite()) {
        return None;
    }
    Some(n / l)
}

/// `max` without NaN handling (a single `maxsd`; inputs are finite).
#[inline(always)]
fn fmax(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

#[inline(always)]
fn fmin(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// Largest absolute coordinate of a point.
#[inline(always)]
fn amax3(p: &P3) -> f64 {
    fmax(fmax(p.x.abs(), p.y.abs()), p.z.abs())
}

/// Largest absolute coordinate of a loop.
#[inline]
fn loop_mag(poly: &[P3]) -> f64 {
    let (mut m0, mut m1) = (0.0f64, 0.0f64);
    let mut it = poly.chunks_exact(2);
    for c in &mut it {
        m0 = fmax(m0, amax3(&c[0]));
        m1 = fmax(m1, amax3(&c[1]));
    }
    for p in it.remainder() {
        m0 = fmax(m0, amax3(p));
    }
    fmax(m0, m1)
}

#[inline(always)]
fn clamp01(x: f64) -> f64 {
    // NaN maps to 0.
    if x > 0.0 {
        if x < 1.0 {
            x
        } else {
            1.0
        }
    } else {
        0.0
    }
}

/// Number of edges of a loop: `k` for polygons, 1 for a segment, and one zero-length edge for a
/// point (so that point–edge pairs are handled by the segment–segment routine).
#[inline(always)]
fn edge_count(k: usize) -> usize {
    if k >= 3 {
        k
    } else {
        1
    }
}

#[inline(always)]
fn next(i: usize, k: usize) -> usize {
    if i + 1 >= k {
        0
    } else {
        i + 1
    }
}

/// Closest points between segments `[p0, p1]` and `[q0, q1]`:
/// `(s, t, p0 + s (p1 - p0), q0 + t (q1 - q0), squared distance)`, `s, t ∈ [0, 1]`.
///
/// Robustness: the unconstrained optimum of `s` is computed after projecting out the second
/// segment's direction (`u1 = P⊥ d1`, `ur = P⊥ (p0 - q0)`, `s* = -(ur·u1)/|u1|²`) instead of the
/// textbook `(bf - ce)/(ae - b²)`, whose cancellation error grows like `1/sin²α` for nearly
/// parallel segments. The remaining error in `s` lies along the flat valley of the distance
/// function and, with the clamping to `[0, 1]`, costs at most `O(ε · length)` in distance. Exactly
/// parallel segments (`|u1|` below `1e-15 |d1|`) take `s = 0`; the clamp-and-reproject steps
/// (`t` from `s`, then `s` from a clamped `t`) then return an exact nearest pair, including for
/// overlapping collinear segments. Zero-length segments are points; no division by zero occurs.
pub fn segment_segment(
    p0: &Point3<f64>,
    p1: &Point3<f64>,
    q0: &Point3<f64>,
    q1: &Point3<f64>,
) -> (f64, f64, Point3<f64>, Point3<f64>, f64) {
    seg_seg(p0, p1, q0, q1)
}

/// [`segment_segment`], always inlined (the hot loops).
#[inline(always)]
fn seg_seg(p0: &P3, p1: &P3, q0: &P3, q1: &P3) -> (f64, f64, P3, P3, f64) {
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    let f = d2.dot(&r);
    let (s, t);
    if !(a > TINY) {
        s = 0.0;
        t = if e > TINY { clamp01(f / e) } else { 0.0 };
    } else {
        let c = d1.dot(&r);
        if !(e > TINY) {
            t = 0.0;
            s = clamp01(-c / a);
        } else {
            let b = d1.dot(&d2);
            let u1 = d1 - d2 * (b / e);
            let uu = u1.norm_squared();
            let mut ss = if uu > a * 1e-30 {
                let ur = r - d2 * (f / e);
                clamp01(-ur.dot(&u1) / uu)
            } else {
                0.0
            };
            let mut tt = (b * ss + f) / e;
            if !(tt >= 0.0) {
                tt = 0.0;
                ss = clamp01(-c / a);
            } else if tt > 1.0 {
                tt = 1.0;
                ss = clamp01((b - c) / a);
            }
            s = ss;
            t = tt;
        }
    }
    let cp = p0 + d1 * s;
    let cq = q0 + d2 * t;
    // The squared distance from the local difference (error ~ε·length, not ε·|coordinates|).
    (s, t, cp, cq, (r + d1 * s - d2 * t).norm_squared())
}

/// Nearest point of segment `[a, b]` to `p`: `(t, point, squared distance)`.
#[inline]
fn point_segment(p: &P3, a: &P3, b: &P3) -> (f64, P3, f64) {
    let d = b - a;
    let w = p - a;
    let dd = d.norm_squared();
    let t = if dd > TINY { clamp01(w.dot(&d) / dd) } else { 0.0 };
    (t, a + d * t, (w - d * t).norm_squared())
}

/// Is `q` (a point in the polygon's plane, within rounding) inside the closed convex polygon?
/// 2D test after dropping the dominant normal axis. Orientation-agnostic: inside iff the edge
/// cross products do not take both signs (zero-length and rounding-length edges are neutral).
#[inline]
fn inside(poly: &[P3], drop: u8, q: &P3) -> bool {
    match drop {
        0 => inside_with(poly, q, |p| (p.y, p.z)),
        1 => inside_with(poly, q, |p| (p.x, p.z)),
        _ => inside_with(poly, q, |p| (p.x, p.y)),
    }
}

#[inline(always)]
fn inside_with(poly: &[P3], q: &P3, f: impl Fn(&P3) -> (f64, f64)) -> bool {
    let (qx, qy) = f(q);
    let Some(last) = poly.last() else { return false };
    let (mut px, mut py) = f(last);
    let mut pos = false;
    let mut neg = false;
    for v in poly {
        let (vx, vy) = f(v);
        let (ex, ey) = (vx - px, vy - py);
        // An edge shorter than rounding (a near-duplicate vertex, e.g. after a transform) has no
        // meaningful direction: its sign could reject half the plane. It is neutral, like an
        // exact duplicate; ignoring its constraint moves the boundary by a rounding amount.
        let tiny = TINY_EDGE * fmax(vx.abs(), vy.abs());
        if ex.abs() > tiny || ey.abs() > tiny {
            let c = ex * (qy - py) - ey * (qx - px);
            pos |= c > 0.0;
            neg |= c < 0.0;
            if pos && neg {
                return false;
            }
        }
        px = vx;
        py = vy;
    }
    if pos || neg {
        return true;
    }
    // Every cross product is zero: the loop has no area in this projection (invalid input); be
    // conservative and accept only points within its bounding box.
    let (mut lx, mut ly) = (f64::INFINITY, f64::INFINITY);
    let (mut hx, mut hy) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    for v in poly {
        let (vx, vy) = f(v);
        lx = lx.min(vx);
        ly = ly.min(vy);
        hx = hx.max(vx);
        hy = hy.max(vy);
    }
    qx >= lx && qx <= hx && qy >= ly && qy <= hy
}

/// Nearest point of `poly` (its plane given as `face`, `None` for points and segments) to `p`.
fn closest_on_poly(p: &P3, poly: &[P3], face: Option<&Face>) -> (P3, f64) {
    match poly.len() {
        0 => (*p, f64::INFINITY),
        1 => (poly[0], (p - poly[0]).norm_squared()),
        2 => {
            let (_, q, d2) = point_segment(p, &poly[0], &poly[1]);
            (q, d2)
        }
        k => {
            if let Some(f) = face {
                let h = f.height(p);
                let q = p - f.n * h;
                if inside(poly, f.drop, &q) {
                    return (q, h * h);
                }
            }
            // Outside (or no plane): the nearest point is on the boundary. Per edge, the foot is
            // an endpoint unless `p` lies in the edge's slab; only then is a division needed.
            let (mut bi, mut bt, mut bd2) = (0usize, 0.0f64, f64::INFINITY);
            let mut w0 = p - poly[0];
            for i in 0..k {
                let j = next(i, k);
                let w1 = p - poly[j];
                let e = poly[j] - poly[i];
                let (wd, ee) = (w0.dot(&e), e.norm_squared());
                let (t, d2) = if !(wd > 0.0) {
                    (0.0, w0.norm_squared())
                } else if wd >= ee {
                    (1.0, w1.norm_squared())
                } else {
                    let t = wd / ee;
                    (t, (w0 - e * t).norm_squared())
                };
                if d2 < bd2 {
                    (bi, bt, bd2) = (i, t, d2);
                }
                w0 = w1;
            }
            let (a, b) = (&poly[bi], &poly[next(bi, k)]);
            (a + (b - a) * bt, bd2)
        }
    }
}

/// Nearest point of the convex polygon (or segment / point, same conventions as
/// [`polygon_distance`]) to `p`, and the squared distance.
///
/// For a polygon: the orthogonal projection onto its plane when it falls inside (squared
/// distance = squared height), otherwise the nearest point of the boundary edges. O(k).
pub fn closest_point_on_polygon(p: &Point3<f64>, poly: &[Point3<f64>], plane: &Plane) -> (Point3<f64>, f64) {
    let face = face_of(poly, plane);
    closest_on_poly(p, poly, face.as_ref())
}

/// Best pair found so far.
#[derive(Clone, Copy, Debug)]
struct Best {
    d2: f64,
    pa: P3,
    pb: P3,
}

/// Unit direction from A to B for the duality certificate of the pair `(p, q)` found by
/// [`seg_seg`] on edges with directions `d1`, `d2` at parameters `(s, t)`.
///
/// Any unit `u` gives a valid lower bound `min_B u·q - max_A u·p`; what matters is that it be
/// the exact optimal direction. `(q - p) / |q - p|` carries the points' rounding `ε·|p|` divided
/// by the distance, which at small distances tilts `u` enough to spoil the certificate over the
/// polygons' extent. For two edges meeting at interior points the optimal direction is the
/// common normal `d1 × d2`, known to full relative accuracy whatever the distance.
#[inline(always)]
fn edge_pair_dir(p: &P3, q: &P3, d1: &V3, d2: &V3, s: f64, t: f64, dn: f64) -> V3 {
    let w = (q - p) * (1.0 / dn);
    if s > 0.0 && s < 1.0 && t > 0.0 && t < 1.0 {
        let n = d1.cross(d2);
        let nn = n.norm_squared();
        if nn > 1e-12 * d1.norm_squared() * d2.norm_squared() {
            let n = n * (1.0 / nn.sqrt());
            return if n.dot(&w) >= 0.0 { n } else { -n };
        }
    }
    w
}

/// Tolerances, all proportional to the magnitude of the coordinates.
#[derive(Clone, Copy, Debug)]
struct Tol {
    /// "Within rounding of the other plane" (coplanar case).
    coplanar: f64,
    /// Accepted duality gap.
    cert: f64,
    /// GJK's stopping gap.
    gjk: f64,
    /// Walking slack of the hill-climbing supports, per unit of direction length: covers
    /// rounding-level non-convexity of the loops (the hull builder's tolerance is `64 ε scale`).
    climb: f64,
}

impl Tol {
    fn new(scale: f64) -> Self {
        let scale = scale.max(TINY);
        Tol {
            coplanar: COPLANAR_FACTOR * EPS * scale,
            cert: CERT_FACTOR * EPS * scale,
            gjk: GJK_FACTOR * EPS * scale,
            climb: 64.0 * EPS * scale,
        }
    }
}

/// Nearest pair between two convex polygons in a common frame. See the module documentation for
/// the algorithm, its completeness and its robustness.
///
/// `a`, `b`: vertex loops (convex, counter-clockwise about their plane's normal; the orientation
/// is in fact not relied upon) with 1 vertex (a point), 2 (a segment) or >= 3 (a convex polygon
/// lying in `plane_*`, within rounding). For 1- or 2-vertex loops the plane has a zero normal and
/// is ignored. Empty loops give an infinite distance.
pub fn polygon_distance(a: &[Point3<f64>], plane_a: &Plane, b: &[Point3<f64>], plane_b: &Plane) -> PolygonDistance {
    let mut st = Stats::default();
    distance_impl(a, plane_a, b, plane_b, &mut st)
}

#[inline]
fn distance_impl(a: &[P3], plane_a: &Plane, b: &[P3], plane_b: &Plane, st: &mut Stats) -> PolygonDistance {
    let (ka, kb) = (a.len(), b.len());
    if ka == 0 || kb == 0 {
        let o = P3::origin();
        return PolygonDistance { dist_sq: f64::INFINITY, point_a: o, point_b: o, intersecting: false };
    }
    if ka == 1 {
        let (q, d2) = closest_on_poly(&a[0], b, face_of(b, plane_b).as_ref());
        return PolygonDistance::separated(a[0], q, d2);
    }
    if kb == 1 {
        let (q, d2) = closest_on_poly(&b[0], a, face_of(a, plane_a).as_ref());
        return PolygonDistance::separated(q, b[0], d2);
    }
    if ka == 2 && kb == 2 {
        let (_, _, pa, pb, d2) = segment_segment(&a[0], &a[1], &b[0], &b[1]);
        return PolygonDistance::separated(pa, pb, d2);
    }
    let fa = face_of(a, plane_a);
    let fb = face_of(b, plane_b);
    if ka <= SMALL_MAX && kb <= SMALL_MAX && edge_count(ka) * edge_count(kb) <= SMALL_PAIRS {
        small_impl(a, fa.as_ref(), b, fb.as_ref())
    } else {
        st.large_path = true;
        large_impl(a, fa.as_ref(), b, fb.as_ref(), st)
    }
}

/// Outcome of the intersection test.
struct Classified {
    /// A strictly on one side of B's plane (A cannot touch B).
    a_side: bool,
    b_side: bool,
    /// Every vertex of one loop within rounding of the other's plane, both straddling.
    coplanar: bool,
    /// A transversal crossing was found: the common point.
    common: Option<P3>,
}

/// One pass over a loop against the other loop's plane: heights (min, max; stored into `out`
/// when it is long enough), the largest absolute coordinate, and the two extreme points (along
/// `d`) of the loop's crossing with the plane: the ends of `A ∩ plane(B)`, each interpolated on
/// an edge at a sign change of the heights (or a vertex at height exactly 0).
#[derive(Clone, Copy)]
struct Scan {
    lo: f64,
    hi: f64,
    mag: f64,
    cross: Option<(P3, P3)>,
    /// Vertex of smallest `|h|` (the lowest, when the loop is on one side of the plane).
    low: usize,
}

#[inline]
fn scan(poly: &[P3], other: Option<&Face>, d: &V3, out: &mut [f64]) -> Scan {
    let Some(f) = other else {
        return Scan { lo: f64::INFINITY, hi: f64::NEG_INFINITY, mag: loop_mag(poly), cross: None, low: 0 };
    };
    let k = poly.len();
    let store = out.len() >= k;
    let mut mag: f64 = 0.0;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut ext: Option<(f64, P3, f64, P3)> = None;
    let mut add = |c: P3| {
        let t = d.dot(&c.coords);
        ext = Some(match ext {
            None => (t, c, t, c),
            Some((tl, cl, th, ch)) => {
                let (tl, cl) = if t < tl { (t, c) } else { (tl, cl) };
                let (th, ch) = if t > th { (t, c) } else { (th, ch) };
                (tl, cl, th, ch)
            }
        });
    };
    let h0 = f.height(&poly[0]);
    let mut hp = h0;
    let (mut low, mut lowh) = (0, f64::INFINITY);
    for i in 0..k {
        let p = &poly[i];
        mag = fmax(mag, amax3(p));
        let h = if i == 0 { h0 } else { f.height(p) };
        lo = fmin(lo, h);
        hi = fmax(hi, h);
        if h.abs() < lowh {
            lowh = h.abs();
            low = i;
        }
        if store {
            out[i] = h;
        }
        if h == 0.0 {
            add(*p);
        } else if i > 0 && ((hp < 0.0 && h > 0.0) || (hp > 0.0 && h < 0.0)) {
            // s ∈ [0, 1] exactly: |hp| <= |hp - h| in floating point for opposite signs.
            let q = &poly[i - 1];
            add(q + (p - q) * (hp / (hp - h)));
        }
        hp = h;
    }
    // Closing edge of a polygon.
    if k >= 3 && ((hp < 0.0 && h0 > 0.0) || (hp > 0.0 && h0 < 0.0)) {
        let (q, p) = (&poly[k - 1], &poly[0]);
        add(q + (p - q) * (hp / (hp - h0)));
    }
    Scan { lo, hi, mag, cross: ext.map(|(_, cl, _, ch)| (cl, ch)), low }
}

/// Direction along which the crossing points of the two loops are ordered: the line of the two
/// planes (any direction for a segment, whose crossing is a single point).
#[inline]
fn cross_dir(fa: Option<&Face>, fb: Option<&Face>) -> V3 {
    match (fa, fb) {
        (Some(x), Some(y)) => x.n.cross(&y.n),
        _ => V3::zeros(),
    }
}

/// The intersection test (see the module docs): sidedness, coplanarity within rounding, and the
/// transversal test of the (at most four) ends of `A ∩ plane(B)` and `B ∩ plane(A)` against the
/// other polygon.
fn classify(a: &[P3], fa: Option<&Face>, b: &[P3], fb: Option<&Face>, sa: &Scan, sb: &Scan, tol: &Tol) -> Classified {
    let a_side = fb.is_some() && (sa.lo > 0.0 || sa.hi < 0.0);
    let b_side = fa.is_some() && (sb.lo > 0.0 || sb.hi < 0.0);
    let may_cross = !a_side && !b_side;
    let coplanar = may_cross
        && ((fb.is_some() && sa.hi.max(-sa.lo) <= tol.coplanar) || (fa.is_some() && sb.hi.max(-sb.lo) <= tol.coplanar));
    let mut common = None;
    if may_cross && !coplanar {
        let test = |cross: Option<(P3, P3)>, other: &[P3], f: Option<&Face>| -> Option<P3> {
            let ((c0, c1), f) = (cross?, f?);
            if inside(other, f.drop, &c0) {
                return Some(c0);
            }
            (c1 != c0 && inside(other, f.drop, &c1)).then_some(c1)
        };
        common = test(sa.cross, b, fb).or_else(|| test(sb.cross, a, fa));
    }
    Classified { a_side, b_side, coplanar, common }
}

/// Final result from the best pair, applying the coplanar-overlap rule.
#[inline]
fn finish(best: &Best, coplanar: bool, tol: &Tol) -> PolygonDistance {
    if coplanar && best.d2 <= 4.0 * tol.coplanar * tol.coplanar {
        // Coplanar within rounding and overlapping within rounding.
        return PolygonDistance::common(nalgebra::center(&best.pa, &best.pb));
    }
    PolygonDistance::separated(best.pa, best.pb, best.d2)
}

/// Small loops: heights, intersection test, enumeration with early certificates.
fn small_impl(a: &[P3], fa: Option<&Face>, b: &[P3], fb: Option<&Face>) -> PolygonDistance {
    let mut ha = [0.0f64; SMALL_MAX];
    let mut hb = [0.0f64; SMALL_MAX];
    let d = cross_dir(fa, fb);
    let sa = scan(a, fb, &d, &mut ha);
    let sb = scan(b, fa, &d, &mut hb);
    let tol = Tol::new(sa.mag.max(sb.mag));
    let cl = classify(a, fa, b, fb, &sa, &sb, &tol);
    if let Some(c) = cl.common {
        return PolygonDistance::common(c);
    }
    let best = small_distance(a, fa, &ha, b, fb, &hb, &cl, &tol);
    finish(&best, cl.coplanar, &tol)
}

/// Lower bound on the distance from edge `(h0, h1)` (heights of its ends) to the other plane.
#[inline(always)]
fn edge_plane_lb(h0: f64, h1: f64) -> f64 {
    if h0 > 0.0 && h1 > 0.0 {
        h0.min(h1)
    } else if h0 < 0.0 && h1 < 0.0 {
        -(h0.max(h1))
    } else {
        0.0
    }
}

/// Index of the smallest `|h|`.
#[inline(always)]
fn argmin_abs(h: &[f64]) -> usize {
    let mut k = 0;
    for i in 1..h.len() {
        if h[i].abs() < h[k].abs() {
            k = i;
        }
    }
    k
}

/// Index of the vertex maximizing `dir · p` (full scan; small loops).
#[inline(always)]
fn argmax_dot(poly: &[P3], dir: &V3) -> usize {
    let (mut im, mut m) = (0, f64::NEG_INFINITY);
    for (i, p) in poly.iter().enumerate() {
        let v = dir.dot(&p.coords);
        if v > m {
            m = v;
            im = i;
        }
    }
    im
}

/// Projections of both loops on `u` (into `pa`, `pb`) with the support indices and values:
/// `(argmax_A, max_A, argmin_B, min_B)`.
#[inline(always)]
fn project_all(a: &[P3], b: &[P3], u: &V3, pa: &mut [f64], pb: &mut [f64]) -> (usize, f64, usize, f64) {
    let (mut im, mut am) = (0, f64::NEG_INFINITY);
    for (i, p) in a.iter().enumerate() {
        let v = u.dot(&p.coords);
        pa[i] = v;
        if v > am {
            am = v;
            im = i;
        }
    }
    let (mut jm, mut bm) = (0, f64::INFINITY);
    for (j, q) in b.iter().enumerate() {
        let v = u.dot(&q.coords);
        pb[j] = v;
        if v < bm {
            bm = v;
            jm = j;
        }
    }
    (im, am, jm, bm)
}

/// Complete enumeration for small loops (`ha[i]`: height of `a[i]` above `fb` when `fb` is
/// `Some`; `hb` likewise), made cheap by certificates and lower bounds:
/// * if A lies strictly on one side of B's plane and its lowest vertex projects inside B, that
///   pair is optimal (`d >= dist(A, plane B) = |h_min|`): no further work (same for B);
/// * edge pairs are visited first, starting from the edges at the supports along the centroid
///   direction (where the optimum usually is: vertex–vertex and vertex–edge optima are found by
///   the edge pairs too);
/// * after every improvement the duality gap along the new direction `u` is computed
///   (`k_A + k_B` dot products); a gap within tolerance ends the search;
/// * every member is skipped when a lower bound (distance to the other plane, or the separation
///   of the two features along the current `u`) reaches the best distance; the vertex–face
///   members (with their point-in-polygon tests) come last, when the bound is tight.
#[allow(clippy::too_many_arguments)]
fn small_distance(a: &[P3], fa: Option<&Face>, ha: &[f64], b: &[P3], fb: Option<&Face>, hb: &[f64], cl: &Classified, tol: &Tol) -> Best {
    let (ka, kb) = (a.len(), b.len());
    if let (true, Some(f)) = (cl.a_side, fb) {
        let i = argmin_abs(&ha[..ka]);
        let h = ha[i];
        let q = a[i] - f.n * h;
        if inside(b, f.drop, &q) {
            return Best { d2: h * h, pa: a[i], pb: q };
        }
    }
    if let (true, Some(f)) = (cl.b_side, fa) {
        let j = argmin_abs(&hb[..kb]);
        let h = hb[j];
        let p = b[j] - f.n * h;
        if inside(a, f.drop, &p) {
            return Best { d2: h * h, pa: p, pb: b[j] };
        }
    }
    let mut best = Best { d2: f64::INFINITY, pa: a[0], pb: b[0] };

    // Ordering: from the supports along the centroid direction (unnormalized: `ka kb (c_B - c_A)`;
    // its projections give no lower bound, so `pa`, `pb` start at +inf / -inf, making the bound
    // `min pb - max pa` -inf: no pruning by `u` before the first candidate is evaluated).
    let mut sa = V3::zeros();
    for p in a {
        sa += p.coords;
    }
    let mut sb = V3::zeros();
    for q in b {
        sb += q.coords;
    }
    let dir = sb * ka as f64 - sa * kb as f64;
    let mut pa = [f64::INFINITY; SMALL_MAX];
    let mut pb = [f64::NEG_INFINITY; SMALL_MAX];
    let (imax, jmin) = (argmax_dot(a, &dir), argmax_dot(b, &(-dir)));
    let (nea, neb) = (edge_count(ka), edge_count(kb));
    // Start with the edge ending at the support vertex, then the one leaving it, and so on.
    let i0 = if nea > 1 { if imax == 0 { nea - 1 } else { imax - 1 } } else { 0 };
    let j0 = if neb > 1 { if jmin == 0 { neb - 1 } else { jmin - 1 } } else { 0 };
    let (mut amax, mut bmin) = (f64::NEG_INFINITY, f64::INFINITY);
    for ii in 0..nea {
        let i = if i0 + ii >= nea { i0 + ii - nea } else { i0 + ii };
        let i1 = next(i, ka);
        let lba = if fb.is_some() { edge_plane_lb(ha[i], ha[i1]) } else { 0.0 };
        if lba * lba >= best.d2 {
            continue;
        }
        for jj in 0..neb {
            let j = if j0 + jj >= neb { j0 + jj - neb } else { j0 + jj };
            let j1 = next(j, kb);
            let lbb = if fa.is_some() { edge_plane_lb(hb[j], hb[j1]) } else { 0.0 };
            let lbu = fmin(pb[j], pb[j1]) - fmax(pa[i], pa[i1]);
            let lb = fmax(fmax(lba, lbb), lbu);
            if lb > 0.0 && lb * lb >= best.d2 {
                continue;
            }
            let (s, t, p, q, d2) = seg_seg(&a[i], &a[i1], &b[j], &b[j1]);
            if d2 < best.d2 {
                best = Best { d2, pa: p, pb: q };
                if d2 == 0.0 {
                    return best;
                }
                let dn = d2.sqrt();
                let u = edge_pair_dir(&p, &q, &(a[i1] - a[i]), &(b[j1] - b[j]), s, t, dn);
                (_, amax, _, bmin) = project_all(a, b, &u, &mut pa, &mut pb);
                if dn - (bmin - amax) <= tol.cert {
                    return best;
                }
            }
        }
    }
    // Vertex–face members, bounded by their height and their separation along the current u.
    if let Some(f) = fb {
        for i in 0..ka {
            let h = ha[i];
            let lb = fmax(h.abs(), bmin - pa[i]);
            if lb * lb < best.d2 {
                let q = a[i] - f.n * h;
                if inside(b, f.drop, &q) {
                    best = Best { d2: h * h, pa: a[i], pb: q };
                }
            }
        }
    }
    if let Some(f) = fa {
        for j in 0..kb {
            let h = hb[j];
            let lb = fmax(h.abs(), pb[j] - amax);
            if lb * lb < best.d2 {
                let p = b[j] - f.n * h;
                if inside(a, f.drop, &p) {
                    best = Best { d2: h * h, pa: p, pb: b[j] };
                }
            }
        }
    }
    best
}

/// Index and value of a vertex (nearly) maximizing `dir · p`, by hill climbing along the loop
/// from `start` in both directions. For a convex loop `dir · p` is unimodal along the loop, with
/// flat runs only at its extreme levels or at duplicate vertices. Steps that decrease by less
/// than `slack` are taken (so duplicates and rounding-level non-convexity do not stop the climb),
/// but a direction is abandoned after [`CLIMB_PATIENCE`] consecutive steps without a new best, so
/// a near-tie plateau (a loop almost orthogonal to `dir`) costs O(1) instead of a full walk. The
/// result is only used to drive GJK; certificates use exact full scans.
#[inline]
fn climb_max(poly: &[P3], dir: &V3, start: usize, slack: f64) -> (usize, f64) {
    let k = poly.len();
    let f = |i: usize| dir.dot(&poly[i].coords);
    let mut best = start;
    let mut bv = f(start);
    let mut visited = 1;
    for forward in [true, false] {
        let (mut i, mut fi) = (start, f(start));
        let mut idle = 0;
        while visited < k && idle < CLIMB_PATIENCE {
            let j = if forward { next(i, k) } else if i == 0 { k - 1 } else { i - 1 };
            let fj = f(j);
            if fj < fi - slack {
                break;
            }
            visited += 1;
            if fj > bv {
                best = j;
                bv = fj;
                idle = 0;
            } else {
                idle += 1;
            }
            i = j;
            fi = fj;
        }
    }
    (best, bv)
}

/// Consecutive non-improving steps after which a climb gives up a direction.
const CLIMB_PATIENCE: u32 = 3;

/// Indices of four vertices spread along a loop.
#[inline(always)]
fn sample_idx(k: usize) -> [usize; 4] {
    [0, k / 4, k / 2, (3 * k) / 4]
}

/// A point of the polygon near its middle, in O(1): the mean of four vertices spread along the
/// loop (a convex combination of vertices, hence a point of the polygon), and the largest
/// absolute coordinate among them (a lower bound on the loop's magnitude).
#[inline]
fn sample_point(poly: &[P3]) -> (P3, f64) {
    let mut s = V3::zeros();
    let mut m: f64 = 0.0;
    for i in sample_idx(poly.len()) {
        s += poly[i].coords;
        m = fmax(m, amax3(&poly[i]));
    }
    (P3::from(s * 0.25), m)
}

/// The sample vertex maximizing `dir · p`: a starting point for a climb within `k/8` steps or so
/// of the support.
#[inline]
fn sample_start(poly: &[P3], dir: &V3) -> usize {
    let mut best = 0;
    let mut bv = f64::NEG_INFINITY;
    for i in sample_idx(poly.len()) {
        let v = dir.dot(&poly[i].coords);
        if v > bv {
            bv = v;
            best = i;
        }
    }
    best
}

/// GJK simplex on `B - A`: points `w = b[ib] - a[ia]` with barycentric weights.
#[derive(Clone, Copy)]
struct Simplex {
    w: [V3; 4],
    ia: [u32; 4],
    ib: [u32; 4],
    lam: [f64; 4],
    n: usize,
}

impl Simplex {
    fn new() -> Self {
        Simplex { w: [V3::zeros(); 4], ia: [0; 4], ib: [0; 4], lam: [0.0; 4], n: 0 }
    }

    fn contains(&self, ia: usize, ib: usize) -> bool {
        (0..self.n).any(|k| self.ia[k] as usize == ia && self.ib[k] as usize == ib)
    }

    fn push(&mut self, w: V3, ia: usize, ib: usize) {
        let n = self.n;
        self.w[n] = w;
        self.ia[n] = ia as u32;
        self.ib[n] = ib as u32;
        self.n = n + 1;
    }

    /// Keeps the entries `idx` with weights `lam`, dropping zero weights.
    fn keep(&mut self, idx: &[usize], lam: &[f64]) {
        let old = *self;
        let mut n = 0;
        for (&k, &l) in idx.iter().zip(lam) {
            if l > 0.0 {
                self.w[n] = old.w[k];
                self.ia[n] = old.ia[k];
                self.ib[n] = old.ib[k];
                self.lam[n] = l;
                n += 1;
            }
        }
        if n == 0 {
            // Cannot happen (weights sum to 1); keep the first point to stay well defined.
            self.w[0] = old.w[idx[0]];
            self.ia[0] = old.ia[idx[0]];
            self.ib[0] = old.ib[idx[0]];
            self.lam[0] = 1.0;
            n = 1;
        }
        self.n = n;
    }

    /// Closest point of the simplex to the origin; reduces the simplex to the supporting subset.
    /// For a tetrahedron that encloses the origin, returns `None` and keeps all four points with
    /// the origin's barycentric weights (the caller verifies the resulting common point).
    fn solve(&mut self) -> Option<V3> {
        match self.n {
            1 => {
                self.lam[0] = 1.0;
                Some(self.w[0])
            }
            2 => {
                let (v, l) = seg_origin(&self.w[0], &self.w[1]);
                self.keep(&[0, 1], &l);
                Some(v)
            }
            3 => {
                let (v, l) = tri_origin(&self.w[0], &self.w[1], &self.w[2]);
                self.keep(&[0, 1, 2], &l);
                Some(v)
            }
            _ => {
                let [w0, w1, w2, w3] = self.w;
                let vol = (w1 - w0).dot(&(w2 - w0).cross(&(w3 - w0)));
                if vol != 0.0 {
                    let l = [
                        w1.dot(&w2.cross(&w3)) / vol,
                        -w0.dot(&w2.cross(&w3)) / vol,
                        w0.dot(&w1.cross(&w3)) / vol,
                        -w0.dot(&w1.cross(&w2)) / vol,
                    ];
                    let sum = l[0] + l[1] + l[2] + l[3];
                    if l.iter().all(|&x| x >= 0.0) && sum > 0.0 && sum.is_finite() {
                        // Normalized, so that Σλ a and Σλ b are exact convex combinations even
                        // when rounding (a nearly flat tetrahedron) spoils Σλ = 1.
                        self.lam = [l[0] / sum, l[1] / sum, l[2] / sum, l[3] / sum];
                        return None;
                    }
                }
                Some(self.solve_faces())
            }
        }
    }

    /// Closest point of a tetrahedron to an exterior origin: the best of its faces (also used
    /// for flat tetrahedra, where the enclosing test is meaningless).
    fn solve_faces(&mut self) -> V3 {
        const FACES: [[usize; 3]; 4] = [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]];
        let mut best = (V3::zeros(), [0.0; 3], 0usize, f64::INFINITY);
        for (fi, fc) in FACES.iter().enumerate() {
            let (v, l) = tri_origin(&self.w[fc[0]], &self.w[fc[1]], &self.w[fc[2]]);
            let vv = v.norm_squared();
            if vv < best.3 {
                best = (v, l, fi, vv);
            }
        }
        self.keep(&FACES[best.2], &best.1);
        best.0
    }

    fn points(&self, a: &[P3], b: &[P3]) -> (P3, P3) {
        let mut x = V3::zeros();
        let mut y = V3::zeros();
        for k in 0..self.n {
            x += a[self.ia[k] as usize].coords * self.lam[k];
            y += b[self.ib[k] as usize].coords * self.lam[k];
        }
        (P3::from(x), P3::from(y))
    }
}

/// Closest point of segment `[a, b]` to the origin and its barycentric weights.
#[inline]
fn seg_origin(a: &V3, b: &V3) -> (V3, [f64; 2]) {
    let d = b - a;
    let dd = d.norm_squared();
    let t = if dd > TINY { clamp01(-a.dot(&d) / dd) } else { 0.0 };
    (a + d * t, [1.0 - t, t])
}

/// Closest point of triangle `abc` to the origin and its barycentric weights (Voronoi-region
/// tests after Ericson, with every division guarded and a fallback to the best edge when the
/// face-region weights are not all positive, e.g. for a degenerate triangle).
fn tri_origin(a: &V3, b: &V3, c: &V3) -> (V3, [f64; 3]) {
    let ab = b - a;
    let ac = c - a;
    let d1 = -ab.dot(a);
    let d2 = -ac.dot(a);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (*a, [1.0, 0.0, 0.0]);
    }
    let d3 = -ab.dot(b);
    let d4 = -ac.dot(b);
    if d3 >= 0.0 && d4 <= d3 {
        return (*b, [0.0, 1.0, 0.0]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let den = d1 - d3;
        let t = if den > 0.0 { clamp01(d1 / den) } else { 0.0 };
        return (a + ab * t, [1.0 - t, t, 0.0]);
    }
    let d5 = -ab.dot(c);
    let d6 = -ac.dot(c);
    if d6 >= 0.0 && d5 <= d6 {
        return (*c, [0.0, 0.0, 1.0]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let den = d2 - d6;
        let t = if den > 0.0 { clamp01(d2 / den) } else { 0.0 };
        return (a + ac * t, [1.0 - t, 0.0, t]);
    }
    let va = d3 * d6 - d5 * d4;
    let e43 = d4 - d3;
    let e56 = d5 - d6;
    if va <= 0.0 && e43 >= 0.0 && e56 >= 0.0 {
        let den = e43 + e56;
        let t = if den > 0.0 { clamp01(e43 / den) } else { 0.0 };
        return (b + (c - b) * t, [0.0, 1.0 - t, t]);
    }
    if va > 0.0 && vb > 0.0 && vc > 0.0 {
        let den = va + vb + vc;
        let (la, lb, lc) = (va / den, vb / den, vc / den);
        return (a * la + b * lb + c * lc, [la, lb, lc]);
    }
    // Inconsistent region tests (degenerate triangle): best of the three edges.
    let (v1, l1) = seg_origin(a, b);
    let (v2, l2) = seg_origin(a, c);
    let (v3, l3) = seg_origin(b, c);
    let (n1, n2, n3) = (v1.norm_squared(), v2.norm_squared(), v3.norm_squared());
    if n1 <= n2 && n1 <= n3 {
        (v1, [l1[0], l1[1], 0.0])
    } else if n2 <= n3 {
        (v2, [l2[0], 0.0, l2[1]])
    } else {
        (v3, [0.0, l3[0], l3[1]])
    }
}

/// Result of the GJK stage.
struct GjkOut {
    best: Best,
    /// A common point, when the simplex enclosed the origin (verified to rounding).
    common: Option<P3>,
    /// The simplex that produced `best` (`None`: the starting pair).
    simplex: Option<Simplex>,
}

/// The duality certificate of a candidate pair along a unit direction `u`: exact supports by
/// full scans, in coordinates relative to the candidate's point on A (so that the support
/// values carry errors of order ε·size, not ε·|coordinates|).
#[derive(Clone, Copy, Debug)]
struct Cert {
    /// Local origin.
    o: P3,
    u: V3,
    /// `argmax_A u·(p - o)`, its value; `argmin_B u·(q - o)`, its value.
    ia: usize,
    amax: f64,
    ib: usize,
    bmin: f64,
    /// Duality gap `|candidate| - (bmin - amax)`: an upper bound on the candidate's excess.
    gap: f64,
}

impl Cert {
    fn new(a: &[P3], b: &[P3], best: &Best, u: V3) -> Cert {
        let o = best.pa;
        let scan_max = |poly: &[P3], u: &V3| -> (usize, f64) {
            let (mut i0, mut m0, mut i1, mut m1) = (0, f64::NEG_INFINITY, 0, f64::NEG_INFINITY);
            let mut k = 0;
            while k + 1 < poly.len() {
                let v0 = u.dot(&(poly[k] - o));
                let v1 = u.dot(&(poly[k + 1] - o));
                if v0 > m0 {
                    m0 = v0;
                    i0 = k;
                }
                if v1 > m1 {
                    m1 = v1;
                    i1 = k + 1;
                }
                k += 2;
            }
            if k < poly.len() {
                let v0 = u.dot(&(poly[k] - o));
                if v0 > m0 {
                    m0 = v0;
                    i0 = k;
                }
            }
            if m1 > m0 {
                (i1, m1)
            } else {
                (i0, m0)
            }
        };
        let (ia, amax) = scan_max(a, &u);
        let (ib, nbmin) = scan_max(b, &(-u));
        let bmin = -nbmin;
        Cert { o, u, ia, amax, ib, bmin, gap: best.d2.sqrt() - (bmin - amax) }
    }

    /// Separation along u: a lower bound on the distance (positive: disjoint).
    fn sep(&self) -> f64 {
        self.bmin - self.amax
    }
}

/// GJK on `B - A` from the pair `(ca, cb)`, with hill-climbing supports. The returned points are
/// exact points of `A` and `B` (convex combinations of their vertices), whatever the
/// convergence; it stops at a duality gap of [`GJK_FACTOR`] `ε · scale`, on a repeated
/// support, when rounding prevents progress, or after [`GJK_MAX_ITER`] iterations.
fn gjk(a: &[P3], b: &[P3], ca: P3, cb: P3, tol: &Tol, st: &mut Stats) -> GjkOut {
    let mut best = Best { d2: (cb - ca).norm_squared(), pa: ca, pb: cb };
    let mut best_s: Option<Simplex> = None;
    let mut v = cb - ca;
    let mut vv = best.d2;
    let mut s = Simplex::new();
    let (mut ia, mut ib) = (sample_start(a, &v), sample_start(b, &(-v)));
    let conv = tol.gjk;
    for _ in 0..GJK_MAX_ITER {
        if !(vv > conv * conv) {
            break;
        }
        st.gjk_iters += 1;
        let vn = vv.sqrt();
        let slack = tol.climb * vn;
        let (ia2, amax) = climb_max(a, &v, ia, slack);
        let (ib2, nbmin) = climb_max(b, &(-v), ib, slack);
        ia = ia2;
        ib = ib2;
        // Duality gap |v| - (min_B v·q - max_A v·p) / |v|.
        if vn - (-nbmin - amax) / vn <= conv {
            break;
        }
        if s.contains(ia, ib) {
            break;
        }
        let mut s2 = s;
        s2.push(b[ib] - a[ia], ia, ib);
        let v2 = match s2.solve() {
            Some(v2) => v2,
            None => {
                // The origin is inside the tetrahedron: Σλ a = Σλ b is a common point.
                let (x, y) = s2.points(a, b);
                if (y - x).norm() <= tol.coplanar {
                    return GjkOut { best, common: Some(nalgebra::center(&x, &y)), simplex: best_s };
                }
                s2.solve_faces()
            }
        };
        let vv2 = v2.norm_squared();
        if !(vv2 < vv) && s.n > 0 {
            break; // no progress (rounding): the previous simplex is the best
        }
        s = s2;
        v = v2;
        vv = vv2;
        if vv < best.d2 {
            let (x, y) = s.points(a, b);
            best = Best { d2: (y - x).norm_squared(), pa: x, pb: y };
            best_s = Some(s);
        }
    }
    GjkOut { best, common: None, simplex: best_s }
}

/// A feature of a loop, as identified from the vertex indices of a GJK simplex.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Feat {
    Vertex(usize),
    Edge(usize, usize),
    /// Three distinct vertices, or two that are not adjacent: a point of the interior.
    Face,
}

/// The feature spanned by the distinct indices `idx` (also returns them, for the inside hint).
fn feature(idx: &[u32], k: usize) -> (Feat, [usize; 3], usize) {
    let mut d = [0usize; 3];
    let mut n = 0;
    for &i in idx {
        let i = i as usize;
        if !d[..n].contains(&i) && n < 3 {
            d[n] = i;
            n += 1;
        }
    }
    let f = match n {
        1 => Feat::Vertex(d[0]),
        2 => {
            let (i, j) = (d[0].min(d[1]), d[0].max(d[1]));
            if j == i + 1 {
                Feat::Edge(i, j)
            } else if i == 0 && j + 1 == k {
                Feat::Edge(j, i)
            } else {
                Feat::Face
            }
        }
        _ => Feat::Face,
    };
    (f, d, n)
}

/// Is `q` inside the polygon? First tries the triangle of three of its vertices (`hint`, a
/// subset of the polygon, hence sufficient), then the full O(k) test.
#[inline]
fn inside_hinted(poly: &[P3], f: &Face, hint: &[usize; 3], nh: usize, q: &P3) -> bool {
    if nh == 3 {
        let tri = [poly[hint[0]], poly[hint[1]], poly[hint[2]]];
        if inside(&tri, f.drop, q) {
            return true;
        }
    }
    inside(poly, f.drop, q)
}

/// Exact closest points of the feature pair behind the GJK candidate.
///
/// GJK certifies the *distance* to rounding, but along directions in which the distance is flat
/// (second order: the lateral position of the foot of a vertex on a face, the parameters of two
/// crossing edges) its points can be off by `sqrt(tol · d)`. Recomputing the pair in closed form
/// for the identified features (vertex–vertex, vertex–edge, edge–edge, or the orthogonal
/// projection onto a face when it falls inside) restores accurate points; the result is never
/// farther than the candidate (up to rounding), since the candidate's points lie on those
/// features.
fn polish(a: &[P3], fa: Option<&Face>, b: &[P3], fb: Option<&Face>, s: Option<&Simplex>, cand: &Best) -> Option<(Best, Option<V3>)> {
    let ((xa, hia, nha), (xb, hib, nhb)) = match s {
        Some(s) => (feature(&s.ia[..s.n], a.len()), feature(&s.ib[..s.n], b.len())),
        None => ((Feat::Face, [0; 3], 0), (Feat::Face, [0; 3], 0)),
    };
    let edge_pts = |poly: &[P3], f: Feat| match f {
        Feat::Vertex(i) => Some((poly[i], poly[i])),
        Feat::Edge(i, j) => Some((poly[i], poly[j])),
        Feat::Face => None,
    };
    if let (Some((p0, p1)), Some((q0, q1))) = (edge_pts(a, xa), edge_pts(b, xb)) {
        let (s, t, pa, pb, d2) = seg_seg(&p0, &p1, &q0, &q1);
        let dn = d2.sqrt();
        let u = (dn > 0.0).then(|| edge_pair_dir(&pa, &pb, &(p1 - p0), &(q1 - q0), s, t, dn));
        return Some((Best { d2, pa, pb }, u));
    }
    if xb == Feat::Face {
        if let Some(f) = fb {
            let h = f.height(&cand.pa);
            let q = cand.pa - f.n * h;
            if inside_hinted(b, f, &hib, nhb, &q) {
                // q - pa = -h n: the exact direction is the face normal.
                let u = if h > 0.0 { -f.n } else { f.n };
                return Some((Best { d2: h * h, pa: cand.pa, pb: q }, Some(u)));
            }
            if let Feat::Vertex(i) = xa {
                let (q, d2) = closest_on_poly(&a[i], b, Some(f));
                return Some((Best { d2, pa: a[i], pb: q }, None));
            }
        }
    }
    if xa == Feat::Face {
        if let Some(f) = fa {
            let h = f.height(&cand.pb);
            let p = cand.pb - f.n * h;
            if inside_hinted(a, f, &hia, nha, &p) {
                // pb - p = h n.
                let u = if h > 0.0 { f.n } else { -f.n };
                return Some((Best { d2: h * h, pa: p, pb: cand.pb }, Some(u)));
            }
            if let Feat::Vertex(j) = xb {
                let (p, d2) = closest_on_poly(&b[j], a, Some(f));
                return Some((Best { d2, pa: p, pb: b[j] }, None));
            }
        }
    }
    None
}

/// Large loops: GJK candidate, polish, duality certificate; the intersection test only when the
/// certificate does not already prove separation; exact members at the supports and at the
/// lowest vertices when it fails; the pruned exact enumeration as the last resort.
///
/// The magnitude of the coordinates (which sets the tolerances) is first bounded from below by
/// a few vertices: a smaller tolerance only makes the certificate stricter, so the full O(k)
/// magnitude pass is deferred to the heights scans, which are needed only when that check fails
/// or the intersection test must run.
fn large_impl(a: &[P3], fa: Option<&Face>, b: &[P3], fb: Option<&Face>, st: &mut Stats) -> PolygonDistance {
    let (xa, ma) = sample_point(a);
    let (xb, mb) = sample_point(b);
    let mut tol = Tol::new(ma.max(mb));
    let g = gjk(a, b, xa, xb, &tol, st);
    if let Some(c) = g.common {
        return PolygonDistance::common(c);
    }
    let mut best = g.best;
    let mut u_exact = None;
    match polish(a, fa, b, fb, g.simplex.as_ref(), &g.best) {
        // Accept the exact pair unless rounding made it farther than the candidate by more
        // than the tolerance (it cannot be farther in exact arithmetic).
        Some((p, u)) if p.d2.sqrt() <= g.best.d2.sqrt() + tol.cert => {
            best = p;
            u_exact = u;
        }
        _ => st.polish_failed = true,
    }
    let dir = |best: &Best, u: Option<V3>| u.unwrap_or_else(|| (best.pb - best.pa) / best.d2.sqrt());
    let touching = |best: &Best, tol: &Tol| !(best.d2.sqrt() > tol.cert);

    // Stage 1: the certificate along the candidate's direction (one exact scan).
    let mut cert = None;
    if !touching(&best, &tol) {
        let c = Cert::new(a, b, &best, dir(&best, u_exact));
        st.stage = 1;
        if c.gap <= tol.cert && c.sep() > 0.0 {
            // Weak duality: every pair is at least `sep > 0` apart along u and `best` achieves
            // it within tolerance: the polygons are disjoint and no intersection test is needed.
            return PolygonDistance::separated(best.pa, best.pb, best.d2);
        }
        cert = Some(c);
    }

    // Stage 2: exact scale, heights, intersection test.
    let d = cross_dir(fa, fb);
    let sa = scan(a, fb, &d, &mut []);
    let sb = scan(b, fa, &d, &mut []);
    tol = Tol::new(sa.mag.max(sb.mag));
    let cl = classify(a, fa, b, fb, &sa, &sb, &tol);
    if let Some(c) = cl.common {
        return PolygonDistance::common(c);
    }
    let mut certified = touching(&best, &tol) || cert.is_some_and(|c| c.gap <= tol.cert);
    st.stage = 2;
    if !certified {
        st.stage = 3;
    }

    // Stage 3: exact members. A loop strictly on one side of the other's plane whose lowest
    // vertex projects inside the other polygon gives the optimum outright (d >= |h_min|).
    if !certified {
        for a_to_b in [true, false] {
            let (side, s, poly, f, other) = if a_to_b { (cl.a_side, &sa, a, fb, b) } else { (cl.b_side, &sb, b, fa, a) };
            if let (true, Some(f)) = (side, f) {
                let p = poly[s.low];
                let h = f.height(&p);
                let q = p - f.n * h;
                if inside(other, f.drop, &q) {
                    if h * h <= best.d2 {
                        best = if a_to_b { Best { d2: h * h, pa: p, pb: q } } else { Best { d2: h * h, pa: q, pb: p } };
                    }
                    certified = true;
                    break;
                }
            }
        }
    }
    // Otherwise: the members at the supports along u, re-certified along their exact direction.
    let mut round = 0;
    while !certified && round < CERT_ROUNDS {
        round += 1;
        let Some(c) = cert else { break };
        match support_members(a, fa, c.ia, b, fb, c.ib, &best) {
            Some((p, v)) => {
                best = p;
                if touching(&best, &tol) {
                    certified = true;
                    break;
                }
                let c = Cert::new(a, b, &best, if v == V3::zeros() { dir(&best, None) } else { v });
                certified = c.gap <= tol.cert;
                cert = Some(c);
            }
            None => break,
        }
    }
    if !certified {
        if let Some(c) = cert {
            st.stage = 4;
            st.refine_ran = true;
            refine(a, fa, b, fb, &c, &mut best, &tol, st);
        }
    }
    finish(&best, cl.coplanar, &tol)
}

/// Rounds of [`support_members`] before falling back to the pruned enumeration.
const CERT_ROUNDS: usize = 2;

/// The exact members at the support vertices `ia` (of A along u) and `ib` (of B along -u): each
/// vertex against the other polygon's interior, and the edges around `ia` against the edges
/// around `ib`. Returns the best pair if it beats `best`, with its exact direction.
fn support_members(a: &[P3], fa: Option<&Face>, ia: usize, b: &[P3], fb: Option<&Face>, ib: usize, best: &Best) -> Option<(Best, V3)> {
    let mut out: Option<(Best, V3)> = None;
    let mut bd2 = best.d2;
    if let Some(f) = fb {
        let h = f.height(&a[ia]);
        if h * h < bd2 {
            let q = a[ia] - f.n * h;
            if inside(b, f.drop, &q) {
                bd2 = h * h;
                out = Some((Best { d2: bd2, pa: a[ia], pb: q }, if h > 0.0 { -f.n } else { f.n }));
            }
        }
    }
    if let Some(f) = fa {
        let h = f.height(&b[ib]);
        if h * h < bd2 {
            let p = b[ib] - f.n * h;
            if inside(a, f.drop, &p) {
                bd2 = h * h;
                out = Some((Best { d2: bd2, pa: p, pb: b[ib] }, if h > 0.0 { f.n } else { -f.n }));
            }
        }
    }
    let (ka, kb) = (a.len(), b.len());
    let ea = [if ia == 0 { edge_count(ka) - 1 } else { ia - 1 }, ia.min(edge_count(ka) - 1)];
    let eb = [if ib == 0 { edge_count(kb) - 1 } else { ib - 1 }, ib.min(edge_count(kb) - 1)];
    for &i in &ea {
        for &j in &eb {
            let (i1, j1) = (next(i, ka), next(j, kb));
            let (s, t, p, q, d2) = seg_seg(&a[i], &a[i1], &b[j], &b[j1]);
            if d2 < bd2 {
                bd2 = d2;
                let u = if d2 > 0.0 { edge_pair_dir(&p, &q, &(a[i1] - a[i]), &(b[j1] - b[j]), s, t, d2.sqrt()) } else { V3::zeros() };
                out = Some((Best { d2, pa: p, pb: q }, u));
            }
        }
    }
    out
}

/// The complete enumeration, each member pruned by its lower bound
/// `max(D + slack_A + slack_B, distance to the other plane)` against `best - tol.cert`.
/// Support values are relative to the certificate's local origin.
#[allow(clippy::too_many_arguments)]
fn refine(a: &[P3], fa: Option<&Face>, b: &[P3], fb: Option<&Face>, c: &Cert, best: &mut Best, tol: &Tol, st: &mut Stats) {
    let (ka, kb) = (a.len(), b.len());
    let (u, o, amax, bmin) = (&c.u, c.o, c.amax, c.bmin);
    let pu = |p: &P3| u.dot(&(p - o));
    let dsep = bmin - amax;
    // Members whose lower bound reaches `cut` cannot improve the best by more than tol.cert.
    let mut cut = best.d2.sqrt() - tol.cert;
    // Slack budget: sa + sb < cut - dsep.
    let mut budget = cut - dsep;
    if !(budget > 0.0) {
        return;
    }
    let hgt = |f: Option<&Face>, p: &P3| f.map_or(0.0, |f| f.height(p));

    // Surviving edges of B: (index, slack, distance to A's plane).
    let mut sv: [(u32, f64, f64); SURVIVOR_CAP] = [(0, 0.0, 0.0); SURVIVOR_CAP];
    let mut nsv = 0usize;
    let mut overflow = false;
    let neb = edge_count(kb);
    for j in 0..neb {
        let j1 = next(j, kb);
        let sb = fmin(pu(&b[j]), pu(&b[j1])) - bmin;
        if sb < budget {
            if nsv < SURVIVOR_CAP {
                let lbb = if fa.is_some() { edge_plane_lb(hgt(fa, &b[j]), hgt(fa, &b[j1])) } else { 0.0 };
                sv[nsv] = (j as u32, sb, lbb);
                nsv += 1;
            } else {
                overflow = true;
            }
        }
    }

    let mut try_pair = |i: usize, i1: usize, j: usize, j1: usize, lb: f64, best: &mut Best, cut: &mut f64, budget: &mut f64| {
        if lb > 0.0 && lb >= *cut {
            return;
        }
        st.refined_pairs += 1;
        let (_, _, pa, pb, d2) = seg_seg(&a[i], &a[i1], &b[j], &b[j1]);
        if d2 < best.d2 {
            *best = Best { d2, pa, pb };
            *cut = d2.sqrt() - tol.cert;
            *budget = *cut - dsep;
        }
    };

    for i in 0..edge_count(ka) {
        let i1 = next(i, ka);
        let sa = amax - fmax(pu(&a[i]), pu(&a[i1]));
        if !(sa < budget) {
            continue;
        }
        let lba = if fb.is_some() { edge_plane_lb(hgt(fb, &a[i]), hgt(fb, &a[i1])) } else { 0.0 };
        if lba > 0.0 && lba >= cut {
            continue;
        }
        if overflow {
            for j in 0..neb {
                let j1 = next(j, kb);
                let sb = fmin(pu(&b[j]), pu(&b[j1])) - bmin;
                if sa + sb >= budget {
                    continue;
                }
                let lbb = if fa.is_some() { edge_plane_lb(hgt(fa, &b[j]), hgt(fa, &b[j1])) } else { 0.0 };
                let lb = (dsep + sa + sb).max(lba).max(lbb);
                try_pair(i, i1, j, j1, lb, best, &mut cut, &mut budget);
            }
        } else {
            for &(j, sb, lbb) in &sv[..nsv] {
                if sa + sb >= budget {
                    continue;
                }
                let j = j as usize;
                let lb = (dsep + sa + sb).max(lba).max(lbb);
                try_pair(i, i1, j, next(j, kb), lb, best, &mut cut, &mut budget);
            }
        }
    }
    // Vertices against the other polygon's interior.
    if let Some(f) = fb {
        for p in a {
            let sa = amax - pu(p);
            if !(sa < budget) {
                continue;
            }
            let h = f.height(p);
            let lb = (dsep + sa).max(h.abs());
            if lb >= cut {
                continue;
            }
            st.refined_pairs += 1;
            let q = p - f.n * h;
            if h * h < best.d2 && inside(b, f.drop, &q) {
                *best = Best { d2: h * h, pa: *p, pb: q };
                cut = h.abs() - tol.cert;
                budget = cut - dsep;
            }
        }
    }
    if let Some(f) = fa {
        for q in b {
            let sb = pu(q) - bmin;
            if !(sb < budget) {
                continue;
            }
            let h = f.height(q);
            let lb = (dsep + sb).max(h.abs());
            if lb >= cut {
                continue;
            }
            st.refined_pairs += 1;
            let p = q - f.n * h;
            if h * h < best.d2 && inside(a, f.drop, &p) {
                *best = Best { d2: h * h, pa: p, pb: *q };
                cut = h.abs() - tol.cert;
                budget = cut - dsep;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    //! Exactness is checked against an independent reference (`reference` below: fan
    //! triangulation, barycentric point–triangle, textbook Cramer segment–segment plus endpoint
    //! candidates, and an explicit edge-pierces-polygon test) and, independently of any
    //! reference, by the optimality (duality / KKT) certificate: with `u = (b - a)/|b - a|`,
    //! `max_A u·x <= u·a + tol` and `min_B u·x >= u·b - tol`.
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    type Poly = (Vec<P3>, Plane);

    fn no_plane() -> Plane {
        Plane { normal: V3::zeros(), offset: 0.0 }
    }

    fn p3(x: f64, y: f64, z: f64) -> P3 {
        P3::new(x, y, z)
    }

    /// Polygon from 2D coordinates in the frame (origin, e1, e2); CCW about e1 × e2.
    fn poly_in_frame(o: &P3, e1: &V3, e2: &V3, pts2: &[(f64, f64)]) -> Poly {
        let v: Vec<P3> = pts2.iter().map(|&(x, y)| o + e1 * x + e2 * y).collect();
        let n = e1.cross(e2).normalize();
        let plane = if v.len() >= 3 { Plane { normal: n, offset: n.dot(&o.coords) } } else { no_plane() };
        (v, plane)
    }

    fn square_z(z: f64, half: f64, cx: f64, cy: f64) -> Poly {
        let v = vec![p3(cx - half, cy - half, z), p3(cx + half, cy - half, z), p3(cx + half, cy + half, z), p3(cx - half, cy + half, z)];
        (v, Plane { normal: V3::z(), offset: z })
    }

    fn regular_z(k: usize, z: f64, r: f64, phase: f64, c: (f64, f64)) -> Poly {
        let v = (0..k)
            .map(|i| {
                let t = phase + std::f64::consts::TAU * i as f64 / k as f64;
                p3(c.0 + r * t.cos(), c.1 + r * t.sin(), z)
            })
            .collect();
        (v, Plane { normal: V3::z(), offset: z })
    }

    fn random_unit(rng: &mut ChaCha8Rng) -> V3 {
        loop {
            let v = V3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            let n = v.norm();
            if n > 0.1 && n <= 1.0 {
                return v / n;
            }
        }
    }

    fn random_frame(rng: &mut ChaCha8Rng) -> (V3, V3, V3) {
        let n = random_unit(rng);
        let t = if n.x.abs() < 0.9 { V3::x() } else { V3::y() };
        let e1 = n.cross(&t).normalize();
        let e2 = n.cross(&e1);
        (e1, e2, n)
    }

    /// Random convex polygon: `k` sorted angles on a random ellipse, in a random plane.
    fn random_polygon(rng: &mut ChaCha8Rng, k: usize, center: &P3, size: f64) -> Poly {
        let (e1, e2, _) = random_frame(rng);
        let rx = size * rng.random_range(0.2..1.0);
        let ry = size * rng.random_range(0.2..1.0);
        let mut ang: Vec<f64> = (0..k).map(|_| rng.random_range(0.0..std::f64::consts::TAU)).collect();
        ang.sort_by(f64::total_cmp);
        let pts: Vec<(f64, f64)> = ang.iter().map(|t| (rx * t.cos(), ry * t.sin())).collect();
        if k >= 3 {
            poly_in_frame(center, &e1, &e2, &pts)
        } else {
            (pts.iter().map(|&(x, y)| center + e1 * x + e2 * y).collect(), no_plane())
        }
    }

    fn rotate(poly: &Poly, rot: &nalgebra::Rotation3<f64>, shift: &V3) -> Poly {
        let v: Vec<P3> = poly.0.iter().map(|p| P3::from(rot * p.coords + shift)).collect();
        let n = rot * poly.1.normal;
        let plane = if v.len() >= 3 { Plane { normal: n, offset: poly.1.offset + n.dot(shift) } } else { no_plane() };
        (v, plane)
    }

    fn scale_of(a: &[P3], b: &[P3]) -> f64 {
        a.iter().chain(b).map(|p| p.coords.amax()).fold(0.0, f64::max)
    }

    /// Independent reference implementation, plain and slow.
    mod reference {
        use super::*;

        pub fn point_segment(p: &P3, a: &P3, b: &P3) -> (P3, f64) {
            let ab = b - a;
            let l2 = ab.dot(&ab);
            if l2 == 0.0 {
                return (*a, (p - a).norm_squared());
            }
            let t = ((p - a).dot(&ab) / l2).clamp(0.0, 1.0);
            let q = a + ab * t;
            (q, (p - q).norm_squared())
        }

        /// Point–polygon: projection along the caller's plane normal (a sliver's own normal is
        /// ill-conditioned), measured from the mean vertex; inside test by 3D triple products;
        /// else the nearest boundary point.
        pub fn point_polygon(p: &P3, poly: &Poly) -> (P3, f64) {
            let (poly, plane) = (&poly.0[..], &poly.1);
            match poly.len() {
                1 => (poly[0], (p - poly[0]).norm_squared()),
                2 => point_segment(p, &poly[0], &poly[1]),
                k => {
                    let n = plane.normal;
                    if n.norm_squared() > 0.5 {
                        let c = poly.iter().fold(V3::zeros(), |s, v| s + v.coords) / k as f64;
                        let q = p - n * (p.coords - c).dot(&n);
                        // Edges of rounding length (near-duplicate vertices) have no direction.
                        let scale = poly.iter().map(|v| v.coords.amax()).fold(0.0, f64::max);
                        let inside = (0..k).all(|i| {
                            let e = poly[(i + 1) % k] - poly[i];
                            e.norm() <= 256.0 * EPS * scale || e.cross(&(q - poly[i])).dot(&n) >= 0.0
                        });
                        if inside {
                            return (q, (p - q).norm_squared());
                        }
                    }
                    let mut best = (poly[0], f64::INFINITY);
                    for i in 0..k {
                        let r = point_segment(p, &poly[i], &poly[(i + 1) % k]);
                        if r.1 < best.1 {
                            best = r;
                        }
                    }
                    best
                }
            }
        }

        /// Segment–segment: four endpoint candidates plus the interior critical point from the
        /// textbook 2x2 system (Cramer), when it lies inside the unit square.
        pub fn seg_seg(p0: &P3, p1: &P3, q0: &P3, q1: &P3) -> (P3, P3, f64) {
            let mut best = {
                let (q, d2) = point_segment(p0, q0, q1);
                (*p0, q, d2)
            };
            let mut consider = |pa: P3, pb: P3| {
                let d2 = (pa - pb).norm_squared();
                if d2 < best.2 {
                    best = (pa, pb, d2);
                }
            };
            let (q, _) = point_segment(p1, q0, q1);
            consider(*p1, q);
            let (p, _) = point_segment(q0, p0, p1);
            consider(p, *q0);
            let (p, _) = point_segment(q1, p0, p1);
            consider(p, *q1);
            let d1 = p1 - p0;
            let d2 = q1 - q0;
            let r = p0 - q0;
            let (a, b, c, e, f) = (d1.dot(&d1), d1.dot(&d2), d1.dot(&r), d2.dot(&d2), d2.dot(&r));
            let den = a * e - b * b;
            if den > 1e-14 * a * e {
                let s = (b * f - c * e) / den;
                let t = (a * f - b * c) / den;
                if (0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&t) {
                    consider(p0 + d1 * s, q0 + d2 * t);
                }
            } else if a > 0.0 && e > 0.0 {
                // Nearly parallel: the textbook system is ill-conditioned; minimize the convex
                // function s -> dist(P(s), Q) by ternary search instead.
                let g = |s: f64| {
                    let p = p0 + d1 * s;
                    let (q, d2) = point_segment(&p, q0, q1);
                    (d2, p, q)
                };
                let (mut lo, mut hi) = (0.0f64, 1.0f64);
                for _ in 0..100 {
                    let m1 = lo + (hi - lo) / 3.0;
                    let m2 = hi - (hi - lo) / 3.0;
                    if g(m1).0 <= g(m2).0 {
                        hi = m2;
                    } else {
                        lo = m1;
                    }
                }
                let (_, p, q) = g(0.5 * (lo + hi));
                consider(p, q);
            }
            best
        }

        fn edges(p: &[P3]) -> Vec<(P3, P3)> {
            match p.len() {
                1 => vec![(p[0], p[0])],
                2 => vec![(p[0], p[1])],
                k => (0..k).map(|i| (p[i], p[(i + 1) % k])).collect(),
            }
        }

        /// Does edge (u, v) pierce polygon `poly`? Returns the crossing point.
        fn pierce(u: &P3, v: &P3, poly: &Poly, scale: f64) -> Option<P3> {
            if poly.0.len() < 3 {
                return None;
            }
            let n = poly.1.normal;
            let c = poly.0.iter().fold(V3::zeros(), |s, v| s + v.coords) / poly.0.len() as f64;
            let hu = n.dot(&(u.coords - c));
            let hv = n.dot(&(v.coords - c));
            if (hu > 0.0 && hv > 0.0) || (hu < 0.0 && hv < 0.0) || hu == hv {
                return None;
            }
            let c = u + (v - u) * (hu / (hu - hv));
            let (_, d2) = point_polygon(&c, poly);
            (d2.sqrt() <= 8.0 * EPS * scale).then_some(c)
        }

        /// Reference distance: vertex–polygon both ways, all edge pairs, and piercing.
        pub fn distance(pa: &Poly, pb: &Poly) -> (f64, P3, P3) {
            let (a, b) = (&pa.0[..], &pb.0[..]);
            let scale = scale_of(a, b);
            let mut best = (f64::INFINITY, a[0], b[0]);
            for p in a {
                let (q, d2) = point_polygon(p, pb);
                if d2 < best.0 {
                    best = (d2, *p, q);
                }
            }
            for q in b {
                let (p, d2) = point_polygon(q, pa);
                if d2 < best.0 {
                    best = (d2, p, *q);
                }
            }
            let (ea, eb) = (edges(a), edges(b));
            for (u, v) in &ea {
                for (w, x) in &eb {
                    let (pa, pb, d2) = seg_seg(u, v, w, x);
                    if d2 < best.0 {
                        best = (d2, pa, pb);
                    }
                }
            }
            for (u, v) in &ea {
                if let Some(c) = pierce(u, v, pb, scale) {
                    return (0.0, c, c);
                }
            }
            for (u, v) in &eb {
                if let Some(c) = pierce(u, v, pa, scale) {
                    return (0.0, c, c);
                }
            }
            best
        }
    }

    /// Checks one result against the reference and the optimality certificate. `slack` scales
    /// the rounding tolerance.
    fn check(a: &Poly, b: &Poly, slack: f64) -> PolygonDistance {
        let r = polygon_distance(&a.0, &a.1, &b.0, &b.1);
        check_result(a, b, &r, slack);
        // Symmetry: swapping the arguments gives the same distance.
        let s = polygon_distance(&b.0, &b.1, &a.0, &a.1);
        let scale = scale_of(&a.0, &b.0).max(1e-300);
        let tol = slack * 64.0 * EPS * scale;
        assert!((s.dist_sq.sqrt() - r.dist_sq.sqrt()).abs() <= tol, "asymmetric: {} vs {}", s.dist_sq.sqrt(), r.dist_sq.sqrt());
        r
    }

    thread_local! {
        /// Largest |distance - reference| seen by `check_result`, in units of ε·scale.
        static WORST: std::cell::Cell<f64> = const { std::cell::Cell::new(0.0) };
    }

    fn worst_and_reset() -> f64 {
        WORST.with(|w| w.replace(0.0))
    }

    fn check_result(a: &Poly, b: &Poly, r: &PolygonDistance, slack: f64) {
        let scale = scale_of(&a.0, &b.0).max(1e-300);
        let tol = slack * 64.0 * EPS * scale;
        assert!(r.dist_sq.is_finite() && r.point_a.coords.iter().all(|x| x.is_finite()) && r.point_b.coords.iter().all(|x| x.is_finite()), "{r:?}");
        let d = r.dist_sq.sqrt();
        // Points on their polygons.
        let (_, ea) = reference::point_polygon(&r.point_a, a);
        let (_, eb) = reference::point_polygon(&r.point_b, b);
        assert!(ea.sqrt() <= tol && eb.sqrt() <= tol, "points off polygons: {} {} (tol {tol:e}) {r:?}", ea.sqrt(), eb.sqrt());
        // Consistency of dist_sq with the points.
        assert!(((r.point_b - r.point_a).norm() - d).abs() <= tol, "inconsistent {r:?}");
        if r.intersecting {
            assert_eq!(r.dist_sq, 0.0);
            assert_eq!(r.point_a, r.point_b);
        }
        // Reference distance.
        let (rd2, _, _) = reference::distance(a, b);
        let rd = rd2.sqrt();
        WORST.with(|w| {
            let e = (d - rd).abs() / (EPS * scale);
            if e > w.get() {
                w.set(e);
            }
        });
        assert!((d - rd).abs() <= tol, "distance {d:e} vs reference {rd:e} (diff {:e}, tol {tol:e})\nA = {:?}\nB = {:?}\n{r:?}", d - rd, a, b);
        // Optimality certificate (independent of the reference).
        if d > 1e3 * tol {
            // The direction of the computed pair is known to ~2 tol / d radians; over the
            // diameter of the polygons that costs up to `diam · 2 tol / d` in the support values.
            let diam = a.0.iter().chain(&b.0).map(|p| (p - a.0[0]).norm()).fold(0.0, f64::max);
            let tol = tol * (1.0 + 2.0 * diam / d);
            let u = (r.point_b - r.point_a) / d;
            let amax = a.0.iter().map(|p| u.dot(&p.coords)).fold(f64::NEG_INFINITY, f64::max);
            let bmin = b.0.iter().map(|p| u.dot(&p.coords)).fold(f64::INFINITY, f64::min);
            assert!(amax <= u.dot(&r.point_a.coords) + tol, "not a supporting point on A: {:e}", amax - u.dot(&r.point_a.coords));
            assert!(bmin >= u.dot(&r.point_b.coords) - tol, "not a supporting point on B: {:e}", u.dot(&r.point_b.coords) - bmin);
        }
    }

    // ---------------------------------------------------------------- segment_segment

    fn ternary_seg_seg(p0: &P3, p1: &P3, q0: &P3, q1: &P3) -> f64 {
        // Convex in s: minimize dist(P(s), segment Q) by ternary search.
        let g = |s: f64| reference::point_segment(&(p0 + (p1 - p0) * s), q0, q1).1;
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for _ in 0..200 {
            let m1 = lo + (hi - lo) / 3.0;
            let m2 = hi - (hi - lo) / 3.0;
            if g(m1) <= g(m2) {
                hi = m2;
            } else {
                lo = m1;
            }
        }
        g(0.5 * (lo + hi)).min(g(0.0)).min(g(1.0))
    }

    fn check_seg(p0: P3, p1: P3, q0: P3, q1: P3, expect: Option<f64>) {
        let (s, t, cp, cq, d2) = segment_segment(&p0, &p1, &q0, &q1);
        let scale = [p0, p1, q0, q1].iter().map(|p| p.coords.amax()).fold(0.0, f64::max).max(1e-300);
        let tol = 16.0 * EPS * scale;
        assert!((0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&t), "s {s} t {t}");
        assert!((cp - (p0 + (p1 - p0) * s)).norm() <= tol && (cq - (q0 + (q1 - q0) * t)).norm() <= tol);
        assert!(((cp - cq).norm() - d2.sqrt()).abs() <= tol);
        let reference = ternary_seg_seg(&p0, &p1, &q0, &q1).sqrt();
        assert!(d2.sqrt() <= reference + tol, "{} > ternary {}", d2.sqrt(), reference);
        assert!(d2.sqrt() >= reference - tol, "{} < ternary {}", d2.sqrt(), reference);
        if let Some(e) = expect {
            assert!((d2.sqrt() - e).abs() <= tol, "{} vs expected {e}", d2.sqrt());
        }
    }

    #[test]
    fn segment_segment_hand_cases() {
        // Skew, crossing in projection.
        check_seg(p3(-1., 0., 0.), p3(1., 0., 0.), p3(0., -1., 2.), p3(0., 1., 2.), Some(2.0));
        // Skew, closest at an endpoint.
        check_seg(p3(0., 0., 0.), p3(1., 0., 0.), p3(3., -1., 1.), p3(3., 1., 1.), Some(5f64.sqrt()));
        // Parallel, overlapping in projection (the line distance, from any overlap point).
        check_seg(p3(0., 0., 0.), p3(4., 0., 0.), p3(1., 1., 0.), p3(6., 1., 0.), Some(1.0));
        check_seg(p3(0., 0., 0.), p3(4., 0., 0.), p3(6., 1., 0.), p3(1., 1., 0.), Some(1.0));
        check_seg(p3(1., 1., 0.), p3(2., 1., 0.), p3(0., 0., 0.), p3(4., 0., 0.), Some(1.0));
        // Parallel, disjoint in projection.
        check_seg(p3(0., 0., 0.), p3(1., 0., 0.), p3(3., 1., 0.), p3(5., 1., 0.), Some(5f64.sqrt()));
        // Collinear overlapping, collinear disjoint.
        check_seg(p3(0., 0., 0.), p3(2., 0., 0.), p3(1., 0., 0.), p3(3., 0., 0.), Some(0.0));
        check_seg(p3(0., 0., 0.), p3(1., 0., 0.), p3(3., 0., 0.), p3(2., 0., 0.), Some(1.0));
        // Crossing.
        check_seg(p3(-1., 0., 0.), p3(1., 0., 0.), p3(0., -1., 0.), p3(0., 1., 0.), Some(0.0));
        // Degenerate: point–segment, segment–point, point–point.
        check_seg(p3(0., 1., 0.), p3(0., 1., 0.), p3(-1., 0., 0.), p3(1., 0., 0.), Some(1.0));
        check_seg(p3(-1., 0., 0.), p3(1., 0., 0.), p3(2., 1., 0.), p3(2., 1., 0.), Some(2f64.sqrt()));
        check_seg(p3(1., 2., 3.), p3(1., 2., 3.), p3(1., 2., 5.), p3(1., 2., 5.), Some(2.0));
        // Nearly parallel at several angles, interior optimum.
        for &ang in &[1e-4, 1e-8, 1e-12, 1e-16, 0.0] {
            let (c, s) = (f64::cos(ang), f64::sin(ang));
            check_seg(p3(-1., 0., 0.), p3(1., 0., 0.), p3(-c, -s, 1e-3), p3(c, s, 1e-3), Some(1e-3));
            check_seg(p3(-1., 0., 0.), p3(1., 0., 0.), p3(-c + 0.5, -s + 1e-9, 0.0), p3(c + 0.5, s + 1e-9, 0.0), None);
        }
        // Offset 1e6 and size 1e-4.
        let o = V3::new(1e6, -1e6, 1e6);
        check_seg(p3(-1., 0., 0.) + o, p3(1., 0., 0.) + o, p3(0., -1., 2.) + o, p3(0., 1., 2.) + o, Some(2.0));
        let k = 1e-4;
        check_seg(p3(-k, 0., 0.), p3(k, 0., 0.), p3(0., -k, 2. * k), p3(0., k, 2. * k), Some(2.0 * k));
    }

    #[test]
    fn segment_segment_random() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for it in 0..1500 {
            let mut pt = |s: f64| p3(rng.random_range(-s..s), rng.random_range(-s..s), rng.random_range(-s..s));
            let (p0, p1, q0) = (pt(1.0), pt(1.0), pt(1.0));
            let q1 = match it % 4 {
                0 => pt(1.0),
                // nearly parallel
                1 => q0 + (p1 - p0) * 0.7 + V3::new(1e-9, -1e-9, 1e-10),
                // exactly parallel, maybe overlapping
                2 => q0 + (p1 - p0) * -1.3,
                // tiny
                _ => q0 + V3::new(1e-13, 0.0, 0.0),
            };
            check_seg(p0, p1, q0, q1, None);
        }
    }

    // ---------------------------------------------------------------- closest_point_on_polygon

    #[test]
    fn closest_point_cases() {
        let sq = square_z(0.0, 1.0, 0.0, 0.0);
        let (q, d2) = closest_point_on_polygon(&p3(0.2, 0.3, 2.0), &sq.0, &sq.1);
        assert_eq!((q, d2), (p3(0.2, 0.3, 0.0), 4.0));
        let (q, d2) = closest_point_on_polygon(&p3(3.0, 0.5, 0.0), &sq.0, &sq.1);
        assert_eq!((q, d2), (p3(1.0, 0.5, 0.0), 4.0));
        let (q, d2) = closest_point_on_polygon(&p3(2.0, 2.0, 1.0), &sq.0, &sq.1);
        assert_eq!((q, d2), (p3(1.0, 1.0, 0.0), 3.0));
        // Segment and point loops ignore the (zero) plane.
        let seg = vec![p3(0., 0., 0.), p3(2., 0., 0.)];
        let (q, d2) = closest_point_on_polygon(&p3(1.0, 1.0, 0.0), &seg, &no_plane());
        assert_eq!((q, d2), (p3(1.0, 0.0, 0.0), 1.0));
        let (q, d2) = closest_point_on_polygon(&p3(1.0, 1.0, 0.0), &[p3(0., 0., 1.)], &no_plane());
        assert_eq!((q, d2), (p3(0.0, 0.0, 1.0), 3.0));
        // Clockwise loop works too; duplicate vertices too.
        let cw: Vec<P3> = sq.0.iter().rev().copied().collect();
        let (q, _) = closest_point_on_polygon(&p3(0.2, 0.3, -2.0), &cw, &Plane { normal: -V3::z(), offset: 0.0 });
        assert_eq!(q, p3(0.2, 0.3, 0.0));
        let dup = vec![sq.0[0], sq.0[0], sq.0[1], sq.0[2], sq.0[2], sq.0[3]];
        let (q, d2) = closest_point_on_polygon(&p3(0.2, -3.0, 0.0), &dup, &sq.1);
        assert!((q - p3(0.2, -1.0, 0.0)).norm() < 1e-15 && (d2 - 4.0).abs() < 1e-15);

        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for it in 0..3000 {
            let k = [3, 4, 5, 8, 17, 40][it % 6];
            let poly = random_polygon(&mut rng, k, &p3(0.3, -0.2, 0.1), 1.0);
            let p = p3(rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0));
            let (q, d2) = closest_point_on_polygon(&p, &poly.0, &poly.1);
            let (_, r2) = reference::point_polygon(&p, &poly);
            assert!((d2.sqrt() - r2.sqrt()).abs() <= 1e-14, "{} vs {}", d2.sqrt(), r2.sqrt());
            assert!(((p - q).norm() - d2.sqrt()).abs() <= 1e-14);
            assert!(reference::point_polygon(&q, &poly).1.sqrt() <= 1e-14);
        }
    }

    // ---------------------------------------------------------------- polygon_distance, hand cases

    #[test]
    fn parallel_faces_at_small_gaps() {
        for &gap in &[1.0, 1e-3, 1e-6, 1e-9, 1e-12] {
            // Squares (small path) and 32-gons (large path), overlapping in projection.
            let a = square_z(0.0, 1.0, 0.0, 0.0);
            let b = square_z(gap, 0.5, 0.3, 0.2);
            let r = check(&a, &b, 1.0);
            assert!(!r.intersecting);
            assert!((r.dist_sq.sqrt() - gap).abs() <= 1e-15, "gap {gap}: {}", r.dist_sq.sqrt());
            let a = regular_z(32, 0.0, 1.0, 0.1, (0.0, 0.0));
            let b = regular_z(32, gap, 0.7, 0.0, (0.2, 0.0));
            let r = check(&a, &b, 1.0);
            assert!(!r.intersecting);
            assert!((r.dist_sq.sqrt() - gap).abs() <= 1e-15, "gap {gap}: {}", r.dist_sq.sqrt());
            // Below, too, and the gap against a tilted polygon whose lowest vertex is at `gap`.
            let b = regular_z(64, -gap, 0.7, 0.0, (0.2, 0.0));
            let r = check(&a, &b, 1.0);
            assert!((r.dist_sq.sqrt() - gap).abs() <= 1e-15, "gap {gap}: {}", r.dist_sq.sqrt());
            let (e1, e2) = (V3::new(1.0, 0.0, 0.3).normalize(), V3::y());
            let t = poly_in_frame(&p3(0.1, 0.1, gap), &e1, &e2, &[(0.0, 0.0), (0.5, -0.2), (0.5, 0.3)]);
            let r = check(&a, &t, 1.0);
            assert!(!r.intersecting && (r.dist_sq.sqrt() - gap).abs() <= 1e-15, "vertex at {gap}: {r:?}");
        }
    }

    #[test]
    fn vertex_touching_face_and_shared_edge() {
        let a = square_z(0.0, 1.0, 0.0, 0.0);
        // Vertex exactly on the face.
        let (e1, e2) = (V3::new(1.0, 0.0, 1.0).normalize(), V3::new(0.0, 1.0, 1.0).normalize());
        let t = poly_in_frame(&p3(0.2, 0.1, 0.0), &e1, &e2, &[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]);
        let r = check(&a, &t, 1.0);
        assert!(r.dist_sq.sqrt() <= 1e-15);
        // Vertex 1e-12 above the face: not touching, distance 1e-12.
        let t2 = poly_in_frame(&p3(0.2, 0.1, 1e-12), &e1, &e2, &[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]);
        let r = check(&a, &t2, 1.0);
        assert!(!r.intersecting && (r.dist_sq.sqrt() - 1e-12).abs() <= 1e-15, "{r:?}");
        // Shared edge (hinge): two squares at an angle.
        let b = poly_in_frame(&p3(1.0, -1.0, 0.0), &V3::new(1.0, 0.0, 1.0).normalize(), &V3::y(), &[(0.0, 0.0), (1.0, 0.0), (1.0, 2.0), (0.0, 2.0)]);
        let r = check(&a, &b, 1.0);
        assert!(r.dist_sq.sqrt() <= 1e-15);
        // Edge-edge parallel contact at a gap and touching.
        for &g in &[0.5, 1e-9, 0.0] {
            let c = poly_in_frame(&p3(1.0 + g, -0.5, 0.0), &V3::new(1.0, 0.0, 1.0).normalize(), &V3::y(), &[(0.0, 0.0), (1.0, 0.0), (1.0, 2.0), (0.0, 2.0)]);
            let r = check(&a, &c, 1.0);
            assert!((r.dist_sq.sqrt() - g).abs() <= 1e-15, "{g}: {r:?}");
        }
    }

    #[test]
    fn crossing_and_coplanar() {
        // X configuration: two triangles piercing each other.
        let a = poly_in_frame(&p3(0., 0., 0.), &V3::x(), &V3::y(), &[(-1.0, -1.0), (1.0, -1.0), (0.0, 1.0)]);
        let b = poly_in_frame(&p3(0., 0., 0.), &V3::x(), &V3::z(), &[(-0.5, -1.0), (0.5, -1.0), (0.0, 1.0)]);
        let r = check(&a, &b, 1.0);
        assert!(r.intersecting && r.dist_sq == 0.0);
        // Chain-link style: each pierces the other only through one edge.
        let b2 = poly_in_frame(&p3(0., 0.5, 0.), &V3::y(), &V3::z(), &[(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]);
        let r = check(&a, &b2, 1.0);
        assert!(r.intersecting);
        // Coplanar overlapping (star of David: no vertex inside the other... both ways).
        let t1 = regular_z(3, 0.0, 1.0, 0.0, (0.0, 0.0));
        let t2 = regular_z(3, 0.0, 1.0, std::f64::consts::PI, (0.0, 0.0));
        let r = check(&t1, &t2, 1.0);
        assert!(r.intersecting);
        let r = check(&regular_z(40, 0.0, 1.0, 0.0, (0.0, 0.0)), &regular_z(40, 0.0, 1.0, 0.05, (0.5, 0.5)), 1.0);
        assert!(r.intersecting);
        // Coplanar, one inside the other.
        let r = check(&square_z(0.0, 1.0, 0.0, 0.0), &square_z(0.0, 0.1, 0.2, 0.3), 1.0);
        assert!(r.intersecting);
        // Coplanar disjoint, gaps down to 1e-9.
        for &g in &[1.0, 1e-6, 1e-9] {
            let r = check(&square_z(0.0, 1.0, 0.0, 0.0), &square_z(0.0, 1.0, 2.0 + g, 0.5), 1.0);
            assert!(!r.intersecting && (r.dist_sq.sqrt() - g).abs() <= 1e-15, "{g}: {r:?}");
            let r = check(&regular_z(48, 0.0, 1.0, 0.0, (0.0, 0.0)), &regular_z(48, 0.0, 1.0, 0.0, (2.0 + g, 0.0)), 1.0);
            assert!(!r.intersecting && (r.dist_sq.sqrt() - g).abs() <= 2e-15, "{g}: {r:?}");
        }
    }

    #[test]
    fn polygon_vs_segment_and_point() {
        let a = square_z(0.0, 1.0, 0.0, 0.0);
        let seg = |p: P3, q: P3| (vec![p, q], no_plane());
        // Segment piercing the face.
        let r = check(&a, &seg(p3(0.2, 0.1, -1.0), p3(0.3, 0.2, 1.0)), 1.0);
        assert!(r.intersecting);
        // Segment above, parallel; segment outside crossing the plane; segment lying in the face.
        let r = check(&a, &seg(p3(-0.5, 0.1, 0.25), p3(0.5, 0.2, 0.25)), 1.0);
        assert!((r.dist_sq.sqrt() - 0.25).abs() < 1e-15);
        let r = check(&a, &seg(p3(2.0, 0.0, -1.0), p3(2.0, 0.0, 1.0)), 1.0);
        assert!((r.dist_sq.sqrt() - 1.0).abs() < 1e-15);
        let r = check(&a, &seg(p3(-0.5, 0.0, 0.0), p3(2.5, 0.0, 0.0)), 1.0);
        assert!(r.intersecting);
        let r = check(&a, &seg(p3(1.5, 0.0, 0.0), p3(2.5, 0.0, 0.0)), 1.0);
        assert!(!r.intersecting && (r.dist_sq.sqrt() - 0.5).abs() < 1e-15);
        // Against a large polygon too.
        let big = regular_z(64, 0.0, 1.0, 0.0, (0.0, 0.0));
        let r = check(&big, &seg(p3(0.2, 0.1, -1.0), p3(0.3, 0.2, 1.0)), 1.0);
        assert!(r.intersecting);
        let r = check(&big, &seg(p3(1.5, 0.0, 1.0), p3(2.5, 0.3, -1.0)), 1.0);
        assert!(!r.intersecting);
        // Points.
        let pt = |p: P3| (vec![p], no_plane());
        let r = check(&a, &pt(p3(0.5, 0.5, 2.0)), 1.0);
        assert_eq!(r.dist_sq, 4.0);
        let r = check(&a, &pt(p3(0.5, 0.5, 0.0)), 1.0);
        assert!(r.intersecting);
        let r = check(&pt(p3(3.0, 0.0, 0.0)), &a, 1.0);
        assert_eq!(r.dist_sq, 4.0);
        let r = check(&pt(p3(3.0, 0.0, 0.0)), &seg(p3(0., 0., 0.), p3(1., 0., 0.)), 1.0);
        assert_eq!(r.dist_sq, 4.0);
        let r = check(&pt(p3(1.0, 0.0, 0.0)), &pt(p3(1.0, 0.0, 0.0)), 1.0);
        assert!(r.intersecting);
        // Segment–segment through polygon_distance.
        let r = check(&seg(p3(-1., 0., 0.), p3(1., 0., 0.)), &seg(p3(0., -1., 1.), p3(0., 1., 1.)), 1.0);
        assert_eq!(r.dist_sq, 1.0);
    }

    #[test]
    fn offsets_sizes_slivers_duplicates() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let base_a = square_z(0.0, 1.0, 0.0, 0.0);
        let base_b = poly_in_frame(&p3(0.3, 0.2, 0.5), &V3::new(1.0, 0.2, 0.4).normalize(), &V3::new(-0.2, 1.0, 0.1).normalize(), &[(0.0, 0.0), (1.0, 0.0), (0.7, 0.8), (-0.1, 0.5)]);
        for &(off, size) in &[(0.0, 1.0), (1e6, 1.0), (0.0, 1e-4), (1e6, 1e-4), (-3e5, 1e3)] {
            for _ in 0..20 {
                let rot = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(random_unit(&mut rng)), rng.random_range(0.0..6.0));
                let shift = V3::new(off, -off, off * 0.5);
                let sc = |p: &Poly| -> Poly {
                    let v: Vec<P3> = p.0.iter().map(|q| P3::from(q.coords * size)).collect();
                    (v, Plane { normal: p.1.normal, offset: p.1.offset * size })
                };
                let a = rotate(&sc(&base_a), &rot, &shift);
                let b = rotate(&sc(&base_b), &rot, &shift);
                let r = check(&a, &b, 4.0);
                let expect = 0.5 * size;
                let scale = scale_of(&a.0, &b.0);
                assert!((r.dist_sq.sqrt() - expect).abs() <= 64.0 * EPS * scale, "off {off} size {size}: {} vs {expect}", r.dist_sq.sqrt());
            }
        }
        // Slivers and needles.
        let needle = poly_in_frame(&p3(0.0, 0.0, 0.3), &V3::x(), &V3::z(), &[(-1.0, 0.0), (1.0, -1e-9), (1.0, 1e-9)]);
        check(&base_a, &needle, 1.0);
        let sliver = poly_in_frame(&p3(0.0, 0.0, 0.0), &V3::x(), &V3::z(), &[(-3.0, -1e-12), (3.0, -1e-12), (3.0, 1e-12), (-3.0, 1e-12)]);
        let r = check(&base_a, &sliver, 1.0);
        assert!(r.intersecting);
        // Duplicate consecutive vertices (zero-length edges) in both loops, small and large.
        let dup = |p: &Poly| -> Poly {
            let mut v = Vec::new();
            for q in &p.0 {
                v.push(*q);
                v.push(*q);
            }
            (v, p.1)
        };
        check(&dup(&base_a), &dup(&base_b), 1.0);
        let big = regular_z(32, 0.3, 0.5, 0.0, (1.4, 0.0));
        check(&dup(&big), &dup(&base_a), 1.0);
        check(&dup(&base_b), &dup(&big), 1.0);
    }

    // ---------------------------------------------------------------- random

    /// Random pairs of random convex polygons of 1..=80 vertices in random planes, at distances
    /// from crossing to far apart.
    #[test]
    fn random_pairs_against_reference() {
        random_pairs(12345, 1500);
        println!("random pairs: worst |d - ref| = {:.1} eps*scale", worst_and_reset());
    }

    fn random_pairs(seed: u64, n: usize) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let sizes = [1usize, 2, 3, 3, 3, 4, 4, 5, 6, 8, 12, 17, 32, 64, 80];
        let mut crossing = 0;
        for it in 0..n {
            let ka = sizes[rng.random_range(0..sizes.len())];
            let kb = if it % 3 == 0 { ka } else { sizes[rng.random_range(0..sizes.len())] };
            let ka = ka.max(if it % 7 == 0 { 3 } else { 1 });
            let a = random_polygon(&mut rng, ka, &p3(0.0, 0.0, 0.0), 1.0);
            let dist = [0.0, 0.3, 0.8, 1.5, 3.0][it % 5];
            let c = P3::from(random_unit(&mut rng) * dist);
            let sz = rng.random_range(0.3..1.5);
            let b = random_polygon(&mut rng, kb, &c, sz);
            let r = check(&a, &b, 1.0);
            crossing += r.intersecting as usize;
        }
        assert!(crossing > n / 10, "too few crossing cases: {crossing}");
    }

    /// Near-degenerate families: parallel planes at tiny gaps, coplanar with tiny lateral gaps,
    /// tiny tilts, nearly touching vertices and edges, all under random rotations (noise).
    #[test]
    fn random_near_degenerate() {
        near_degenerate(99, 1200);
        println!("near-degenerate: worst |d - ref| = {:.1} eps*scale", worst_and_reset());
    }

    fn near_degenerate(seed: u64, n: usize) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for it in 0..n {
            let ka = [3usize, 4, 6, 16, 32, 64][it % 6];
            let kb = [3usize, 4, 5, 24, 64, 4][(it / 6) % 6];
            let gap = [0.0, 1e-15, 1e-12, 1e-9, 1e-6, 1e-3][rng.random_range(0..6)];
            let tilt: f64 = [0.0, 0.0, 1e-12, 1e-8, 1e-4][rng.random_range(0..5)];
            let kind = it % 4;
            let a = regular_z(ka, 0.0, 1.0, rng.random_range(0.0..1.0), (0.0, 0.0));
            let (e1, e2) = (V3::new(tilt.cos(), 0.0, tilt.sin()), V3::y());
            let b = match kind {
                // stacked, overlapping in projection
                0 => {
                    let pts: Vec<(f64, f64)> = regular_z(kb, 0.0, 0.6, rng.random_range(0.0..1.0), (0.0, 0.0)).0.iter().map(|p| (p.x, p.y)).collect();
                    poly_in_frame(&p3(0.2, -0.1, gap + tilt * 0.6), &e1, &e2, &pts)
                }
                // coplanar side by side (2D gap)
                1 => {
                    let r = 0.5;
                    let pts: Vec<(f64, f64)> = regular_z(kb, 0.0, r, 0.0, (0.0, 0.0)).0.iter().map(|p| (p.x, p.y)).collect();
                    // leftmost vertex of b at x = r cos(pi) = -r when kb even
                    poly_in_frame(&p3(1.0 + r + gap, 0.0, 0.0), &e1, &e2, &pts)
                }
                // parallel planes, offset laterally (edge–edge or vertex–edge optimum)
                2 => {
                    let pts: Vec<(f64, f64)> = regular_z(kb, 0.0, 0.5, 0.3, (0.0, 0.0)).0.iter().map(|p| (p.x, p.y)).collect();
                    poly_in_frame(&p3(1.6 + gap, 0.3, gap), &e1, &e2, &pts)
                }
                // tilted polygon touching / hovering by a vertex
                _ => {
                    let f1 = V3::new(1.0, 0.0, 1.0).normalize();
                    let f2 = V3::new(0.0, 1.0, 0.5).normalize();
                    let pts: Vec<(f64, f64)> = regular_z(kb, 0.0, 0.5, 0.0, (0.5, 0.0)).0.iter().map(|p| (p.x, p.y)).collect();
                    // vertex 0 of b is at local (1.0, 0): place it at height `gap` above A
                    let o = p3(0.1, 0.1, gap) - f1 * 1.0;
                    poly_in_frame(&o, &f1, &f2, &pts)
                }
            };
            let rot = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(random_unit(&mut rng)), rng.random_range(0.0..6.0));
            let shift = if it % 5 == 0 { V3::new(1e6, 2e6, -1e6) } else { V3::zeros() };
            let a = rotate(&a, &rot, &shift);
            let b = rotate(&b, &rot, &shift);
            check(&a, &b, 1.0);
        }
    }

    /// Nearly coplanar polygons at tiny tilts: crossing through each other's interior (distance
    /// 0), and straddling each other's plane while laterally apart (distance = the lateral gap,
    /// to rounding). This is where the transversal test is ill-conditioned.
    #[test]
    fn near_coplanar_tilted() {
        coplanar_tilted(2024, 600);
        println!("near-coplanar tilted: worst |d - ref| = {:.1} eps*scale", worst_and_reset());
    }

    fn coplanar_tilted(seed: u64, n: usize) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for it in 0..n {
            let ka = [3usize, 4, 7, 32, 64][it % 5];
            let kb = [3usize, 4, 12, 48][(it / 5) % 4];
            let tilt: f64 = [1e-15, 1e-13, 1e-11, 1e-9, 1e-6, 1e-3][rng.random_range(0..6)];
            let lateral = [0.0, 0.0, 1e-12, 1e-9, 1e-6, 0.3][rng.random_range(0..6)];
            let a = regular_z(ka, 0.0, 1.0, rng.random_range(0.0..1.0), (0.0, 0.0));
            let rb = 0.5;
            let pts: Vec<(f64, f64)> = regular_z(kb, 0.0, rb, rng.random_range(0.0..1.0), (0.0, 0.0)).0.iter().map(|p| (p.x, p.y)).collect();
            // Tilt about the y axis through B's center; B's center at x = cx: inside A when
            // `lateral == 0` (crossing), beyond A's rightmost point otherwise.
            let cx = if lateral == 0.0 { rng.random_range(-0.3..0.3) } else { 1.0 + rb + lateral };
            let e1 = V3::new(tilt.cos(), 0.0, tilt.sin());
            let b = poly_in_frame(&p3(cx, rng.random_range(-0.2..0.2), 0.0), &e1, &V3::y(), &pts);
            let rot = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(random_unit(&mut rng)), rng.random_range(0.0..6.0));
            let shift = if it % 3 == 0 { V3::new(-2e5, 1e6, 3e5) } else { V3::zeros() };
            let (a, b) = (rotate(&a, &rot, &shift), rotate(&b, &rot, &shift));
            let r = check(&a, &b, 1.0);
            if lateral == 0.0 {
                let tol = 64.0 * EPS * scale_of(&a.0, &b.0);
                assert!(r.dist_sq.sqrt() <= tol, "crossing at tilt {tilt:e}: {r:?}");
            }
        }
    }

    /// A "merged CAD face": a rectangle whose sides carry many collinear vertices.
    fn cad_rect(o: &P3, e1: &V3, e2: &V3, w: f64, h: f64, per_side: usize) -> Poly {
        let mut pts = Vec::new();
        for i in 0..per_side {
            pts.push((w * i as f64 / per_side as f64, 0.0));
        }
        for i in 0..per_side {
            pts.push((w, h * i as f64 / per_side as f64));
        }
        for i in 0..per_side {
            pts.push((w - w * i as f64 / per_side as f64, h));
        }
        for i in 0..per_side {
            pts.push((0.0, h - h * i as f64 / per_side as f64));
        }
        poly_in_frame(o, e1, e2, &pts)
    }

    /// Exact contacts (shared edge, crossing edges, vertex on edge, vertex on face) of random
    /// polygons, then rotated and shifted: rounding-level distances; plus collinear-vertex faces
    /// and near-duplicate vertices.
    #[test]
    fn contacts_cad_faces_near_duplicates() {
        let mut rng = ChaCha8Rng::seed_from_u64(77);
        let mut stats = (0u32, 0u32);
        let mut worst_contact: f64 = 0.0;
        for it in 0..800 {
            let k = [3usize, 4, 6, 20, 64][it % 5];
            let a = regular_z(k, 0.0, 1.0, 0.0, (0.0, 0.0));
            // Vertex 0 of `a` is (1, 0, 0); edge 0 runs from it towards vertex 1.
            let (v0, v1) = (a.0[0], a.0[1]);
            let tilt: f64 = rng.random_range(0.2..3.0);
            let b = match it % 4 {
                // hinge: share edge 0 exactly, other plane
                0 => {
                    let e = (v1 - v0).normalize();
                    let out = V3::new(v0.x + v1.x, v0.y + v1.y, 0.0).normalize();
                    let f2 = out * tilt.cos() + V3::z() * tilt.sin();
                    let len = (v1 - v0).norm();
                    poly_in_frame(&v0, &e, &f2, &[(0.0, 0.0), (len, 0.0), (len * 0.6, 0.8), (0.1, 0.5)])
                }
                // edge crossing edge 0 at its midpoint, from above
                1 => {
                    let m = nalgebra::center(&v0, &v1);
                    let dir = V3::new(0.0, 0.0, 1.0) * tilt.sin() + (v1 - v0).normalize().cross(&V3::z()) * tilt.cos();
                    let f2 = (v1 - v0).normalize().cross(&dir).normalize();
                    poly_in_frame(&m, &dir, &f2, &[(0.0, 0.0), (0.7, -0.2), (0.6, 0.4)])
                }
                // vertex on edge 0 (midpoint), polygon above
                2 => {
                    let m = nalgebra::center(&v0, &v1);
                    let f1 = V3::new(0.3, 0.2, 1.0).normalize();
                    let f2 = f1.cross(&V3::x()).normalize();
                    poly_in_frame(&m, &f1, &f2, &[(0.0, 0.0), (0.7, -0.3), (0.8, 0.3)])
                }
                // CAD face against a polygon: near contact (vertex on face at small gaps)
                _ => {
                    let f1 = V3::new(1.0, 0.1, 0.7).normalize();
                    let f2 = f1.cross(&V3::y()).normalize();
                    let gap = [0.0, 1e-12, 1e-6][rng.random_range(0..3)];
                    cad_rect(&p3(0.2, 0.1, gap), &f1, &f2, 0.6, 0.4, rng.random_range(1..30))
                }
            };
            let a = if it % 5 == 4 && it % 4 == 3 { cad_rect(&p3(-0.5, -0.5, 0.0), &V3::x(), &V3::y(), 1.0, 1.0, 25) } else { a };
            // Near-duplicate vertices: split some vertices into two 1e-15-apart copies.
            let jitter = |p: &Poly, rng: &mut ChaCha8Rng| -> Poly {
                let mut v = Vec::new();
                for q in &p.0 {
                    v.push(*q);
                    if rng.random_range(0..4) == 0 {
                        v.push(q + V3::new(1e-15, -1e-15, 0.0));
                    }
                }
                (v, p.1)
            };
            let (a, b) = if it % 3 == 0 { (jitter(&a, &mut rng), jitter(&b, &mut rng)) } else { (a, b) };
            let rot = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(random_unit(&mut rng)), rng.random_range(0.0..6.0));
            let shift = if it % 7 == 0 { V3::new(1e6, -1e6, 5e5) } else { V3::zeros() };
            let (a, b) = (rotate(&a, &rot, &shift), rotate(&b, &rot, &shift));
            if std::env::var("DBG").is_ok() && it == 3 {
                let fa = face_of(&a.0, &a.1);
                let fb = face_of(&b.0, &b.1);
                let (xa, ma) = sample_point(&a.0);
                let (xb, mb) = sample_point(&b.0);
                let tol = Tol::new(ma.max(mb));
                let mut st = Stats::default();
                let g = gjk(&a.0, &b.0, xa, xb, &tol, &mut st);
                let s = g.simplex.unwrap();
                println!("gjk best {:?} simplex ia {:?} ib {:?} n {} lam {:?}", g.best, s.ia, s.ib, s.n, s.lam);
                println!("feat a {:?} feat b {:?}", feature(&s.ia[..s.n], a.0.len()), feature(&s.ib[..s.n], b.0.len()));
                let pol = polish(&a.0, fa.as_ref(), &b.0, fb.as_ref(), Some(&s), &g.best).map(|x| x.0);
                println!("polish {pol:?}");
                println!("gjk pa off A {}", reference::point_polygon(&g.best.pa, &a).1.sqrt());
            }
            let mut st = Stats::default();
            let r = distance_impl(&a.0, &a.1, &b.0, &b.1, &mut st);
            if std::env::var("DBG").is_ok() {
                let (_, ea) = reference::point_polygon(&r.point_a, &a);
                if ea.sqrt() > 1e-10 {
                    println!("it {it} ka {} kb {} {st:?}\nA={:?}\nB={:?}", a.0.len(), b.0.len(), a, b);
                }
            }
            check_result(&a, &b, &r, 2.0);
            stats.0 = stats.0.max(st.refined_pairs);
            stats.1 += st.refine_ran as u32;
            if it % 4 != 3 {
                let es = EPS * scale_of(&a.0, &b.0);
                assert!(r.dist_sq.sqrt() <= 128.0 * es, "contact {}: {r:?}", it % 4);
                worst_contact = worst_contact.max(r.dist_sq.sqrt() / es);
            }
        }
        println!("contacts: max refined members {}, fallbacks {}, worst contact distance {worst_contact:.1} eps*scale", stats.0, stats.1);
    }

    /// The large-polygon path must not degrade to the quadratic enumeration in the common cases.
    #[test]
    fn large_path_prunes() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut worst = 0;
        for it in 0..150 {
            let k = [32usize, 64, 100][it % 3];
            let a = random_polygon(&mut rng, k, &p3(0.0, 0.0, 0.0), 1.0);
            let c = P3::from(random_unit(&mut rng) * 2.5);
            let b = random_polygon(&mut rng, k, &c, 1.0);
            let mut st = Stats::default();
            let r = distance_impl(&a.0, &a.1, &b.0, &b.1, &mut st);
            check_result(&a, &b, &r, 1.0);
            assert!(st.large_path);
            // Disjoint random pairs: settled by the first certificate, without the heights pass.
            assert_eq!(st.stage, 1, "{st:?}");
            worst = worst.max(st.refined_pairs);
        }
        // Stacked coaxial caps and side-by-side coplanar caps, rotated (noisy).
        for it in 0..48 {
            let gap = [1.0, 1e-6, 1e-9, 0.0][it % 4];
            let a = regular_z(64, 0.0, 1.0, 0.0, (0.0, 0.0));
            let b = if it % 8 < 4 { regular_z(64, gap, 1.0, 0.0, (0.0, 0.0)) } else { regular_z(64, 0.0, 1.0, 0.0, (2.0 + gap, 0.0)) };
            let rot = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(random_unit(&mut rng)), rng.random_range(0.0..6.0));
            let (a, b) = (rotate(&a, &rot, &V3::zeros()), rotate(&b, &rot, &V3::zeros()));
            let mut st = Stats::default();
            let r = distance_impl(&a.0, &a.1, &b.0, &b.1, &mut st);
            check_result(&a, &b, &r, 1.0);
            if gap > 0.0 {
                assert!(!st.refine_ran, "gap {gap}: {st:?}");
            }
            worst = worst.max(st.refined_pairs);
        }
        assert!(worst <= 200, "pruned enumeration evaluated {worst} members");
    }

    #[test]
    fn no_nan_on_degenerate_input() {
        let z = no_plane();
        let p = p3(1.0, 2.0, 3.0);
        // All vertices equal, collinear "polygons", zero plane for a polygon.
        let same = vec![p; 5];
        let line: Vec<P3> = (0..5).map(|i| p3(i as f64, 0.0, 0.0)).collect();
        let sq = square_z(0.0, 1.0, 0.0, 0.0);
        for (x, px) in [(&same, &z), (&line, &z), (&sq.0, &z), (&sq.0, &sq.1)] {
            for (y, py) in [(&same, &z), (&line, &z), (&sq.0, &z), (&sq.0, &sq.1)] {
                let r = polygon_distance(x, px, y, py);
                assert!(r.dist_sq.is_finite() && r.point_a.coords.iter().chain(r.point_b.coords.iter()).all(|c| c.is_finite()), "{r:?}");
            }
        }
        let r = polygon_distance(&[], &z, &sq.0, &sq.1);
        assert!(r.dist_sq.is_infinite() && !r.intersecting);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(400))]
        #[test]
        fn proptest_triangles_and_quads(seed in 0u64..u64::MAX, ka in 3usize..5, kb in 1usize..5, d in 0.0f64..3.0) {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let a = random_polygon(&mut rng, ka, &p3(0.0, 0.0, 0.0), 1.0);
            let c = P3::from(random_unit(&mut rng) * d);
            let b = random_polygon(&mut rng, kb, &c, 1.0);
            check(&a, &b, 1.0);
        }
    }

    /// Long randomized run over many seeds: `cargo test --release soak -- --ignored`.
    #[test]
    #[ignore = "long soak run, opt-in: cargo test --release soak -- --ignored"]
    fn soak() {
        let seeds: u64 = std::env::var("SOAK").ok().and_then(|s| s.parse().ok()).unwrap_or(20);
        for seed in 0..seeds {
            random_pairs(1000 + seed, 4000);
            near_degenerate(2000 + seed, 3000);
            coplanar_tilted(3000 + seed, 1500);
        }
        println!("soak ({seeds} seeds x 8500 pairs): worst |d - ref| = {:.1} eps*scale", worst_and_reset());
    }

    // ---------------------------------------------------------------- micro-benchmark

    /// Micro-benchmark, ns per call (no assertions on time):
    /// `cargo test --release --lib bench_polygon_distance -- --ignored --nocapture --test-threads=1`.
    /// Random pairs are random convex polygons (sorted angles on random ellipses, random planes)
    /// with centres 2.5 apart (disjoint) or 0.6 apart (a crossing/disjoint mix); each case cycles
    /// over 256 different pairs so that branch prediction does not see a single configuration.
    #[test]
    #[ignore = "timing printout, no assertions (speed is not tested): run with -- --ignored --nocapture"]
    fn bench_polygon_distance() {
        use std::hint::black_box;
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        {
            let pts: Vec<P3> = (0..64).map(|_| p3(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))).collect();
            let n = 4_000_000;
            let t0 = std::time::Instant::now();
            let mut acc = 0.0;
            for i in 0..n {
                let k = i & 63;
                acc += black_box(segment_segment(black_box(&pts[k]), &pts[(k + 1) & 63], &pts[(k + 7) & 63], &pts[(k + 9) & 63])).4;
            }
            println!("{:30} {:7.1} ns/call  [{acc:.2e}]", "segment_segment", t0.elapsed().as_nanos() as f64 / n as f64);
        }
        let cases: &[(&str, usize, usize, f64)] = &[
            ("tri-tri", 3, 3, 2.5),
            ("quad-quad", 4, 4, 2.5),
            ("32-gon vs 32-gon", 32, 32, 2.5),
            ("64-gon vs 64-gon", 64, 64, 2.5),
            ("tri-tri crossing mix", 3, 3, 0.6),
            ("quad-quad crossing mix", 4, 4, 0.6),
            ("64 vs 64 crossing mix", 64, 64, 0.6),
            ("6-gon vs 6-gon", 6, 6, 2.5),
            ("tri vs 64-gon", 3, 64, 2.5),
            ("segment vs 64-gon", 2, 64, 2.5),
            ("point vs 64-gon", 1, 64, 2.5),
            ("100-gon vs 100-gon", 100, 100, 2.5),
        ];
        for &(name, ka, kb, d) in cases {
            let pairs: Vec<(Poly, Poly)> = (0..256)
                .map(|_| {
                    let a = random_polygon(&mut rng, ka, &p3(0.0, 0.0, 0.0), 1.0);
                    let c = P3::from(random_unit(&mut rng) * d);
                    (a, random_polygon(&mut rng, kb, &c, 1.0))
                })
                .collect();
            bench(name, &pairs);
        }
        // Stacked coaxial caps (parallel faces) and coplanar side-by-side.
        let rot = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(V3::new(0.3, 0.5, 0.8)), 0.7);
        for &k in &[4usize, 32, 64] {
            let stacked = vec![(rotate(&regular_z(k, 0.0, 1.0, 0.0, (0.0, 0.0)), &rot, &V3::zeros()), rotate(&regular_z(k, 0.5, 0.8, 0.1, (0.1, 0.0)), &rot, &V3::zeros()))];
            bench(&format!("stacked {k}-gons"), &stacked);
            let side = vec![(rotate(&regular_z(k, 0.0, 1.0, 0.0, (0.0, 0.0)), &rot, &V3::zeros()), rotate(&regular_z(k, 0.0, 1.0, 0.1, (2.3, 0.4)), &rot, &V3::zeros()))];
            bench(&format!("coplanar side-by-side {k}-gons"), &side);
        }
    }

    fn bench(name: &str, pairs: &[(Poly, Poly)]) {
        use std::hint::black_box;
        use std::time::Instant;
        let reps = (2_000_000 / pairs.len()).max(1);
        let mut acc = 0.0;
        let t0 = Instant::now();
        for _ in 0..reps {
            for (a, b) in pairs {
                acc += black_box(polygon_distance(black_box(&a.0), &a.1, black_box(&b.0), &b.1)).dist_sq;
            }
        }
        let ns = t0.elapsed().as_nanos() as f64 / (reps * pairs.len()) as f64;
        let mut large = 0;
        let mut refined = 0u64;
        let mut iters = 0u64;
        let mut inter = 0usize;
        let mut stages = [0usize; 5];
        for (a, b) in pairs {
            let mut st = Stats::default();
            inter += distance_impl(&a.0, &a.1, &b.0, &b.1, &mut st).intersecting as usize;
            large += st.large_path as usize;
            refined += st.refined_pairs as u64;
            iters += st.gjk_iters as u64;
            stages[st.stage as usize] += 1;
        }
        println!(
            "{name:30} {ns:7.1} ns/call  (pairs {n}: intersecting {inter}, GJK path {large}, GJK iters/call {:.1}, settled at stage 1/2/3/4: {:?}, fallback members {refined}) [{acc:.2e}]",
            iters as f64 / pairs.len() as f64,
            &stages[1..],
            n = pairs.len()
        );
    }
}
