//! RViz markers of a [`Snapshot`]: one line per pair between its witness points, coloured from
//! red (touching) to green (`max_distance` or more); for a pair whose hulls overlap (or nest), an
//! arrow in [`OVERLAP_COLOR`] from `point_a` along the push-out normal, as long as the depth;
//! and, on request, the hulls themselves.

use crate::geometry::{ConvexPolyhedron, FaceId};
use crate::msgs::{ColorRGBA, Duration, Header, Marker, MarkerArray, Point, Pose, Quaternion, Time, Vector3};
use crate::scene::{BodyId, Scene};

use super::monitor::{PairOutcome, Snapshot};

/// Namespace of the witness-line markers (`id` = pair index).
pub const LINES_NS: &str = "distances";
/// Namespace of the hull markers (`id` = body index, links first).
pub const HULLS_NS: &str = "hulls";

/// Colour of the depth arrow of an overlapping pair (magenta: not on the red-green scale).
pub const OVERLAP_COLOR: ColorRGBA = ColorRGBA { r: 1.0, g: 0.0, b: 1.0, a: 1.0 };

/// Red at 0, yellow halfway, green at `max_distance` and beyond (overlaps are drawn as arrows in
/// [`OVERLAP_COLOR`] instead).
pub fn distance_color(distance: f64, max_distance: f64) -> ColorRGBA {
    let t = if max_distance > 0.0 { (distance / max_distance).clamp(0.0, 1.0) } else { 1.0 } as f32;
    let (r, g) = if t < 0.5 { (1.0, 2.0 * t) } else { (2.0 * (1.0 - t), 1.0) };
    ColorRGBA { r, g, b: 0.0, a: 1.0 }
}

fn point(p: &nalgebra::Point3<f64>) -> Point {
    Point { x: p.x, y: p.y, z: p.z }
}

/// Witness lines of every pair: ADD for pairs with a distance, DELETE for the others (so a
/// stale line never lingers in RViz). A pair whose interiors intersect gets an ARROW instead
/// (same namespace and id): from `point_a` to `point_a + depth · normal`, the translation of
/// body B that separates the hulls (shaft `line_width`, head twice as wide).
pub fn witness_markers(snapshot: &Snapshot, max_distance: f64, line_width: f64) -> MarkerArray {
    let header = Header { stamp: Time::from_nanos(snapshot.stamp_ns), frame_id: snapshot.frame_id.clone() };
    let markers = snapshot
        .pairs
        .iter()
        .map(|r| {
            let mut m = Marker {
                header: header.clone(),
                ns: LINES_NS.into(),
                id: r.pair as i32,
                pose: Pose::default(),
                ..Default::default()
            };
            match &r.outcome {
                PairOutcome::Computed { result, .. } if result.status.penetrates() => {
                    let depth = result.penetration_depth();
                    m.type_ = Marker::ARROW;
                    m.action = Marker::ADD;
                    m.scale = Vector3 { x: line_width, y: 2.0 * line_width, z: 0.0 };
                    m.color = OVERLAP_COLOR;
                    m.points = vec![point(&result.point_a), point(&(result.point_a + result.normal * depth))];
                    m.text = format!(
                        "{} - {}: overlap {:.4} m (signed distance {:.4} m)",
                        r.body_a.plain(),
                        r.body_b.plain(),
                        depth,
                        result.signed_distance
                    );
                }
                PairOutcome::Computed { result, .. } => {
                    m.type_ = Marker::LINE_LIST;
                    m.action = Marker::ADD;
                    m.scale = Vector3 { x: line_width, y: 0.0, z: 0.0 };
                    m.color = distance_color(result.distance, max_distance);
                    m.points = vec![point(&result.point_a), point(&result.point_b)];
                    m.text = format!("{} - {}: {:.4} m", r.body_a.plain(), r.body_b.plain(), result.distance);
                }
                _ => m.action = Marker::DELETE,
            }
            m
        })
        .collect();
    MarkerArray { markers }
}

fn hull_triangles(hull: &ConvexPolyhedron) -> Vec<Point> {
    let mut pts = Vec::new();
    for f in 0..hull.num_faces() {
        let face = hull.face_points(f as FaceId);
        for k in 1..face.len().saturating_sub(1) {
            pts.extend([point(&face[0]), point(&face[k]), point(&face[k + 1])]);
        }
    }
    pts
}

/// The monitored hulls as translucent triangle lists, each in its own frame (links in the link
/// frame, obstacles at their origin in their frame), so RViz moves them with TF.
pub fn hull_markers(scene: &Scene, stamp_ns: i64) -> MarkerArray {
    let mut markers = Vec::new();
    let ids = (0..scene.links().len()).map(BodyId::Link).chain((0..scene.obstacles().len()).map(BodyId::Obstacle));
    for (k, id) in ids.enumerate() {
        let (frame, pose) = match id {
            BodyId::Link(i) => (scene.links()[i].name.clone(), Pose::default()),
            BodyId::Obstacle(i) => {
                let o = &scene.obstacles()[i];
                let t = o.origin.translation.vector;
                let q = o.origin.rotation.quaternion();
                (
                    o.frame.clone(),
                    Pose {
                        position: Point { x: t.x, y: t.y, z: t.z },
                        orientation: Quaternion { x: q.i, y: q.j, z: q.k, w: q.w },
                    },
                )
            }
        };
        markers.push(Marker {
            header: Header { stamp: Time::from_nanos(stamp_ns), frame_id: frame },
            ns: HULLS_NS.into(),
            id: k as i32,
            type_: Marker::TRIANGLE_LIST,
            action: Marker::ADD,
            pose,
            scale: Vector3 { x: 1.0, y: 1.0, z: 1.0 },
            color: ColorRGBA { r: 0.3, g: 0.5, b: 0.9, a: 0.35 },
            lifetime: Duration::default(),
            frame_locked: true,
            points: hull_triangles(scene.hull(id)),
            ..Default::default()
        });
    }
    MarkerArray { markers }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_run_from_red_to_green() {
        assert_eq!(distance_color(0.0, 0.5), ColorRGBA { r: 1.0, g: 0.0, b: 0.0, a: 1.0 });
        assert_eq!(distance_color(0.25, 0.5), ColorRGBA { r: 1.0, g: 1.0, b: 0.0, a: 1.0 });
        assert_eq!(distance_color(9.0, 0.5), ColorRGBA { r: 0.0, g: 1.0, b: 0.0, a: 1.0 });
    }
}
