//! Limits on what a user, a file or the network can hand the monitor, where more than one module
//! enforces the same bound. Each limit is listed, with what happens beyond it, in
//! `docs/reliability.md`.
//!
//! Why a coordinate range at all: a pose is composed from transforms (TF chains, URDF joint
//! origins, obstacle poses), and each composition rounds to the magnitude of the translations
//! involved. At 1e14 m one unit in the last place is 1.6 cm, so a gap of 1 cm cannot even be
//! represented, while the geometry core, which only sees the finished poses, would call its answer
//! exact. Within [`MAX_COORDINATE_M`] the rounding of a composed pose stays near 1e-10 m, far
//! below any clearance a robot cares about; beyond it an input is refused where it enters, never
//! turned into a status.
//!
//! Rotations come as quaternions (TF transforms, query poses, `query` command lines) and are
//! judged by one rule, [`unit_quaternion`], with tf2's tolerance.

use nalgebra::{Quaternion, UnitQuaternion};

/// Largest accepted magnitude of a coordinate, in metres: of a translation (TF, joint origin,
/// obstacle or query pose), of a mesh vertex after scaling, of a primitive's dimension.
///
/// 1 000 km: a unit in the last place there is 1.2e-10 m. Frames far from the origin (a UTM
/// `map`, an `earth` frame) do not count against it unless the scene needs them: only the
/// transforms below the common ancestor of a body's frame and the fixed frame are used.
pub const MAX_COORDINATE_M: f64 = 1.0e6;

/// Longest name (a frame, link, joint or pair name) quoted whole in an error, a log line or a
/// reply. Names come from files and the network and may be megabytes long.
pub const SHOWN_NAME_BYTES: usize = 64;

/// `text` itself when it is at most `max_bytes` long; otherwise its first `max_bytes` bytes (cut
/// back to a character boundary) and how many bytes were left out, so a cut is never mistaken
/// for the whole.
pub fn clip_text(text: &str, max_bytes: usize) -> String {
    if text.len() <= max_bytes {
        return text.to_string();
    }
    let mut end = max_bytes;
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}... ({} bytes left out)", &text[..end], text.len() - end)
}

/// A name as errors and logs show it: [`clip_text`] at [`SHOWN_NAME_BYTES`].
pub fn shown_name(name: &str) -> String {
    clip_text(name, SHOWN_NAME_BYTES)
}

/// The first `shown` names of a list, each as [`shown_name`] quotes it, and how many more there
/// are: a description from the network can have 100 000 links, and the message goes to a log.
pub fn shown_names(names: &[String], shown: usize) -> String {
    let mut out: Vec<String> = names.iter().take(shown).map(|n| shown_name(n)).collect();
    if names.len() > shown {
        out.push(format!("and {} more", names.len() - shown));
    }
    out.join(", ")
}

/// Why a coordinate was refused.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum CoordinateError {
    /// NaN or infinite.
    #[error("{value} is not a finite number")]
    NotFinite { value: f64 },
    /// Finite but beyond [`MAX_COORDINATE_M`].
    #[error("{value:e} m is beyond the accepted coordinate range of ±{limit:e} m (docs/reliability.md)")]
    OutOfRange { value: f64, limit: f64 },
}

/// Checks one coordinate (a translation component, a vertex coordinate, a length) against the
/// accepted range.
pub fn check_coordinate(value: f64) -> Result<f64, CoordinateError> {
    if !value.is_finite() {
        Err(CoordinateError::NotFinite { value })
    } else if value.abs() > MAX_COORDINATE_M {
        Err(CoordinateError::OutOfRange { value, limit: MAX_COORDINATE_M })
    } else {
        Ok(value)
    }
}

/// Checks the three components of a point or translation (`[x, y, z]`).
pub fn check_coordinates(values: [f64; 3]) -> Result<[f64; 3], CoordinateError> {
    for v in values {
        check_coordinate(v)?;
    }
    Ok(values)
}

/// tf2 rejects a quaternion whose squared norm is further than this from 1
/// (`tf2::BufferCore::setTransform`, "TF_DENORMALIZED_QUATERNION"). The same bound holds for
/// every rotation the monitor is handed, so a pose that TF would take is taken everywhere.
pub const QUATERNION_NORM_TOLERANCE: f64 = 0.01;

/// A quaternion that is not a rotation: its squared norm is further than
/// [`QUATERNION_NORM_TOLERANCE`] from 1, or not a number.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NotUnitQuaternion {
    pub norm_squared: f64,
}

/// The rotation of the quaternion `x y z w` (ROS order), normalised: recorded and hand-written
/// rotations are often slightly off unit length. Each caller names the refused field itself.
pub fn unit_quaternion(x: f64, y: f64, z: f64, w: f64) -> Result<UnitQuaternion<f64>, NotUnitQuaternion> {
    let norm_squared = x * x + y * y + z * z + w * w;
    if norm_squared.is_nan() || (norm_squared - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        return Err(NotUnitQuaternion { norm_squared });
    }
    Ok(UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_text_keeps_short_text_and_counts_what_it_leaves_out() {
        assert_eq!(clip_text("abc", 3), "abc");
        assert_eq!(clip_text("abcdef", 2), "ab... (4 bytes left out)");
        // 'é' is two bytes: the cut moves back to a character boundary.
        assert_eq!(clip_text("aéb", 2), "a... (3 bytes left out)");
        assert_eq!(shown_name(&"x".repeat(1 << 20)).len(), SHOWN_NAME_BYTES + "... (1048512 bytes left out)".len());
    }

    #[test]
    fn range_edges() {
        assert_eq!(check_coordinate(0.0), Ok(0.0));
        assert_eq!(check_coordinate(-MAX_COORDINATE_M), Ok(-MAX_COORDINATE_M));
        assert!(matches!(
            check_coordinate(MAX_COORDINATE_M * (1.0 + f64::EPSILON)),
            Err(CoordinateError::OutOfRange { .. })
        ));
        assert!(matches!(check_coordinate(1e308), Err(CoordinateError::OutOfRange { .. })));
        assert!(matches!(check_coordinate(f64::NAN), Err(CoordinateError::NotFinite { .. })));
        assert!(matches!(check_coordinate(f64::NEG_INFINITY), Err(CoordinateError::NotFinite { .. })));
        assert!(matches!(check_coordinates([0.0, f64::NAN, 0.0]), Err(CoordinateError::NotFinite { .. })));
    }

    #[test]
    fn quaternions_within_tf2s_tolerance_are_normalised_others_refused() {
        let q = unit_quaternion(0.0, 0.0, 0.0, 1.004).unwrap();
        assert!((q.quaternion().norm() - 1.0).abs() < 1e-15 && q.angle() == 0.0);
        assert!(unit_quaternion(0.0, 0.0, 0.0, 1.006).is_err(), "squared norm 1.012");
        assert_eq!(unit_quaternion(0.0, 0.0, 0.0, 0.0), Err(NotUnitQuaternion { norm_squared: 0.0 }));
        assert_eq!(unit_quaternion(0.0, 0.0, 2.0, 0.0), Err(NotUnitQuaternion { norm_squared: 4.0 }));
        assert!(unit_quaternion(f64::NAN, 0.0, 0.0, 1.0).is_err());
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let yaw = unit_quaternion(0.0, 0.0, s, s).unwrap();
        assert!((yaw.angle() - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }
}
