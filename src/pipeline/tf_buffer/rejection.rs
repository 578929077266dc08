//! Why a transform was not taken: one variant per refusal, with the names and numbers that
//! explain it, a short kind for counters, and whether the refusal supersedes the pose held.

use crate::limits::CoordinateError;

use super::MAX_FRAME_ID_BYTES;

/// Why one transform of a message was not taken.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TfRejected {
    #[error("transform {parent:?} -> {child:?} has an empty frame id")]
    EmptyFrameId { parent: String, child: String },
    #[error("transform {frame:?} -> {frame:?} has the same frame as parent and child")]
    SelfTransform { frame: String },
    #[error(
        "transform with a {which} frame id of {length} bytes (starting {shown:?}): longer than \
         {MAX_FRAME_ID_BYTES} bytes, refused"
    )]
    FrameIdTooLong { which: &'static str, length: usize, shown: String },
    #[error("transform {parent:?} -> {child:?} is not finite: translation {translation:?}, rotation {rotation:?}")]
    NotFinite { parent: String, child: String, translation: [f64; 3], rotation: [f64; 4] },
    #[error("transform {parent:?} -> {child:?} has a translation {translation:?} out of range: {error}; the previous transform stays")]
    OutOfRange { parent: String, child: String, translation: [f64; 3], error: CoordinateError },
    #[error(
        "transform {parent:?} -> {child:?} has a rotation that is not a unit quaternion \
         (x y z w = {rotation:?}, squared norm {norm_squared}); the previous transform stays"
    )]
    NotUnitQuaternion { parent: String, child: String, rotation: [f64; 4], norm_squared: f64 },
    #[error(
        "transform {parent:?} -> {child:?} on /tf is stamped {stamp_ns} ns (0: unset, < 0: before the epoch): \
         a moving frame needs the time it holds for, so it is refused; a transform that never changes \
         belongs on /tf_static, where stamps do not count"
    )]
    Undated { parent: String, child: String, stamp_ns: i64 },
    #[error(
        "transform {parent:?} -> {child:?} stamped {stamp_ns} ns is older than the one held \
         ({held_ns} ns): dropped as out of order"
    )]
    OutOfOrder { parent: String, child: String, stamp_ns: i64, held_ns: i64 },
    #[error(
        "transform {parent:?} -> {child:?} would close a loop in the transform tree \
         ({child:?} is an ancestor of {parent:?}); the previous transform stays"
    )]
    Loop { parent: String, child: String },
    #[error(
        "transform {parent:?} -> {child:?}: frame {child:?} is not needed by the scene and {limit} such frames \
         are held already: dropped"
    )]
    NotNeeded { parent: String, child: String, limit: usize },
    #[error("transform {parent:?} -> {child:?}: the transform buffer holds {limit} frames already: dropped")]
    BufferFull { parent: String, child: String, limit: usize },
}

impl TfRejected {
    /// A short name of the kind, for counters and throttling keys.
    pub fn kind(&self) -> &'static str {
        match self {
            TfRejected::EmptyFrameId { .. } => "empty_frame_id",
            TfRejected::SelfTransform { .. } => "self_transform",
            TfRejected::FrameIdTooLong { .. } => "frame_id_too_long",
            TfRejected::NotFinite { .. } => "not_finite",
            TfRejected::OutOfRange { .. } => "out_of_range",
            TfRejected::NotUnitQuaternion { .. } => "not_unit_quaternion",
            TfRejected::Undated { .. } => "undated",
            TfRejected::OutOfOrder { .. } => "out_of_order",
            TfRejected::Loop { .. } => "loop",
            TfRejected::NotNeeded { .. } => "not_needed",
            TfRejected::BufferFull { .. } => "buffer_full",
        }
    }

    /// Whether the refused transform was the newest word on its child frame, so that the pose
    /// held for that frame is superseded: a well-formed transform of the frame whose values were
    /// refused. Not an older arrival, not a refusal for room (a frame not held has no pose to
    /// supersede), and not a transform whose frame ids are malformed (empty, over-long, its own
    /// parent): such a message says nothing reliable about the frame it names.
    pub(super) fn supersedes(&self) -> bool {
        !matches!(
            self,
            TfRejected::OutOfOrder { .. }
                | TfRejected::NotNeeded { .. }
                | TfRejected::BufferFull { .. }
                | TfRejected::EmptyFrameId { .. }
                | TfRejected::FrameIdTooLong { .. }
                | TfRejected::SelfTransform { .. }
        )
    }
}
