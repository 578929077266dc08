//! The transform tree built from `/tf` and `/tf_static`: the latest transform of each child
//! frame, composed on demand into a frame's pose in the fixed frame.
//!
//! Unlike tf2 it keeps no history: the monitor always evaluates the newest poses, so a time
//! cache would only cost memory. What tf2 guarantees and we keep: a transform whose rotation is
//! not a unit quaternion (beyond tf2's own tolerance,
//! [`QUATERNION_NORM_TOLERANCE`](crate::limits::QUATERNION_NORM_TOLERANCE)), or that holds NaN or infinity, is rejected
//! and the previous one stays; a lookup's time is the oldest stamp among the dynamic transforms
//! it used (static transforms never age). The newest is kept too: a transform stamped ahead of
//! the clock must not hide behind older ones on the same chain.
//!
//! What anyone on the network can send is bounded here (docs/reliability.md): frame names
//! ([`MAX_FRAME_ID_BYTES`]), translations ([`crate::limits::MAX_COORDINATE_M`]), the frames held
//! ([`MAX_TF_FRAMES`]) and among them the frames the scene does not need
//! ([`MAX_SPARE_TF_FRAMES`]). Every refusal is returned and counted by kind.
//!
//! Work is linear in the transforms taken: a transform that keeps its parent (every update of
//! a running system) or whose child has no children yet (a tree built from the root down, or
//! from the leaves up) needs no loop check; only re-parenting a frame that has children walks
//! the new parent's chain. [`TfBuffer::work`] counts the steps so tests can hold that.

use std::cell::Cell;
use std::collections::{BTreeMap, HashMap, HashSet};

use nalgebra::{Isometry3, Translation3};

use crate::limits::{shown_name, unit_quaternion, CoordinateError, MAX_COORDINATE_M};
use crate::msgs::{TransformStamped, TFMessage};

/// An older transform than the one held, by at most this much, is an out-of-order arrival and is
/// dropped; older by more, it is taken as the publisher's clock having jumped back (a restarted
/// simulation or bag) and replaces the one held.
pub const TIME_JUMP_BACK_NS: i64 = 1_000_000_000;

/// Longest accepted frame id, in bytes (after a leading `/` is removed). ROS frame ids are
/// link names, optionally with a namespace prefix: far below this. A longer one is refused
/// whole, and only its first [`SHOWN_NAME_BYTES`](crate::limits::SHOWN_NAME_BYTES) bytes are ever shown.
pub const MAX_FRAME_ID_BYTES: usize = 256;


/// Most child frames held at once. The frames the scene needs and their ancestors are kept
/// first; a new frame beyond this is refused (counted as `buffer_full`).
pub const MAX_TF_FRAMES: usize = 20_000;

/// Most child frames held that the scene does not need (yet): another robot's frames, a
/// localizer's `map`, or an ancestor on `/tf_static` that arrived before the child frame that
/// proves it is needed. Static ones are kept in preference (`/tf_static` is latched once, a
/// dropped one never comes back; a dropped `/tf` one comes back with the next message).
pub const MAX_SPARE_TF_FRAMES: usize = 1_000;

/// At most this many rejections of one message are returned one by one
/// ([`TfUpdate::rejected`]); all are counted.
pub const LISTED_REJECTIONS: usize = 16;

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
    fn supersedes(&self) -> bool {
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

/// What taking one message changed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TfUpdate {
    /// Transforms taken.
    pub accepted: usize,
    /// Transforms refused, with the reason (the previous transform of that child stays): the
    /// first [`LISTED_REJECTIONS`] of the message.
    pub rejected: Vec<TfRejected>,
    /// Transforms refused in all (listed or not).
    pub rejected_count: usize,
    /// Child frames whose publisher's clock jumped back by more than [`TIME_JUMP_BACK_NS`]; their
    /// new transforms were taken (at most [`LISTED_REJECTIONS`] named).
    pub time_jumps: Vec<String>,
    /// Frames the scene does not need that were dropped to make room for static ones (or after
    /// the tree changed and they stopped being needed).
    pub evicted: usize,
    /// Refusals that superseded a held transform (its child's pose is no longer known): the
    /// poses changed even if nothing was taken.
    pub superseded: usize,
}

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
    /// Why the newest arrival for this child was refused, since this transform was taken.
    superseded_by: Option<String>,
}

/// The latest transform of every child frame.
#[derive(Clone, Debug)]
pub struct TfBuffer {
    fixed_frame: String,
    /// The frames the scene looks up (with the fixed frame); `None`: every frame is needed.
    scene_frames: Option<HashSet<String>>,
    edges: HashMap<String, Edge>,
    /// Number of edges whose parent is the frame (frames known only as a parent are here).
    children: HashMap<String, usize>,
    /// Scene frames and every ancestor of them: the frames whose transforms are kept first.
    needed: HashSet<String>,
    /// Held child frames that are not needed, dynamic and static.
    spare_dynamic: HashSet<String>,
    spare_static: HashSet<String>,
    /// Frames of the message being taken that are ancestors of needed frames by its own
    /// transforms: one message may list a parent's transform before its child's.
    needed_in_message: HashSet<String>,
    /// A needed frame was re-parented: the needed set is recomputed after the message.
    needed_stale: bool,
    out_of_order: u64,
    refused: BTreeMap<&'static str, u64>,
    evicted: u64,
    work: Cell<u64>,
}

/// Largest translation a transform may carry to be held at all: beyond it squares overflow.
/// The coordinate range ([`MAX_COORDINATE_M`]) is judged where transforms are composed, in
/// [`TfBuffer::lookup`]: a transform above the common ancestor of a body's frame and the fixed
/// frame (`earth -> map` at 6.4e6 m, a UTM `map`) is never composed, so it must not be refused.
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
        let error = CoordinateError::OutOfRange { value: translation.into_iter().fold(0.0, |m, v| v.abs().max(m)), limit: MAX_HELD_TRANSLATION_M };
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
        transform: Transform { translation: Vector3 { x: t.x, y: t.y, z: t.z }, rotation: Q { x: q.i, y: q.j, z: q.k, w: q.w } },
    }
}

/// Whether a held transform is newer than an arriving one only by being stamped ahead of the
/// clock, while the arriving one is stamped at or before it. A stamp ahead of the clock is a
/// claim about the future (clocks apart, a wrong or post-dated stamp): it must not make the
/// current transforms that follow it "out of order" until the clock catches up (issue 10,
/// item 1: a link froze for the lead of one transform). Two stamps both ahead of the clock
/// (a publisher whose clock runs ahead) are still ordered by stamp; without a clock, always.
fn held_only_ahead_of_the_clock(held_ns: i64, arriving_ns: i64, clock_ns: Option<i64>) -> bool {
    clock_ns.is_some_and(|now| held_ns > now && arriving_ns <= now)
}

/// Frame ids without a leading `/`, or why they are unusable.
fn frame_ids(t: &TransformStamped) -> Result<(&str, &str), TfRejected> {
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

impl TfBuffer {
    /// An empty buffer resolving poses in `fixed_frame`, keeping every frame (up to
    /// [`MAX_TF_FRAMES`]).
    pub fn new(fixed_frame: impl Into<String>) -> Self {
        Self::build(fixed_frame.into(), None)
    }

    /// An empty buffer for a scene that looks up `frames` (the fixed frame is added): those
    /// and their ancestors are kept, other frames up to [`MAX_SPARE_TF_FRAMES`].
    pub fn for_frames(fixed_frame: impl Into<String>, frames: impl IntoIterator<Item = String>) -> Self {
        let fixed_frame = fixed_frame.into();
        let mut scene: HashSet<String> = frames.into_iter().map(|f| f.trim_start_matches('/').to_string()).collect();
        scene.insert(fixed_frame.clone());
        Self::build(fixed_frame, Some(scene))
    }

    fn build(fixed_frame: String, scene_frames: Option<HashSet<String>>) -> Self {
        TfBuffer {
            needed: scene_frames.clone().unwrap_or_default(),
            fixed_frame,
            scene_frames,
            edges: HashMap::new(),
            children: HashMap::new(),
            spare_dynamic: HashSet::new(),
            spare_static: HashSet::new(),
            needed_in_message: HashSet::new(),
            needed_stale: false,
            out_of_order: 0,
            refused: BTreeMap::new(),
            evicted: 0,
            work: Cell::new(0),
        }
    }

    pub fn fixed_frame(&self) -> &str {
        &self.fixed_frame
    }

    /// Child frames held.
    pub fn frames(&self) -> impl Iterator<Item = &str> {
        self.edges.keys().map(|s| s.as_str())
    }

    /// Number of child frames held.
    pub fn frame_count(&self) -> usize {
        self.edges.len()
    }

    /// Number of held child frames the scene does not need.
    pub fn spare_frame_count(&self) -> usize {
        self.spare_dynamic.len() + self.spare_static.len()
    }

    /// Whether `frame` is known (a child of some transform, or the fixed frame).
    pub fn knows(&self, frame: &str) -> bool {
        frame == self.fixed_frame || self.edges.contains_key(frame) || self.children.contains_key(frame)
    }

    /// Transforms dropped as out of order since the buffer was made.
    pub fn out_of_order_count(&self) -> u64 {
        self.out_of_order
    }

    /// Transforms refused since the buffer was made, by [`TfRejected::kind`].
    pub fn refused_counts(&self) -> &BTreeMap<&'static str, u64> {
        &self.refused
    }

    /// Transforms refused since the buffer was made, all kinds.
    pub fn refused_total(&self) -> u64 {
        self.refused.values().sum()
    }

    /// Held frames dropped since the buffer was made (to make room, or no longer needed).
    pub fn evicted_count(&self) -> u64 {
        self.evicted
    }

    /// Steps taken so far by loop checks, needed-frame marking and lookups (one per transform
    /// visited): what tests hold linear, since time cannot be asserted on a shared machine.
    pub fn work(&self) -> u64 {
        self.work.get()
    }

    fn step(&self) {
        self.work.set(self.work.get() + 1);
    }

    /// Takes every transform of `msg` (from `/tf_static` when `is_static`), the clock unknown.
    /// `/tf_static` transforms are merged by child frame, like tf2's latched static buffer.
    pub fn apply(&mut self, msg: &TFMessage, is_static: bool) -> TfUpdate {
        self.apply_at(msg, is_static, None)
    }

    /// Takes every transform of `msg` arriving when the clock reads `clock_ns` (`None`: not
    /// known, e.g. simulated time before the first `/clock`): a held transform stamped ahead
    /// of the clock then does not make an arriving one stamped at or before the clock "out of
    /// order" (see [`held_only_ahead_of_the_clock`]).
    pub fn apply_at(&mut self, msg: &TFMessage, is_static: bool, clock_ns: Option<i64>) -> TfUpdate {
        let mut update = TfUpdate::default();
        self.needed_in_message = self.ancestors_in_message(msg);
        for t in &msg.transforms {
            match self.insert_one(t, is_static, clock_ns) {
                Ok(jumped) => {
                    update.accepted += 1;
                    if jumped && update.time_jumps.len() < LISTED_REJECTIONS {
                        update.time_jumps.push(shown_name(&t.child_frame_id));
                    }
                }
                Err(e) => {
                    *self.refused.entry(e.kind()).or_insert(0) += 1;
                    update.rejected_count += 1;
                    if e.supersedes() && self.edges.contains_key(t.child_frame_id.trim_start_matches('/')) {
                        update.superseded += 1;
                    }
                    if update.rejected.len() < LISTED_REJECTIONS {
                        update.rejected.push(e);
                    }
                }
            }
        }
        self.needed_in_message = HashSet::new();
        update.evicted += self.refresh_needed();
        update
    }

    /// The frames that `msg`'s own transforms make ancestors of needed frames (linear in the
    /// message: each frame is visited once).
    fn ancestors_in_message(&self, msg: &TFMessage) -> HashSet<String> {
        let mut found = HashSet::new();
        if self.scene_frames.is_none() {
            return found;
        }
        let parent_of: HashMap<&str, &str> = msg.transforms.iter().filter_map(|t| frame_ids(t).ok()).map(|(p, c)| (c, p)).collect();
        for (&child, &parent) in &parent_of {
            if !self.needed.contains(child) {
                continue;
            }
            let mut at = parent;
            for _ in 0..=parent_of.len() {
                self.step();
                if self.needed.contains(at) || !found.insert(at.to_string()) {
                    break;
                }
                match parent_of.get(at) {
                    Some(&p) => at = p,
                    None => break,
                }
            }
        }
        found
    }

    /// Takes one transform, the clock unknown. `Ok(true)` when it was taken after its
    /// publisher's clock jumped back.
    pub fn insert(&mut self, t: &TransformStamped, is_static: bool) -> Result<bool, TfRejected> {
        self.insert_at(t, is_static, None)
    }

    /// Takes one transform arriving when the clock reads `clock_ns` (see [`Self::apply_at`]).
    pub fn insert_at(&mut self, t: &TransformStamped, is_static: bool, clock_ns: Option<i64>) -> Result<bool, TfRejected> {
        let r = self.insert_one(t, is_static, clock_ns);
        if let Err(e) = &r {
            *self.refused.entry(e.kind()).or_insert(0) += 1;
        }
        self.refresh_needed();
        r
    }

    fn insert_one(&mut self, t: &TransformStamped, is_static: bool, clock_ns: Option<i64>) -> Result<bool, TfRejected> {
        let (parent, child) = frame_ids(t)?;
        let checked = self.check(t, parent, child, is_static, clock_ns);
        let (iso, jumped) = match checked {
            Ok(ok) => ok,
            Err(e) => {
                if e.supersedes() {
                    if let Some(edge) = self.edges.get_mut(child) {
                        edge.superseded_by = Some(e.to_string());
                    }
                }
                return Err(e);
            }
        };
        let stamp_ns = t.header.stamp.as_nanos();
        let edge = Edge { parent: parent.to_string(), child_in_parent: iso, stamp_ns, is_static, superseded_by: None };
        self.store(child, edge)?;
        Ok(jumped)
    }

    /// Every check of a transform against itself and the tree: its isometry, and whether it
    /// comes after a clock jump back.
    fn check(&mut self, t: &TransformStamped, parent: &str, child: &str, is_static: bool, clock_ns: Option<i64>) -> Result<(Isometry3<f64>, bool), TfRejected> {
        let iso = transform_to_isometry(t)?;
        let stamp_ns = t.header.stamp.as_nanos();
        if !is_static && stamp_ns <= 0 {
            return Err(TfRejected::Undated { parent: parent.into(), child: child.into(), stamp_ns });
        }
        let mut jumped = false;
        if let Some(held) = self.edges.get(child) {
            if !is_static && !held.is_static && stamp_ns < held.stamp_ns && !held_only_ahead_of_the_clock(held.stamp_ns, stamp_ns, clock_ns) {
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
        if self.may_close_loop(parent, child) {
            // Walking up from `parent` must not reach `child`.
            let mut at = parent;
            for _ in 0..=self.edges.len() {
                self.step();
                if at == child {
                    return Err(TfRejected::Loop { parent: parent.into(), child: child.into() });
                }
                match self.edges.get(at) {
                    Some(e) => at = &e.parent,
                    None => break,
                }
            }
        }
        Ok((iso, jumped))
    }

    /// Whether the transform `parent -> child` could close a loop: only a new parent for a
    /// frame that has children can (the tree held has none).
    fn may_close_loop(&self, parent: &str, child: &str) -> bool {
        let same_parent = self.edges.get(child).is_some_and(|e| e.parent == parent);
        !same_parent && self.children.contains_key(child)
    }

    /// Whether the scene needs `frame` (every frame when no scene was given).
    fn is_needed(&self, frame: &str) -> bool {
        self.scene_frames.is_none() || self.needed.contains(frame) || self.needed_in_message.contains(frame)
    }

    /// Stores a checked transform, making room or refusing it when the buffer is full.
    fn store(&mut self, child: &str, edge: Edge) -> Result<(), TfRejected> {
        let needed = self.is_needed(child);
        let refuse_full = |limit: usize, needed: bool| {
            let (parent, child) = (edge.parent.clone(), child.to_string());
            if needed { TfRejected::BufferFull { parent, child, limit } } else { TfRejected::NotNeeded { parent, child, limit } }
        };
        let old = self.edges.get(child).map(|e| (e.parent.clone(), e.is_static));
        if old.is_none() {
            if self.edges.len() >= MAX_TF_FRAMES {
                return Err(refuse_full(MAX_TF_FRAMES, true));
            }
            if !needed && self.spare_frame_count() >= MAX_SPARE_TF_FRAMES {
                // A static transform is latched once: it displaces a /tf one, which comes back.
                let victim = if edge.is_static { self.spare_dynamic.iter().next().cloned() } else { None };
                match victim {
                    Some(v) => {
                        self.remove(&v);
                        self.evicted += 1;
                    }
                    None => return Err(refuse_full(MAX_SPARE_TF_FRAMES, false)),
                }
            }
        }
        let reparented = old.as_ref().is_some_and(|(p, _)| *p != edge.parent);
        if let Some((old_parent, _)) = &old {
            if reparented {
                self.release_parent(old_parent);
            }
        }
        if old.is_none() || reparented {
            *self.children.entry(edge.parent.clone()).or_insert(0) += 1;
        }
        let parent = edge.parent.clone();
        let is_static = edge.is_static;
        self.edges.insert(child.to_string(), edge);
        if self.scene_frames.is_some() {
            if needed {
                if reparented {
                    // Old ancestors may no longer be needed: recomputed once the message is in.
                    self.needed_stale = true;
                }
                // The child may be needed by this message only: from now on for good.
                self.needed.insert(child.to_string());
                self.spare_dynamic.remove(child);
                self.spare_static.remove(child);
                self.mark_needed(&parent);
            } else {
                self.spare_dynamic.remove(child);
                self.spare_static.remove(child);
                if is_static { self.spare_static.insert(child.to_string()) } else { self.spare_dynamic.insert(child.to_string()) };
            }
        }
        Ok(())
    }

    fn release_parent(&mut self, parent: &str) {
        if let Some(n) = self.children.get_mut(parent) {
            *n -= 1;
            if *n == 0 {
                self.children.remove(parent);
            }
        }
    }

    fn remove(&mut self, child: &str) {
        if let Some(e) = self.edges.remove(child) {
            self.release_parent(&e.parent);
        }
        self.spare_dynamic.remove(child);
        self.spare_static.remove(child);
    }

    /// Marks `frame` and its ancestors needed, up to the first frame already marked (whose
    /// ancestors are marked already): each frame is marked once, so building a tree is linear.
    fn mark_needed(&mut self, frame: &str) {
        let mut at = frame.to_string();
        for _ in 0..=self.edges.len() {
            self.step();
            if !self.needed.insert(at.clone()) {
                break;
            }
            self.spare_dynamic.remove(&at);
            self.spare_static.remove(&at);
            match self.edges.get(&at) {
                Some(e) => at = e.parent.clone(),
                None => break,
            }
        }
    }

    /// After a needed frame was re-parented: the needed set from the scene frames again, and
    /// the frames no longer needed become spare (dropped beyond [`MAX_SPARE_TF_FRAMES`], /tf
    /// ones first). Returns the frames dropped.
    fn refresh_needed(&mut self) -> usize {
        if !std::mem::take(&mut self.needed_stale) {
            return 0;
        }
        let Some(scene) = self.scene_frames.clone() else { return 0 };
        self.needed = HashSet::new();
        self.spare_dynamic.clear();
        self.spare_static.clear();
        for f in &scene {
            self.mark_needed(f);
        }
        for (child, e) in &self.edges {
            if !self.needed.contains(child) {
                if e.is_static { self.spare_static.insert(child.clone()) } else { self.spare_dynamic.insert(child.clone()) };
            }
        }
        let mut dropped = 0;
        while self.spare_frame_count() > MAX_SPARE_TF_FRAMES {
            let victim = self.spare_dynamic.iter().next().or_else(|| self.spare_static.iter().next()).cloned();
            let Some(v) = victim else { break };
            self.remove(&v);
            dropped += 1;
        }
        self.evicted += dropped as u64;
        dropped
    }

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
        Walk { at: frame, depth: self.depth(frame), pose: Isometry3::identity(), stamps: None, superseded: None, out_of_range: None }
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
        b.insert(&tf("world", "a", [1.0, 0.0, 0.0], ID, 1), false).unwrap();
        let bad = [
            tf("world", "a", [f64::NAN, 0.0, 0.0], ID, 1),
            tf("world", "a", [0.0; 3], [0.0; 4], 1),
            tf("world", "a", [0.0; 3], [0.0, 0.0, 0.0, 2.0], 1),
            tf("", "a", [0.0; 3], ID, 1),
            tf("a", "a", [0.0; 3], ID, 1),
            tf("world", "a", [1e308, 0.0, 0.0], ID, 2),
            tf("world", "a", [0.0; 3], ID, 0),
            tf("world", "a", [0.0; 3], ID, -5),
        ];
        for t in &bad {
            assert!(b.insert(t, false).is_err(), "{t:?}");
        }
        assert_eq!(b.lookup("a").unwrap().pose.translation.x, 1.0);
    }

    /// Review finding: a refusal for the frame ids (an empty parent, a parent too long, a
    /// transform to itself) was counted as superseding the held transform without marking it,
    /// so an update was published with nothing changed. Such a message says nothing reliable
    /// about its child: neither counted nor marked now. A refused value is both.
    #[test]
    fn a_refused_frame_id_neither_counts_nor_marks_a_superseded_transform() {
        for bad_parent in ["", "a", &"p".repeat(MAX_FRAME_ID_BYTES + 1)] {
            let mut b = TfBuffer::new("world");
            b.insert(&tf("world", "a", [1.0, 0.0, 0.0], ID, 1), false).unwrap();
            let u = b.apply_at(&TFMessage { transforms: vec![tf(bad_parent, "a", [0.0; 3], ID, 2)] }, false, None);
            assert_eq!((u.rejected_count, u.superseded), (1, 0), "{bad_parent:.8}: {u:?}");
            assert!(b.lookup("a").unwrap().superseded.is_none(), "{bad_parent:.8}");
        }
        let mut b = TfBuffer::new("world");
        b.insert(&tf("world", "a", [1.0, 0.0, 0.0], ID, 1), false).unwrap();
        let u = b.apply_at(&TFMessage { transforms: vec![tf("world", "a", [f64::NAN, 0.0, 0.0], ID, 2)] }, false, None);
        assert_eq!((u.rejected_count, u.superseded), (1, 1), "{u:?}");
        assert!(b.lookup("a").unwrap().superseded.as_ref().is_some_and(|s| s.frame == "a"));
    }

    /// Beyond the coordinate range but not overflowing: held, and refused only where a pose is
    /// composed of it; above the common ancestor it is never composed.
    #[test]
    fn a_transform_beyond_the_range_is_refused_where_it_is_composed() {
        let mut b = TfBuffer::new("base");
        b.insert(&tf("earth", "map", [6.4e6, 0.0, 0.0], ID, 1), false).unwrap();
        b.insert(&tf("map", "base", [1.0, 0.0, 0.0], ID, 1), false).unwrap();
        b.insert(&tf("base", "a", [0.0, 0.0, -2e6], ID, 1), false).unwrap();
        b.insert(&tf("base", "c", [0.0, 0.5, 0.0], ID, 1), false).unwrap();
        assert_eq!(b.lookup("c").unwrap().pose.translation.y, 0.5);
        let e = b.lookup("a").unwrap_err();
        assert!(matches!(&e, LookupError::OutOfRange { child, .. } if child == "a"), "{e:?}");
        assert!(e.to_string().contains("coordinate range"), "{e}");
        assert!(matches!(b.lookup("earth"), Err(LookupError::OutOfRange { .. })), "the far frame itself is composed of it");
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
        b.insert(&tf("world", "a", [0.0; 3], ID, 1), false).unwrap();
        b.insert(&tf("a", "b", [0.0; 3], ID, 1), false).unwrap();
        assert!(matches!(b.insert(&tf("b", "world", [0.0; 3], ID, 1), false), Err(TfRejected::Loop { .. })));
        b.insert(&tf("other", "c", [0.0; 3], ID, 1), false).unwrap();
        assert!(matches!(b.lookup("c"), Err(LookupError::NotConnected { .. })));
        assert!(matches!(b.lookup("nope"), Err(LookupError::Unknown { .. })));
    }

    #[test]
    fn static_transforms_may_be_stamped_zero_dynamic_ones_may_not() {
        let mut b = TfBuffer::new("world");
        assert_eq!(b.insert(&tf("world", "s", [1.0, 0.0, 0.0], ID, 0), true), Ok(false));
        assert!(matches!(b.insert(&tf("world", "d", [1.0, 0.0, 0.0], ID, 0), false), Err(TfRejected::Undated { stamp_ns: 0, .. })));
        assert_eq!(b.refused_counts().get("undated"), Some(&1));
    }

    #[test]
    fn a_reparented_needed_frame_releases_its_old_ancestors_and_spares_stay_bounded() {
        let mut b = TfBuffer::for_frames("base", ["arm".to_string()]);
        b.insert(&tf("base", "arm", [0.0; 3], ID, 1), false).unwrap();
        b.insert(&tf("old_parent", "base", [0.0; 3], ID, 1), false).unwrap();
        assert_eq!(b.spare_frame_count(), 0, "base's parent is needed: base is");
        // base moves under a new parent: old_parent's own transform is no longer needed.
        b.insert(&tf("grand", "old_parent", [0.0; 3], ID, 1), false).unwrap();
        assert_eq!(b.spare_frame_count(), 0);
        b.insert(&tf("new_parent", "base", [0.0; 3], ID, 2), false).unwrap();
        assert_eq!(b.spare_frame_count(), 1, "old_parent -> grand is spare now");
        for i in 0..(MAX_SPARE_TF_FRAMES + 10) {
            let _ = b.insert(&tf("x", &format!("junk{i}"), [0.0; 3], ID, 1), false);
        }
        assert_eq!(b.spare_frame_count(), MAX_SPARE_TF_FRAMES);
        assert_eq!(b.refused_counts().get("not_needed"), Some(&11));
        assert!(b.lookup("arm").is_ok());
    }

    #[test]
    fn over_long_frame_ids_are_refused_and_never_quoted_whole() {
        let mut b = TfBuffer::new("world");
        let long = "n".repeat(1 << 20);
        let e = b.insert(&tf("world", &long, [0.0; 3], ID, 1), false).unwrap_err();
        assert!(matches!(e, TfRejected::FrameIdTooLong { which: "child", length: 1048576, .. }), "{e:?}");
        assert!(e.to_string().len() < 400, "{}", e.to_string().len());
        assert_eq!(b.frame_count(), 0);
        let e = b.lookup(&long).unwrap_err();
        assert!(e.to_string().len() < 400);
    }

    #[test]
    fn a_post_dated_transform_holds_back_only_others_stamped_ahead_of_the_clock() {
        let mut b = TfBuffer::new("world");
        let now = 10_000_000_000;
        b.insert_at(&tf("world", "a", [1.0, 0.0, 0.0], ID, now + 490_000_000), false, Some(now)).unwrap();
        // Both ahead of the clock (a publisher whose clock runs ahead): ordered by stamp.
        assert!(matches!(b.insert_at(&tf("world", "a", [2.0, 0.0, 0.0], ID, now + 400_000_000), false, Some(now + 10)), Err(TfRejected::OutOfOrder { .. })));
        // Stamped at or before the clock: current, taken.
        assert_eq!(b.insert_at(&tf("world", "a", [3.0, 0.0, 0.0], ID, now + 5_000_000), false, Some(now + 10_000_000)), Ok(false));
        assert_eq!(b.lookup("a").unwrap().pose.translation.x, 3.0);
        // Without a clock: by stamp alone, as before.
        let mut c = TfBuffer::new("world");
        c.insert(&tf("world", "a", [1.0, 0.0, 0.0], ID, now + 490_000_000), false).unwrap();
        assert!(c.insert(&tf("world", "a", [3.0, 0.0, 0.0], ID, now + 5_000_000), false).is_err());
    }
}
