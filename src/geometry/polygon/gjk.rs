//! GJK on the Minkowski difference `B - A` of two large loops, with supports by hill climbing
//! along the loops: it supplies a candidate pair (and its simplex), which the large path then
//! polishes and certifies.

use super::basic::{amax3, fmax, next, Best, Tol};
use super::simplex::Simplex;
use super::{Pt3, Stats, Vec3};

/// GJK iteration cap; the certificate and pruned enumeration make the answer exact regardless.
const GJK_MAX_ITER: usize = 64;

/// Index and value of a vertex (nearly) maximizing `dir · p`, by hill climbing along the loop
/// from `start` in both directions. For a convex loop `dir · p` is unimodal along the loop, with
/// flat runs only at its extreme levels or at duplicate vertices. Steps that decrease by less
/// than `slack` are taken (so duplicates and rounding-level non-convexity do not stop the climb),
/// but a direction is abandoned after [`CLIMB_PATIENCE`] consecutive steps without a new best, so
/// a near-tie plateau (a loop almost orthogonal to `dir`) costs O(1) instead of a full walk. The
/// result is only used to drive GJK; certificates use exact full scans.
#[inline]
pub(super) fn climb_max(poly: &[Pt3], dir: &Vec3, start: usize, slack: f64) -> (usize, f64) {
    let k = poly.len();
    let f = |i: usize| dir.dot(&poly[i].coords);
    let mut best = start;
    let mut bv = f(start);
    let mut visited = 1;
    for forward in [true, false] {
        let (mut i, mut fi) = (start, f(start));
        let mut idle = 0;
        while visited < k && idle < CLIMB_PATIENCE {
            let j = if forward {
                next(i, k)
            } else if i == 0 {
                k - 1
            } else {
                i - 1
            };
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
pub(super) const CLIMB_PATIENCE: u32 = 3;

/// Indices of four vertices spread along a loop.
#[inline(always)]
pub(super) fn sample_idx(k: usize) -> [usize; 4] {
    [0, k / 4, k / 2, (3 * k) / 4]
}

/// A point of the polygon near its middle, in O(1): the mean of four vertices spread along the
/// loop (a convex combination of vertices, hence a point of the polygon), and the largest
/// absolute coordinate among them (a lower bound on the loop's magnitude).
#[inline]
pub(super) fn sample_point(poly: &[Pt3]) -> (Pt3, f64) {
    let mut s = Vec3::zeros();
    let mut m: f64 = 0.0;
    for i in sample_idx(poly.len()) {
        s += poly[i].coords;
        m = fmax(m, amax3(&poly[i]));
    }
    (Pt3::from(s * 0.25), m)
}

/// The sample vertex maximizing `dir · p`: a starting point for a climb within `k/8` steps or so
/// of the support.
#[inline]
pub(super) fn sample_start(poly: &[Pt3], dir: &Vec3) -> usize {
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

/// Result of the GJK stage.
pub(super) struct GjkOut {
    pub(super) best: Best,
    /// A common point, when the simplex enclosed the origin (verified to rounding).
    pub(super) common: Option<Pt3>,
    /// The simplex that produced `best` (`None`: the starting pair).
    pub(super) simplex: Option<Simplex>,
}

/// GJK on `B - A` from the pair `(ca, cb)`, with hill-climbing supports. The returned points are
/// exact points of `A` and `B` (convex combinations of their vertices), whatever the
/// convergence; it stops at a duality gap of [`GJK_FACTOR`] `ε · scale`, on a repeated
/// support, when rounding prevents progress, or after [`GJK_MAX_ITER`] iterations.
pub(super) fn gjk(a: &[Pt3], b: &[Pt3], ca: Pt3, cb: Pt3, tol: &Tol, st: &mut Stats) -> GjkOut {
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
