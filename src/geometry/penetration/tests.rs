//! Unit tests of the penetration depth; the property runs against the oracle are in
//! `tests/penetration_vs_oracle.rs`.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use super::exhaustive_depth;
use crate::geometry::certificate::certify;
use crate::geometry::hull::convex_hull;
use crate::geometry::polyhedron::ConvexPolyhedron;
use crate::geometry::qldpa::qldpa_distance;
use crate::geometry::result::{ContactStatus, DepthExit, QueryParams};
use crate::geometry::shapes::parallelepiped;

fn pose(t: [f64; 3], axis_angle: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::from_scaled_axis(Vector3::from(axis_angle)),
    )
}

fn hull(points: &[[f64; 3]]) -> ConvexPolyhedron {
    let pts: Vec<Point3<f64>> = points.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect();
    convex_hull(&pts).expect("hull")
}

fn check(a: &ConvexPolyhedron, pa: &Isometry3<f64>, b: &ConvexPolyhedron, pb: &Isometry3<f64>) -> f64 {
    let r = qldpa_distance(a, pa, b, pb, &QueryParams::default(), None);
    assert!(r.status.penetrates(), "{r:?}");
    let (depth, _) = exhaustive_depth(a, pa, b, pb);
    assert!((r.signed_distance + depth).abs() <= 1e-12, "signed {} vs oracle depth {depth}\n{r:?}", r.signed_distance);
    let c = certify(a, pa, b, pb, &r);
    assert!(c.holds, "{c:?}\n{r:?}");
    -r.signed_distance
}

#[test]
fn boxes_overlapping_face_to_face_have_the_overlap_as_depth() {
    let a = parallelepiped(1.0, 1.0, 1.0);
    let d = check(&a, &pose([0.0; 3], [0.0; 3]), &a, &pose([1.9, 0.3, 0.2], [0.0; 3]));
    assert!((d - 0.1).abs() < 1e-14, "{d}");
}

#[test]
fn tiny_tetrahedra_from_the_first_property_failure() {
    let a = hull(&[
        [0.003361432919630508, 0.0, 0.0],
        [0.04090230771498435, 0.0, 0.0],
        [0.0, 0.914596920620145, -0.12292231853586814],
        [0.0, 0.0, 0.0],
    ]);
    let b = hull(&[
        [1.489973596365332, 0.0, 0.5181076962981034],
        [-1.206782865273645, -0.6991029072171266, 0.0],
        [0.0, 0.0, 0.4848382388861921],
        [0.0, 0.0, 0.550203782876012],
    ]);
    let pa = pose(
        [-1.0130292251666235, -0.6190864828835421, -0.4549255282367205],
        [-1.6256550375129775, 2.4609531700058906, 1.6204820975302028],
    );
    let pb = pose(
        [-1.90885310861114, -0.7866358452960477, 0.0],
        [0.3059483156341087, -2.3363098037294145, -2.5694974534836468],
    );
    check(&a, &pa, &b, &pb);
}

#[test]
fn nested_boxes_off_centre_push_out_the_short_way() {
    let a = parallelepiped(1.0, 1.0, 1.0);
    let b = parallelepiped(0.2, 0.2, 0.2);
    let d = check(&a, &pose([0.0; 3], [0.0; 3]), &b, &pose([0.5, 0.1, 0.0], [0.0; 3]));
    assert!((d - 0.7).abs() < 1e-14, "{d}");
    let d = check(&b, &pose([0.5, 0.1, 0.0], [0.0; 3]), &a, &pose([0.0; 3], [0.0; 3]));
    assert!((d - 0.7).abs() < 1e-14, "{d}");
    let _ = (ContactStatus::Overlapping, DepthExit::CandidateScan);
}

#[test]
fn a_point_inside_a_box_comes_out_through_the_nearest_face() {
    let a = parallelepiped(1.0, 2.0, 3.0);
    let p = hull(&[[0.0, 0.0, 0.0]]);
    let frame = pose([0.4, -0.2, 1.0], [0.3, -0.5, 0.2]);
    let at = frame * pose([0.7, 0.5, -0.3], [0.0; 3]);
    assert!((check(&a, &frame, &p, &at) - 0.3).abs() < 1e-14);
    assert!((check(&p, &at, &a, &frame) - 0.3).abs() < 1e-14);
}

#[test]
fn a_segment_across_a_box_comes_out_sideways() {
    // A segment through the box along x, off-centre in y: the way out is +y, 0.25.
    let a = parallelepiped(1.0, 1.0, 1.0);
    let s = hull(&[[-3.0, 0.0, 0.0], [3.0, 0.0, 0.0]]);
    let d = check(&a, &pose([0.0; 3], [0.0; 3]), &s, &pose([0.0, 0.75, 0.1], [0.0; 3]));
    assert!((d - 0.25).abs() < 1e-14, "{d}");
}
