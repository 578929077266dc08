//! The GJK simplex on `B - A` (up to four points with their vertex indices and barycentric
//! weights) and the closest points of a segment and a triangle to the origin.

use super::basic::TINY;
use super::{Pt3, Vec3};
use crate::geometry::numerics::clamp01;

/// GJK simplex on `B - A`: points `w = b[ib] - a[ia]` with barycentric weights.
#[derive(Clone, Copy)]
pub(super) struct Simplex {
    pub(super) w: [Vec3; 4],
    pub(super) ia: [u32; 4],
    pub(super) ib: [u32; 4],
    pub(super) lam: [f64; 4],
    pub(super) n: usize,
}

impl Simplex {
    pub(super) fn new() -> Self {
        Simplex { w: [Vec3::zeros(); 4], ia: [0; 4], ib: [0; 4], lam: [0.0; 4], n: 0 }
    }

    pub(super) fn contains(&self, ia: usize, ib: usize) -> bool {
        (0..self.n).any(|k| self.ia[k] as usize == ia && self.ib[k] as usize == ib)
    }

    pub(super) fn push(&mut self, w: Vec3, ia: usize, ib: usize) {
        let n = self.n;
        self.w[n] = w;
        self.ia[n] = ia as u32;
        self.ib[n] = ib as u32;
        self.n = n + 1;
    }

    /// Keeps the entries `idx` with weights `lam`, dropping zero weights.
    pub(super) fn keep(&mut self, idx: &[usize], lam: &[f64]) {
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
    pub(super) fn solve(&mut self) -> Option<Vec3> {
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
    pub(super) fn solve_faces(&mut self) -> Vec3 {
        const FACES: [[usize; 3]; 4] = [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]];
        let mut best = (Vec3::zeros(), [0.0; 3], 0usize, f64::INFINITY);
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

    pub(super) fn points(&self, a: &[Pt3], b: &[Pt3]) -> (Pt3, Pt3) {
        let mut x = Vec3::zeros();
        let mut y = Vec3::zeros();
        for k in 0..self.n {
            x += a[self.ia[k] as usize].coords * self.lam[k];
            y += b[self.ib[k] as usize].coords * self.lam[k];
        }
        (Pt3::from(x), Pt3::from(y))
    }
}

/// Closest point of segment `[a, b]` to the origin and its barycentric weights.
#[inline]
pub(super) fn seg_origin(a: &Vec3, b: &Vec3) -> (Vec3, [f64; 2]) {
    let d = b - a;
    let dd = d.norm_squared();
    let t = if dd > TINY { clamp01(-a.dot(&d) / dd) } else { 0.0 };
    (a + d * t, [1.0 - t, t])
}

/// Closest point of triangle `abc` to the origin and its barycentric weights (Voronoi-region
/// tests after Ericson, with every division guarded and a fallback to the best edge when the
/// face-region weights are not all positive, e.g. for a degenerate triangle).
pub(super) fn tri_origin(a: &Vec3, b: &Vec3, c: &Vec3) -> (Vec3, [f64; 3]) {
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
