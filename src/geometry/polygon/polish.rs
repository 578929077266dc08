//! Exact closest points of the feature pair behind a GJK candidate: GJK certifies distances, not
//! the position of points along directions where the distance is flat.

use super::basic::Best;
use super::plane::{closest_on_poly, inside, LoopPlane};
use super::segment::{edge_pair_dir, seg_seg};
use super::simplex::Simplex;
use super::{Pt3, Vec3};

/// A feature of a loop, as identified from the vertex indices of a GJK simplex.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum LoopFeature {
    Vertex(usize),
    Edge(usize, usize),
    /// Three distinct vertices, or two that are not adjacent: a point of the interior.
    Interior,
}

/// The feature spanned by the distinct indices `idx` (also returns them, for the inside hint).
pub(super) fn feature(idx: &[u32], k: usize) -> (LoopFeature, [usize; 3], usize) {
    let mut d = [0usize; 3];
    let mut n = 0;
    for &i in idx {
        let i = i as usize;
        if !d[..n].contains(&i) && n < 3 {
            d[n] = i;
            n += 1;
        }
    }
    let f = match n {
        1 => LoopFeature::Vertex(d[0]),
        2 => {
            let (i, j) = (d[0].min(d[1]), d[0].max(d[1]));
            if j == i + 1 {
                LoopFeature::Edge(i, j)
            } else if i == 0 && j + 1 == k {
                LoopFeature::Edge(j, i)
            } else {
                LoopFeature::Interior
            }
        }
        _ => LoopFeature::Interior,
    };
    (f, d, n)
}

/// Is `q` inside the polygon? First tries the triangle of three of its vertices (`hint`, a
/// subset of the polygon, hence sufficient), then the full O(k) test.
#[inline]
pub(super) fn inside_hinted(poly: &[Pt3], f: &LoopPlane, hint: &[usize; 3], nh: usize, q: &Pt3) -> bool {
    if nh == 3 {
        let tri = [poly[hint[0]], poly[hint[1]], poly[hint[2]]];
        if inside(&tri, f.drop, q) {
            return true;
        }
    }
    inside(poly, f.drop, q)
}

/// Exact closest points of the feature pair behind the GJK candidate.
///
/// GJK certifies the *distance* to rounding, but along directions in which the distance is flat
/// (second order: the lateral position of the foot of a vertex on a face, the parameters of two
/// crossing edges) its points can be off by `sqrt(tol · d)`. Recomputing the pair in closed form
/// for the identified features (vertex–vertex, vertex–edge, edge–edge, or the orthogonal
/// projection onto a face when it falls inside) restores accurate points; the result is never
/// farther than the candidate (up to rounding), since the candidate's points lie on those
/// features.
pub(super) fn polish(
    a: &[Pt3],
    fa: Option<&LoopPlane>,
    b: &[Pt3],
    fb: Option<&LoopPlane>,
    s: Option<&Simplex>,
    cand: &Best,
) -> Option<(Best, Option<Vec3>)> {
    let ((xa, hia, nha), (xb, hib, nhb)) = match s {
        Some(s) => (feature(&s.ia[..s.n], a.len()), feature(&s.ib[..s.n], b.len())),
        None => ((LoopFeature::Interior, [0; 3], 0), (LoopFeature::Interior, [0; 3], 0)),
    };
    let edge_pts = |poly: &[Pt3], f: LoopFeature| match f {
        LoopFeature::Vertex(i) => Some((poly[i], poly[i])),
        LoopFeature::Edge(i, j) => Some((poly[i], poly[j])),
        LoopFeature::Interior => None,
    };
    if let (Some((p0, p1)), Some((q0, q1))) = (edge_pts(a, xa), edge_pts(b, xb)) {
        let (s, t, pa, pb, d2) = seg_seg(&p0, &p1, &q0, &q1);
        let dn = d2.sqrt();
        let u = (dn > 0.0).then(|| edge_pair_dir(&pa, &pb, &(p1 - p0), &(q1 - q0), s, t, dn));
        return Some((Best { d2, pa, pb }, u));
    }
    if xb == LoopFeature::Interior {
        if let Some(f) = fb {
            let h = f.height(&cand.pa);
            let q = cand.pa - f.n * h;
            if inside_hinted(b, f, &hib, nhb, &q) {
                // q - pa = -h n: the exact direction is the face normal.
                let u = if h > 0.0 { -f.n } else { f.n };
                return Some((Best { d2: h * h, pa: cand.pa, pb: q }, Some(u)));
            }
            if let LoopFeature::Vertex(i) = xa {
                let (q, d2) = closest_on_poly(&a[i], b, Some(f));
                return Some((Best { d2, pa: a[i], pb: q }, None));
            }
        }
    }
    if xa == LoopFeature::Interior {
        if let Some(f) = fa {
            let h = f.height(&cand.pb);
            let p = cand.pb - f.n * h;
            if inside_hinted(a, f, &hia, nha, &p) {
                // pb - p = h n.
                let u = if h > 0.0 { f.n } else { -f.n };
                return Some((Best { d2: h * h, pa: p, pb: cand.pb }, Some(u)));
            }
            if let LoopFeature::Vertex(j) = xb {
                let (p, d2) = closest_on_poly(&b[j], a, Some(f));
                return Some((Best { d2, pa: p, pb: b[j] }, None));
            }
        }
    }
    None
}
