//! Robust 3D convex hull of a point cloud, returned as a [`ConvexPolyhedron`].
//!
//! Pipeline (each stage is a small function below):
//! 1. **Input check**: empty input and non-finite coordinates are errors.
//! 2. **Working coordinates**: the cloud is scaled by a power of two (exact) so that its largest
//!    coordinate lies in `[0.5, 1)`, and snapped to multiples of `2^-80` (which moves only
//!    coordinates far below the tolerance). On these coordinates Shewchuk's adaptive predicates
//!    can neither overflow nor underflow, so every orientation test is *exact*, whatever the
//!    magnitude of the input.
//! 3. **Welding**: points closer than the tolerance `tol = ROUNDING_FACTOR * max(magnitude,
//!    extent)` (the formula of [`ConvexPolyhedron`]) are merged, with a sort on a grid of cell
//!    size `2 tol` (O(n log n)).
//! 4. **Dimension detection** with the same tolerance: a point, a segment, a flat polygon (all
//!    points in a slab of width `2 tol`), or a solid.
//! 5. **Solid**: Quickhull in which every visibility decision is the exact `orient3d` predicate,
//!    so the triangulation is always a consistent convex surface. A point that provably lies
//!    within two tolerances of the current hull (small height above a face, plus float error
//!    bound, and an exact test that it projects into that face) is dropped instead of becoming
//!    a vertex; that keeps nearly coplanar clouds cheap and their faces clean.
//! 6. **Face merging**: coplanar triangles (within `tol`) are merged into convex polygon faces by
//!    region growing; every region is checked (a disk, planar, convex) and regrown with *exact*
//!    coplanarity if the check fails. Vertices strictly inside a face disappear, and vertices
//!    that lie within `tol` of an edge between two faces are removed (Douglas–Peucker on the
//!    chain shared by the two faces).
//! 7. **Checks**: the result is checked like [`ConvexPolyhedron::validate`] with slack 4 (Euler,
//!    planarity, convexity, outward normals); if a variant fails, a more conservative one is
//!    tried (no edge simplification, exact merging only, no merging at all).
//!
//! Every vertex of the result is a bitwise copy of an input point, and every input point lies
//! within a small multiple of the tolerance of the hull.
//!
//! **Skinny faces.** [`ConvexPolyhedron`] computes face planes with Newell's method in f64, whose
//! normal is off by about `eps * magnitude * perimeter / area` radians. For a face much longer
//! than wide (a rotated 1 x 0.001 rod, a needle triangle of a thin plate) that error exceeds
//! the fixed tolerance of `validate`, although the face is exact. The checks here grant each
//! face that numerical error (`plane_angle_error`); such hulls are returned (they are the
//! exact hull) even though `validate(4.0)` may reject them.

use nalgebra::Point3;
use robust::{orient2d, orient3d, Coord, Coord3D};

use super::polyhedron::{BodyKind, ConvexPolyhedron, TopologyError, ROUNDING_FACTOR};

/// Why a convex hull could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HullError {
    #[error("cannot build the convex hull of an empty point set")]
    Empty,
    #[error("point {index} has a non-finite coordinate {coordinate:?}")]
    NonFinite { index: usize, coordinate: [f64; 3] },
    #[error("{count} points given; at most {max} are supported")]
    TooManyPoints { count: usize, max: usize },
    /// The hull exists but cannot be represented: the face normals of a [`ConvexPolyhedron`]
    /// (Newell's method, in f64) overflow or underflow at this scale (roughly beyond 1e75 or below
    /// 1e-75 for flat and solid bodies).
    #[error("coordinates of magnitude {magnitude:e} (extent {extent:e}) are out of the representable range")]
    OutOfRange { magnitude: f64, extent: f64 },
    /// Internal failure of the topology checks. Should never happen.
    #[error("internal hull failure: {0}")]
    Topology(#[from] TopologyError),
    /// Internal inconsistency of the hull construction. Should never happen.
    #[error("internal hull failure: {0}")]
    Internal(&'static str),
}

/// Computes the convex hull of `points`.
///
/// The result's [`BodyKind`] follows the affine dimension of the cloud at rounding tolerance:
/// a single point, a segment (its two extreme points), a flat polygon (two faces with opposite
/// normals) or a solid with convex polygon faces. Hull vertices are bitwise copies of input
/// points. O(n log n) expected time.
pub fn convex_hull(points: &[Point3<f64>]) -> Result<ConvexPolyhedron, HullError> {
    check_input(points)?;
    let work = Work::new(points);
    match detect_dimension(&work) {
        Dimension::Point => point_body(points, &work),
        Dimension::Segment { lo, hi } => segment_body(points, &work, lo, hi),
        Dimension::Polygon { normal } => polygon_body(points, &work, normal),
        Dimension::Solid { simplex } => solid_body(points, &work, simplex),
    }
}

/// Sentinel for "no index".
const NONE: u32 = u32::MAX;
/// Slack (in tolerances) with which a finished body is accepted: what callers validate with.
/// The float planes of [`ConvexPolyhedron`] (Newell's method) carry an error of about
/// `eps * magnitude * length / width` for a face, so genuinely skinny faces need this room.
const CHECK_SLACK: f64 = 4.0;
/// Slack (in tolerances) within which a merged face must be planar: tighter than
/// [`CHECK_SLACK`], so merging never uses up the room skinny faces need.
const REGION_SLACK: f64 = 2.0;
/// A triangle whose height is below this many tolerances has an unreliable float normal: its
/// orientation is not used to refuse merging it into a neighbouring face.
const SLIVER_FACTOR: f64 = 16.0;
/// A point is dropped from Quickhull when it provably lies within this many tolerances of the
/// current hull (height plus float error bound, over a face it projects into). Points near a face
/// plane within the tolerance plus rounding noise then never become vertices, which is what makes
/// nearly coplanar faces merge cleanly.
const DROP_SLACK: f64 = 2.0;
/// Working coordinates are multiples of `2^-SNAP_BITS` (see [`Work::new`]).
const SNAP_BITS: i32 = 80;
/// Above this `V * F` the O(V F) [`ConvexPolyhedron::validate`] is replaced by local checks.
const FULL_VALIDATE_LIMIT: usize = 1 << 23;
/// Largest supported number of points (indices are `u32`, faces need up to ~2n ids).
const MAX_POINTS: usize = (u32::MAX / 4) as usize;

// ---------------------------------------------------------------------------------------------
// Small vector helpers on plain arrays (the hot loops avoid nalgebra's generic machinery).

type V3 = [f64; 3];

#[inline]
fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
#[inline]
fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
#[inline]
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
/// `a * b - c * d` with Kahan's fused-multiply-add algorithm: accurate to a couple of ulps of
/// the *result*, where the naive formula errs by ulps of the products (fatal when they cancel).
#[inline]
fn diff_of_products(a: f64, b: f64, c: f64, d: f64) -> f64 {
    let w = c * d;
    let e = (-c).mul_add(d, w);
    let f = a.mul_add(b, -w);
    f + e
}
/// Cross product with each component accurate to its own magnitude: for nearly parallel `a`
/// and `b` the result stays perpendicular to both to within `eps * |a| * |b|`, which the
/// naive formula does not guarantee.
#[inline]
fn cross_accurate(a: V3, b: V3) -> V3 {
    [
        diff_of_products(a[1], b[2], a[2], b[1]),
        diff_of_products(a[2], b[0], a[0], b[2]),
        diff_of_products(a[0], b[1], a[1], b[0]),
    ]
}
#[inline]
fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}
#[inline]
fn coord3(p: V3) -> Coord3D<f64> {
    Coord3D {
        x: p[0],
        y: p[1],
        z: p[2],
    }
}

/// Distance from `p` to the segment `a`-`b` (to `a` if the segment is degenerate).
fn segment_distance(p: V3, a: V3, b: V3) -> f64 {
    let d = sub(b, a);
    let ap = sub(p, a);
    let dd = dot(d, d);
    let t = if dd > 0.0 {
        (dot(ap, d) / dd).clamp(0.0, 1.0)
    } else {
        0.0
    };
    norm(sub(ap, scale(d, t)))
}

/// Newell's normal and vertex mean of a loop, computed exactly as
/// [`ConvexPolyhedron::from_faces`] does, so that local checks see the planes the body will have.
fn newell(pts: &[V3], ids: &[u32]) -> (V3, V3) {
    let mut n = [0.0; 3];
    let mut c = [0.0; 3];
    for i in 0..ids.len() {
        let p = pts[ids[i] as usize];
        let q = pts[ids[(i + 1) % ids.len()] as usize];
        n[0] += (p[1] - q[1]) * (p[2] + q[2]);
        n[1] += (p[2] - q[2]) * (p[0] + q[0]);
        n[2] += (p[0] - q[0]) * (p[1] + q[1]);
        c = add(c, p);
    }
    (n, scale(c, 1.0 / ids.len().max(1) as f64))
}

/// [`plane_angle_error`] for a loop in working coordinates.
fn loop_angle_error(pts: &[V3], ids: &[u32]) -> f64 {
    let k = ids.len();
    let c = scale(
        ids.iter().fold([0.0; 3], |acc, &v| add(acc, pts[v as usize])),
        1.0 / k.max(1) as f64,
    );
    let mut area2 = [0.0; 3];
    let mut perimeter = 0.0;
    let mut magnitude: f64 = 0.0;
    for i in 0..k {
        let p = pts[ids[i] as usize];
        let q = pts[ids[(i + 1) % k] as usize];
        area2 = add(area2, cross(sub(p, c), sub(q, c)));
        perimeter += norm(sub(q, p));
        magnitude = magnitude.max(p[0].abs()).max(p[1].abs()).max(p[2].abs());
    }
    let area2 = norm(area2);
    if area2 > 0.0 {
        8.0 * f64::EPSILON * magnitude * perimeter / area2
    } else {
        f64::INFINITY
    }
}

// ---------------------------------------------------------------------------------------------
// Input and working coordinates.

/// Rejects empty input, too many points and non-finite coordinates.
fn check_input(points: &[Point3<f64>]) -> Result<(), HullError> {
    if points.is_empty() {
        return Err(HullError::Empty);
    }
    if points.len() > MAX_POINTS {
        return Err(HullError::TooManyPoints {
            count: points.len(),
            max: MAX_POINTS,
        });
    }
    for (index, p) in points.iter().enumerate() {
        if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            return Err(HullError::NonFinite {
                index,
                coordinate: [p.x, p.y, p.z],
            });
        }
    }
    Ok(())
}

/// Exponent `e` with `2^e <= x < 2^(e+1)` for finite `x > 0` (subnormals included).
fn binary_exponent(x: f64) -> i32 {
    let biased = ((x.to_bits() >> 52) & 0x7ff) as i32;
    if biased == 0 {
        // Subnormal: scale up exactly first.
        binary_exponent(x * 2f64.powi(64)) - 64
    } else {
        biased - 1023
    }
}

/// `x * 2^k`, in steps small enough that no intermediate power of two overflows; exact unless
/// the result is subnormal.
fn scale_pow2(mut x: f64, mut k: i32) -> f64 {
    while k > 500 {
        x *= 2f64.powi(500);
        k -= 500;
    }
    while k < -500 {
        x *= 2f64.powi(-500);
        k += 500;
    }
    x * 2f64.powi(k)
}

/// The welded cloud in working coordinates.
struct Work {
    /// Working coordinates of the representatives (welded points).
    pts: Vec<V3>,
    /// Input index of each representative.
    orig: Vec<u32>,
    /// Tolerance in working units.
    tol: f64,
    /// Largest absolute input coordinate and input extent (original units), for error reports.
    magnitude: f64,
    extent: f64,
}

impl Work {
    /// Scales the cloud by a power of two so that its largest coordinate is in `[0.5, 1)`, snaps
    /// to multiples of `2^-80` (moving only coordinates below `2^-80`, i.e. far below the
    /// tolerance), and welds. Power-of-two scaling commutes with rounding, so the
    /// tolerance and every float computation mean the same as on the input; the snap bounds the
    /// exponent range of the predicates' intermediate expansions (no underflow), which keeps them
    /// exact.
    fn new(points: &[Point3<f64>]) -> Self {
        let mut magnitude: f64 = 0.0;
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points {
            let q = [p.x, p.y, p.z];
            for a in 0..3 {
                magnitude = magnitude.max(q[a].abs());
                lo[a] = lo[a].min(q[a]);
                hi[a] = hi[a].max(q[a]);
            }
        }
        let extent = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max);
        let k = if magnitude > 0.0 {
            -(binary_exponent(magnitude) + 1)
        } else {
            0
        };
        let snap = 2f64.powi(SNAP_BITS);
        // `+ 0.0` turns -0.0 into 0.0, so that sorting by `total_cmp` is sorting by value.
        let to_work = |c: f64| (scale_pow2(c, k) * snap).round() / snap + 0.0;
        let all: Vec<V3> = points
            .iter()
            .map(|p| [to_work(p.x), to_work(p.y), to_work(p.z)])
            .collect();

        let mut m_w: f64 = 0.0;
        let mut lo_w = [f64::INFINITY; 3];
        let mut hi_w = [f64::NEG_INFINITY; 3];
        for q in &all {
            for a in 0..3 {
                m_w = m_w.max(q[a].abs());
                lo_w[a] = lo_w[a].min(q[a]);
                hi_w[a] = hi_w[a].max(q[a]);
            }
        }
        let e_w = (0..3).map(|a| hi_w[a] - lo_w[a]).fold(0.0, f64::max);
        let tol = ROUNDING_FACTOR * m_w.max(e_w).max(f64::MIN_POSITIVE);
        let reps = weld(&all, lo_w, tol);
        let pts = reps.iter().map(|&i| all[i as usize]).collect();
        Work {
            pts,
            orig: reps,
            tol,
            magnitude,
            extent,
        }
    }
}

/// Representatives of the cloud after merging points within `tol` of an earlier representative.
///
/// Points are sorted by their cell on a grid of size `2 tol`; a point is compared only with the
/// representatives of the (at most 8) cells its `tol`-ball touches that were already processed.
/// Representatives end up pairwise farther apart than `tol`, and every input point lies within
/// `tol` of its representative. A cell holds a bounded number of representatives, so this is
/// O(n log n) even for heavy clusters.
fn weld(all: &[V3], lo: V3, tol: f64) -> Vec<u32> {
    let cell = 2.0 * tol;
    let cell_of = |p: V3| -> ([i64; 3], V3) {
        let mut key = [0i64; 3];
        let mut frac = [0.0; 3];
        for a in 0..3 {
            let t = (p[a] - lo[a]) / cell;
            let f = t.floor();
            key[a] = f as i64;
            frac[a] = t - f;
        }
        (key, frac)
    };
    let keys: Vec<[i64; 3]> = all.iter().map(|&p| cell_of(p).0).collect();
    let mut order: Vec<u32> = (0..all.len() as u32).collect();
    order.sort_unstable_by(|&i, &j| keys[i as usize].cmp(&keys[j as usize]).then(i.cmp(&j)));

    // Cells in key order, each with its range of representatives in `reps`.
    let mut cells: Vec<([i64; 3], usize, usize)> = Vec::new();
    let mut reps: Vec<u32> = Vec::new();
    let tol2 = tol * tol;
    for &i in &order {
        let p = all[i as usize];
        let (key, frac) = cell_of(p);
        let mut offsets: [[i64; 2]; 3] = [[0, 0]; 3];
        for a in 0..3 {
            // The ball of radius tol = half a cell reaches the lower neighbour iff frac < 1/2.
            offsets[a] = [if frac[a] < 0.51 { -1 } else { 0 }, if frac[a] > 0.49 { 1 } else { 0 }];
        }
        let mut found = false;
        'search: for dx in offsets[0][0]..=offsets[0][1] {
            for dy in offsets[1][0]..=offsets[1][1] {
                for dz in offsets[2][0]..=offsets[2][1] {
                    let ck = [key[0] + dx, key[1] + dy, key[2] + dz];
                    if let Ok(ci) = cells.binary_search_by(|c| c.0.cmp(&ck)) {
                        let (_, s, e) = cells[ci];
                        for &r in &reps[s..e] {
                            let d = sub(p, all[r as usize]);
                            if dot(d, d) <= tol2 {
                                found = true;
                                break 'search;
                            }
                        }
                    }
                }
            }
        }
        if found {
            continue;
        }
        match cells.last_mut() {
            Some(last) if last.0 == key => last.2 += 1,
            _ => cells.push((key, reps.len(), reps.len() + 1)),
        }
        reps.push(i);
    }
    reps
}

// ---------------------------------------------------------------------------------------------
// Dimension detection.

enum Dimension {
    Point,
    /// Representatives with the smallest and largest projection on the line.
    Segment {
        lo: u32,
        hi: u32,
    },
    /// Unit normal of the plane the cloud is flat in.
    Polygon {
        normal: V3,
    },
    /// Four representatives spanning a tetrahedron of non-zero (exact) volume.
    Solid {
        simplex: [u32; 4],
    },
}

/// Index of the representative maximising `f`.
fn argmax(n: usize, f: impl Fn(usize) -> f64) -> usize {
    let mut best = 0;
    let mut best_v = f64::NEG_INFINITY;
    for i in 0..n {
        let v = f(i);
        if v > best_v {
            best_v = v;
            best = i;
        }
    }
    best
}

/// Farthest-point construction: `p0` far from an arbitrary point, `p1` farthest from `p0`,
/// `p2` farthest from their line, then the cloud's thickness along the normal of that plane.
/// Each distance is computed from well-separated points, so its rounding error is a few ulps of
/// the coordinates, far below the tolerance: a cloud with 1e-9 relative noise is a solid, a
/// rotated exactly-planar cloud is flat.
fn detect_dimension(work: &Work) -> Dimension {
    let pts = &work.pts;
    let n = pts.len();
    let tol = work.tol;
    if n <= 1 {
        return Dimension::Point;
    }
    let s = pts[0];
    let i0 = argmax(n, |i| norm(sub(pts[i], s)));
    let p0 = pts[i0];
    let i1 = argmax(n, |i| norm(sub(pts[i], p0)));
    let p1 = pts[i1];
    let d = sub(p1, p0);
    let dl = norm(d);
    // (Finite inputs: no NaN can reach these comparisons.)
    if dl <= tol {
        return Dimension::Point;
    }
    let line_dist = |p: V3| norm(cross(sub(p, p0), d)) / dl;
    let i2 = argmax(n, |i| line_dist(pts[i]));
    if line_dist(pts[i2]) <= tol {
        let lo = argmax(n, |i| -dot(pts[i], d));
        let hi = argmax(n, |i| dot(pts[i], d));
        let (lo, hi) = if lo == hi { (i0, i1) } else { (lo, hi) };
        return Dimension::Segment {
            lo: lo as u32,
            hi: hi as u32,
        };
    }
    // The accurate cross product keeps the normal perpendicular to the line even when p2 is
    // barely off it; heights are then accurate to a few eps * magnitude.
    let nrm = cross_accurate(d, sub(pts[i2], p0));
    let normal = scale(nrm, 1.0 / norm(nrm));
    let height = |i: usize| dot(normal, sub(pts[i], p0));
    let (mut hmin, mut hmax) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..n {
        let h = height(i);
        hmin = hmin.min(h);
        hmax = hmax.max(h);
    }
    if hmax - hmin <= 2.0 * tol {
        return Dimension::Polygon { normal };
    }
    // The farthest point from the plane; the exact predicate has the last word (a point exactly
    // in the plane cannot start a tetrahedron, whatever its float height says).
    let pt = |i: usize| coord3(pts[i]);
    let off_plane = |i: usize| orient3d(pt(i0), pt(i1), pt(i2), pt(i)) != 0.0;
    let i3 = argmax(n, |i| {
        if off_plane(i) {
            height(i).abs()
        } else {
            f64::NEG_INFINITY
        }
    });
    if !off_plane(i3) {
        return Dimension::Polygon { normal };
    }
    Dimension::Solid {
        simplex: [i0 as u32, i1 as u32, i2 as u32, i3 as u32],
    }
}

// ---------------------------------------------------------------------------------------------
// Building bodies.

/// Builds a body from loops of representative ids: keeps only the representatives used,
/// numbered in representative order, with their original (bitwise) coordinates.
fn build_body(
    points: &[Point3<f64>],
    work: &Work,
    kind: BodyKind,
    mut loops: Vec<Vec<u32>>,
) -> Result<ConvexPolyhedron, TopologyError> {
    let mut new_id = vec![NONE; work.pts.len()];
    for l in &loops {
        for &v in l {
            new_id[v as usize] = 0;
        }
    }
    let mut vertices = Vec::new();
    for (r, id) in new_id.iter_mut().enumerate() {
        if *id == 0 {
            *id = vertices.len() as u32;
            vertices.push(points[work.orig[r] as usize]);
        }
    }
    for l in &mut loops {
        for v in l.iter_mut() {
            *v = new_id[*v as usize];
        }
    }
    ConvexPolyhedron::from_faces(kind, vertices, &loops)
}

/// Maps a failure of a flat or solid body to an error: out-of-range magnitudes explain
/// degenerate normals (Newell's products overflow or underflow); anything else is internal.
fn body_error(work: &Work, err: TopologyError) -> HullError {
    let extreme = work.magnitude > 1e70 || work.magnitude.max(work.extent) < 1e-70;
    if extreme {
        HullError::OutOfRange {
            magnitude: work.magnitude,
            extent: work.extent,
        }
    } else {
        HullError::Topology(err)
    }
}

fn point_body(points: &[Point3<f64>], work: &Work) -> Result<ConvexPolyhedron, HullError> {
    Ok(build_body(points, work, BodyKind::Point, vec![vec![0]])?)
}

fn segment_body(points: &[Point3<f64>], work: &Work, lo: u32, hi: u32) -> Result<ConvexPolyhedron, HullError> {
    Ok(build_body(points, work, BodyKind::Segment, vec![vec![lo, hi]])?)
}

// ---------------------------------------------------------------------------------------------
// Flat polygons.

/// A flat cloud: exact 2D hull (monotone chain with `orient2d`) in the coordinate plane most
/// aligned with the cloud's plane. Dropping a coordinate is exact and, for a normal whose
/// largest component is at least `1/sqrt(3)`, a bijection of the plane; so the 2D hull is the
/// projection of the cloud's hull. Stored as the loop and its reverse.
fn polygon_body(points: &[Point3<f64>], work: &Work, normal: V3) -> Result<ConvexPolyhedron, HullError> {
    let pts = &work.pts;
    let k = (0..3).fold(0, |best, a| if normal[a].abs() > normal[best].abs() { a } else { best });
    let (iu, iv) = ((k + 1) % 3, (k + 2) % 3);
    let uv = |i: u32| Coord {
        x: pts[i as usize][iu],
        y: pts[i as usize][iv],
    };
    let hull = monotone_chain(pts.len(), uv);
    if hull.len() < 3 {
        // Exactly collinear in projection although not within tol of a line in 3D: cannot
        // happen for a genuinely flat cloud; the extreme points still bound it.
        let lo = *hull.first().unwrap_or(&0);
        let hi = *hull.last().unwrap_or(&0);
        return if lo == hi {
            point_body(points, work)
        } else {
            segment_body(points, work, lo, hi)
        };
    }
    let mut best = BestBody::default();
    for simplify in [true, false] {
        let lp = if simplify {
            simplify_loop(pts, &hull, work.tol)
        } else {
            hull.clone()
        };
        let rev: Vec<u32> = lp.iter().rev().copied().collect();
        if best.offer(build_body(points, work, BodyKind::Polygon, vec![lp, rev])) {
            break;
        }
    }
    best.finish(work)
}

/// Andrew's monotone chain on points `0..n` given by `uv`, with the exact `orient2d`: a
/// counter-clockwise loop without duplicate or collinear vertices.
fn monotone_chain(n: usize, uv: impl Fn(u32) -> Coord<f64>) -> Vec<u32> {
    let mut order: Vec<u32> = (0..n as u32).collect();
    order.sort_unstable_by(|&a, &b| {
        let (p, q) = (uv(a), uv(b));
        p.x.total_cmp(&q.x).then(p.y.total_cmp(&q.y)).then(a.cmp(&b))
    });
    order.dedup_by(|a, b| {
        let (p, q) = (uv(*a), uv(*b));
        p.x == q.x && p.y == q.y
    });
    if order.len() < 3 {
        return order;
    }
    let mut hull: Vec<u32> = Vec::with_capacity(order.len() + 1);
    let turn_left = |h: &[u32], c: u32| orient2d(uv(h[h.len() - 2]), uv(h[h.len() - 1]), uv(c)) > 0.0;
    for &i in &order {
        while hull.len() >= 2 && !turn_left(&hull, i) {
            hull.pop();
        }
        hull.push(i);
    }
    let lower_len = hull.len() + 1;
    for &i in order.iter().rev().skip(1) {
        while hull.len() >= lower_len && !turn_left(&hull, i) {
            hull.pop();
        }
        hull.push(i);
    }
    hull.pop(); // the first point, repeated
    hull
}

/// Removes loop vertices that lie within `tol` of the edge their neighbours would form.
/// Corners (farther than `tol` from the chord of their neighbours) are kept, and the chains
/// between consecutive corners are simplified by Douglas–Peucker, so every removed vertex is
/// within `tol` of the final polygon. Returns the loop unchanged if fewer than three corners.
fn simplify_loop(pts: &[V3], lp: &[u32], tol: f64) -> Vec<u32> {
    let n = lp.len();
    let p = |i: usize| pts[lp[i % n] as usize];
    let corners: Vec<usize> = (0..n)
        .filter(|&i| segment_distance(p(i), p(i + n - 1), p(i + 1)) > tol)
        .collect();
    if corners.len() < 3 {
        return lp.to_vec();
    }
    let mut keep = vec![false; n];
    let mut chain: Vec<u32> = Vec::new();
    let mut chain_keep: Vec<bool> = Vec::new();
    for (ci, &c) in corners.iter().enumerate() {
        let next = corners[(ci + 1) % corners.len()];
        let end = if next > c { next } else { next + n };
        chain.clear();
        chain.extend((c..=end).map(|i| lp[i % n]));
        douglas_peucker(pts, &chain, tol, &mut chain_keep);
        for (j, &kp) in chain_keep.iter().enumerate() {
            if kp {
                keep[(c + j) % n] = true;
            }
        }
    }
    let out: Vec<u32> = (0..n).filter(|&i| keep[i]).map(|i| lp[i]).collect();
    if out.len() < 3 {
        lp.to_vec()
    } else {
        out
    }
}

/// Douglas–Peucker on the polyline `chain`: `keep[i]` is set for the endpoints and for every
/// vertex needed so that each dropped vertex is within `tol` of the kept polyline.
fn douglas_peucker(pts: &[V3], chain: &[u32], tol: f64, keep: &mut Vec<bool>) {
    keep.clear();
    keep.resize(chain.len(), false);
    if chain.is_empty() {
        return;
    }
    keep[0] = true;
    keep[chain.len() - 1] = true;
    let mut stack = vec![(0usize, chain.len() - 1)];
    while let Some((i, j)) = stack.pop() {
        if j <= i + 1 {
            continue;
        }
        let (a, b) = (pts[chain[i] as usize], pts[chain[j] as usize]);
        let mut far = (i, 0.0f64);
        for k in i + 1..j {
            let d = segment_distance(pts[chain[k] as usize], a, b);
            if d > far.1 {
                far = (k, d);
            }
        }
        if far.1 > tol {
            keep[far.0] = true;
            stack.push((i, far.0));
            stack.push((far.0, j));
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Solids: exact Quickhull.

/// A triangle of the Quickhull surface, counter-clockwise seen from outside.
#[derive(Clone, Copy)]
struct Face {
    v: [u32; 3],
    /// `adj[i]`: the face across the edge `v[i] -> v[(i + 1) % 3]`.
    adj: [u32; 3],
    /// Float unit normal (zero if it could not be computed): only used to *choose* points and
    /// to drop points provably near the hull, never for a visibility decision.
    normal: V3,
    /// Bound on the height error per unit distance from `v[0]` (infinite if no normal).
    err_k: f64,
    /// Head of the outside-set list (points strictly above this face).
    head: u32,
    furthest: u32,
    furthest_h: f64,
    /// Visit stamp and visibility of the current step's search.
    visit: u32,
    visible: bool,
    alive: bool,
}

/// The triangulated hull surface: triangles with neighbour indices.
struct TriMesh {
    tris: Vec<[u32; 3]>,
    adj: Vec<[u32; 3]>,
}

/// Quickhull state. Outside sets are intrusive linked lists over the points (`next`), dead
/// faces are recycled through `free`: memory stays O(n).
struct QuickHull<'a> {
    pts: &'a [V3],
    tol: f64,
    faces: Vec<Face>,
    free: Vec<u32>,
    next: Vec<u32>,
    stamp: u32,
    visible: Vec<u32>,
    horizon: Vec<(u32, u32, u32)>,
    new_faces: Vec<u32>,
    start_of: Vec<u32>,
    start_stamp: Vec<u32>,
    stack: Vec<u32>,
}

impl<'a> QuickHull<'a> {
    fn new(pts: &'a [V3], tol: f64) -> Self {
        let n = pts.len();
        QuickHull {
            pts,
            tol,
            faces: Vec::with_capacity(2 * n.min(1 << 20) + 8),
            free: Vec::new(),
            next: vec![NONE; n],
            stamp: 0,
            visible: Vec::new(),
            horizon: Vec::new(),
            new_faces: Vec::new(),
            start_of: vec![NONE; n],
            start_stamp: vec![0; n],
            stack: Vec::new(),
        }
    }

    /// Exact: is point `p` strictly above (outside) face `f`?
    #[inline]
    fn above(&self, f: u32, p: u32) -> bool {
        let v = self.faces[f as usize].v;
        let pt = |i: u32| coord3(self.pts[i as usize]);
        orient3d(pt(v[0]), pt(v[1]), pt(v[2]), pt(p)) < 0.0
    }

    /// Float height of `p` above face `f` and a bound on its error.
    #[inline]
    fn height(&self, f: u32, p: u32) -> (f64, f64) {
        let face = &self.faces[f as usize];
        let rel = sub(self.pts[p as usize], self.pts[face.v[0] as usize]);
        (dot(face.normal, rel), face.err_k * norm(rel))
    }

    /// Allocates a face (recycling dead slots) with its float plane.
    fn alloc_face(&mut self, v: [u32; 3]) -> u32 {
        let (a, b, c) = (
            self.pts[v[0] as usize],
            self.pts[v[1] as usize],
            self.pts[v[2] as usize],
        );
        let e1 = sub(b, a);
        let e2 = sub(c, a);
        let n = cross(e1, e2);
        let len = norm(n);
        // Cross-product components carry an absolute error of a few eps * |e1| |e2|; relative
        // to |n| that is the normal's angular error, which scales the height error with distance.
        let (normal, err_k) = if len > 0.0 && len.is_finite() {
            (
                scale(n, 1.0 / len),
                8.0 * f64::EPSILON * norm(e1) * norm(e2) / len + 4.0 * f64::EPSILON,
            )
        } else {
            ([0.0; 3], f64::INFINITY)
        };
        let face = Face {
            v,
            adj: [NONE; 3],
            normal,
            err_k,
            head: NONE,
            furthest: NONE,
            furthest_h: f64::NEG_INFINITY,
            visit: 0,
            visible: false,
            alive: true,
        };
        match self.free.pop() {
            Some(id) => {
                self.faces[id as usize] = face;
                id
            }
            None => {
                self.faces.push(face);
                (self.faces.len() - 1) as u32
            }
        }
    }

    /// Does the projection of `p` onto face `f`'s plane fall inside the triangle? Decided
    /// exactly against the three planes through an edge along the float normal (each contains
    /// its edge exactly, so the test is consistent however thin the triangle). Together with a
    /// small height this bounds the *distance* from `p` to the face, hence to the hull; a small
    /// height alone would not (near a sharp edge, or beyond the tip of a needle, a point can be
    /// far outside yet barely above the face's plane).
    fn projects_into(&self, f: u32, p: u32) -> bool {
        let face = &self.faces[f as usize];
        let pt = |i: u32| coord3(self.pts[i as usize]);
        let q = pt(p);
        (0..3).all(|k| {
            let (a, b, c) = (face.v[k], face.v[(k + 1) % 3], face.v[(k + 2) % 3]);
            let up = coord3(add(self.pts[a as usize], face.normal));
            let side_c = orient3d(pt(a), pt(b), up, pt(c));
            let side_q = orient3d(pt(a), pt(b), up, q);
            side_c != 0.0 && (side_q == 0.0 || (side_q > 0.0) == (side_c > 0.0))
        })
    }

    /// Puts `p` into the outside set of the face among `candidates` it is highest above (only
    /// faces it is strictly above count). It is dropped instead when it is above none (it is
    /// inside) or when one of them provably lies within [`DROP_SLACK`] tolerances of it (see
    /// [`Self::projects_into`]): dropping such points keeps nearly coplanar clouds from turning
    /// into thousands of needle-thin triangles, at a cost below the tolerance.
    fn assign(&mut self, p: u32, candidates: &[u32]) {
        let mut keep: Option<(u32, f64)> = None;
        for &f in candidates {
            if !self.above(f, p) {
                continue;
            }
            let (h, err) = self.height(f, p);
            if h - err > DROP_SLACK * self.tol {
                // Certainly too far outside the hull (which is below this plane) to drop.
                keep = Some((f, h));
                break;
            }
            if h + err <= DROP_SLACK * self.tol && self.projects_into(f, p) {
                return;
            }
            if keep.is_none_or(|(_, best)| h > best) {
                keep = Some((f, h));
            }
        }
        if let Some((f, h)) = keep {
            let face = &mut self.faces[f as usize];
            self.next[p as usize] = face.head;
            face.head = p;
            if h > face.furthest_h || face.furthest == NONE {
                face.furthest_h = h;
                face.furthest = p;
            }
        }
    }

    /// Builds the initial tetrahedron (outward oriented) and distributes the points.
    fn init(&mut self, simplex: [u32; 4]) -> Result<(), HullError> {
        let [a, b, c, d] = simplex;
        let mut tris = [[a, b, c], [a, d, b], [a, c, d], [b, d, c]];
        let opposite = [d, c, b, a];
        for (t, &o) in tris.iter_mut().zip(&opposite) {
            let pt = |i: u32| coord3(self.pts[i as usize]);
            let s = orient3d(pt(t[0]), pt(t[1]), pt(t[2]), pt(o));
            if s == 0.0 {
                return Err(HullError::Internal("degenerate initial simplex"));
            }
            if s < 0.0 {
                t.swap(1, 2);
            }
        }
        let ids: Vec<u32> = tris.iter().map(|&t| self.alloc_face(t)).collect();
        for &f in &ids {
            for k in 0..3 {
                let (from, to) = {
                    let v = self.faces[f as usize].v;
                    (v[k], v[(k + 1) % 3])
                };
                let g = ids
                    .iter()
                    .copied()
                    .find(|&g| g != f && edge_index(&self.faces[g as usize].v, to, from).is_some());
                match g {
                    Some(g) => self.faces[f as usize].adj[k] = g,
                    None => return Err(HullError::Internal("initial simplex not closed")),
                }
            }
        }
        for p in 0..self.pts.len() as u32 {
            if !simplex.contains(&p) {
                self.assign(p, &ids);
            }
        }
        self.stack
            .extend(ids.iter().copied().filter(|&f| self.faces[f as usize].head != NONE));
        Ok(())
    }

    /// Main loop: repeatedly adds the farthest outside point of some face.
    fn run(&mut self) -> Result<(), HullError> {
        let mut budget = self.pts.len() + 1;
        while let Some(f) = self.stack.pop() {
            let face = &self.faces[f as usize];
            if !face.alive || face.head == NONE {
                continue;
            }
            if budget == 0 {
                return Err(HullError::Internal("quickhull made no progress"));
            }
            budget -= 1;
            let eye = face.furthest;
            self.add_point(eye, f)?;
        }
        Ok(())
    }

    /// Adds `eye` (strictly above face `start`): finds the visible faces, replaces them by a cone
    /// of new faces over the horizon and redistributes their outside points.
    fn add_point(&mut self, eye: u32, start: u32) -> Result<(), HullError> {
        self.find_visible(eye, start)?;
        self.build_cone(eye)?;
        let visible = std::mem::take(&mut self.visible);
        let new_faces = std::mem::take(&mut self.new_faces);
        for &f in &visible {
            let mut p = self.faces[f as usize].head;
            while p != NONE {
                let nxt = self.next[p as usize];
                if p != eye {
                    self.assign(p, &new_faces);
                }
                p = nxt;
            }
            let face = &mut self.faces[f as usize];
            face.alive = false;
            face.head = NONE;
            self.free.push(f);
        }
        self.stack.extend(
            new_faces
                .iter()
                .copied()
                .filter(|&f| self.faces[f as usize].head != NONE),
        );
        self.visible = visible;
        self.new_faces = new_faces;
        Ok(())
    }

    /// Breadth-first search of the faces `eye` is strictly above, recording the horizon edges
    /// (visible face edge `a -> b`, invisible neighbour). With exact predicates the visible set is
    /// a disk, so its boundary is one simple cycle.
    fn find_visible(&mut self, eye: u32, start: u32) -> Result<(), HullError> {
        self.stamp = self.stamp.wrapping_add(1);
        let s = self.stamp;
        self.visible.clear();
        self.horizon.clear();
        {
            let f = &mut self.faces[start as usize];
            f.visit = s;
            f.visible = true;
        }
        self.visible.push(start);
        let mut i = 0;
        while i < self.visible.len() {
            let f = self.visible[i];
            i += 1;
            let face = self.faces[f as usize];
            for k in 0..3 {
                let g = face.adj[k];
                if g == NONE || !self.faces.get(g as usize).is_some_and(|x| x.alive) {
                    return Err(HullError::Internal("broken face adjacency"));
                }
                if self.faces[g as usize].visit != s {
                    let vis = self.above(g, eye);
                    let gf = &mut self.faces[g as usize];
                    gf.visit = s;
                    gf.visible = vis;
                    if vis {
                        self.visible.push(g);
                    }
                }
                if !self.faces[g as usize].visible {
                    self.horizon.push((face.v[k], face.v[(k + 1) % 3], g));
                }
            }
        }
        Ok(())
    }

    /// Creates the cone of faces `(a, b, eye)` over the horizon and links them to each other and
    /// to the faces beyond the horizon.
    fn build_cone(&mut self, eye: u32) -> Result<(), HullError> {
        let s = self.stamp;
        self.new_faces.clear();
        let horizon = std::mem::take(&mut self.horizon);
        for &(a, b, g) in &horizon {
            let nf = self.alloc_face([a, b, eye]);
            let Some(j) = edge_index(&self.faces[g as usize].v, b, a) else {
                return Err(HullError::Internal("horizon edge missing in neighbour"));
            };
            self.faces[g as usize].adj[j] = nf;
            self.faces[nf as usize].adj[0] = g;
            if self.start_stamp[a as usize] == s {
                return Err(HullError::Internal("horizon is not a simple cycle"));
            }
            self.start_stamp[a as usize] = s;
            self.start_of[a as usize] = nf;
            self.new_faces.push(nf);
        }
        self.horizon = horizon;
        for i in 0..self.new_faces.len() {
            let nf = self.new_faces[i];
            let b = self.faces[nf as usize].v[1];
            if self.start_stamp[b as usize] != s {
                return Err(HullError::Internal("horizon is not closed"));
            }
            let m = self.start_of[b as usize];
            self.faces[nf as usize].adj[1] = m;
            self.faces[m as usize].adj[2] = nf;
        }
        Ok(())
    }

    /// The alive faces as a compact triangle mesh.
    fn into_mesh(self) -> Result<TriMesh, HullError> {
        let mut id = vec![NONE; self.faces.len()];
        let mut tris = Vec::new();
        for (i, f) in self.faces.iter().enumerate() {
            if f.alive {
                id[i] = tris.len() as u32;
                tris.push(f.v);
            }
        }
        let mut adj = Vec::with_capacity(tris.len());
        for f in self.faces.iter().filter(|f| f.alive) {
            let mut a = [NONE; 3];
            for (slot, &g) in a.iter_mut().zip(&f.adj) {
                *slot = id.get(g as usize).copied().unwrap_or(NONE);
                if *slot == NONE {
                    return Err(HullError::Internal("face adjacent to a dead face"));
                }
            }
            adj.push(a);
        }
        Ok(TriMesh { tris, adj })
    }
}

/// Position `i` of the directed edge `from -> to` in triangle `v` (`v[i] == from`).
#[inline]
fn edge_index(v: &[u32; 3], from: u32, to: u32) -> Option<usize> {
    (0..3).find(|&i| v[i] == from && v[(i + 1) % 3] == to)
}

// ---------------------------------------------------------------------------------------------
// Solids: merging coplanar triangles into polygon faces.

#[derive(Clone, Copy, PartialEq, Eq)]
enum MergeMode {
    /// Triangles within `tol` of the face plane.
    Tolerance,
    /// Exactly coplanar triangles only (`orient3d == 0`): always a convex polygon.
    Exact,
    /// No merging: the triangles themselves.
    Off,
}

/// Region growing over the triangle mesh. Per-triangle float data is computed once; scratch
/// arrays are stamped instead of cleared.
struct Merger<'a> {
    pts: &'a [V3],
    tol: f64,
    mesh: &'a TriMesh,
    /// Unnormalised normal (twice the area vector), its length and the centroid per triangle.
    cross: Vec<V3>,
    len: Vec<f64>,
    centroid: Vec<V3>,
    /// Triangle height (`2 area / longest edge`): how reliable its float normal is.
    height: Vec<f64>,
    /// Triangles by decreasing area: seeds are the most reliable planes.
    order: Vec<u32>,
    region_of: Vec<u32>,
    vert_stamp: Vec<u32>,
    vert_next: Vec<u32>,
    stamp: u32,
}

impl<'a> Merger<'a> {
    fn new(pts: &'a [V3], tol: f64, mesh: &'a TriMesh) -> Self {
        let m = mesh.tris.len();
        let mut cross_v = Vec::with_capacity(m);
        let mut len = Vec::with_capacity(m);
        let mut centroid = Vec::with_capacity(m);
        let mut height = Vec::with_capacity(m);
        for t in &mesh.tris {
            let (a, b, c) = (pts[t[0] as usize], pts[t[1] as usize], pts[t[2] as usize]);
            // Accurate products: a skinny triangle's plane stays good enough to merge its
            // coplanar neighbour (the naive cross product errs by eps * |e1| |e2|).
            let n = cross_accurate(sub(b, a), sub(c, a));
            let l = norm(n);
            let longest = norm(sub(b, a)).max(norm(sub(c, b))).max(norm(sub(a, c)));
            cross_v.push(n);
            len.push(l);
            centroid.push(scale(add(add(a, b), c), 1.0 / 3.0));
            height.push(if longest > 0.0 { l / longest } else { 0.0 });
        }
        let mut order: Vec<u32> = (0..m as u32).collect();
        order.sort_unstable_by(|&i, &j| len[j as usize].total_cmp(&len[i as usize]).then(i.cmp(&j)));
        Merger {
            pts,
            tol,
            mesh,
            cross: cross_v,
            len,
            centroid,
            height,
            order,
            region_of: vec![NONE; m],
            vert_stamp: vec![0; pts.len()],
            vert_next: vec![NONE; pts.len()],
            stamp: 0,
        }
    }

    /// Partitions the triangles into faces and returns each face's boundary loop
    /// (counter-clockwise seen from outside).
    fn merge(&mut self, mode: MergeMode) -> Vec<Vec<u32>> {
        self.region_of.fill(NONE);
        let mut loops: Vec<Vec<u32>> = Vec::new();
        let mut region: Vec<u32> = Vec::new();
        let mut lp: Vec<u32> = Vec::new();
        for oi in 0..self.order.len() {
            let seed = self.order[oi];
            if self.region_of[seed as usize] != NONE {
                continue;
            }
            let rid = loops.len() as u32;
            region.clear();
            let mut ok = false;
            if mode == MergeMode::Tolerance {
                self.grow(seed, rid, MergeMode::Tolerance, &mut region);
                ok = self.finish_region(rid, &region, &mut lp);
            }
            if !ok && mode != MergeMode::Off {
                self.reset(&region);
                self.grow(seed, rid, MergeMode::Exact, &mut region);
                ok = self.finish_region(rid, &region, &mut lp);
            }
            if !ok {
                self.reset(&region);
                region.clear();
                region.push(seed);
                self.region_of[seed as usize] = rid;
                lp.clear();
                lp.extend_from_slice(&self.mesh.tris[seed as usize]);
            }
            loops.push(lp.clone());
        }
        loops
    }

    fn reset(&mut self, region: &[u32]) {
        for &t in region {
            self.region_of[t as usize] = NONE;
        }
    }

    /// Grows region `rid` from `seed` over edge-adjacent unassigned triangles accepted by `mode`.
    /// In tolerance mode the reference plane is the area-weighted mean of the region's
    /// triangles, which gets more accurate as the region grows (a single small seed triangle's
    /// float normal is not accurate enough across a large face).
    fn grow(&mut self, seed: u32, rid: u32, mode: MergeMode, region: &mut Vec<u32>) {
        region.clear();
        region.push(seed);
        self.region_of[seed as usize] = rid;
        let s = seed as usize;
        let mut acc_n = self.cross[s];
        let mut acc_c = scale(self.centroid[s], self.len[s]);
        let mut acc_w = self.len[s];
        let seed_v = self.mesh.tris[s];
        let mut qi = 0;
        while qi < region.len() {
            let t = region[qi] as usize;
            qi += 1;
            for k in 0..3 {
                let u = self.mesh.adj[t][k];
                if self.region_of[u as usize] != NONE {
                    continue;
                }
                let accept = match mode {
                    MergeMode::Tolerance => self.accepts_tolerance(u, acc_n, acc_c, acc_w),
                    MergeMode::Exact => self.accepts_exact(u, seed_v),
                    MergeMode::Off => false,
                };
                if accept {
                    let ui = u as usize;
                    self.region_of[ui] = rid;
                    region.push(u);
                    acc_n = add(acc_n, self.cross[ui]);
                    acc_c = add(acc_c, scale(self.centroid[ui], self.len[ui]));
                    acc_w += self.len[ui];
                }
            }
        }
    }

    /// All vertices within `tol` of the region plane, and a normal that agrees with it unless
    /// the triangle is a sliver whose float normal means nothing.
    fn accepts_tolerance(&self, u: u32, acc_n: V3, acc_c: V3, acc_w: f64) -> bool {
        let nl = norm(acc_n);
        if !(nl > 0.0 && acc_w > 0.0) {
            return false;
        }
        let n = scale(acc_n, 1.0 / nl);
        let c = scale(acc_c, 1.0 / acc_w);
        let t = self.mesh.tris[u as usize];
        if t.iter().any(|&v| dot(n, sub(self.pts[v as usize], c)).abs() > self.tol) {
            return false;
        }
        dot(self.cross[u as usize], acc_n) > 0.0 || self.height[u as usize] <= SLIVER_FACTOR * self.tol
    }

    /// Exactly coplanar with the seed triangle. On a convex surface coplanar neighbours always
    /// face the same way, so no orientation test is needed.
    fn accepts_exact(&self, u: u32, seed_v: [u32; 3]) -> bool {
        let pt = |i: u32| coord3(self.pts[i as usize]);
        self.mesh.tris[u as usize]
            .iter()
            .all(|&v| seed_v.contains(&v) || orient3d(pt(seed_v[0]), pt(seed_v[1]), pt(seed_v[2]), pt(v)) == 0.0)
    }

    /// Extracts the region's boundary loop into `lp` and checks that the region is a disk with a
    /// planar, convex boundary whose plane faces the region's way; `false` if not.
    fn finish_region(&mut self, rid: u32, region: &[u32], lp: &mut Vec<u32>) -> bool {
        if !self.boundary_loop(rid, region, lp) {
            return false;
        }
        if region.len() == 1 {
            return true;
        }
        let (n, c) = newell(self.pts, lp);
        let nl = norm(n);
        if !(nl > 0.0 && nl.is_finite()) {
            return false;
        }
        let n = scale(n, 1.0 / nl);
        let offset = dot(n, c);
        let acc = region.iter().fold([0.0; 3], |acc, &t| add(acc, self.cross[t as usize]));
        if dot(acc, n) <= 0.0 {
            return false;
        }
        // Every vertex of the region, on the loop or interior (then dropped), near the plane,
        // up to the numerical error of the plane the body will compute for this loop.
        let angle = loop_angle_error(self.pts, lp);
        for &t in region {
            for &v in &self.mesh.tris[t as usize] {
                let p = self.pts[v as usize];
                let limit = REGION_SLACK * self.tol + angle * norm(sub(p, c));
                if (dot(n, p) - offset).abs() > limit {
                    return false;
                }
            }
        }
        // Convex within tol: no vertex deeper than tol inside the chord of its neighbours.
        let m = lp.len();
        for i in 0..m {
            let a = self.pts[lp[(i + m - 1) % m] as usize];
            let b = self.pts[lp[i] as usize];
            let c2 = self.pts[lp[(i + 1) % m] as usize];
            let chord = norm(sub(c2, a));
            if chord <= 0.0 {
                return false;
            }
            let bulge = dot(cross(sub(b, a), sub(c2, a)), n) / chord;
            if bulge < -self.tol {
                return false;
            }
        }
        true
    }

    /// The boundary half-edges of the region, chained into one loop; `false` if they do not form
    /// exactly one simple cycle (a region touching itself at a vertex, or with a hole).
    fn boundary_loop(&mut self, rid: u32, region: &[u32], lp: &mut Vec<u32>) -> bool {
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.vert_stamp.fill(0);
            self.stamp = 1;
        }
        let s = self.stamp;
        let mut count = 0usize;
        let mut first = NONE;
        for &t in region {
            let tv = self.mesh.tris[t as usize];
            for k in 0..3 {
                if self.region_of[self.mesh.adj[t as usize][k] as usize] == rid {
                    continue;
                }
                let (a, b) = (tv[k], tv[(k + 1) % 3]);
                if self.vert_stamp[a as usize] == s {
                    return false; // two boundary edges leave `a`: pinched
                }
                self.vert_stamp[a as usize] = s;
                self.vert_next[a as usize] = b;
                count += 1;
                first = a;
            }
        }
        if count < 3 {
            return false;
        }
        lp.clear();
        let mut v = first;
        loop {
            lp.push(v);
            if lp.len() > count || self.vert_stamp[v as usize] != s {
                return false;
            }
            v = self.vert_next[v as usize];
            if v == first {
                break;
            }
        }
        lp.len() == count
    }
}

/// Removes vertices that belong to exactly two faces and lie within `tol` of the edge those
/// faces would share without them (points on an edge of the hull). Each chain of such vertices
/// between two real corners is simplified by Douglas–Peucker, once, from its lower-numbered face;
/// a face is never reduced below three vertices. Topology is re-checked by the caller. Returns
/// whether anything was removed.
fn simplify_solid_faces(pts: &[V3], tol: f64, loops: &mut [Vec<u32>]) -> bool {
    let mut count = vec![0u32; pts.len()];
    for l in loops.iter() {
        for &v in l {
            count[v as usize] += 1;
        }
    }
    let mut half_edges: Vec<(u32, u32, u32)> = Vec::new();
    for (f, l) in loops.iter().enumerate() {
        for i in 0..l.len() {
            half_edges.push((l[i], l[(i + 1) % l.len()], f as u32));
        }
    }
    half_edges.sort_unstable();
    let face_across = |from: u32, to: u32| -> Option<u32> {
        half_edges
            .binary_search_by(|h| (h.0, h.1).cmp(&(to, from)))
            .ok()
            .map(|k| half_edges[k].2)
    };
    let mut removed = vec![false; pts.len()];
    let mut face_removed = vec![0usize; loops.len()];
    let mut chain: Vec<u32> = Vec::new();
    let mut keep: Vec<bool> = Vec::new();
    for a in 0..loops.len() {
        let l = &loops[a];
        let n = l.len();
        let Some(start) = (0..n).find(|&i| count[l[i] as usize] >= 3) else {
            continue;
        };
        let at = |j: usize| l[(start + j) % n];
        let mut j = 1;
        while j < n {
            if count[at(j) as usize] != 2 {
                j += 1;
                continue;
            }
            let j0 = j;
            while j < n && count[at(j) as usize] == 2 {
                j += 1;
            }
            // Run at(j0..j), between corners at(j0 - 1) and at(j) (at(n) == at(0)).
            let (u, w) = (at(j0 - 1), at(j));
            let Some(b) = face_across(u, at(j0)) else { continue };
            let b = b as usize;
            if b <= a || u == w {
                continue;
            }
            chain.clear();
            chain.extend((j0 - 1..=j).map(at));
            douglas_peucker(pts, &chain, tol, &mut keep);
            let drop = keep.iter().filter(|&&k| !k).count();
            if drop == 0 || n - face_removed[a] - drop < 3 || loops[b].len() - face_removed[b] - drop < 3 {
                continue;
            }
            for (k, &kp) in keep.iter().enumerate() {
                if !kp {
                    removed[chain[k] as usize] = true;
                }
            }
            face_removed[a] += drop;
            face_removed[b] += drop;
        }
    }
    if face_removed.iter().all(|&r| r == 0) {
        return false;
    }
    for l in loops.iter_mut() {
        l.retain(|&v| !removed[v as usize]);
    }
    true
}

/// Bound on the angular error (radians) of the float normal [`ConvexPolyhedron::from_faces`]
/// computes for a face with vertices `ids` (Newell's method in f64): each Newell term carries an
/// absolute error of a few `eps * |edge| * magnitude`, against a normal of length twice the area.
/// A vertex at distance `d` from the face centroid may therefore appear `angle * d` off the plane
/// for purely numerical reasons; for a skinny face this exceeds any fixed tolerance although the
/// face is exact. Infinite for a face without area.
fn plane_angle_error(pts: &[Point3<f64>], ids: &[u32]) -> f64 {
    let k = ids.len();
    let c = ids
        .iter()
        .fold(Point3::origin(), |acc: Point3<f64>, &v| acc + pts[v as usize].coords)
        / k.max(1) as f64;
    let mut area2 = nalgebra::Vector3::zeros();
    let mut perimeter = 0.0;
    let mut magnitude: f64 = 0.0;
    for i in 0..k {
        let p = pts[ids[i] as usize];
        let q = pts[ids[(i + 1) % k] as usize];
        area2 += (p - c).cross(&(q - c));
        perimeter += (q - p).norm();
        magnitude = magnitude.max(p.coords.amax());
    }
    let area2 = area2.norm();
    if area2 > 0.0 {
        8.0 * f64::EPSILON * magnitude * perimeter / area2
    } else {
        f64::INFINITY
    }
}

/// How far a flat or solid body is from passing [`ConvexPolyhedron::validate`], in units of its
/// tolerance, once each face is granted the numerical error of its own plane
/// ([`plane_angle_error`]): planarity of every face, and convexity (every vertex below every face
/// plane when `V * F` is small, otherwise every vertex next to an edge of the face; local
/// convexity of a closed surface implies global convexity). Structural failures (Euler's
/// formula, inward normals, a polygon's two faces not opposite) are errors.
fn body_excess(poly: &ConvexPolyhedron) -> Result<f64, TopologyError> {
    let (nv, nf) = (poly.num_vertices(), poly.num_faces());
    let full = nv.saturating_mul(nf) <= FULL_VALIDATE_LIMIT;
    match poly.kind() {
        BodyKind::Point | BodyKind::Segment => return Ok(0.0),
        BodyKind::Polygon => poly.validate(f64::INFINITY)?,
        BodyKind::Solid => {
            let e = poly.num_edges();
            let chi = nv as i64 - e as i64 + nf as i64;
            if chi != 2 {
                return Err(TopologyError::Euler { v: nv, e, f: nf, chi });
            }
        }
    }
    let tol = poly.tolerance();
    let pts = poly.vertices();
    let solid = poly.kind() == BodyKind::Solid;
    // Per face: its plane's angular error and its vertex mean; planarity on the way.
    let mut worst: f64 = 0.0;
    let mut face_info: Vec<(f64, Point3<f64>)> = Vec::with_capacity(nf);
    for f in 0..nf as u32 {
        let ids = poly.face(f);
        let angle = plane_angle_error(pts, ids);
        let c = ids
            .iter()
            .fold(Point3::origin(), |acc: Point3<f64>, &v| acc + pts[v as usize].coords)
            / ids.len() as f64;
        let plane = poly.plane(f);
        for &v in ids {
            let p = &pts[v as usize];
            worst = worst.max((plane.height(p).abs() - angle * (p - c).norm()).max(0.0) / tol);
        }
        face_info.push((angle, c));
    }
    if !solid {
        return Ok(worst);
    }
    // Outward normals: the centroid strictly below every plane, up to the plane's own error
    // (beyond that a face is inside out, which no slack repairs).
    for (f, &(angle, c)) in face_info.iter().enumerate() {
        let hc = poly.plane(f as u32).height(poly.centroid());
        if hc >= 0.0 && hc >= angle * (poly.centroid() - c).norm() {
            return Err(TopologyError::InwardNormal { face: f, height: hc });
        }
    }
    let excess = |f: u32, p: &Point3<f64>| {
        let (angle, c) = face_info[f as usize];
        (poly.plane(f).height(p) - angle * (p - c).norm()).max(0.0) / tol
    };
    if full {
        for f in 0..nf as u32 {
            for p in pts {
                worst = worst.max(excess(f, p));
            }
        }
        return Ok(worst);
    }
    // Local convexity: across each edge `v[j] -> v[j+1]` of face `g`, the vertices of `g` next
    // to that edge must be below the plane of the face `f` on the other side.
    for g in 0..nf as u32 {
        let gl = poly.face(g);
        let m = gl.len();
        for (j, &f) in poly.face_edge_opposites(g).iter().enumerate() {
            for w in [gl[(j + 2) % m], gl[(j + m - 1) % m]] {
                worst = worst.max(excess(f, &pts[w as usize]));
            }
        }
    }
    Ok(worst)
}

/// Keeps the best of a sequence of candidate bodies: the first whose excess is within
/// [`CHECK_SLACK`] wins; otherwise the one with the smallest excess (its faces are as exact as
/// the input allows, only the float planes of skinny faces are off); structural failures are
/// remembered for the error report.
#[derive(Default)]
struct BestBody {
    best: Option<(f64, ConvexPolyhedron)>,
    last_err: Option<TopologyError>,
}

impl BestBody {
    /// Offers a candidate; `true` if it is good enough to stop.
    fn offer(&mut self, candidate: Result<ConvexPolyhedron, TopologyError>) -> bool {
        let poly = match candidate {
            Ok(poly) => poly,
            Err(e) => {
                self.last_err = Some(e);
                return false;
            }
        };
        match body_excess(&poly) {
            Ok(x) => {
                let good = x <= CHECK_SLACK;
                if self.best.as_ref().is_none_or(|(bx, _)| x < *bx) {
                    self.best = Some((x, poly));
                }
                good
            }
            Err(e) => {
                self.last_err = Some(e);
                false
            }
        }
    }

    fn finish(self, work: &Work) -> Result<ConvexPolyhedron, HullError> {
        match self.best {
            Some((_, poly)) => Ok(poly),
            None => Err(body_error(
                work,
                self.last_err.unwrap_or(TopologyError::DegenerateNormal { face: 0 }),
            )),
        }
    }
}

/// A solid: exact Quickhull, then face merging with progressively more conservative variants
/// until the body passes the checks.
fn solid_body(points: &[Point3<f64>], work: &Work, simplex: [u32; 4]) -> Result<ConvexPolyhedron, HullError> {
    let mut qh = QuickHull::new(&work.pts, work.tol);
    qh.init(simplex)?;
    qh.run()?;
    let mesh = qh.into_mesh()?;
    let mut merger = Merger::new(&work.pts, work.tol, &mesh);
    let mut best = BestBody::default();
    'variants: for mode in [MergeMode::Tolerance, MergeMode::Exact, MergeMode::Off] {
        let mut loops = merger.merge(mode);
        let simplified = mode != MergeMode::Off && simplify_solid_faces(&work.pts, work.tol, &mut loops);
        if best.offer(build_body(points, work, BodyKind::Solid, loops)) {
            break 'variants;
        }
        // Merging is deterministic: regrowing is cheaper than keeping an unsimplified copy.
        if simplified && best.offer(build_body(points, work, BodyKind::Solid, merger.merge(mode))) {
            break 'variants;
        }
    }
    best.finish(work)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Quaternion, UnitQuaternion, Vector3};
    use proptest::prelude::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use std::collections::HashSet;
    use std::time::Instant;

    /// Containment slack (in tolerances) checked for every input point.
    const CONTAIN: f64 = 4.0;

    fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
        Point3::new(x, y, z)
    }

    fn cloud_tol(points: &[Point3<f64>]) -> f64 {
        let mut m: f64 = 0.0;
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for q in points {
            m = m.max(q.coords.amax());
            lo = lo.inf(&q.coords);
            hi = hi.sup(&q.coords);
        }
        ROUNDING_FACTOR * m.max((hi - lo).amax()).max(f64::MIN_POSITIVE)
    }

    fn random_rotation(rng: &mut ChaCha8Rng) -> UnitQuaternion<f64> {
        loop {
            let q = Quaternion::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            if q.norm() > 0.1 {
                return UnitQuaternion::from_quaternion(q);
            }
        }
    }

    fn transform(points: &[Point3<f64>], rot: &UnitQuaternion<f64>, offset: Vector3<f64>) -> Vec<Point3<f64>> {
        points.iter().map(|q| rot * q + offset).collect()
    }

    fn on_sphere(rng: &mut ChaCha8Rng, n: usize) -> Vec<Point3<f64>> {
        (0..n)
            .map(|_| loop {
                let v = Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
                let l = v.norm();
                if l > 0.1 && l <= 1.0 {
                    break Point3::from(v / l);
                }
            })
            .collect()
    }

    fn cube_corners(h: f64) -> Vec<Point3<f64>> {
        (0..8)
            .map(|i| {
                p(
                    if i & 1 == 0 { -h } else { h },
                    if i & 2 == 0 { -h } else { h },
                    if i & 4 == 0 { -h } else { h },
                )
            })
            .collect()
    }

    /// Distance from `q` to the segment `a`-`b`.
    fn seg_dist(q: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>) -> f64 {
        segment_distance(q.coords.into(), a.coords.into(), b.coords.into())
    }

    /// Distance from `q` to the triangle `a b c`: to its interior when `q` projects inside
    /// (normal from the accurate cross product, so slivers are handled), else to its edges.
    fn triangle_distance(q: V3, a: V3, b: V3, c: V3) -> f64 {
        let edges = segment_distance(q, a, b)
            .min(segment_distance(q, b, c))
            .min(segment_distance(q, c, a));
        let n = cross_accurate(sub(b, a), sub(c, a));
        let nl = norm(n);
        if nl <= 0.0 {
            return edges;
        }
        let inside = [(a, b), (b, c), (c, a)]
            .iter()
            .all(|&(u, v)| dot(cross_accurate(sub(v, u), sub(q, u)), n) >= 0.0);
        if inside {
            edges.min(dot(sub(q, a), n).abs() / nl)
        } else {
            edges
        }
    }

    /// Distance from `q` to a polygon body (a fan of triangles), independent of its float normal.
    /// Computed in coordinates scaled by `s` (a power of two keeping them near 1).
    fn polygon_distance(poly: &ConvexPolyhedron, q: &Point3<f64>, s: f64) -> f64 {
        let f = poly.face(0);
        let v = |i: usize| -> V3 { (poly.vertex(f[i]).coords * s).into() };
        let q: V3 = (q.coords * s).into();
        (1..f.len() - 1)
            .map(|i| triangle_distance(q, v(0), v(i), v(i + 1)))
            .fold(f64::INFINITY, f64::min)
            / s
    }

    /// Every property a hull must have: vertices are bitwise input points, every input point is
    /// inside within `CONTAIN` tolerances, and the body validates: strictly with
    /// `validate(4.0)` when `strict`, otherwise up to the numerical error of each face's float
    /// plane (skinny faces, see `plane_angle_error`). Large hulls are checked on a sample.
    fn check_with(points: &[Point3<f64>], poly: &ConvexPolyhedron, strict: bool) {
        let tol = cloud_tol(points);
        let (v, f) = (poly.num_vertices(), poly.num_faces());
        if strict && v * f <= 4_000_000 {
            poly.validate(4.0)
                .unwrap_or_else(|e| panic!("validate failed: {e} ({:?}, V {v} F {f})", poly.kind()));
        }
        let excess = body_excess(poly).unwrap_or_else(|e| panic!("invalid body: {e}"));
        assert!(excess <= 4.0, "excess {excess} (V {v} F {f})");
        let inputs: HashSet<[u64; 3]> = points
            .iter()
            .map(|q| [q.x.to_bits(), q.y.to_bits(), q.z.to_bits()])
            .collect();
        for q in poly.vertices() {
            assert!(
                inputs.contains(&[q.x.to_bits(), q.y.to_bits(), q.z.to_bits()]),
                "vertex {q:?} is not an input point"
            );
        }
        // Point and segment bodies may have any magnitude: measure in a frame scaled to ~1.
        let m = points.iter().fold(0.0f64, |m, q| m.max(q.coords.amax()));
        let s = if m > 0.0 {
            2f64.powi(-(binary_exponent(m) + 1))
        } else {
            1.0
        };
        let faces: Vec<(f64, Point3<f64>)> = (0..f as u32)
            .map(|fi| {
                let ids = poly.face(fi);
                let c = ids.iter().fold(Vector3::zeros(), |acc, &w| acc + poly.vertex(w).coords) / ids.len() as f64;
                (plane_angle_error(poly.vertices(), ids), Point3::from(c))
            })
            .collect();
        let cost = match poly.kind() {
            BodyKind::Polygon => v,
            BodyKind::Solid => f,
            _ => 1,
        };
        let step = (points.len() * cost / 20_000_000).max(1);
        for q in points.iter().step_by(step) {
            let out = match poly.kind() {
                BodyKind::Point => ((q - poly.vertex(0)) * s).norm() / s,
                BodyKind::Segment => seg_dist(&(q * s), &(poly.vertex(0) * s), &(poly.vertex(1) * s)) / s,
                BodyKind::Polygon => polygon_distance(poly, q, s),
                BodyKind::Solid => (0..f)
                    .map(|fi| poly.plane(fi as u32).height(q) - faces[fi].0 * (q - faces[fi].1).norm())
                    .fold(f64::NEG_INFINITY, f64::max),
            };
            assert!(
                out <= CONTAIN * tol,
                "point {q:?} is {out:e} outside ({:?}, tol {tol:e})",
                poly.kind()
            );
        }
    }

    fn check(points: &[Point3<f64>], poly: &ConvexPolyhedron) {
        check_with(points, poly, true)
    }

    /// A hull that must validate strictly.
    fn hull_ok(points: &[Point3<f64>]) -> ConvexPolyhedron {
        let poly = convex_hull(points).unwrap_or_else(|e| panic!("hull failed: {e}"));
        check_with(points, &poly, true);
        poly
    }

    /// A hull that may contain skinny faces (random and thin clouds).
    fn hull_conditioned(points: &[Point3<f64>]) -> ConvexPolyhedron {
        let poly = convex_hull(points).unwrap_or_else(|e| panic!("hull failed: {e}"));
        check_with(points, &poly, false);
        poly
    }

    /// A hull built with its own build time printed (checks excluded); `strict` as in
    /// [`check_with`].
    fn timed_hull(label: &str, points: &[Point3<f64>], strict: bool) -> ConvexPolyhedron {
        let start = Instant::now();
        let poly = convex_hull(points).unwrap_or_else(|e| panic!("hull failed: {e}"));
        eprintln!(
            "{label} ({} points): {:?}, V {} F {}",
            points.len(),
            start.elapsed(),
            poly.num_vertices(),
            poly.num_faces()
        );
        check_with(points, &poly, strict);
        poly
    }

    fn face_sizes(poly: &ConvexPolyhedron) -> Vec<usize> {
        let mut s: Vec<usize> = (0..poly.num_faces() as u32).map(|f| poly.face(f).len()).collect();
        s.sort_unstable();
        s
    }

    // --- input errors ---------------------------------------------------------------------

    #[test]
    fn empty_input_is_an_error() {
        assert_eq!(convex_hull(&[]).unwrap_err(), HullError::Empty);
    }

    #[test]
    fn non_finite_coordinates_are_reported_with_their_index() {
        let mut pts = cube_corners(1.0);
        pts[3].y = f64::NAN;
        match convex_hull(&pts).unwrap_err() {
            HullError::NonFinite { index: 3, coordinate } => assert!(coordinate[1].is_nan()),
            e => panic!("unexpected {e:?}"),
        }
        pts[3].y = 0.0;
        pts[5].z = f64::INFINITY;
        assert_eq!(
            convex_hull(&pts).unwrap_err(),
            HullError::NonFinite {
                index: 5,
                coordinate: [pts[5].x, pts[5].y, f64::INFINITY]
            }
        );
        pts[5].z = 1.0;
        pts[0].x = f64::NEG_INFINITY;
        assert!(matches!(
            convex_hull(&pts).unwrap_err(),
            HullError::NonFinite { index: 0, .. }
        ));
    }

    #[test]
    fn huge_solids_are_out_of_range_not_a_panic() {
        let pts: Vec<_> = cube_corners(1e200);
        assert!(matches!(convex_hull(&pts).unwrap_err(), HullError::OutOfRange { .. }));
        let tiny: Vec<_> = cube_corners(1e-200);
        assert!(matches!(convex_hull(&tiny).unwrap_err(), HullError::OutOfRange { .. }));
        // Points and segments have no normals: any finite magnitude works.
        let poly = hull_ok(&[p(1e300, -1e300, 0.0), p(1e300, -1e300, 0.0)]);
        assert_eq!(poly.kind(), BodyKind::Point);
        let poly = hull_ok(&[p(1e300, 0.0, 0.0), p(-1e300, 0.0, 0.0), p(0.0, 0.0, 0.0)]);
        assert_eq!(poly.kind(), BodyKind::Segment);
        let poly = hull_ok(&cube_corners(1e60));
        assert_eq!(poly.num_faces(), 6);
        let poly = hull_ok(&cube_corners(1e-60));
        assert_eq!(poly.num_faces(), 6);
    }

    // --- low-dimensional clouds -------------------------------------------------------------

    #[test]
    fn single_point_and_copies_give_a_point_body() {
        let poly = hull_ok(&[p(1.5, -2.0, 3.25)]);
        assert_eq!(poly.kind(), BodyKind::Point);
        assert_eq!(poly.num_faces(), 1);
        assert_eq!(poly.face(0), &[0]);
        assert_eq!(*poly.vertex(0), p(1.5, -2.0, 3.25));

        let copies = vec![p(1e6, 2e6, -3e6); 1000];
        let poly = hull_ok(&copies);
        assert_eq!((poly.kind(), poly.num_vertices()), (BodyKind::Point, 1));

        // A cluster within the tolerance of one point.
        let c = p(0.3, 0.1, -0.7);
        let tol = cloud_tol(&[c]);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let cluster: Vec<_> = (0..500)
            .map(|_| {
                c + Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                ) * 0.2
                    * tol
            })
            .collect();
        let poly = hull_ok(&cluster);
        assert_eq!(poly.kind(), BodyKind::Point);
        let zero = hull_ok(&[p(0.0, 0.0, 0.0), p(-0.0, 0.0, 0.0)]);
        assert_eq!(zero.kind(), BodyKind::Point);
    }

    #[test]
    fn two_points_give_a_segment() {
        let a = p(0.1, 0.2, 0.3);
        let b = p(-1.0, 4.0, 2.0);
        let poly = hull_ok(&[a, b, a, b]);
        assert_eq!(poly.kind(), BodyKind::Segment);
        assert_eq!(poly.num_vertices(), 2);
        assert_eq!(poly.face(0).len(), 2);
        let vs: HashSet<[u64; 3]> = poly
            .vertices()
            .iter()
            .map(|q| [q.x.to_bits(), q.y.to_bits(), q.z.to_bits()])
            .collect();
        assert!(vs.contains(&[a.x.to_bits(), a.y.to_bits(), a.z.to_bits()]));
        assert!(vs.contains(&[b.x.to_bits(), b.y.to_bits(), b.z.to_bits()]));
    }

    #[test]
    fn collinear_points_give_the_extreme_segment() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for &offset in &[0.0, 1e6] {
            let rot = random_rotation(&mut rng);
            let o = Vector3::new(offset, -offset, 0.5 * offset);
            let line: Vec<_> = (0..200).map(|i| p(i as f64 / 199.0 * 3.0 - 1.0, 0.0, 0.0)).collect();
            let mut pts = transform(&line, &rot, o);
            pts.reverse();
            pts.swap(0, 100);
            let poly = hull_ok(&pts);
            assert_eq!(poly.kind(), BodyKind::Segment, "offset {offset}");
            let ends = [rot * line[0] + o, rot * line[199] + o];
            for q in poly.vertices() {
                assert!(ends.iter().any(|e| e == q), "{q:?} is not an end");
            }
        }
    }

    #[test]
    fn three_points_give_a_triangle_polygon() {
        let pts = [p(0.0, 0.0, 0.0), p(1.0, 0.0, 0.0), p(0.0, 1.0, 0.5)];
        let poly = hull_ok(&pts);
        assert_eq!(poly.kind(), BodyKind::Polygon);
        assert_eq!(poly.num_faces(), 2);
        assert_eq!(face_sizes(&poly), vec![3, 3]);
        let (n0, n1) = (poly.plane(0).normal, poly.plane(1).normal);
        assert!((n0 + n1).norm() < 1e-12);
    }

    #[test]
    fn coplanar_points_give_a_polygon_without_collinear_vertices() {
        let square = [p(0.0, 0.0, 1.0), p(1.0, 0.0, 1.0), p(1.0, 1.0, 1.0), p(0.0, 1.0, 1.0)];
        let poly = hull_ok(&square);
        assert_eq!(poly.kind(), BodyKind::Polygon);
        assert_eq!(face_sizes(&poly), vec![4, 4]);
        let mut more = square.to_vec();
        more.extend([
            p(0.5, 0.5, 1.0),
            p(0.5, 0.0, 1.0),
            p(1.0, 0.25, 1.0),
            p(0.0, 0.75, 1.0),
            p(0.5, 1.0, 1.0),
        ]);
        let poly = hull_ok(&more);
        assert_eq!(face_sizes(&poly), vec![4, 4]);
        assert_eq!(poly.num_vertices(), 4);
    }

    #[test]
    fn flat_clouds_give_polygons() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for trial in 0..20 {
            let flat: Vec<_> = (0..300)
                .map(|_| p(rng.random_range(-1.0..1.0), rng.random_range(-2.0..2.0), 0.0))
                .collect();
            let poly = hull_ok(&flat);
            assert_eq!(poly.kind(), BodyKind::Polygon);
            // Rotated (planar only up to rounding) and translated.
            let offset = if trial % 2 == 0 { 0.0 } else { 1e6 };
            let pts = transform(
                &flat,
                &random_rotation(&mut rng),
                Vector3::new(offset, 0.3 * offset, -offset),
            );
            let rotated = hull_ok(&pts);
            assert_eq!(rotated.kind(), BodyKind::Polygon, "trial {trial}");
            assert_eq!(rotated.num_faces(), 2);
            let (f0, f1) = (rotated.face(0), rotated.face(1));
            let rev: Vec<u32> = f1.iter().rev().copied().collect();
            assert!((0..f0.len()).any(|s| (0..f0.len()).all(|i| f0[(i + s) % f0.len()] == rev[i])));
        }
    }

    #[test]
    fn rotated_grid_square_keeps_only_its_corners() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let grid: Vec<_> = (0..2500)
            .map(|i| p((i % 50) as f64 / 49.0, (i / 50) as f64 / 49.0, 0.0))
            .collect();
        for _ in 0..5 {
            let pts = transform(&grid, &random_rotation(&mut rng), Vector3::new(3.0, -2.0, 1.0));
            let poly = hull_ok(&pts);
            assert_eq!(poly.kind(), BodyKind::Polygon);
            assert_eq!(face_sizes(&poly), vec![4, 4]);
        }
    }

    #[test]
    fn circle_points_give_a_polygon_with_all_of_them() {
        let n = 100_000;
        let pts: Vec<_> = (0..n)
            .map(|i| {
                let t = i as f64 / n as f64 * std::f64::consts::TAU;
                p(t.cos(), t.sin(), 0.25)
            })
            .collect();
        let poly = timed_hull("circle", &pts, true);
        assert_eq!(poly.kind(), BodyKind::Polygon);
        assert_eq!(poly.num_vertices(), n);
    }

    #[test]
    fn thin_clouds_with_noise_are_solids() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for trial in 0..20 {
            let rot = random_rotation(&mut rng);
            let noise = if trial < 10 { 1e-9 } else { 1e-11 };
            let thin: Vec<_> = (0..400)
                .map(|_| {
                    p(
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-noise..noise),
                    )
                })
                .collect();
            let poly = hull_conditioned(&transform(&thin, &rot, Vector3::new(0.5, 0.0, -0.25)));
            assert_eq!(poly.kind(), BodyKind::Solid, "trial {trial}");
            assert!(poly.volume() > 0.0);
        }
    }

    #[test]
    fn slabs_near_the_tolerance_are_valid_either_way() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        for trial in 0..40 {
            let k = 0.5 + trial as f64 * 0.25;
            let base: Vec<_> = (0..200)
                .map(|_| p(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), 0.0))
                .collect();
            let tol = cloud_tol(&base);
            let mut pts: Vec<_> = base
                .iter()
                .map(|q| p(q.x, q.y, rng.random_range(-1.0..1.0) * k * tol))
                .collect();
            if trial % 2 == 1 {
                pts = transform(&pts, &random_rotation(&mut rng), Vector3::zeros());
            }
            hull_conditioned(&pts);
        }
    }

    // --- solids ---------------------------------------------------------------------------------

    fn platonic() -> Vec<(&'static str, Vec<Point3<f64>>, usize, usize)> {
        let phi = (1.0 + 5f64.sqrt()) / 2.0;
        let mut ico = Vec::new();
        let mut dod = cube_corners(1.0);
        for s1 in [-1.0, 1.0] {
            for s2 in [-1.0, 1.0] {
                ico.extend([p(0.0, s1, s2 * phi), p(s1, s2 * phi, 0.0), p(s1 * phi, 0.0, s2)]);
                dod.extend([
                    p(0.0, s1 / phi, s2 * phi),
                    p(s1 / phi, s2 * phi, 0.0),
                    p(s1 * phi, 0.0, s2 / phi),
                ]);
            }
        }
        let tet = vec![
            p(1.0, 1.0, 1.0),
            p(1.0, -1.0, -1.0),
            p(-1.0, 1.0, -1.0),
            p(-1.0, -1.0, 1.0),
        ];
        let oct = vec![
            p(1.0, 0.0, 0.0),
            p(-1.0, 0.0, 0.0),
            p(0.0, 1.0, 0.0),
            p(0.0, -1.0, 0.0),
            p(0.0, 0.0, 1.0),
            p(0.0, 0.0, -1.0),
        ];
        vec![
            ("tetrahedron", tet, 4, 3),
            ("cube", cube_corners(1.0), 6, 4),
            ("octahedron", oct, 8, 3),
            ("dodecahedron", dod, 12, 5),
            ("icosahedron", ico, 20, 3),
        ]
    }

    #[test]
    fn platonic_solids_have_their_faces() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for (name, pts, faces, size) in platonic() {
            for trial in 0..10 {
                let pts = if trial == 0 {
                    pts.clone()
                } else {
                    let o = if trial % 2 == 0 {
                        Vector3::new(1e6, -2e6, 5e5)
                    } else {
                        Vector3::new(0.1, 0.2, 0.3)
                    };
                    transform(&pts, &random_rotation(&mut rng), o)
                };
                let poly = hull_ok(&pts);
                assert_eq!(poly.kind(), BodyKind::Solid);
                assert_eq!(poly.num_faces(), faces, "{name} trial {trial}");
                assert_eq!(poly.num_vertices(), pts.len(), "{name}");
                assert!(
                    face_sizes(&poly).iter().all(|&s| s == size),
                    "{name}: {:?}",
                    face_sizes(&poly)
                );
            }
        }
    }

    /// Rotated boxes of aspect up to 1e6 stay boxes. Their long faces are exact but so skinny
    /// that the polyhedron's Newell planes drift by more than the fixed tolerance of
    /// `validate(4.0)` from aspect ~1e3 on; the conditioned check grants that drift.
    #[test]
    fn thin_rods_are_boxes() {
        let mut rng = ChaCha8Rng::seed_from_u64(22);
        for &w in &[1e-2, 1e-3, 1e-4, 1e-6] {
            for _ in 0..20 {
                let rod: Vec<_> = (0..8)
                    .map(|i| p((i & 1) as f64, ((i >> 1) & 1) as f64 * w, ((i >> 2) & 1) as f64 * w))
                    .collect();
                let pts = transform(&rod, &random_rotation(&mut rng), Vector3::new(0.3, 0.2, 0.1));
                let poly = hull_conditioned(&pts);
                assert_eq!(face_sizes(&poly), vec![4; 6], "width {w}");
            }
        }
    }

    /// A cube with random points inside, on its faces and on its edges, and duplicated corners.
    fn cube_with_extras(rng: &mut ChaCha8Rng, h: f64) -> Vec<Point3<f64>> {
        let mut pts = cube_corners(h);
        for _ in 0..300 {
            let mut v = [
                rng.random_range(-h..h),
                rng.random_range(-h..h),
                rng.random_range(-h..h),
            ];
            let kind = rng.random_range(0..3);
            let a = rng.random_range(0..3);
            if kind >= 1 {
                v[a] = if rng.random_bool(0.5) { h } else { -h };
            }
            if kind == 2 {
                let b = (a + 1) % 3;
                v[b] = if rng.random_bool(0.5) { h } else { -h };
            }
            pts.push(p(v[0], v[1], v[2]));
        }
        pts.extend(cube_corners(h));
        pts
    }

    #[test]
    fn cube_with_points_inside_and_on_faces_and_edges() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        for _ in 0..10 {
            let pts = cube_with_extras(&mut rng, 1.0);
            let poly = hull_ok(&pts);
            assert_eq!(face_sizes(&poly), vec![4; 6]);
            assert_eq!(poly.num_vertices(), 8);
            assert!((poly.volume() - 8.0).abs() < 1e-12);
        }
    }

    #[test]
    fn rotated_and_translated_cubes_keep_six_faces() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for trial in 0..40 {
            let base = if trial % 2 == 0 {
                cube_corners(0.5)
            } else {
                cube_with_extras(&mut rng, 0.5)
            };
            let o = match trial % 4 {
                0 | 1 => Vector3::new(0.2, -0.1, 0.05),
                _ => Vector3::new(1e6, 1e6, -1e6),
            };
            let pts = transform(&base, &random_rotation(&mut rng), o);
            let poly = hull_ok(&pts);
            assert_eq!(face_sizes(&poly), vec![4; 6], "trial {trial}");
            assert_eq!(poly.num_vertices(), 8, "trial {trial}");
        }
    }

    #[test]
    fn tiny_bodies_keep_their_shape() {
        let mut rng = ChaCha8Rng::seed_from_u64(10);
        for &size in &[1e-4, 1e-8] {
            for trial in 0..10 {
                let base = cube_with_extras(&mut rng, size / 2.0);
                let o = if trial < 5 {
                    Vector3::zeros()
                } else {
                    Vector3::new(3.0 * size, -size, 0.5)
                };
                let pts = transform(&base, &random_rotation(&mut rng), o);
                let poly = hull_ok(&pts);
                assert_eq!(face_sizes(&poly), vec![4; 6], "size {size} trial {trial}");
            }
        }
        // 1e-4 at an offset of 1e6: 1e-10 rounding on a 1e-8 tolerance, still a cube.
        for _ in 0..5 {
            let pts = transform(
                &cube_corners(0.5e-4),
                &random_rotation(&mut rng),
                Vector3::new(1e6, 2e6, -1e6),
            );
            let poly = hull_ok(&pts);
            assert_eq!(face_sizes(&poly), vec![4; 6]);
        }
    }

    #[test]
    fn prisms_have_n_plus_two_faces() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for &n in &[3usize, 4, 5, 7, 12, 50, 200, 1000] {
            let mut base = Vec::new();
            for i in 0..n {
                let t = i as f64 / n as f64 * std::f64::consts::TAU;
                base.push(p(t.cos(), t.sin(), 0.0));
                base.push(p(t.cos(), t.sin(), 1.5));
            }
            let poly = hull_ok(&base);
            assert_eq!(poly.num_faces(), n + 2, "n = {n}");
            let rotated = transform(&base, &random_rotation(&mut rng), Vector3::new(-0.5, 2.0, 1.0));
            let poly = hull_ok(&rotated);
            assert_eq!(poly.num_faces(), n + 2, "rotated n = {n}");
        }
    }

    fn grid_on_cube_faces(m: usize) -> Vec<Point3<f64>> {
        let mut pts = Vec::new();
        let c = |i: usize| i as f64 / (m - 1) as f64 * 2.0 - 1.0;
        for a in 0..3 {
            for s in [-1.0, 1.0] {
                for i in 0..m {
                    for j in 0..m {
                        let mut v = [0.0; 3];
                        v[a] = s;
                        v[(a + 1) % 3] = c(i);
                        v[(a + 2) % 3] = c(j);
                        pts.push(p(v[0], v[1], v[2]));
                    }
                }
            }
        }
        pts
    }

    #[test]
    fn grid_on_cube_faces_merges_to_six_faces() {
        let pts = grid_on_cube_faces(200);
        let poly = timed_hull("grid on cube faces", &pts, true);
        assert_eq!(face_sizes(&poly), vec![4; 6]);
        assert_eq!(poly.num_vertices(), 8);
    }

    #[test]
    fn rotated_grid_on_cube_faces_merges_to_six_faces() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let grid = grid_on_cube_faces(60);
        for trial in 0..4 {
            let o = if trial % 2 == 0 {
                Vector3::zeros()
            } else {
                Vector3::new(1e6, 0.0, 1e6)
            };
            let pts = transform(&grid, &random_rotation(&mut rng), o);
            let poly = timed_hull("rotated grid", &pts, true);
            assert_eq!(poly.num_faces(), 6, "trial {trial}: {:?}", face_sizes(&poly));
        }
        let pts = transform(
            &grid_on_cube_faces(200),
            &random_rotation(&mut rng),
            Vector3::new(0.1, 0.2, 0.3),
        );
        let poly = timed_hull("rotated grid", &pts, true);
        assert_eq!(poly.num_faces(), 6);
    }

    #[test]
    fn random_points_on_a_sphere() {
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        for &n in &[10usize, 100, 2000] {
            let pts = on_sphere(&mut rng, n);
            let poly = hull_ok(&pts);
            assert_eq!(poly.num_vertices(), n);
        }
    }

    #[test]
    fn hundred_thousand_points_on_a_sphere() {
        let mut rng = ChaCha8Rng::seed_from_u64(14);
        let pts = on_sphere(&mut rng, 100_000);
        let start = Instant::now();
        let poly = convex_hull(&pts).expect("hull");
        eprintln!(
            "sphere of 100k points: {:?} ({} faces)",
            start.elapsed(),
            poly.num_faces()
        );
        check(&pts, &poly);
        assert_eq!(poly.num_vertices(), 100_000);
    }

    #[test]
    fn uv_sphere_with_repeated_poles() {
        let (rings, segs) = (200usize, 250usize);
        let mut pts = Vec::new();
        for i in 0..=rings {
            let th = i as f64 / rings as f64 * std::f64::consts::PI;
            for j in 0..segs {
                let ph = j as f64 / segs as f64 * std::f64::consts::TAU;
                pts.push(p(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()));
            }
        }
        let poly = timed_hull("uv sphere", &pts, true);
        // Poles collapse to one vertex each; every ring is a vertex ring.
        assert_eq!(poly.num_vertices(), (rings - 1) * segs + 2);
    }

    #[test]
    fn integer_points_on_a_sphere_are_exactly_cospherical() {
        let r2 = 25 * 25;
        let mut pts = Vec::new();
        for x in -25i32..=25 {
            for y in -25i32..=25 {
                let z2 = r2 - x * x - y * y;
                if z2 >= 0 {
                    let z = (z2 as f64).sqrt();
                    if z == z.round() {
                        pts.push(p(x as f64, y as f64, z));
                        pts.push(p(x as f64, y as f64, -z));
                    }
                }
            }
        }
        let poly = hull_ok(&pts);
        assert_eq!(poly.kind(), BodyKind::Solid);
    }

    #[test]
    fn duplicates_and_near_duplicates_are_welded() {
        let mut rng = ChaCha8Rng::seed_from_u64(15);
        let tol = cloud_tol(&cube_corners(1.0));
        let mut pts = Vec::new();
        for _ in 0..5 {
            for c in cube_corners(1.0) {
                pts.push(c);
                pts.push(
                    c + Vector3::new(
                        rng.random_range(-0.3..0.3),
                        rng.random_range(-0.3..0.3),
                        rng.random_range(-0.3..0.3),
                    ) * tol,
                );
            }
        }
        let poly = hull_ok(&pts);
        assert_eq!(poly.num_vertices(), 8);
        assert_eq!(face_sizes(&poly), vec![4; 6]);
    }

    #[test]
    fn random_clouds_of_many_shapes() {
        let mut rng = ChaCha8Rng::seed_from_u64(16);
        for trial in 0..300 {
            let n = rng.random_range(1..400);
            let coarse = rng.random_range(0..3);
            let mut pts: Vec<_> = (0..n)
                .map(|_| {
                    let mut v = Vector3::new(
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                    );
                    if coarse > 0 {
                        v = (v * 4.0 * coarse as f64).map(f64::round);
                    }
                    Point3::from(v)
                })
                .collect();
            if trial % 3 == 0 {
                pts = transform(&pts, &random_rotation(&mut rng), Vector3::new(1e3, 0.0, 0.0));
            }
            hull_conditioned(&pts);
        }
    }

    /// A triangulated cylinder as a mesh exporter writes it (vertex cloud of a robot link).
    fn cylinder(segments: usize, radius: f64, length: f64) -> Vec<Point3<f64>> {
        let mut pts = Vec::new();
        for i in 0..segments {
            let t = i as f64 / segments as f64 * std::f64::consts::TAU;
            pts.push(p(radius * t.cos(), radius * t.sin(), 0.0));
            pts.push(p(radius * t.cos(), radius * t.sin(), length));
        }
        pts.push(p(0.0, 0.0, 0.0));
        pts.push(p(0.0, 0.0, length));
        pts
    }

    #[test]
    fn cylinder_meshes_like_robot_links() {
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        for &segments in &[16usize, 64, 256] {
            for trial in 0..6 {
                let o = if trial < 3 {
                    Vector3::new(0.3, -0.2, 0.8)
                } else {
                    Vector3::new(1e3, 2e3, -5e2)
                };
                let pts = transform(&cylinder(segments, 0.05, 0.3), &random_rotation(&mut rng), o);
                let poly = hull_conditioned(&pts);
                assert_eq!(poly.num_faces(), segments + 2, "segments {segments} trial {trial}");
                assert_eq!(poly.num_vertices(), 2 * segments);
            }
        }
    }

    #[test]
    fn random_points_on_rotated_cube_faces() {
        let mut rng = ChaCha8Rng::seed_from_u64(18);
        let mut base = cube_corners(1.0);
        for _ in 0..100_000 {
            let mut v = [
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ];
            v[rng.random_range(0..3)] = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            base.push(p(v[0], v[1], v[2]));
        }
        let pts = transform(&base, &random_rotation(&mut rng), Vector3::new(0.5, 0.25, -0.125));
        let poly = timed_hull("random points on rotated cube faces", &pts, true);
        assert_eq!(face_sizes(&poly), vec![4; 6]);
    }

    /// The unit cube's corners plus `n` points on its faces, each moved off its face by up to
    /// `noise` (absolute).
    fn noisy_cube(rng: &mut ChaCha8Rng, n: usize, noise: f64) -> Vec<Point3<f64>> {
        let mut pts = cube_corners(1.0);
        for _ in 0..n {
            let mut v = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
            let a = rng.random_range(0..3);
            let s = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            v[a] = s * (1.0 + rng.random_range(-1.0..1.0) * noise);
            pts.push(p(v[0], v[1], v[2]));
        }
        pts
    }

    #[test]
    fn noise_below_the_tolerance_on_cube_faces_still_merges() {
        let mut rng = ChaCha8Rng::seed_from_u64(19);
        let tol = cloud_tol(&cube_corners(1.0));
        for &k in &[0.25, 0.5, 0.9] {
            let pts = noisy_cube(&mut rng, 5000, k * tol);
            let poly = hull_conditioned(&pts);
            assert_eq!(poly.num_faces(), 6, "noise {k} tol: {:?}", face_sizes(&poly));
        }
    }

    #[test]
    fn noise_above_the_tolerance_on_cube_faces_is_valid() {
        let mut rng = ChaCha8Rng::seed_from_u64(20);
        let tol = cloud_tol(&cube_corners(1.0));
        for &k in &[1.5, 3.0, 10.0, 100.0] {
            let pts = noisy_cube(&mut rng, 3000, k * tol);
            let pts = transform(&pts, &random_rotation(&mut rng), Vector3::zeros());
            hull_conditioned(&pts);
        }
    }

    #[test]
    fn large_clusters_weld_quickly() {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let mut pts = cube_corners(1.0);
        let tol = cloud_tol(&pts);
        for c in cube_corners(1.0) {
            for _ in 0..20_000 {
                let d = Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
                pts.push(c + d * 0.25 * tol);
            }
        }
        let poly = timed_hull("cube with clustered corners", &pts, true);
        assert_eq!(face_sizes(&poly), vec![4; 6]);
        // Clusters a few tolerances wide are tiny polytopes of their own: valid, not merged away.
        for q in pts.iter_mut().skip(8) {
            *q = Point3::from(q.coords.map(|c| c.signum()) + (q.coords - q.coords.map(|c| c.signum())) * 12.0);
        }
        timed_hull("cube with wider clusters", &pts, false);
    }

    /// Regression (found by `proptest_nearly_degenerate_clouds`): clusters on a line, so that
    /// the hull has needle triangles and a point lies beyond a needle's tip, barely above its
    /// plane. A margin-based "projects into the triangle" test let that point be dropped
    /// although it is 0.23 outside.
    #[test]
    fn point_beyond_a_needle_tip_is_kept() {
        let raw = [
            [-1.1949191968573811, 0.17849742941818816, -0.7350556310054367],
            [-1.0483715185129217, -0.12680298032492882, -0.36720316359151617],
            [-0.9018238401685121, -0.4321033900680557, 0.0006493038224357761],
            [-0.7552761618240345, -0.7374037998111603, 0.3685017712364205],
            [-0.7552761618240711, -0.7374037998111923, 0.368501771236424],
            [-0.6087284834796187, -1.0427042095542842, 0.7363542386503469],
            [-0.6087284834796195, -1.0427042095543169, 0.736354238650365],
            [-0.6087284834795992, -1.0427042095542836, 0.7363542386503797],
            [-0.15781656339538241, -0.8266525145203067, 0.7360295867391365],
            [-0.15781656339539785, -0.8266525145202713, 0.7360295867391538],
            [-0.1578165633953641, -0.8266525145202602, 0.7360295867391609],
            [0.15781656339537142, 0.8266525145202595, -0.7360295867391539],
            [0.15781656339538497, 0.8266525145203023, -0.7360295867391463],
            [0.6087284834796333, 1.0427042095542842, -0.7363542386503688],
            [0.7552761618240507, 0.7374037998111694, -0.3685017712363786],
            [1.1949191968573545, -0.17849742941822946, 0.7350556310054475],
            [1.1949191968573833, -0.17849742941818644, 0.7350556310054452],
        ];
        let pts: Vec<_> = raw.iter().map(|c| p(c[0], c[1], c[2])).collect();
        let poly = hull_conditioned(&pts);
        let q = pts[13];
        assert!(
            poly.vertices().contains(&q),
            "the point beyond the tip must be a vertex"
        );
    }

    fn cloud_strategy() -> impl Strategy<Value = Vec<Point3<f64>>> {
        let pt = (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0);
        (
            prop::collection::vec(pt, 1..80),
            0u8..6,    // shape modifier
            -8i32..=8, // decimal scale exponent
            0u8..3,    // offset class
            any::<[u32; 4]>(),
        )
            .prop_map(|(raw, shape, exp, off, rot)| {
                let scale = 10f64.powi(exp);
                let mut v: Vec<Vector3<f64>> = raw.iter().map(|&(x, y, z)| Vector3::new(x, y, z)).collect();
                match shape {
                    1 => v.iter_mut().for_each(|q| q.z = 0.0), // flat
                    2 => v.iter_mut().for_each(|q| {
                        q.y = 0.0;
                        q.z = 0.0
                    }), // collinear
                    3 => v.iter_mut().for_each(|q| *q = q.map(|c| (c * 2.0).round())), // lattice
                    4 => {
                        let dup: Vec<_> = v.iter().take(10).copied().collect();
                        v.extend(dup); // duplicates
                    }
                    5 => v.iter_mut().for_each(|q| {
                        let l = q.norm();
                        if l > 0.0 {
                            *q /= l
                        }
                    }), // sphere
                    _ => {}
                }
                let q = Quaternion::new(rot[0] as f64 + 1.0, rot[1] as f64, rot[2] as f64, rot[3] as f64);
                let r = UnitQuaternion::from_quaternion(q);
                let offset = match off {
                    0 => Vector3::zeros(),
                    1 => Vector3::new(3.0, -2.0, 1.0) * scale,
                    _ => Vector3::new(1e6, -1e6, 5e5),
                };
                v.iter().map(|q| Point3::from(r * (q * scale) + offset)).collect()
            })
    }

    /// Clouds built to be nearly degenerate at the tolerance scale: points of a lattice of
    /// `steps` values per axis with a few axes collapsed, perturbed by `noise` tolerances, then
    /// rotated and offset.
    fn degenerate_strategy() -> impl Strategy<Value = Vec<Point3<f64>>> {
        (
            prop::collection::vec((0u8..5, 0u8..5, 0u8..5), 1..120),
            0u8..8, // which axes collapse (bit mask)
            prop::sample::select(vec![0.0, 0.1, 0.5, 0.9, 1.1, 2.0, 5.0, 50.0]),
            any::<[u32; 4]>(),
            prop::sample::select(vec![0.0, 1.0, 1e6]),
            any::<u64>(),
        )
            .prop_map(|(cells, collapse, noise, rot, offset, seed)| {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let tol = ROUNDING_FACTOR * (2.0 + offset);
                let q = Quaternion::new(rot[0] as f64 + 1.0, rot[1] as f64, rot[2] as f64, rot[3] as f64);
                let r = UnitQuaternion::from_quaternion(q);
                cells
                    .iter()
                    .map(|&(i, j, k)| {
                        let mut v = Vector3::new(i as f64, j as f64, k as f64) * 0.5 - Vector3::repeat(1.0);
                        for a in 0..3 {
                            if collapse & (1 << a) != 0 {
                                v[a] = 0.0;
                            }
                            v[a] += rng.random_range(-1.0..1.0) * noise * tol;
                        }
                        Point3::from(r * v + Vector3::repeat(offset))
                    })
                    .collect()
            })
    }

    /// A solid of a known shape: 0 box (random points on its faces, corners included), 1 prism,
    /// 2 points on a sphere, 3 cylinder mesh. Returns the points and the face count expected
    /// when the noise is well below the tolerance (`None`: no expectation).
    fn shape_points(shape: u8, n: usize, aspect: f64, rng: &mut ChaCha8Rng) -> (Vec<Point3<f64>>, Option<usize>) {
        match shape {
            0 => {
                let h = Vector3::new(1.0, aspect, 0.5);
                let mut pts: Vec<_> = cube_corners(1.0)
                    .iter()
                    .map(|c| Point3::from(c.coords.component_mul(&h)))
                    .collect();
                for _ in 0..n {
                    let mut v = Vector3::new(
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                    );
                    v[rng.random_range(0..3)] = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                    pts.push(Point3::from(v.component_mul(&h)));
                }
                (pts, Some(6))
            }
            1 => {
                let k = 3 + n % 40;
                let mut pts = Vec::new();
                for i in 0..k {
                    let t = i as f64 / k as f64 * std::f64::consts::TAU;
                    pts.push(p(t.cos(), t.sin(), 0.0));
                    pts.push(p(t.cos(), t.sin(), aspect));
                }
                (pts, Some(k + 2))
            }
            2 => (on_sphere(rng, n.max(4)), None),
            _ => (cylinder(8 + n % 64, aspect.min(1.0) * 0.2, 1.0), Some(8 + n % 64 + 2)),
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse::<u32>().ok()).map_or(100, |c| c / 4 + 1),
            failure_persistence: None,
            ..ProptestConfig::default()
        })]

        /// Known solids, perturbed by `noise` tolerances, rotated, scaled and offset: always
        /// valid, and with noise well below the tolerance they keep their faces.
        #[test]
        fn proptest_structured_solids(
            shape in 0u8..4,
            n in 4usize..1500,
            aspect in prop::sample::select(vec![1.0, 0.3, 0.05]),
            noise in prop::sample::select(vec![0.0, 0.05, 0.2, 1.0, 3.0, 30.0]),
            size_exp in -4i32..=4,
            offset in prop::sample::select(vec![0.0, 10.0, 1e6]),
            seed in any::<u64>(),
        ) {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let (base, faces) = shape_points(shape, n, aspect, &mut rng);
            let size = 10f64.powi(size_exp);
            let rot = random_rotation(&mut rng);
            let o = Vector3::new(offset, -0.5 * offset, 0.25 * offset);
            let exact: Vec<_> = base.iter().map(|q| rot * (q * size) + o).collect();
            let tol = cloud_tol(&exact);
            let pts: Vec<_> = exact
                .iter()
                .map(|q| {
                    let jitter = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
                    q + jitter * noise * tol
                })
                .collect();
            let poly = convex_hull(&pts).map_err(|e| TestCaseError::fail(format!("{e}")))?;
            check_with(&pts, &poly, false);
            // Faces stay faces when the jitter keeps every face within a fraction of the
            // tolerance of its plane (four points jittered by 0.05 tol in each coordinate are),
            // and when the shape's features are far above the tolerance: a 1e-4 body at 1e6 has
            // a tolerance of 1e-8, and vertices of its fine cylinders then stick out of their
            // neighbours' chord by less than that (they are legitimately dropped).
            if let (Some(f), true) = (faces, noise <= 0.05 && tol < 1e-9 * size) {
                prop_assert_eq!(poly.num_faces(), f, "faces {:?}", face_sizes(&poly));
            }
        }
    }

    proptest! {
        // 400 cases by default; PROPTEST_CASES overrides (the explicit config would hide it).
        #![proptest_config(ProptestConfig {
            cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(400),
            failure_persistence: None,
            ..ProptestConfig::default()
        })]

        #[test]
        fn proptest_nearly_degenerate_clouds(pts in degenerate_strategy()) {
            let poly = convex_hull(&pts).map_err(|e| TestCaseError::fail(format!("{e}")))?;
            check_with(&pts, &poly, false);
        }

        #[test]
        fn proptest_random_clouds(pts in cloud_strategy()) {
            let poly = convex_hull(&pts).map_err(|e| TestCaseError::fail(format!("{e}")))?;
            check_with(&pts, &poly, false);
        }

        #[test]
        fn proptest_extreme_magnitudes_never_panic(
            raw in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0), 1..40),
            exp in -300i32..=300,
            flat in any::<bool>(),
        ) {
            let s = 10f64.powi(exp);
            let pts: Vec<_> = raw.iter().map(|&(x, y, z)| p(x * s, y * s, if flat { 0.0 } else { z * s })).collect();
            match convex_hull(&pts) {
                Ok(poly) => check_with(&pts, &poly, false),
                Err(HullError::OutOfRange { .. }) => prop_assert!(exp.abs() > 60, "exp {}", exp),
                Err(e) => prop_assert!(false, "unexpected error {}", e),
            }
        }
    }
}
