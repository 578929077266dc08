//! The transform tree built from `/tf` and `/tf_static`: the latest transform of each child
//! frame, composed on demand into a frame's pose in the fixed frame.
//!
//! Unlike tf2 it keeps no history: the monitor always evaluates the newest poses, so a time
//! cache would only cost memory. What tf2 guarantees and we keep: a transform whose rotation is
//! not a unit quaternion (beyond tf2's own tolerance,
//! [`QUATERNION_NORM_TOLERANCE`](crate::limits::QUATERNION_NORM_TOLERANCE)), or that holds NaN or
//! infinity, is rejected and the previous one stays; a lookup's time is the oldest stamp among
//! the dynamic transforms it used (static transforms never age). The newest is kept too: a
//! transform stamped ahead of the clock must not hide behind older ones on the same chain.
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
//!
//! The files: `transform.rs` judges one transform message on its own (frame ids, values) and
//! converts it; `stamps.rs` orders stamps; `rejection.rs` names every refusal; this file takes
//! messages into the tree; `retention.rs` decides which frames are held; `lookup.rs` composes a
//! frame's pose.

mod lookup;
mod rejection;
mod retention;
mod stamps;
#[cfg(test)]
mod tests;
mod transform;

use std::cell::Cell;
use std::collections::{BTreeMap, HashMap, HashSet};

use nalgebra::Isometry3;

use crate::limits::shown_name;
use crate::msgs::{TFMessage, TransformStamped};

pub use lookup::{LookupError, StampedPose, Superseded};
pub use rejection::TfRejected;
pub use stamps::{StampRange, TIME_JUMP_BACK_NS};
pub use transform::{isometry_to_transform, transform_to_isometry, MAX_FRAME_ID_BYTES, MAX_HELD_TRANSLATION_M};

use stamps::held_only_ahead_of_the_clock;
use transform::frame_ids;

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

    /// Takes one transform, the clock unknown. `Ok(true)` when it was taken after its
    /// publisher's clock jumped back.
    pub fn insert(&mut self, t: &TransformStamped, is_static: bool) -> Result<bool, TfRejected> {
        self.insert_at(t, is_static, None)
    }

    /// Takes one transform arriving when the clock reads `clock_ns` (see [`Self::apply_at`]).
    pub fn insert_at(
        &mut self,
        t: &TransformStamped,
        is_static: bool,
        clock_ns: Option<i64>,
    ) -> Result<bool, TfRejected> {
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
    fn check(
        &mut self,
        t: &TransformStamped,
        parent: &str,
        child: &str,
        is_static: bool,
        clock_ns: Option<i64>,
    ) -> Result<(Isometry3<f64>, bool), TfRejected> {
        let iso = transform_to_isometry(t)?;
        let stamp_ns = t.header.stamp.as_nanos();
        if !is_static && stamp_ns <= 0 {
            return Err(TfRejected::Undated { parent: parent.into(), child: child.into(), stamp_ns });
        }
        let mut jumped = false;
        if let Some(held) = self.edges.get(child) {
            if !is_static
                && !held.is_static
                && stamp_ns < held.stamp_ns
                && !held_only_ahead_of_the_clock(held.stamp_ns, stamp_ns, clock_ns)
            {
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
}
