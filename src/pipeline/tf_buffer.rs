//! The transform tree built from `/tf` and `/tf_static`: the latest transform of each child
//! frame, composed on demand into a frame's pose in the fixed frame.
//!
//! Unlike tf2 it keeps no history: the monitor always evaluates the newest poses, so a time
//! cache would only cost memory. What tf2 guarantees and we keep: a transform whose rotation is
//! not a unit quaternion (beyond tf2's own tolerance), or that holds NaN or infinity, is rejected
//! and the previous one stays; a lookup's time is the oldest stamp among the dynamic transforms
//! it used (static transforms never age). The newest is kept too: a transform stamped ahead of
//! the clock must not hide behind older ones on the same chain.

use std::collections::HashMap;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use crate::msgs::{TransformStamped, TFMessage};

/// tf2 rejects a quaternion whose squared norm is further than this from 1
/// (`tf2::BufferCore::setTransform`, "TF_DENORMALIZED_QUATERNION").
pub const QUATERNION_NORM_TOLERANCE: f64 = 0.01;

/// An older transform than the one held, by at most this much, is an out-of-order arrival and is
/// dropped; older by more, it is taken as the publisher's clock having jumped back (a restarted
/// simulation or bag) and replaces the one held.
pub const TIME_JUMP_BACK_NS: i64 = 1_000_000_000;

/// Why one transform of a message was not taken.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TfRejected {
    #[error("transform {parent:?} -> {child:?} has an empty frame id")]
    EmptyFrameId { parent: String, child: String },
    #[error("transform {frame:?} -> {frame:?} has the same frame as parent and child")]
    SelfTransform { frame: String },
    #[error("transform {parent:?} -> {child:?} is not finite: translation {translation:?}, rotation {rotation:?}")]
    NotFinite { parent: String, child: String, translation: [f64; 3], rotation: [f64; 4] },
    #[error(
        "transform {parent:?} -> {child:?} has a rotation that is not a unit quaternion \
         (x y z w = {rotation:?}, squared norm {norm_squared}); the previous transform stays"
    )]
    NotUnitQuaternion { parent: String, child: String, rotation: [f64; 4], norm_squared: f64 },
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
}

/// What taking one message changed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TfUpdate {
    /// Transforms taken.
    pub accepted: usize,
    /// Transforms refused, with the reason (the previous transform of that child stays).
    pub rejected: Vec<TfRejected>,
    /// Child frames whose publisher's clock jumped back by more than [`TIME_JUMP_BACK_NS`]; their
    /// new transforms were taken.
    pub time_jumps: Vec<String>,
}

/// Why a frame has no pose in the fixed frame.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum LookupError {
    #[error("frame {frame:?} has not been received on /tf or /tf_static")]
    Unknown { frame: String },
    #[error(
        "frame {frame:?} is not connected to the fixed frame {fixed:?}: its tree ends at {frame_root:?}, \
         the fixed frame's at {fixed_root:?}"
    )]
    NotConnected { frame: String, fixed: String, frame_root: String, fixed_root: String },
}

/// A frame's pose in the fixed frame and the time it holds for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StampedPose {
    /// Frame → fixed frame.
    pub pose: Isometry3<f64>,
    /// Stamps of the dynamic transforms composed; `None` when only static transforms (or
    /// none) were needed.
    pub stamps: Option<StampRange>,
}

/// Oldest and newest stamp (ns) of the dynamic transforms a pose was composed from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StampRange {
    pub oldest: i64,
    pub newest: i64,
}

impl StampRange {
    pub fn at(ns: i64) -> Self {
        StampRange { oldest: ns, newest: ns }
    }

    /// The range covering both.
    pub fn merge(self, other: StampRange) -> Self {
        StampRange { oldest: self.oldest.min(other.oldest), newest: self.newest.max(other.newest) }
    }

    /// The range covering both, either possibly absent.
    pub fn merge_opt(a: Option<StampRange>, b: Option<StampRange>) -> Option<StampRange> {
        match (a, b) {
            (Some(a), Some(b)) => Some(a.merge(b)),
            (a, b) => a.or(b),
        }
    }
}

#[derive(Clone, Debug)]
struct Edge {
    parent: String,
    /// Child frame → parent frame.
    child_in_parent: Isometry3<f64>,
    stamp_ns: i64,
    is_static: bool,
}

/// The latest transform of every child frame.
#[derive(Clone, Debug)]
pub struct TfBuffer {
    fixed_frame: String,
    edges: HashMap<String, Edge>,
    out_of_order: u64,
}

/// A transform message's rotation and translation as an isometry, or why not.
pub fn transform_to_isometry(t: &TransformStamped) -> Result<Isometry3<f64>, TfRejected> {
    let (parent, child) = (t.header.frame_id.clone(), t.child_frame_id.clone());
    let tr = t.transform.translation;
    let q = t.transform.rotation;
    let translation = [tr.x, tr.y, tr.z];
    let rotation = [q.x, q.y, q.z, q.w];
    if translation.iter().chain(&rotation).any(|v| !v.is_finite()) {
        return Err(TfRejected::NotFinite { parent, child, translation, rotation });
    }
    let norm_squared = rotation.iter().map(|v| v * v).sum::<f64>();
    if (norm_squared - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        return Err(TfRejected::NotUnitQuaternion { parent, child, rotation, norm_squared });
    }
    let unit = UnitQuaternion::from_quaternion(Quaternion::new(q.w, q.x, q.y, q.z));
    Ok(Isometry3::from_parts(Translation3::new(tr.x, tr.y, tr.z), unit))
}

impl TfBuffer {
    /// An empty buffer resolving poses in `fixed_frame`.
    pub fn new(fixed_frame: impl Into<String>) -> Self {
        TfBuffer { fixed_frame: fixed_frame.into(), edges: HashMap::new(), out_of_order: 0 }
    }

    pub fn fixed_frame(&self) -> &str {
        &self.fixed_frame
    }

    /// Child frames held.
    pub fn frames(&self) -> impl Iterator<Item = &str> {
        self.edges.keys().map(|s| s.as_str())
    }

    /// Whether `frame` is known (a child of some transform, or the fixed frame).
    pub fn knows(&self, frame: &str) -> bool {
        frame == self.fixed_frame || self.edges.contains_key(frame) || self.edges.values().any(|e| e.parent == frame)
    }

    /// Transforms dropped as out of order since the buffer was made.
    pub fn out_of_order_count(&self) -> u64 {
        self.out_of_order
    }

    /// Takes every transform of `msg` (from `/tf_static` when `is_static`). `/tf_static`
    /// transforms are merged by child frame, like tf2's latched static buffer.
    pub fn apply(&mut self, msg: &TFMessage, is_static: bool) -> TfUpdate {
        let mut update = TfUpdate::default();
        for t in &msg.transforms {
            match self.insert(t, is_static) {
                Ok(jumped) => {
                    update.accepted += 1;
                    if jumped {
                        update.time_jumps.push(t.child_frame_id.clone());
                    }
                }
                Err(e) => update.rejected.push(e),
            }
        }
        update
    }

    /// Takes one transform. `Ok(true)` when it was taken after its publisher's clock jumped back.
    pub fn insert(&mut self, t: &TransformStamped, is_static: bool) -> Result<bool, TfRejected> {
        let (parent, child) = (t.header.frame_id.trim_start_matches('/'), t.child_frame_id.trim_start_matches('/'));
        if parent.is_empty() || child.is_empty() {
            return Err(TfRejected::EmptyFrameId { parent: parent.into(), child: child.into() });
        }
        if parent == child {
            return Err(TfRejected::SelfTransform { frame: child.into() });
        }
        let iso = transform_to_isometry(t)?;
        let stamp_ns = t.header.stamp.as_nanos();
        let mut jumped = false;
        if let Some(held) = self.edges.get(child) {
            if !is_static && !held.is_static && stamp_ns < held.stamp_ns {
                if held.stamp_ns - stamp_ns <= TIME_JUMP_BACK_NS {
                    self.out_of_order += 1;
                    return Err(TfRejected::OutOfOrder {
                        parent: parent.into(),
                        child: child.into(),
                        stamp_ns,
                        held_ns: held.stamp_ns,
                    });
                }
                jumped = true;
            }
        }
        // Refuse a loop: walking up from `parent` must not reach `child`.
        let mut at = parent;
        for _ in 0..=self.edges.len() {
            if at == child {
                return Err(TfRejected::Loop { parent: parent.into(), child: child.into() });
            }
            match self.edges.get(at) {
                Some(e) => at = &e.parent,
                None => break,
            }
        }
        self.edges.insert(
            child.to_string(),
            Edge { parent: parent.to_string(), child_in_parent: iso, stamp_ns, is_static },
        );
        Ok(jumped)
    }

    /// Number of transforms from `frame` up to its tree's root.
    fn depth(&self, frame: &str) -> usize {
        let (mut at, mut n) = (frame, 0);
        // Inserts refuse loops, so a walk ends within `edges.len()` steps.
        for _ in 0..=self.edges.len() {
            let Some(e) = self.edges.get(at) else { break };
            at = &e.parent;
            n += 1;
        }
        n
    }

    fn walk_from<'a>(&'a self, frame: &'a str) -> Walk<'a> {
        Walk { at: frame, depth: self.depth(frame), pose: Isometry3::identity(), stamps: None }
    }

    /// One transform up: the walk's frame moves to its parent.
    fn up<'a>(&'a self, w: &mut Walk<'a>) {
        let e = &self.edges[w.at];
        w.pose = e.child_in_parent * w.pose;
        if !e.is_static {
            w.stamps = StampRange::merge_opt(w.stamps, Some(StampRange::at(e.stamp_ns)));
        }
        w.at = &e.parent;
        w.depth -= 1;
    }

    /// Pose of `frame` in the fixed frame, composed through the frames' lowest common ancestor.
    pub fn lookup(&self, frame: &str) -> Result<StampedPose, LookupError> {
        let frame = frame.trim_start_matches('/');
        if frame == self.fixed_frame {
            return Ok(StampedPose { pose: Isometry3::identity(), stamps: None });
        }
        if !self.knows(frame) {
            return Err(LookupError::Unknown { frame: frame.into() });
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
        Ok(StampedPose { pose: b.pose.inverse() * a.pose, stamps: StampRange::merge_opt(a.stamps, b.stamps) })
    }
}

/// A climb from a frame towards its root: where it is, how many transforms remain above, the
/// start frame's pose in the current one, and the stamps on the way.
struct Walk<'a> {
    at: &'a str,
    depth: usize,
    pose: Isometry3<f64>,
    stamps: Option<StampRange>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{Header, Quaternion as Q, Time, Transform, Vector3};

    fn tf(parent: &str, child: &str, xyz: [f64; 3], q: [f64; 4], ns: i64) -> TransformStamped {
        TransformStamped {
            header: Header { stamp: Time::from_nanos(ns), frame_id: parent.into() },
            child_frame_id: child.into(),
            transform: Transform {
                translation: Vector3 { x: xyz[0], y: xyz[1], z: xyz[2] },
                rotation: Q { x: q[0], y: q[1], z: q[2], w: q[3] },
            },
        }
    }
    const ID: [f64; 4] = [0.0, 0.0, 0.0, 1.0];

    #[test]
    fn composes_a_chain_and_reports_the_oldest_and_newest_dynamic_stamps() {
        let mut b = TfBuffer::new("world");
        b.insert(&tf("world", "base", [1.0, 0.0, 0.0], ID, 0), true).unwrap();
        let s = std::f64::consts::FRAC_1_SQRT_2;
        b.insert(&tf("base", "a", [0.0, 1.0, 0.0], [0.0, 0.0, s, s], 20), false).unwrap();
        b.insert(&tf("a", "b", [1.0, 0.0, 0.0], ID, 10), false).unwrap();
        let p = b.lookup("b").unwrap();
        // b's origin: world <- base (+x) <- a (+y, yaw 90°) <- b (+x in a = +y in base).
        assert!((p.pose.translation.vector - nalgebra::Vector3::new(1.0, 2.0, 0.0)).norm() < 1e-15);
        assert_eq!(p.stamps, Some(StampRange { oldest: 10, newest: 20 }));
        assert_eq!(b.lookup("base").unwrap().stamps, None);
    }

    #[test]
    fn stamps_above_the_common_ancestor_do_not_count() {
        // map -> odom post-dated 1 s (as AMCL does), odom -> base fresh, base -> arm fresh: the
        // arm in base's frame uses only base -> arm.
        let mut b = TfBuffer::new("base");
        b.insert(&tf("map", "odom", [1.0, 0.0, 0.0], ID, 2_000), false).unwrap();
        b.insert(&tf("odom", "base", [0.0, 1.0, 0.0], ID, 1_000), false).unwrap();
        b.insert(&tf("base", "arm", [0.0, 0.0, 1.0], ID, 900), false).unwrap();
        let p = b.lookup("arm").unwrap();
        assert!((p.pose.translation.vector - nalgebra::Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-15);
        assert_eq!(p.stamps, Some(StampRange { oldest: 900, newest: 900 }));
        // An obstacle in map: through map, so both sides' transforms count.
        let m = b.lookup("map").unwrap();
        assert!((m.pose.translation.vector - nalgebra::Vector3::new(-1.0, -1.0, 0.0)).norm() < 1e-15);
        assert_eq!(m.stamps, Some(StampRange { oldest: 1_000, newest: 2_000 }));
    }

    #[test]
    fn looks_up_through_a_common_root_when_the_fixed_frame_is_not_the_root() {
        let mut b = TfBuffer::new("base");
        b.insert(&tf("world", "base", [1.0, 0.0, 0.0], ID, 5), false).unwrap();
        b.insert(&tf("world", "table", [0.0, 2.0, 0.0], ID, 7), false).unwrap();
        let p = b.lookup("table").unwrap();
        assert!((p.pose.translation.vector - nalgebra::Vector3::new(-1.0, 2.0, 0.0)).norm() < 1e-15);
        assert_eq!(p.stamps, Some(StampRange { oldest: 5, newest: 7 }));
    }

    #[test]
    fn rejects_bad_transforms_and_keeps_the_previous_one() {
        let mut b = TfBuffer::new("world");
        b.insert(&tf("world", "a", [1.0, 0.0, 0.0], ID, 0), false).unwrap();
        let bad = [
            tf("world", "a", [f64::NAN, 0.0, 0.0], ID, 1),
            tf("world", "a", [0.0; 3], [0.0; 4], 1),
            tf("world", "a", [0.0; 3], [0.0, 0.0, 0.0, 2.0], 1),
            tf("", "a", [0.0; 3], ID, 1),
            tf("a", "a", [0.0; 3], ID, 1),
        ];
        for t in &bad {
            assert!(b.insert(t, false).is_err(), "{t:?}");
        }
        assert_eq!(b.lookup("a").unwrap().pose.translation.x, 1.0);
    }

    #[test]
    fn out_of_order_is_dropped_and_a_big_jump_back_is_taken() {
        let mut b = TfBuffer::new("world");
        b.insert(&tf("world", "a", [1.0, 0.0, 0.0], ID, 5_000_000_000), false).unwrap();
        assert!(matches!(b.insert(&tf("world", "a", [2.0, 0.0, 0.0], ID, 4_500_000_000), false), Err(TfRejected::OutOfOrder { .. })));
        assert_eq!(b.out_of_order_count(), 1);
        assert_eq!(b.insert(&tf("world", "a", [3.0, 0.0, 0.0], ID, 1_000_000_000), false), Ok(true));
        assert_eq!(b.lookup("a").unwrap().pose.translation.x, 3.0);
    }

    #[test]
    fn refuses_loops_and_names_unconnected_frames() {
        let mut b = TfBuffer::new("world");
        b.insert(&tf("world", "a", [0.0; 3], ID, 0), false).unwrap();
        b.insert(&tf("a", "b", [0.0; 3], ID, 0), false).unwrap();
        assert!(matches!(b.insert(&tf("b", "world", [0.0; 3], ID, 0), false), Err(TfRejected::Loop { .. })));
        b.insert(&tf("other", "c", [0.0; 3], ID, 0), false).unwrap();
        assert!(matches!(b.lookup("c"), Err(LookupError::NotConnected { .. })));
        assert!(matches!(b.lookup("nope"), Err(LookupError::Unknown { .. })));
    }
}
