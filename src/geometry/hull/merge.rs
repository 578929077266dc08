//! Stage 6: merging coplanar triangles of the Quickhull surface into convex polygon faces by
//! region growing.

use nalgebra::Vector3;
use robust::orient3d;

use super::quickhull::TriMesh;
use super::vec3::{add, coord3, cross, cross_accurate, dot, norm, scale, sub, V3};
use super::NONE;
use crate::geometry::numerics::{loop_mean, newell_normal};

/// Slack (in tolerances) within which a merged face must be planar: tighter than the
/// `CHECK_SLACK` of the finished body (`validation`), so merging never uses up the room skinny
/// faces need.
const REGION_SLACK: f64 = 2.0;

/// A triangle whose height is below this many tolerances has an unreliable float normal: its
/// orientation is not used to refuse merging it into a neighbouring face.
const SLIVER_FACTOR: f64 = 16.0;

/// [`ConvexPolyhedron::plane_angle_error`](crate::geometry::ConvexPolyhedron::plane_angle_error)
/// for a loop in working coordinates.
fn loop_angle_error(pts: &[V3], ids: &[u32]) -> f64 {
    let k = ids.len();
    let c = scale(ids.iter().fold([0.0; 3], |acc, &v| add(acc, pts[v as usize])), 1.0 / k.max(1) as f64);
    let mut area2 = [0.0; 3];
    let mut perimeter = 0.0;
    let mut magnitude: f64 = 0.0;
    for i in 0..k {
        let p = pts[ids[i] as usize];
        let q = pts[ids[(i + 1) % k] as usize];
        area2 = add(area2, cross(sub(p, c), sub(q, c)));
        perimeter += norm(sub(q, p));
        magnitude = magnitude.max(p[0].abs()).max(p[1].abs()).max(p[2].abs());
    }
    let area2 = norm(area2);
    if area2 > 0.0 {
        8.0 * f64::EPSILON * magnitude * perimeter / area2
    } else {
        f64::INFINITY
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum MergeMode {
    /// Triangles within `tol` of the face plane.
    Tolerance,
    /// Exactly coplanar triangles only (`orient3d == 0`): always a convex polygon.
    Exact,
    /// No merging: the triangles themselves.
    Off,
}

/// Region growing over the triangle mesh. Per-triangle float data is computed once; scratch
/// arrays are stamped instead of cleared.
pub(super) struct Merger<'a> {
    pts: &'a [V3],
    tol: f64,
    mesh: &'a TriMesh,
    /// Unnormalised normal (twice the area vector), its length and the centroid per triangle.
    cross: Vec<V3>,
    len: Vec<f64>,
    centroid: Vec<V3>,
    /// Triangle height (`2 area / longest edge`): how reliable its float normal is.
    height: Vec<f64>,
    /// Triangles by decreasing area: seeds are the most reliable planes.
    order: Vec<u32>,
    region_of: Vec<u32>,
    vert_stamp: Vec<u32>,
    vert_next: Vec<u32>,
    stamp: u32,
}

impl<'a> Merger<'a> {
    pub(super) fn new(pts: &'a [V3], tol: f64, mesh: &'a TriMesh) -> Self {
        let m = mesh.tris.len();
        let mut cross_v = Vec::with_capacity(m);
        let mut len = Vec::with_capacity(m);
        let mut centroid = Vec::with_capacity(m);
        let mut height = Vec::with_capacity(m);
        for t in &mesh.tris {
            let (a, b, c) = (pts[t[0] as usize], pts[t[1] as usize], pts[t[2] as usize]);
            // Accurate products: a skinny triangle's plane stays good enough to merge its
            // coplanar neighbour (the naive cross product errs by eps * |e1| |e2|).
            let n = cross_accurate(sub(b, a), sub(c, a));
            let l = norm(n);
            let longest = norm(sub(b, a)).max(norm(sub(c, b))).max(norm(sub(a, c)));
            cross_v.push(n);
            len.push(l);
            centroid.push(scale(add(add(a, b), c), 1.0 / 3.0));
            height.push(if longest > 0.0 { l / longest } else { 0.0 });
        }
        let mut order: Vec<u32> = (0..m as u32).collect();
        order.sort_unstable_by(|&i, &j| len[j as usize].total_cmp(&len[i as usize]).then(i.cmp(&j)));
        Merger {
            pts,
            tol,
            mesh,
            cross: cross_v,
            len,
            centroid,
            height,
            order,
            region_of: vec![NONE; m],
            vert_stamp: vec![0; pts.len()],
            vert_next: vec![NONE; pts.len()],
            stamp: 0,
        }
    }

    /// Partitions the triangles into faces and returns each face's boundary loop
    /// (counter-clockwise seen from outside).
    pub(super) fn merge(&mut self, mode: MergeMode) -> Vec<Vec<u32>> {
        self.region_of.fill(NONE);
        let mut loops: Vec<Vec<u32>> = Vec::new();
        let mut region: Vec<u32> = Vec::new();
        let mut lp: Vec<u32> = Vec::new();
        for oi in 0..self.order.len() {
            let seed = self.order[oi];
            if self.region_of[seed as usize] != NONE {
                continue;
            }
            let rid = loops.len() as u32;
            region.clear();
            let mut ok = false;
            if mode == MergeMode::Tolerance {
                self.grow(seed, rid, MergeMode::Tolerance, &mut region);
                ok = self.finish_region(rid, &region, &mut lp);
            }
            if !ok && mode != MergeMode::Off {
                self.reset(&region);
                self.grow(seed, rid, MergeMode::Exact, &mut region);
                ok = self.finish_region(rid, &region, &mut lp);
            }
            if !ok {
                self.reset(&region);
                region.clear();
                region.push(seed);
                self.region_of[seed as usize] = rid;
                lp.clear();
                lp.extend_from_slice(&self.mesh.tris[seed as usize]);
            }
            loops.push(lp.clone());
        }
        loops
    }

    fn reset(&mut self, region: &[u32]) {
        for &t in region {
            self.region_of[t as usize] = NONE;
        }
    }

    /// Grows region `rid` from `seed` over edge-adjacent unassigned triangles accepted by `mode`.
    /// In tolerance mode the reference plane is the area-weighted mean of the region's
    /// triangles, which gets more accurate as the region grows (a single small seed triangle's
    /// float normal is not accurate enough across a large face).
    fn grow(&mut self, seed: u32, rid: u32, mode: MergeMode, region: &mut Vec<u32>) {
        region.clear();
        region.push(seed);
        self.region_of[seed as usize] = rid;
        let s = seed as usize;
        let mut acc_n = self.cross[s];
        let mut acc_c = scale(self.centroid[s], self.len[s]);
        let mut acc_w = self.len[s];
        let seed_v = self.mesh.tris[s];
        let mut qi = 0;
        while qi < region.len() {
            let t = region[qi] as usize;
            qi += 1;
            for k in 0..3 {
                let u = self.mesh.adj[t][k];
                if self.region_of[u as usize] != NONE {
                    continue;
                }
                let accept = match mode {
                    MergeMode::Tolerance => self.accepts_tolerance(u, acc_n, acc_c, acc_w),
                    MergeMode::Exact => self.accepts_exact(u, seed_v),
                    MergeMode::Off => false,
                };
                if accept {
                    let ui = u as usize;
                    self.region_of[ui] = rid;
                    region.push(u);
                    acc_n = add(acc_n, self.cross[ui]);
                    acc_c = add(acc_c, scale(self.centroid[ui], self.len[ui]));
                    acc_w += self.len[ui];
                }
            }
        }
    }

    /// All vertices within `tol` of the region plane, and a normal that agrees with it unless
    /// the triangle is a sliver whose float normal means nothing.
    fn accepts_tolerance(&self, u: u32, acc_n: V3, acc_c: V3, acc_w: f64) -> bool {
        let nl = norm(acc_n);
        if !(nl > 0.0 && acc_w > 0.0) {
            return false;
        }
        let n = scale(acc_n, 1.0 / nl);
        let c = scale(acc_c, 1.0 / acc_w);
        let t = self.mesh.tris[u as usize];
        if t.iter().any(|&v| dot(n, sub(self.pts[v as usize], c)).abs() > self.tol) {
            return false;
        }
        dot(self.cross[u as usize], acc_n) > 0.0 || self.height[u as usize] <= SLIVER_FACTOR * self.tol
    }

    /// Exactly coplanar with the seed triangle. On a convex surface coplanar neighbours always
    /// face the same way, so no orientation test is needed.
    fn accepts_exact(&self, u: u32, seed_v: [u32; 3]) -> bool {
        let pt = |i: u32| coord3(self.pts[i as usize]);
        self.mesh.tris[u as usize]
            .iter()
            .all(|&v| seed_v.contains(&v) || orient3d(pt(seed_v[0]), pt(seed_v[1]), pt(seed_v[2]), pt(v)) == 0.0)
    }

    /// Extracts the region's boundary loop into `lp` and checks that the region is a disk with a
    /// planar, convex boundary whose plane faces the region's way; `false` if not.
    fn finish_region(&mut self, rid: u32, region: &[u32], lp: &mut Vec<u32>) -> bool {
        if !self.boundary_loop(rid, region, lp) {
            return false;
        }
        if region.len() == 1 {
            return true;
        }
        // The plane exactly as `ConvexPolyhedron::from_faces` will compute it (Newell's normal
        // relative to the vertex mean), so the checks below see the body's own plane.
        let vertex = |i: usize| Vector3::from(self.pts[lp[i] as usize]);
        let c = loop_mean(lp.len(), vertex);
        let Some(n) = newell_normal(lp.len(), vertex, &c) else {
            return false;
        };
        let (n, c): (V3, V3) = (n.into(), c.into());
        let offset = dot(n, c);
        let acc = region.iter().fold([0.0; 3], |acc, &t| add(acc, self.cross[t as usize]));
        if dot(acc, n) <= 0.0 {
            return false;
        }
        // Every vertex of the region, on the loop or interior (then dropped), near the plane,
        // up to the numerical error of the plane the body will compute for this loop.
        let angle = loop_angle_error(self.pts, lp);
        for &t in region {
            for &v in &self.mesh.tris[t as usize] {
                let p = self.pts[v as usize];
                let limit = REGION_SLACK * self.tol + angle * norm(sub(p, c));
                if (dot(n, p) - offset).abs() > limit {
                    return false;
                }
            }
        }
        // Convex within tol: no vertex deeper than tol inside the chord of its neighbours.
        let m = lp.len();
        for i in 0..m {
            let a = self.pts[lp[(i + m - 1) % m] as usize];
            let b = self.pts[lp[i] as usize];
            let c2 = self.pts[lp[(i + 1) % m] as usize];
            let chord = norm(sub(c2, a));
            if chord <= 0.0 {
                return false;
            }
            let bulge = dot(cross(sub(b, a), sub(c2, a)), n) / chord;
            if bulge < -self.tol {
                return false;
            }
        }
        true
    }

    /// The boundary half-edges of the region, chained into one loop; `false` if they do not form
    /// exactly one simple cycle (a region touching itself at a vertex, or with a hole).
    fn boundary_loop(&mut self, rid: u32, region: &[u32], lp: &mut Vec<u32>) -> bool {
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.vert_stamp.fill(0);
            self.stamp = 1;
        }
        let s = self.stamp;
        let mut count = 0usize;
        let mut first = NONE;
        for &t in region {
            let tv = self.mesh.tris[t as usize];
            for k in 0..3 {
                if self.region_of[self.mesh.adj[t as usize][k] as usize] == rid {
                    continue;
                }
                let (a, b) = (tv[k], tv[(k + 1) % 3]);
                if self.vert_stamp[a as usize] == s {
                    return false; // two boundary edges leave `a`: pinched
                }
                self.vert_stamp[a as usize] = s;
                self.vert_next[a as usize] = b;
                count += 1;
                first = a;
            }
        }
        if count < 3 {
            return false;
        }
        lp.clear();
        let mut v = first;
        loop {
            lp.push(v);
            if lp.len() > count || self.vert_stamp[v as usize] != s {
                return false;
            }
            v = self.vert_next[v as usize];
            if v == first {
                break;
            }
        }
        lp.len() == count
    }
}
