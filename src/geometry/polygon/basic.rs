//! The small pieces every stage of the polygon distance shares: NaN-free min and max, loop
//! magnitude and indexing, the best pair so far, the pair's tolerances, and the lower bound of
//! an edge against a plane.

use super::Pt3;

pub(super) const EPS: f64 = f64::EPSILON;
/// "Within rounding of the other plane" for the coplanar case, in units of `ε · scale`.
const COPLANAR_FACTOR: f64 = 64.0;
/// Accepted duality gap of a certified answer, in units of `ε · scale`.
const CERT_FACTOR: f64 = 4.0;
/// GJK's own stopping gap, in units of `ε · scale`. GJK only supplies a candidate (polished and
/// certified afterwards); iterating it to the certificate's precision wastes time in near-tie
/// directions (parallel faces), where its progress is pure rounding.
const GJK_FACTOR: f64 = 8.0;
/// Below this squared length a segment is a point (only guards divisions; any larger value is
/// handled by the formulas).
pub(super) const TINY: f64 = f64::MIN_POSITIVE;

/// `max` without NaN handling (a single `maxsd`; inputs are finite).
#[inline(always)]
pub(super) fn fmax(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

#[inline(always)]
pub(super) fn fmin(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// Largest absolute coordinate of a point.
#[inline(always)]
pub(super) fn amax3(p: &Pt3) -> f64 {
    fmax(fmax(p.x.abs(), p.y.abs()), p.z.abs())
}

/// Largest absolute coordinate of a loop.
#[inline]
pub(super) fn loop_mag(poly: &[Pt3]) -> f64 {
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

/// Number of edges of a loop: `k` for polygons, 1 for a segment, and one zero-length edge for a
/// point (so that point–edge pairs are handled by the segment–segment routine).
#[inline(always)]
pub(super) fn edge_count(k: usize) -> usize {
    if k >= 3 {
        k
    } else {
        1
    }
}

#[inline(always)]
pub(super) fn next(i: usize, k: usize) -> usize {
    if i + 1 >= k {
        0
    } else {
        i + 1
    }
}

/// Best pair found so far.
#[derive(Clone, Copy, Debug)]
pub(super) struct Best {
    pub(super) d2: f64,
    pub(super) pa: Pt3,
    pub(super) pb: Pt3,
}

/// Tolerances, all proportional to the magnitude of the coordinates.
#[derive(Clone, Copy, Debug)]
pub(super) struct Tol {
    /// "Within rounding of the other plane" (coplanar case).
    pub(super) coplanar: f64,
    /// Accepted duality gap.
    pub(super) cert: f64,
    /// GJK's stopping gap.
    pub(super) gjk: f64,
    /// Walking slack of the hill-climbing supports, per unit of direction length: covers
    /// rounding-level non-convexity of the loops (the hull builder's tolerance is `64 ε scale`).
    pub(super) climb: f64,
}

impl Tol {
    #[inline]
    pub(super) fn new(scale: f64) -> Self {
        let scale = scale.max(TINY);
        Tol {
            coplanar: COPLANAR_FACTOR * EPS * scale,
            cert: CERT_FACTOR * EPS * scale,
            gjk: GJK_FACTOR * EPS * scale,
            climb: 64.0 * EPS * scale,
        }
    }
}

/// Lower bound on the distance from edge `(h0, h1)` (heights of its ends) to the other plane.
#[inline(always)]
pub(super) fn edge_plane_lb(h0: f64, h1: f64) -> f64 {
    if h0 > 0.0 && h1 > 0.0 {
        h0.min(h1)
    } else if h0 < 0.0 && h1 < 0.0 {
        -(h0.max(h1))
    } else {
        0.0
    }
}
