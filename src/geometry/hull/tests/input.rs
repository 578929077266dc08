//! Input errors: empty input, non-finite coordinates, magnitudes out of range.

use super::*;

#[test]
fn empty_input_is_an_error() {
    assert_eq!(convex_hull(&[]).unwrap_err(), HullError::Empty);
}

#[test]
fn non_finite_coordinates_are_reported_with_their_index() {
    let mut pts = cube_corners(1.0);
    pts[3].y = f64::NAN;
    match convex_hull(&pts).unwrap_err() {
        HullError::NonFinite { index: 3, coordinate } => assert!(coordinate[1].is_nan()),
        e => panic!("unexpected {e:?}"),
    }
    pts[3].y = 0.0;
    pts[5].z = f64::INFINITY;
    assert_eq!(
        convex_hull(&pts).unwrap_err(),
        HullError::NonFinite { index: 5, coordinate: [pts[5].x, pts[5].y, f64::INFINITY] }
    );
    pts[5].z = 1.0;
    pts[0].x = f64::NEG_INFINITY;
    assert!(matches!(convex_hull(&pts).unwrap_err(), HullError::NonFinite { index: 0, .. }));
}

#[test]
fn huge_solids_are_out_of_range_not_a_panic() {
    let pts: Vec<_> = cube_corners(1e200);
    assert!(matches!(convex_hull(&pts).unwrap_err(), HullError::OutOfRange { .. }));
    let tiny: Vec<_> = cube_corners(1e-200);
    assert!(matches!(convex_hull(&tiny).unwrap_err(), HullError::OutOfRange { .. }));
    // Points and segments have no normals: any finite magnitude works.
    let poly = hull_ok(&[p(1e300, -1e300, 0.0), p(1e300, -1e300, 0.0)]);
    assert_eq!(poly.kind(), BodyKind::Point);
    let poly = hull_ok(&[p(1e300, 0.0, 0.0), p(-1e300, 0.0, 0.0), p(0.0, 0.0, 0.0)]);
    assert_eq!(poly.kind(), BodyKind::Segment);
    let poly = hull_ok(&cube_corners(1e60));
    assert_eq!(poly.num_faces(), 6);
    let poly = hull_ok(&cube_corners(1e-60));
    assert_eq!(poly.num_faces(), 6);
}
