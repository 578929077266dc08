//! Dropping vertices that lie within the tolerance of an edge (Douglas–Peucker): on the loop of
//! a flat polygon, and on the chains two faces of a solid share.

use super::vec3::{segment_distance, V3};

/// Removes loop vertices that lie within `tol` of the edge their neighbours would form.
/// Corners (farther than `tol` from the chord of their neighbours) are kept, and the chains
/// between consecutive corners are simplified by Douglas–Peucker, so every removed vertex is
/// within `tol` of the final polygon. Returns the loop unchanged if fewer than three corners.
pub(super) fn simplify_loop(pts: &[V3], lp: &[u32], tol: f64) -> Vec<u32> {
    let n = lp.len();
    let p = |i: usize| pts[lp[i % n] as usize];
    let corners: Vec<usize> = (0..n).filter(|&i| segment_distance(p(i), p(i + n - 1), p(i + 1)) > tol).collect();
    if corners.len() < 3 {
        return lp.to_vec();
    }
    let mut keep = vec![false; n];
    let mut chain: Vec<u32> = Vec::new();
    let mut chain_keep: Vec<bool> = Vec::new();
    for (ci, &c) in corners.iter().enumerate() {
        let next = corners[(ci + 1) % corners.len()];
        let end = if next > c { next } else { next + n };
        chain.clear();
        chain.extend((c..=end).map(|i| lp[i % n]));
        douglas_peucker(pts, &chain, tol, &mut chain_keep);
        for (j, &kp) in chain_keep.iter().enumerate() {
            if kp {
                keep[(c + j) % n] = true;
            }
        }
    }
    let out: Vec<u32> = (0..n).filter(|&i| keep[i]).map(|i| lp[i]).collect();
    if out.len() < 3 {
        lp.to_vec()
    } else {
        out
    }
}

/// Douglas–Peucker on the polyline `chain`: `keep[i]` is set for the endpoints and for every
/// vertex needed so that each dropped vertex is within `tol` of the kept polyline.
fn douglas_peucker(pts: &[V3], chain: &[u32], tol: f64, keep: &mut Vec<bool>) {
    keep.clear();
    keep.resize(chain.len(), false);
    if chain.is_empty() {
        return;
    }
    keep[0] = true;
    keep[chain.len() - 1] = true;
    let mut stack = vec![(0usize, chain.len() - 1)];
    while let Some((i, j)) = stack.pop() {
        if j <= i + 1 {
            continue;
        }
        let (a, b) = (pts[chain[i] as usize], pts[chain[j] as usize]);
        let mut far = (i, 0.0f64);
        for k in i + 1..j {
            let d = segment_distance(pts[chain[k] as usize], a, b);
            if d > far.1 {
                far = (k, d);
            }
        }
        if far.1 > tol {
            keep[far.0] = true;
            stack.push((i, far.0));
            stack.push((far.0, j));
        }
    }
}

/// Removes vertices that belong to exactly two faces and lie within `tol` of the edge those
/// faces would share without them (points on an edge of the hull). Each chain of such vertices
/// between two real corners is simplified by Douglas–Peucker, once, from its lower-numbered face;
/// a face is never reduced below three vertices. Topology is re-checked by the caller. Returns
/// whether anything was removed.
pub(super) fn simplify_solid_faces(pts: &[V3], tol: f64, loops: &mut [Vec<u32>]) -> bool {
    let mut count = vec![0u32; pts.len()];
    for l in loops.iter() {
        for &v in l {
            count[v as usize] += 1;
        }
    }
    let mut half_edges: Vec<(u32, u32, u32)> = Vec::new();
    for (f, l) in loops.iter().enumerate() {
        for i in 0..l.len() {
            half_edges.push((l[i], l[(i + 1) % l.len()], f as u32));
        }
    }
    half_edges.sort_unstable();
    let face_across = |from: u32, to: u32| -> Option<u32> {
        half_edges.binary_search_by(|h| (h.0, h.1).cmp(&(to, from))).ok().map(|k| half_edges[k].2)
    };
    let mut removed = vec![false; pts.len()];
    let mut face_removed = vec![0usize; loops.len()];
    let mut chain: Vec<u32> = Vec::new();
    let mut keep: Vec<bool> = Vec::new();
    for a in 0..loops.len() {
        let l = &loops[a];
        let n = l.len();
        let Some(start) = (0..n).find(|&i| count[l[i] as usize] >= 3) else {
            continue;
        };
        let at = |j: usize| l[(start + j) % n];
        let mut j = 1;
        while j < n {
            if count[at(j) as usize] != 2 {
                j += 1;
                continue;
            }
            let j0 = j;
            while j < n && count[at(j) as usize] == 2 {
                j += 1;
            }
            // Run at(j0..j), between corners at(j0 - 1) and at(j) (at(n) == at(0)).
            let (u, w) = (at(j0 - 1), at(j));
            let Some(b) = face_across(u, at(j0)) else { continue };
            let b = b as usize;
            if b <= a || u == w {
                continue;
            }
            chain.clear();
            chain.extend((j0 - 1..=j).map(at));
            douglas_peucker(pts, &chain, tol, &mut keep);
            let drop = keep.iter().filter(|&&k| !k).count();
            if drop == 0 || n - face_removed[a] - drop < 3 || loops[b].len() - face_removed[b] - drop < 3 {
                continue;
            }
            for (k, &kp) in keep.iter().enumerate() {
                if !kp {
                    removed[chain[k] as usize] = true;
                }
            }
            face_removed[a] += drop;
            face_removed[b] += drop;
        }
    }
    if face_removed.iter().all(|&r| r == 0) {
        return false;
    }
    for l in loops.iter_mut() {
        l.retain(|&v| !removed[v as usize]);
    }
    true
}
