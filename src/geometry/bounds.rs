//! Cheap proven lower bounds on the distance between two placed hulls: each hull's bounding
//! sphere (centre and radius in the body's own frame, computed once per body), so a pair far
//! beyond a cut-off (`max_distance`) is told without running QLDPA.
//!
//! The bound never exceeds the distance between the hulls: the radius is rounded up and the
//! centre distance minus the radii rounded down, by more than the rounding of every operation
//! involved (see [`BoundingSphere::lower_bound`]).

use nalgebra::{Isometry3, Point3};

/// A sphere containing every vertex of a hull (so the whole hull), in the hull's own frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundingSphere {
    pub center: Point3<f64>,
    /// At least the largest distance from `center` to a vertex, rounded up.
    pub radius: f64,
}

/// Relative slack covering the rounding of a norm of a difference of two points (three
/// subtractions, three products, two sums and a square root: under 8 units of rounding; 16 here).
const NORM_SLACK: f64 = 16.0 * f64::EPSILON;

/// Slack of a placed centre and of the final difference, relative to the magnitudes involved
/// (a rotation by a unit quaternion and a translation: under 30 units of rounding; 64 here).
const PLACE_SLACK: f64 = 64.0 * f64::EPSILON;

impl BoundingSphere {
    /// The sphere centred on the middle of the points' bounding box that contains them all.
    /// `None` for no points or a non-finite coordinate.
    pub fn enclosing(points: &[Point3<f64>]) -> Option<BoundingSphere> {
        let first = points.first()?;
        let (mut lo, mut hi) = (first.coords, first.coords);
        for p in points {
            if !p.coords.iter().all(|v| v.is_finite()) {
                return None;
            }
            lo = lo.inf(&p.coords);
            hi = hi.sup(&p.coords);
        }
        // Any centre is correct; the box middle is within sqrt(3)/2 of optimal and costs nothing.
        let center = Point3::from(lo + (hi - lo) * 0.5);
        let far = points.iter().map(|p| (p - center).norm()).fold(0.0_f64, f64::max);
        Some(BoundingSphere { center, radius: (far * (1.0 + NORM_SLACK)).next_up() })
    }

    /// A lower bound on the distance between the hull bounded by `self` placed at `pose_a` and
    /// the hull bounded by `other` placed at `pose_b` (local-to-world poses): the distance
    /// between the placed centres minus both radii, less a slack proportional to every
    /// magnitude that entered the computation. Negative when the spheres overlap (then it says
    /// nothing: the hull distance is 0 or more).
    pub fn lower_bound(&self, pose_a: &Isometry3<f64>, other: &BoundingSphere, pose_b: &Isometry3<f64>) -> f64 {
        let ca = pose_a * self.center;
        let cb = pose_b * other.center;
        let centers = (cb - ca).norm();
        let magnitude = self.center.coords.norm()
            + other.center.coords.norm()
            + pose_a.translation.vector.norm()
            + pose_b.translation.vector.norm()
            + self.radius
            + other.radius
            + centers;
        let gap = centers * (1.0 - NORM_SLACK) - self.radius - other.radius;
        (gap - PLACE_SLACK * magnitude).next_down()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    #[test]
    fn sphere_contains_its_points_and_bounds_a_known_gap() {
        let pts: Vec<Point3<f64>> = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]]
            .iter()
            .map(|p| Point3::from(*p))
            .collect();
        let s = BoundingSphere::enclosing(&pts).unwrap();
        assert_eq!(s.center, Point3::new(0.5, 1.0, 1.5));
        assert!(pts.iter().all(|p| (p - s.center).norm() <= s.radius));
        // Two unit-radius point clouds 10 m apart: the bound is 10 - 2 radii, a little less.
        let unit = BoundingSphere { center: Point3::origin(), radius: 1.0 };
        let a = Isometry3::identity();
        let b =
            Isometry3::from_parts(Translation3::new(10.0, 0.0, 0.0), UnitQuaternion::from_scaled_axis(Vector3::z()));
        let lb = unit.lower_bound(&a, &unit, &b);
        assert!(lb < 8.0 && lb > 8.0 - 1e-12, "{lb}");
        assert!(BoundingSphere::enclosing(&[]).is_none());
        assert!(BoundingSphere::enclosing(&[Point3::new(f64::NAN, 0.0, 0.0)]).is_none());
    }
}
