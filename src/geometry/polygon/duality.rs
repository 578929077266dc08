//! The weak-duality bound of a candidate pair: for any unit `u`, every pair of points is at least
//! `min_B u·q - max_A u·p` apart, so a candidate within tolerance of that bound is optimal.

use super::basic::Best;
use super::{Pt3, Vec3};

/// The duality certificate of a candidate pair along a unit direction `u`: exact supports by
/// full scans, in coordinates relative to the candidate's point on A (so that the support
/// values carry errors of order ε·size, not ε·|coordinates|).
#[derive(Clone, Copy, Debug)]
pub(super) struct DualityCert {
    /// Local origin.
    pub(super) o: Pt3,
    pub(super) u: Vec3,
    /// `argmax_A u·(p - o)`, its value; `argmin_B u·(q - o)`, its value.
    pub(super) ia: usize,
    pub(super) amax: f64,
    pub(super) ib: usize,
    pub(super) bmin: f64,
    /// Duality gap `|candidate| - (bmin - amax)`: an upper bound on the candidate's excess.
    pub(super) gap: f64,
}

impl DualityCert {
    pub(super) fn new(a: &[Pt3], b: &[Pt3], best: &Best, u: Vec3) -> DualityCert {
        let o = best.pa;
        let scan_max = |poly: &[Pt3], u: &Vec3| -> (usize, f64) {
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
        DualityCert { o, u, ia, amax, ib, bmin, gap: best.d2.sqrt() - (bmin - amax) }
    }

    /// Separation along u: a lower bound on the distance (positive: disjoint).
    pub(super) fn sep(&self) -> f64 {
        self.bmin - self.amax
    }
}
