//! A polygon's plane as the distance code uses it (unit normal, an anchor vertex, the axis dropped
//! for 2D tests), the orientation-agnostic point-in-polygon test, and the nearest point of a loop
//! (point, segment or polygon) to a point.

use super::basic::{fmax, next, EPS};
use super::{Pt3, Vec3};
use crate::geometry::numerics::{newell_normal, point_segment};
use crate::geometry::polyhedron::Plane;

/// Edges shorter than this times the coordinates' magnitude are neutral in point-in-polygon tests.
const TINY_EDGE: f64 = 64.0 * EPS;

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
pub(super) struct LoopPlane {
    pub(super) n: Vec3,
    pub(super) o: Pt3,
    pub(super) drop: u8,
}

impl LoopPlane {
    #[inline(always)]
    pub(super) fn height(&self, p: &Pt3) -> f64 {
        self.n.dot(&(p - self.o))
    }
}

/// The plane of a loop with `>= 3` vertices. The caller's normal is used when it is (close to)
/// unit; a non-unit normal is normalized; a zero or non-finite one is replaced by Newell's
/// normal of the loop (relative to its first vertex, the anchor). `None` for points, segments
/// and loops without area.
#[inline]
pub(super) fn loop_plane(poly: &[Pt3], plane: &Plane) -> Option<LoopPlane> {
    if poly.len() < 3 {
        return None;
    }
    let n2 = plane.normal.norm_squared();
    let n = if n2.is_finite() && (n2 - 1.0).abs() <= 1e-9 {
        plane.normal
    } else if n2.is_finite() && n2 > 1e-200 {
        plane.normal / n2.sqrt()
    } else {
        newell_normal(poly.len(), |i| poly[i].coords, &poly[0].coords)?
    };
    let (ax, ay, az) = (n.x.abs(), n.y.abs(), n.z.abs());
    let drop = if ax >= ay && ax >= az {
        0
    } else if ay >= az {
        1
    } else {
        2
    };
    Some(LoopPlane { n, o: poly[0], drop })
}

/// Is `q` (a point in the polygon's plane, within rounding) inside the closed convex polygon?
/// 2D test after dropping the dominant normal axis. Orientation-agnostic: inside iff the edge
/// cross products do not take both signs (zero-length and rounding-length edges are neutral).
#[inline]
pub(super) fn inside(poly: &[Pt3], drop: u8, q: &Pt3) -> bool {
    match drop {
        0 => inside_with(poly, q, |p| (p.y, p.z)),
        1 => inside_with(poly, q, |p| (p.x, p.z)),
        _ => inside_with(poly, q, |p| (p.x, p.y)),
    }
}

#[inline(always)]
pub(super) fn inside_with(poly: &[Pt3], q: &Pt3, f: impl Fn(&Pt3) -> (f64, f64)) -> bool {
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
#[inline]
pub(super) fn closest_on_poly(p: &Pt3, poly: &[Pt3], face: Option<&LoopPlane>) -> (Pt3, f64) {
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
