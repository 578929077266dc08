//! The intersection test of two polygons: heights of each loop above the other's plane (one pass
//! per loop, which also yields the ends of its crossing with that plane), sidedness, coplanarity
//! within rounding, and the transversal test of the crossing ends against the other polygon.
//! Also the final result from the best pair under the coplanar-overlap rule.

use super::basic::{amax3, fmax, fmin, loop_mag, Best, Tol};
use super::plane::{inside, LoopPlane};
use super::{PolygonDistance, Pt3, Vec3};

/// Outcome of the intersection test.
pub(super) struct Classified {
    /// A strictly on one side of B's plane (A cannot touch B).
    pub(super) a_side: bool,
    pub(super) b_side: bool,
    /// Every vertex of one loop within rounding of the other's plane, both straddling.
    pub(super) coplanar: bool,
    /// A transversal crossing was found: the common point.
    pub(super) common: Option<Pt3>,
}

/// One pass over a loop against the other loop's plane: heights (min, max; stored into `out`
/// when it is long enough), the largest absolute coordinate, and the two extreme points (along
/// `d`) of the loop's crossing with the plane: the ends of `A ∩ plane(B)`, each interpolated on
/// an edge at a sign change of the heights (or a vertex at height exactly 0).
#[derive(Clone, Copy)]
pub(super) struct Scan {
    pub(super) lo: f64,
    pub(super) hi: f64,
    pub(super) mag: f64,
    pub(super) cross: Option<(Pt3, Pt3)>,
    /// Vertex of smallest `|h|` (the lowest, when the loop is on one side of the plane).
    pub(super) low: usize,
}

#[inline]
pub(super) fn scan(poly: &[Pt3], other: Option<&LoopPlane>, d: &Vec3, out: &mut [f64]) -> Scan {
    let Some(f) = other else {
        return Scan { lo: f64::INFINITY, hi: f64::NEG_INFINITY, mag: loop_mag(poly), cross: None, low: 0 };
    };
    let k = poly.len();
    let store = out.len() >= k;
    let mut mag: f64 = 0.0;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut ext: Option<(f64, Pt3, f64, Pt3)> = None;
    let mut add = |c: Pt3| {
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
pub(super) fn cross_dir(fa: Option<&LoopPlane>, fb: Option<&LoopPlane>) -> Vec3 {
    match (fa, fb) {
        (Some(x), Some(y)) => x.n.cross(&y.n),
        _ => Vec3::zeros(),
    }
}

/// The intersection test (`docs/qldpa.md`, "Intersection test"): sidedness, coplanarity within rounding, and the
/// transversal test of the (at most four) ends of `A ∩ plane(B)` and `B ∩ plane(A)` against the
/// other polygon.
#[inline]
pub(super) fn classify(
    a: &[Pt3],
    fa: Option<&LoopPlane>,
    b: &[Pt3],
    fb: Option<&LoopPlane>,
    sa: &Scan,
    sb: &Scan,
    tol: &Tol,
) -> Classified {
    let a_side = fb.is_some() && (sa.lo > 0.0 || sa.hi < 0.0);
    let b_side = fa.is_some() && (sb.lo > 0.0 || sb.hi < 0.0);
    let may_cross = !a_side && !b_side;
    let coplanar = may_cross
        && ((fb.is_some() && sa.hi.max(-sa.lo) <= tol.coplanar) || (fa.is_some() && sb.hi.max(-sb.lo) <= tol.coplanar));
    let mut common = None;
    if may_cross && !coplanar {
        let test = |cross: Option<(Pt3, Pt3)>, other: &[Pt3], f: Option<&LoopPlane>| -> Option<Pt3> {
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
pub(super) fn finish(best: &Best, coplanar: bool, tol: &Tol) -> PolygonDistance {
    if coplanar && best.d2 <= 4.0 * tol.coplanar * tol.coplanar {
        // Coplanar within rounding and overlapping within rounding.
        return PolygonDistance::common(nalgebra::center(&best.pa, &best.pb));
    }
    PolygonDistance::separated(best.pa, best.pb, best.d2)
}
