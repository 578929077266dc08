//! One transform message on its own, before the tree is consulted: its frame ids and its values
//! (finite, a translation that can be held, a unit quaternion), converted to an isometry; and the
//! message of an isometry, as robot_state_publisher sends it.

use nalgebra::{Isometry3, Translation3};

use crate::limits::{shown_name, unit_quaternion, CoordinateError};
use crate::msgs::TransformStamped;

use super::TfRejected;

/// Longest accepted frame id, in bytes (after a leading `/` is removed). ROS frame ids are
/// link names, optionally with a namespace prefix: far below this. A longer one is refused
/// whole, and only its first [`SHOWN_NAME_BYTES`](crate::limits::SHOWN_NAME_BYTES) bytes are ever shown.
pub const MAX_FRAME_ID_BYTES: usize = 256;

/// Largest translation a transform may carry to be held at all: beyond it squares overflow.
/// The coordinate range ([`MAX_COORDINATE_M`](crate::limits::MAX_COORDINATE_M)) is judged where
/// transforms are composed, in [`TfBuffer::lookup`](super::TfBuffer::lookup): a transform above
/// the common ancestor of a body's frame and the fixed frame (`earth -> map` at 6.4e6 m, a UTM
/// `map`) is never composed, so it must not be refused.
pub const MAX_HELD_TRANSLATION_M: f64 = 1e150;

/// A transform message's rotation and translation as an isometry, or why not.
pub fn transform_to_isometry(t: &TransformStamped) -> Result<Isometry3<f64>, TfRejected> {
    let names = || (shown_name(&t.header.frame_id), shown_name(&t.child_frame_id));
    let tr = t.transform.translation;
    let q = t.transform.rotation;
    let translation = [tr.x, tr.y, tr.z];
    let rotation = [q.x, q.y, q.z, q.w];
    if translation.iter().chain(&rotation).any(|v| !v.is_finite()) {
        let (parent, child) = names();
        return Err(TfRejected::NotFinite { parent, child, translation, rotation });
    }
    if translation.iter().any(|v| v.abs() > MAX_HELD_TRANSLATION_M) {
        let (parent, child) = names();
        let error = CoordinateError::OutOfRange {
            value: translation.into_iter().fold(0.0, |m, v| v.abs().max(m)),
            limit: MAX_HELD_TRANSLATION_M,
        };
        return Err(TfRejected::OutOfRange { parent, child, translation, error });
    }
    let unit = unit_quaternion(q.x, q.y, q.z, q.w).map_err(|e| {
        let (parent, child) = names();
        TfRejected::NotUnitQuaternion { parent, child, rotation, norm_squared: e.norm_squared }
    })?;
    Ok(Isometry3::from_parts(Translation3::new(tr.x, tr.y, tr.z), unit))
}

/// The transform message of a rigid pose: `child`'s frame in `parent`'s, stamped `stamp_ns`
/// (what robot_state_publisher sends; the inverse of [`transform_to_isometry`]).
pub fn isometry_to_transform(parent: &str, child: &str, iso: &Isometry3<f64>, stamp_ns: i64) -> TransformStamped {
    use crate::msgs::{Header, Quaternion as Q, Time, Transform, Vector3};
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    TransformStamped {
        header: Header { stamp: Time::from_nanos(stamp_ns), frame_id: parent.into() },
        child_frame_id: child.into(),
        transform: Transform {
            translation: Vector3 { x: t.x, y: t.y, z: t.z },
            rotation: Q { x: q.i, y: q.j, z: q.k, w: q.w },
        },
    }
}

/// Frame ids without a leading `/`, or why they are unusable.
pub(super) fn frame_ids(t: &TransformStamped) -> Result<(&str, &str), TfRejected> {
    let (parent, child) = (t.header.frame_id.trim_start_matches('/'), t.child_frame_id.trim_start_matches('/'));
    for (which, name) in [("parent", parent), ("child", child)] {
        if name.len() > MAX_FRAME_ID_BYTES {
            return Err(TfRejected::FrameIdTooLong { which, length: name.len(), shown: shown_name(name) });
        }
    }
    if parent.is_empty() || child.is_empty() {
        return Err(TfRejected::EmptyFrameId { parent: parent.into(), child: child.into() });
    }
    if parent == child {
        return Err(TfRejected::SelfTransform { frame: child.into() });
    }
    Ok((parent, child))
}
