//! The pruned exact enumeration of the large path: every member (edge pair, vertex against the
//! other polygon) bounded below along the certificate's direction and by its distance to the
//! other plane, and evaluated only when that bound is below the best distance.

use super::basic::{edge_count, edge_plane_lb, fmax, fmin, next, Best, Tol};
use super::duality::DualityCert;
use super::plane::{inside, LoopPlane};
use super::segment::seg_seg;
use super::{Pt3, Stats};

/// Capacity of the stack buffer of surviving edges in the pruned enumeration (beyond it the
/// enumeration streams over all edges, still without allocating).
const SURVIVOR_CAP: usize = 64;

/// The complete enumeration, each member pruned by its lower bound
/// `max(D + slack_A + slack_B, distance to the other plane)` against `best - tol.cert`.
/// Support values are relative to the certificate's local origin.
#[allow(clippy::too_many_arguments)]
pub(super) fn refine(
    a: &[Pt3],
    fa: Option<&LoopPlane>,
    b: &[Pt3],
    fb: Option<&LoopPlane>,
    c: &DualityCert,
    best: &mut Best,
    tol: &Tol,
    st: &mut Stats,
) {
    let (ka, kb) = (a.len(), b.len());
    let (u, o, amax, bmin) = (&c.u, c.o, c.amax, c.bmin);
    let pu = |p: &Pt3| u.dot(&(p - o));
    let dsep = bmin - amax;
    // Members whose lower bound reaches `cut` cannot improve the best by more than tol.cert.
    let mut cut = best.d2.sqrt() - tol.cert;
    // Slack budget: sa + sb < cut - dsep.
    let mut budget = cut - dsep;
    if !(budget > 0.0) {
        return;
    }
    let hgt = |f: Option<&LoopPlane>, p: &Pt3| f.map_or(0.0, |f| f.height(p));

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

    let mut try_pair =
        |i: usize, i1: usize, j: usize, j1: usize, lb: f64, best: &mut Best, cut: &mut f64, budget: &mut f64| {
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
