//! Small loops (triangles, quads: up to [`SMALL_PAIRS`] edge pairs): the complete enumeration,
//! made cheap by certificates and lower bounds.

use super::basic::{edge_count, edge_plane_lb, fmax, fmin, next, Best, Tol};
use super::intersection::{classify, cross_dir, finish, scan, Classified};
use super::plane::{inside, LoopPlane};
use super::segment::{edge_pair_dir, seg_seg};
use super::{PolygonDistance, Pt3, Vec3};

/// Largest loop handled by the brute-force path (heights are kept in stack arrays of this size).
pub(super) const SMALL_MAX: usize = 8;
/// Largest number of edge pairs handled by the brute-force path.
pub(super) const SMALL_PAIRS: usize = 16;

/// Small loops: heights, intersection test, enumeration with early certificates.
#[inline]
pub(super) fn small_impl(a: &[Pt3], fa: Option<&LoopPlane>, b: &[Pt3], fb: Option<&LoopPlane>) -> PolygonDistance {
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

/// Index of the smallest `|h|`.
#[inline(always)]
pub(super) fn argmin_abs(h: &[f64]) -> usize {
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
pub(super) fn argmax_dot(poly: &[Pt3], dir: &Vec3) -> usize {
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
pub(super) fn project_all(a: &[Pt3], b: &[Pt3], u: &Vec3, pa: &mut [f64], pb: &mut [f64]) -> (usize, f64, usize, f64) {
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
#[inline]
pub(super) fn small_distance(
    a: &[Pt3],
    fa: Option<&LoopPlane>,
    ha: &[f64],
    b: &[Pt3],
    fb: Option<&LoopPlane>,
    hb: &[f64],
    cl: &Classified,
    tol: &Tol,
) -> Best {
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
    let mut sa = Vec3::zeros();
    for p in a {
        sa += p.coords;
    }
    let mut sb = Vec3::zeros();
    for q in b {
        sb += q.coords;
    }
    let dir = sb * ka as f64 - sa * kb as f64;
    let mut pa = [f64::INFINITY; SMALL_MAX];
    let mut pb = [f64::NEG_INFINITY; SMALL_MAX];
    let (imax, jmin) = (argmax_dot(a, &dir), argmax_dot(b, &(-dir)));
    let (nea, neb) = (edge_count(ka), edge_count(kb));
    // Start with the edge ending at the support vertex, then the one leaving it, and so on.
    let i0 = if nea > 1 {
        if imax == 0 {
            nea - 1
        } else {
            imax - 1
        }
    } else {
        0
    };
    let j0 = if neb > 1 {
        if jmin == 0 {
            neb - 1
        } else {
            jmin - 1
        }
    } else {
        0
    };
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
