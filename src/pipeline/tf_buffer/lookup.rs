//! Composing a frame's pose in the fixed frame: two walks up the tree, from the frame and from
//! the fixed frame, meeting at their lowest common ancestor; the stamps, superseded transforms
//! and out-of-range translations met on the way decide what the pose is worth.

use nalgebra::Isometry3;

use crate::limits::{shown_name, MAX_COORDINATE_M};

use super::{StampRange, TfBuffer};

/// Why a frame has no pose in the fixed frame.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LookupError {
    #[error("frame {frame:?} has not been received on /tf or /tf_static")]
    Unknown { frame: String },
    #[error(
        "frame {frame:?} is not connected to the fixed frame {fixed:?}: its tree ends at {frame_root:?}, \
         the fixed frame's at {fixed_root:?}"
    )]
    NotConnected { frame: String, fixed: String, frame_root: String, fixed_root: String },
    /// A transform the pose is composed of lies beyond the coordinate range: composing it would
    /// round the pose by more than the distances reported (docs/reliability.md).
    #[error(
        "the pose of {frame:?} is composed of the transform {parent:?} -> {child:?} at {translation:?} m, beyond the \
         accepted coordinate range of ±{limit:e} m (docs/reliability.md); choose a fixed frame nearer the robot"
    )]
    OutOfRange { frame: String, parent: String, child: String, translation: [f64; 3], limit: f64 },
}

/// The held transform of `frame` was superseded: a newer transform of it arrived and was
/// refused, so where the frame is now is unknown.
#[derive(Clone, Debug, PartialEq)]
pub struct Superseded {
    pub frame: String,
    /// Why the newer transform was refused.
    pub reason: String,
}

/// A frame's pose in the fixed frame and the time it holds for.
#[derive(Clone, Debug, PartialEq)]
pub struct StampedPose {
    /// Frame → fixed frame.
    pub pose: Isometry3<f64>,
    /// Stamps of the dynamic transforms composed; `None` when only static transforms (or
    /// none) were needed.
    pub stamps: Option<StampRange>,
    /// The first transform on the way (from the frame up) whose newest arrival was refused.
    pub superseded: Option<Superseded>,
}

impl TfBuffer {
    /// Number of transforms from `frame` up to its tree's root.
    fn depth(&self, frame: &str) -> usize {
        let (mut at, mut n) = (frame, 0);
        // Inserts refuse loops, so a walk ends within `edges.len()` steps.
        for _ in 0..=self.edges.len() {
            self.step();
            let Some(e) = self.edges.get(at) else { break };
            at = &e.parent;
            n += 1;
        }
        n
    }

    fn walk_from<'a>(&'a self, frame: &'a str) -> Walk<'a> {
        Walk {
            at: frame,
            depth: self.depth(frame),
            pose: Isometry3::identity(),
            stamps: None,
            superseded: None,
            out_of_range: None,
        }
    }

    /// One transform up: the walk's frame moves to its parent.
    fn up<'a>(&'a self, w: &mut Walk<'a>) {
        self.step();
        let e = &self.edges[w.at];
        w.pose = e.child_in_parent * w.pose;
        if !e.is_static {
            w.stamps = StampRange::merge_opt(w.stamps, Some(StampRange::at(e.stamp_ns)));
        }
        if w.out_of_range.is_none() && e.child_in_parent.translation.vector.iter().any(|c| c.abs() > MAX_COORDINATE_M) {
            w.out_of_range = Some((w.at, e.parent.as_str(), e.child_in_parent.translation.vector.into()));
        }
        if let (None, Some(reason)) = (&w.superseded, &e.superseded_by) {
            w.superseded = Some(Superseded { frame: w.at.to_string(), reason: reason.clone() });
        }
        w.at = &e.parent;
        w.depth -= 1;
    }

    /// Pose of `frame` in the fixed frame, composed through the frames' lowest common ancestor.
    pub fn lookup(&self, frame: &str) -> Result<StampedPose, LookupError> {
        let frame = frame.trim_start_matches('/');
        if frame == self.fixed_frame {
            return Ok(StampedPose { pose: Isometry3::identity(), stamps: None, superseded: None });
        }
        if !self.knows(frame) {
            return Err(LookupError::Unknown { frame: shown_name(frame) });
        }
        // Composed through the lowest common ancestor only: the transforms above it cancel out,
        // so neither their values nor their stamps (a post-dated map -> odom, a localizer that
        // stopped) belong to this pose. Both walks climb to equal depth, then together until
        // they meet; meeting nowhere means two trees.
        let (mut a, mut b) = (self.walk_from(frame), self.walk_from(&self.fixed_frame));
        while a.depth > b.depth {
            self.up(&mut a);
        }
        while b.depth > a.depth {
            self.up(&mut b);
        }
        while a.at != b.at {
            if a.depth == 0 {
                return Err(LookupError::NotConnected {
                    frame: frame.into(),
                    fixed: self.fixed_frame.clone(),
                    frame_root: a.at.to_string(),
                    fixed_root: b.at.to_string(),
                });
            }
            self.up(&mut a);
            self.up(&mut b);
        }
        if let Some((child, parent, t)) = a.out_of_range.or(b.out_of_range) {
            return Err(LookupError::OutOfRange {
                frame: shown_name(frame),
                parent: shown_name(parent),
                child: shown_name(child),
                translation: t,
                limit: MAX_COORDINATE_M,
            });
        }
        Ok(StampedPose {
            pose: b.pose.inverse() * a.pose,
            stamps: StampRange::merge_opt(a.stamps, b.stamps),
            superseded: a.superseded.or(b.superseded),
        })
    }
}

/// A climb from a frame towards its root: where it is, how many transforms remain above, the
/// start frame's pose in the current one, the stamps on the way, and the first superseded
/// transform met.
struct Walk<'a> {
    at: &'a str,
    depth: usize,
    pose: Isometry3<f64>,
    stamps: Option<StampRange>,
    superseded: Option<Superseded>,
    /// The first transform on the way beyond the coordinate range: (child, parent, translation).
    out_of_range: Option<(&'a str, &'a str, [f64; 3])>,
}
