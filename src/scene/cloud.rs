//! Point-cloud preparation before the hull: an exact interior cull (Akl–Toussaint) so that large
//! meshes reach the hull builder with mostly their outer points.
//!
//! The extreme points of the cloud in 26 directions span a polytope inside the cloud's hull; a
//! point strictly inside it (by a margin well above rounding) cannot be a hull vertex and is
//! dropped. Points on or near its boundary are kept, so the hull is unchanged.

use nalgebra::{Point3, Vector3};

use crate::geometry::{convex_hull, BodyKind};

/// Clouds smaller than this go to the hull as they are.
pub const CULL_MIN_POINTS: usize = 4096;

/// `points` without points strictly inside the hull of its extreme points (order kept).
pub fn cull_interior(points: Vec<Point3<f64>>) -> Vec<Point3<f64>> {
    if points.len() < CULL_MIN_POINTS {
        return points;
    }
    let mut dirs = Vec::with_capacity(26);
    for x in -1i32..=1 {
        for y in -1i32..=1 {
            for z in -1i32..=1 {
                if (x, y, z) != (0, 0, 0) {
                    dirs.push(Vector3::new(x as f64, y as f64, z as f64));
                }
            }
        }
    }
    let mut best = vec![(f64::NEG_INFINITY, 0usize); dirs.len()];
    for (i, p) in points.iter().enumerate() {
        for (k, d) in dirs.iter().enumerate() {
            let v = d.dot(&p.coords);
            if v > best[k].0 {
                best[k] = (v, i);
            }
        }
    }
    let mut ext: Vec<Point3<f64>> = best.iter().map(|&(_, i)| points[i]).collect();
    ext.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)).then(a.z.total_cmp(&b.z)));
    ext.dedup();
    let Ok(inner) = convex_hull(&ext) else { return points };
    if inner.kind() != BodyKind::Solid {
        return points;
    }
    // Margin: far above the rounding of a height evaluation at this magnitude.
    let margin = 1e-9 * inner.magnitude().max(inner.size());
    let planes = inner.planes().to_vec();
    points.into_iter().filter(|p| planes.iter().any(|pl| pl.height(p) > -margin)).collect()
}
