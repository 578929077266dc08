//! Large loops: the GJK candidate, its polish and duality certificate, the intersection test when
//! the certificate does not prove separation, the exact members at the supports, and the pruned
//! enumeration as the last resort.

use super::basic::{edge_count, next, Best, Tol};
use super::duality::DualityCert;
use super::gjk::{gjk, sample_point};
use super::intersection::{classify, cross_dir, finish, scan};
use super::plane::{inside, LoopPlane};
use super::polish::polish;
use super::refine::refine;
use super::segment::{edge_pair_dir, seg_seg};
use super::{PolygonDistance, Pt3, Stats, Vec3};

/// Large loops: GJK candidate, polish, duality certificate; the intersection test only when the
/// certificate does not already prove separation; exact members at the supports and at the
/// lowest vertices when it fails; the pruned exact enumeration as the last resort.
///
/// The magnitude of the coordinates (which sets the tolerances) is first bounded from below by
/// a few vertices: a smaller tolerance only makes the certificate stricter, so the full O(k)
/// magnitude pass is deferred to the heights scans, which are needed only when that check fails
/// or the intersection test must run.
pub(super) fn large_impl(
    a: &[Pt3],
    fa: Option<&LoopPlane>,
    b: &[Pt3],
    fb: Option<&LoopPlane>,
    st: &mut Stats,
) -> PolygonDistance {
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
    let dir = |best: &Best, u: Option<Vec3>| u.unwrap_or_else(|| (best.pb - best.pa) / best.d2.sqrt());
    let touching = |best: &Best, tol: &Tol| !(best.d2.sqrt() > tol.cert);

    // Stage 1: the certificate along the candidate's direction (one exact scan).
    let mut cert = None;
    if !touching(&best, &tol) {
        let c = DualityCert::new(a, b, &best, dir(&best, u_exact));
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
            let (side, s, poly, f, other) =
                if a_to_b { (cl.a_side, &sa, a, fb, b) } else { (cl.b_side, &sb, b, fa, a) };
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
                let c = DualityCert::new(a, b, &best, if v == Vec3::zeros() { dir(&best, None) } else { v });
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
pub(super) const CERT_ROUNDS: usize = 2;

/// The exact members at the support vertices `ia` (of A along u) and `ib` (of B along -u): each
/// vertex against the other polygon's interior, and the edges around `ia` against the edges
/// around `ib`. Returns the best pair if it beats `best`, with its exact direction.
pub(super) fn support_members(
    a: &[Pt3],
    fa: Option<&LoopPlane>,
    ia: usize,
    b: &[Pt3],
    fb: Option<&LoopPlane>,
    ib: usize,
    best: &Best,
) -> Option<(Best, Vec3)> {
    let mut out: Option<(Best, Vec3)> = None;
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
                let u = if d2 > 0.0 {
                    edge_pair_dir(&p, &q, &(a[i1] - a[i]), &(b[j1] - b[j]), s, t, d2.sqrt())
                } else {
                    Vec3::zeros()
                };
                out = Some((Best { d2, pa: p, pb: q }, u));
            }
        }
    }
    out
}
