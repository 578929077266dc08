//! The distance monitor: poses in (TF messages or joint states), one QLDPA query per monitored
//! pair with the previous update's face pair as warm start, a [`Snapshot`] out.
//!
//! This is the one pipeline behind the ROS node, the offline bag replay and the query service,
//! so all three give the same numbers for the same poses. It does no I/O and knows no clock: the
//! caller passes "now" (wall or ROS time in the node, the message's bag time in a replay).
//!
//! It also decides which pose messages yield output ([`Monitor::update_due`],
//! [`Snapshot::has_output`]), so the node and the replay publish the same updates.

use std::cell::RefCell;
use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use nalgebra::Isometry3;

use crate::geometry::{qldpa_distance, DistanceResult, QueryParams, WarmStart};
use crate::msgs::{JointState, TFMessage};
use crate::scene::kinematics::{JointKind, LinkPoseOf};
use crate::scene::{BodyId, BodyName, KinematicsError, Scene};

use crate::limits::{check_coordinate, check_coordinates, shown_name, CoordinateError};

use super::gradient::{self, GradientStatus, JointPositionSource, JointSnapshot, PairGradient};
use super::tf_buffer::{LookupError, StampRange, Superseded, TfBuffer, TfUpdate};

/// Where the monitor's current poses come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PoseInput {
    /// `/tf` and `/tf_static`.
    Tf,
    /// `/joint_states` through the URDF's kinematics (the root link placed by TF if TF knows
    /// it, else at the fixed frame's origin).
    JointStates,
}

/// The time an evaluation happens at, on the clock the poses are judged by.
///
/// Every evaluation function takes `impl Into<EvalTime>`, so a plain `i64` (nanoseconds) works.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EvalTime {
    /// Nanoseconds since the epoch of the clock in use (wall time, ROS time or a bag's time).
    At(i64),
    /// The clock has not started: `use_sim_time` is on and no `/clock` message has arrived.
    /// Pose ages cannot be judged then, so no pose is stale and every `pose_age` is 0; a
    /// snapshot without poses is stamped 0, as ROS time reads before its first `/clock`.
    ClockNotStarted,
}

impl From<i64> for EvalTime {
    fn from(ns: i64) -> Self {
        EvalTime::At(ns)
    }
}

impl EvalTime {
    /// Nanoseconds to stamp output with (0 before the clock started).
    pub fn stamp_ns(self) -> i64 {
        match self {
            EvalTime::At(ns) => ns,
            EvalTime::ClockNotStarted => 0,
        }
    }
}

/// Settings of a [`Monitor`].
#[derive(Clone, Debug)]
pub struct MonitorSettings {
    /// Frame all results are expressed in; `None`: the URDF's root link.
    pub fixed_frame: Option<String>,
    /// A pose older than this (seconds) makes its pairs [`PairOutcome::PoseStale`]; 0 or less
    /// disables the check.
    pub max_pose_age: f64,
    /// A pose stamped more than this (seconds) ahead of the clock makes its pairs
    /// [`PairOutcome::PoseStale`] with a negative age: the clocks disagree, so its age cannot be
    /// told. Post-dated transforms are normal in ROS (Nav2 AMCL stamps map -> odom its
    /// `transform_tolerance`, 1 s by default, ahead), hence a separate, larger bound; 0 or less
    /// disables the check.
    pub max_future_stamp: f64,
    pub params: QueryParams,
    /// Start each pair's query from its previous face pair.
    pub warm_start: bool,
    pub input: PoseInput,
    /// Give every computed pair its gradient row in the joints ([`PairReport::gradient`]) and
    /// every snapshot the joints it is over ([`Snapshot::joints`]).
    pub jacobians: bool,
}

impl Default for MonitorSettings {
    fn default() -> Self {
        MonitorSettings {
            fixed_frame: None,
            max_pose_age: 0.5,
            max_future_stamp: 2.0,
            params: QueryParams::default(),
            warm_start: true,
            input: PoseInput::Tf,
            jacobians: false,
        }
    }
}

/// Why a pair has no distance.
#[derive(Clone, Debug, PartialEq)]
pub enum PairOutcome {
    /// The distance was computed. The result is boxed: it is about 1 KB with its depth seed
    /// (`geometry::DepthSeed`), and a report of every pair is moved several times per update;
    /// in a large scene most pairs are FAR or stale and must not pay that copy (measured on the
    /// 1000-pair benchmark scene: the copies were a quarter of an update's time).
    Computed { result: Box<DistanceResult>, warm_started: bool },
    /// A body's frame has no pose.
    PoseMissing { frame: String, reason: PoseMissingReason },
    /// A body's pose is older than `max_pose_age` (`age` > 0), or stamped more than
    /// `max_future_stamp` ahead of the clock (`age` < 0: clock skew or a wrong stamp).
    PoseStale { frame: String, age: f64 },
    /// The poses could not be formed (e.g. joint positions the kinematics refused).
    NotComputed { reason: NotComputedReason },
    /// A body's pose is superseded: the newest transform of `frame` (on its chain to the fixed
    /// frame) was refused, so the pose held is no longer where the frame is. On the wire a
    /// `pose_stale` with exit `pose_superseded`; `PairReport::pose_age` is the held pose's age.
    /// `reason` is the TF buffer's account of the refusal ([`Superseded::reason`]).
    PoseSuperseded { frame: String, reason: String },
    /// Not computed exactly: a proven lower bound on the hull distance (the distance between
    /// the two hulls' bounding spheres, rounded down) exceeds the pair's `max_distance`. The
    /// hull distance is at least `lower_bound`. The pair's warm start is kept for when it comes
    /// back within the cut-off.
    Far { lower_bound: f64 },
}

/// Why a body has no usable pose in the fixed frame.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PoseMissingReason {
    /// The TF buffer cannot give its frame's pose.
    #[error(transparent)]
    Lookup(#[from] LookupError),
    /// Each transform was within the coordinate range, but their composition is not: the
    /// geometry's rounding would exceed the distances it reports there.
    #[error("its pose in {fixed_frame:?} is at {position:?}: {error}")]
    OutOfRange { fixed_frame: String, position: [f64; 3], error: CoordinateError },
}

/// Why no pair could be evaluated: the link poses of the current input could not be formed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum NotComputedReason {
    /// The robot has no usable kinematics, or it refused the joint positions.
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// Joint-state input, and no message has given this joint a position yet.
    #[error("no /joint_states position received yet for joint {joint:?}")]
    NoJointPosition { joint: String },
}

/// One monitored pair at one instant.
#[derive(Clone, Debug, PartialEq)]
pub struct PairReport {
    /// Index in [`Scene::pairs`].
    pub pair: usize,
    pub body_a: BodyName,
    pub body_b: BodyName,
    pub outcome: PairOutcome,
    /// Seconds from the oldest transform used to "now" (0 when only static ones were used).
    pub pose_age: f64,
    /// Sum of the two hulls' approximation errors (metres).
    pub approximation_error: f64,
    /// The signed distance's row in the joints (computed pairs, with
    /// [`MonitorSettings::jacobians`]).
    pub gradient: Option<PairGradient>,
}

impl PairReport {
    /// The computed result, if any.
    pub fn result(&self) -> Option<&DistanceResult> {
        match &self.outcome {
            PairOutcome::Computed { result, .. } => Some(result),
            _ => None,
        }
    }

    /// A proven lower bound on the hull distance: the bound of a FAR pair, the distance itself
    /// of a computed one (0 when the hulls overlap), `None` otherwise.
    pub fn distance_lower_bound(&self) -> Option<f64> {
        match &self.outcome {
            PairOutcome::Computed { result, .. } => Some(result.distance),
            PairOutcome::Far { lower_bound } => Some(*lower_bound),
            _ => None,
        }
    }
}

/// Results of one evaluation.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// Time (ns) of the poses used: the oldest transform any pair used; "now" if none was dated.
    pub stamp_ns: i64,
    /// Frame of every point and normal.
    pub frame_id: String,
    pub pairs: Vec<PairReport>,
    /// Index in `pairs` of the smallest computed signed distance (the deepest overlap when hulls
    /// overlap; otherwise the smallest distance). FAR pairs are not computed: never the closest.
    pub closest: Option<usize>,
    pub compute_time: Duration,
    /// The joints of the gradient rows and where the robot was (with
    /// [`MonitorSettings::jacobians`] and a usable kinematics).
    pub joints: Option<JointSnapshot>,
}

impl Snapshot {
    /// Whether this snapshot is output (published, written to a bag) when it follows a pose
    /// update: when one pair has a distance, is FAR, or says its pose was superseded. The other pairs
    /// carry their status, so a frame that never appears costs its own pairs only; a snapshot
    /// with neither would say nothing a consumer can act on. (The node's watchdog and its
    /// fixed-rate publishing output every snapshot they make: silence is what they replace.)
    pub fn has_output(&self) -> bool {
        // A FAR pair says something too (its bound): a scene whose pairs are all beyond their
        // cut-offs still publishes.
        self.pairs.iter().any(|r| {
            r.result().is_some() || matches!(r.outcome, PairOutcome::PoseSuperseded { .. } | PairOutcome::Far { .. })
        })
    }
}

/// A request for pairs that are not monitored.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PairSelectionError {
    #[error("{a:?} and {b:?} are not a monitored pair; monitored pairs: {}", valid.join(", "))]
    Unknown { a: String, b: String, valid: Vec<String> },
    #[error("pairs_a has {a} names but pairs_b has {b}; give one name of each per pair")]
    Lengths { a: usize, b: usize },
}

/// Why a joint-state message was not taken.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum JointStateError {
    #[error("joint_states: {names} names but {positions} positions")]
    Lengths { names: usize, positions: usize },
    #[error("joint_states: position of {joint:?} is not finite ({value})")]
    NotFinite { joint: String, value: f64 },
    #[error("joint_states: position of {joint:?} is out of range: {error}")]
    OutOfRange { joint: String, error: CoordinateError },
    #[error(
        "joint_states: the message is stamped {stamp_ns} ns (0: unset, < 0: before the epoch): the positions need \
         the time they hold for, so the message is refused"
    )]
    Undated { stamp_ns: i64 },
    #[error("joint_states: the robot's kinematics is unavailable: {0}")]
    NoKinematics(String),
}

/// Distances of the monitored pairs of a scene, tracked over pose updates.
pub struct Monitor {
    scene: Arc<Scene>,
    settings: MonitorSettings,
    tf: TfBuffer,
    fixed_frame: String,
    root_link: String,
    /// Last good position of each independent joint (joint-state input).
    joints: HashMap<String, f64>,
    /// Velocity of each independent joint from the newest `/joint_states` that gave one
    /// (for the distance rates of gradient rows).
    velocities: HashMap<String, f64>,
    /// Stamp of the newest `/joint_states` message (whatever its value: a clock reset or a
    /// looping bag must not leave a stamp from the future behind). One stamp for all joints:
    /// a per-joint age would need, for each link, the joints on its chain to the root.
    joint_stamp_ns: Option<i64>,
    warm: Vec<Option<WarmStart>>,
    pair_names: Vec<(String, String)>,
    /// The two bodies of each pair, named once: a report clones them (shared, no allocation).
    pair_bodies: Vec<(BodyName, BodyName)>,
    /// Per body (links, then obstacles): the robot link it moves with, if any (a link itself;
    /// an obstacle whose frame is a link).
    moving_links: Vec<Option<String>>,
}

/// A frame's pose in the fixed frame, the stamps it was composed from, and the transform on its
/// chain that was superseded, if any.
type FramePose = (Isometry3<f64>, Option<StampRange>, Option<Superseded>);

/// A body's pose, or the frame that has none and why (boxed: the rare path).
type BodyPose = Result<FramePose, Box<(String, PoseMissingReason)>>;

/// Warm starts an evaluation changed: (pair index, new start or none).
type WarmChanges = Vec<(usize, Option<WarmStart>)>;

/// Poses given in place of the buffer's (frame → pose in the fixed frame, with its stamp).
type Overrides = HashMap<String, FramePose>;

impl Monitor {
    pub fn new(scene: Arc<Scene>, settings: MonitorSettings) -> Self {
        let root_link = match scene.kinematics() {
            Ok(k) => k.root_link().to_string(),
            Err(_) => String::new(),
        };
        let fixed_frame = settings.fixed_frame.clone().filter(|f| !f.is_empty()).unwrap_or_else(|| root_link.clone());
        let pair_names = scene
            .pairs()
            .iter()
            .map(|p| (scene.body_name(p.a).plain().to_string(), scene.body_name(p.b).plain().to_string()))
            .collect();
        let pair_bodies = scene.pairs().iter().map(|p| (scene.body_name(p.a), scene.body_name(p.b))).collect();
        let robot_links: std::collections::HashSet<&str> =
            scene.kinematics().map(|k| k.link_names().iter().map(String::as_str).collect()).unwrap_or_default();
        let moving_links = scene
            .links()
            .iter()
            .map(|l| &l.name)
            .chain(scene.obstacles().iter().map(|o| &o.frame))
            .map(|f| robot_links.contains(f.as_str()).then(|| f.clone()))
            .collect();
        // The frames the scene looks up: link frames, obstacle frames and the root link (placed
        // by TF under joint-state input); the TF buffer keeps these and their ancestors first.
        let scene_frames: Vec<String> = scene
            .links()
            .iter()
            .map(|l| l.name.clone())
            .chain(scene.obstacles().iter().map(|o| o.frame.clone()))
            .chain([root_link.clone()])
            .collect();
        Monitor {
            warm: vec![None; scene.pairs().len()],
            tf: TfBuffer::for_frames(fixed_frame.clone(), scene_frames),
            scene,
            settings,
            fixed_frame,
            root_link,
            joints: HashMap::new(),
            velocities: HashMap::new(),
            joint_stamp_ns: None,
            pair_names,
            pair_bodies,
            moving_links,
        }
    }

    pub fn scene(&self) -> &Arc<Scene> {
        &self.scene
    }
    pub fn settings(&self) -> &MonitorSettings {
        &self.settings
    }
    pub fn fixed_frame(&self) -> &str {
        &self.fixed_frame
    }
    pub fn tf_buffer(&self) -> &TfBuffer {
        &self.tf
    }
    /// Changes the staleness limit (seconds; 0 or less disables it).
    pub fn set_max_pose_age(&mut self, seconds: f64) {
        self.settings.max_pose_age = seconds;
    }
    /// Changes [`MonitorSettings::max_future_stamp`].
    pub fn set_max_future_stamp(&mut self, seconds: f64) {
        self.settings.max_future_stamp = seconds;
    }
    /// Turns the gradient rows on or off ([`MonitorSettings::jacobians`]).
    pub fn set_jacobians(&mut self, on: bool) {
        self.settings.jacobians = on;
    }
    /// Changes the query parameters and whether queries start from the previous face pair.
    pub fn set_query(&mut self, params: QueryParams, warm_start: bool) {
        self.settings.params = params;
        self.settings.warm_start = warm_start;
    }
    /// `(a, b)` names of every monitored pair, in [`Scene::pairs`] order.
    pub fn pair_names(&self) -> &[(String, String)] {
        &self.pair_names
    }

    /// Takes a `/tf` (or, `is_static`, `/tf_static`) message, the clock unknown: transforms
    /// are ordered by their stamps alone (see [`Self::apply_tf_at`]).
    pub fn apply_tf(&mut self, msg: &TFMessage, is_static: bool) -> TfUpdate {
        self.tf.apply(msg, is_static)
    }

    /// Takes a `/tf` (or `/tf_static`) message arriving at `now`: a held transform stamped
    /// ahead of the clock does not make later ones stamped at or before the clock "out of
    /// order", so one post-dated transform cannot freeze its frame for its lead.
    pub fn apply_tf_at(&mut self, msg: &TFMessage, is_static: bool, now: impl Into<EvalTime>) -> TfUpdate {
        let clock = match now.into() {
            EvalTime::At(ns) => Some(ns),
            EvalTime::ClockNotStarted => None,
        };
        self.tf.apply_at(msg, is_static, clock)
    }

    /// Takes a `/joint_states` message: the positions of known independent joints are kept
    /// (others — mimic joints, other robots' joints — are ignored and counted in the `Ok`
    /// value). A message with mismatched lengths or a non-finite position is refused whole, and
    /// the last good positions stay.
    pub fn apply_joint_state(&mut self, msg: &JointState) -> Result<usize, JointStateError> {
        let k = self.scene.kinematics().map_err(|e| JointStateError::NoKinematics(e.to_string()))?;
        if msg.name.len() != msg.position.len() {
            return Err(JointStateError::Lengths { names: msg.name.len(), positions: msg.position.len() });
        }
        // The robot's independent joints, with their kinds; other names (another robot's joints
        // on a shared topic, mimic joints) are ignored before any value is judged.
        let independent = |n: &str| match k.joint(n) {
            Some((kind, Some((source, _, _)))) if source == n => Some(kind),
            _ => None,
        };
        for (n, &v) in msg.name.iter().zip(&msg.position) {
            let Some(kind) = independent(n) else { continue };
            // A prismatic position is a length; an angle only has to be finite (a continuous
            // wheel joint passes 1e6 rad in a day, and any finite angle is a rotation).
            let checked = match kind {
                JointKind::Prismatic => check_coordinate(v).map(|_| ()),
                JointKind::Revolute | JointKind::Continuous | JointKind::Fixed => {
                    if v.is_finite() {
                        Ok(())
                    } else {
                        Err(CoordinateError::NotFinite { value: v })
                    }
                }
            };
            match checked {
                Ok(()) => {}
                Err(CoordinateError::NotFinite { .. }) => {
                    return Err(JointStateError::NotFinite { joint: shown_name(n), value: v })
                }
                Err(error) => return Err(JointStateError::OutOfRange { joint: shown_name(n), error }),
            }
        }
        let stamp_ns = msg.header.stamp.as_nanos();
        if stamp_ns <= 0 {
            return Err(JointStateError::Undated { stamp_ns });
        }
        let mut ignored = 0;
        for (n, &v) in msg.name.iter().zip(&msg.position) {
            if independent(n).is_some() {
                self.joints.insert(n.clone(), v);
            } else {
                ignored += 1;
            }
        }
        // Velocities are optional in a JointState (empty, or one per name); a message without
        // them says nothing about the velocities, so the ones held are dropped rather than kept
        // from an older message.
        self.velocities.clear();
        if msg.velocity.len() == msg.name.len() {
            for (n, &v) in msg.name.iter().zip(&msg.velocity) {
                if independent(n).is_some() && v.is_finite() {
                    self.velocities.insert(n.clone(), v);
                }
            }
        }
        // The newest message wins, as for the positions.
        self.joint_stamp_ns = Some(stamp_ns);
        Ok(ignored)
    }

    /// Whether every monitored pair's bodies have a pose now (the moment to publish on "every
    /// complete pose update").
    pub fn poses_complete(&self) -> bool {
        let overrides = match self.current_overrides() {
            Ok(o) => o,
            Err(_) => return false,
        };
        self.scene
            .pairs()
            .iter()
            .all(|p| self.body_pose(p.a, &overrides).is_ok() && self.body_pose(p.b, &overrides).is_ok())
    }

    /// Whether the TF update `u`, of a `/tf` message (or, `is_static`, a `/tf_static` one),
    /// calls for a new snapshot. A transform taken does, except that static transforms alone do
    /// only once they complete the poses (robot_state_publisher latches `/tf_static` before the
    /// first `/tf`: no half-empty output for it). A refusal that superseded a held pose always
    /// does: its pairs must say so now, not leave the last output looking current. A
    /// `/joint_states` message [`Self::apply_joint_state`] took always calls for one.
    pub fn update_due(&self, u: &TfUpdate, is_static: bool) -> bool {
        u.superseded > 0 || (u.accepted > 0 && (!is_static || self.poses_complete()))
    }

    /// Distances of every monitored pair at the current poses; updates the warm starts.
    pub fn evaluate(&mut self, now: impl Into<EvalTime>) -> Snapshot {
        let at: EvalTime = now.into();
        let all: Vec<usize> = (0..self.scene.pairs().len()).collect();
        match self.current_overrides() {
            Ok(o) => self.evaluate_with(&all, &o, at),
            Err(reason) => self.not_computed(&all, at, reason),
        }
    }

    /// Indices of the requested pairs (`a[i]` with `b[i]`, either order); all when both are empty.
    pub fn select_pairs(&self, a: &[String], b: &[String]) -> Result<Vec<usize>, PairSelectionError> {
        if a.len() != b.len() {
            return Err(PairSelectionError::Lengths { a: a.len(), b: b.len() });
        }
        if a.is_empty() {
            return Ok((0..self.pair_names.len()).collect());
        }
        a.iter()
            .zip(b)
            .map(|(x, y)| {
                self.pair_names.iter().position(|(p, q)| (p == x && q == y) || (p == y && q == x)).ok_or_else(|| {
                    PairSelectionError::Unknown {
                        a: x.clone(),
                        b: y.clone(),
                        valid: self.pair_names.iter().map(|(p, q)| format!("{p}/{q}")).collect(),
                    }
                })
            })
            .collect()
    }

    /// Distances of `pairs` at the current poses (warm starts read, not updated), with gradient
    /// rows when `jacobians`.
    pub fn query_current(&self, pairs: &[usize], jacobians: bool, now: impl Into<EvalTime>) -> Snapshot {
        let at: EvalTime = now.into();
        match self.current_overrides() {
            Ok(o) => self.run(pairs, &o, at, jacobians).0,
            Err(reason) => self.not_computed(pairs, at, reason),
        }
    }

    /// Distances of `pairs` with the given link poses (fixed frame) in place of the buffer's;
    /// frames not given come from the buffer. With `jacobians`, gradient rows and the joint
    /// positions the poses imply.
    pub fn query_link_poses(
        &self,
        pairs: &[usize],
        poses: &[(String, Isometry3<f64>)],
        jacobians: bool,
        now: impl Into<EvalTime>,
    ) -> Snapshot {
        let at: EvalTime = now.into();
        let mut o: Overrides = self.current_overrides().unwrap_or_default();
        for (n, p) in poses {
            o.insert(n.clone(), (*p, None, None));
        }
        let (mut snap, _) = self.run(pairs, &o, at, jacobians);
        if let (Some(j), Ok(k)) = (&mut snap.joints, self.scene.kinematics()) {
            // The positions the given poses imply, whatever the input.
            let pose = |_: usize, n: &str| self.frame_pose(n, &o).ok().map(|(p, _, _)| p);
            j.positions = k.positions_from_poses(&pose).into_iter().map(|r| r.unwrap_or(f64::NAN)).collect();
            j.position_source = JointPositionSource::LinkPoses;
        }
        snap
    }

    /// Distances of `pairs` with the given joint positions; joints not given keep their last
    /// `/joint_states` value, or 0. With `jacobians`, gradient rows at those positions.
    pub fn query_joint_positions(
        &self,
        pairs: &[usize],
        positions: &[(String, f64)],
        jacobians: bool,
        now: impl Into<EvalTime>,
    ) -> Result<Snapshot, KinematicsError> {
        let at: EvalTime = now.into();
        let k = self.scene.kinematics().map_err(|e| e.clone())?;
        let mut q: HashMap<String, f64> = k.joint_names().iter().map(|n| (n.clone(), 0.0)).collect();
        q.extend(self.joints.iter().map(|(n, v)| (n.clone(), *v)));
        for (n, v) in positions {
            if !k.joint_names().contains(n) {
                // Let the kinematics name the problem (unknown joint or mimic joint).
                k.forward_named([(n.as_str(), *v)])?;
            }
            q.insert(n.clone(), *v);
        }
        let o = self.fk_overrides(&q, None)?;
        let (mut snap, _) = self.run(pairs, &o, at, jacobians);
        if let Some(j) = &mut snap.joints {
            // The positions asked for (joints not given keep their current value).
            j.positions = k.joint_names().iter().map(|n| q[n]).collect();
            j.position_source = JointPositionSource::Given;
        }
        Ok(snap)
    }

    // ---- internals ----

    /// The poses that replace the buffer for the current input: none for TF, all links for
    /// joint states.
    fn current_overrides(&self) -> Result<Overrides, NotComputedReason> {
        match self.settings.input {
            PoseInput::Tf => Ok(HashMap::new()),
            PoseInput::JointStates => {
                let k = self.scene.kinematics().map_err(|e| e.clone())?;
                if let Some(missing) = k.joint_names().iter().find(|n| !self.joints.contains_key(*n)) {
                    return Err(NotComputedReason::NoJointPosition { joint: missing.clone() });
                }
                Ok(self.fk_overrides(&self.joints, self.joint_stamp_ns.map(StampRange::at))?)
            }
        }
    }

    /// Link poses from joint positions `q` whose stamps are `stamps` (`None`: given, not measured).
    fn fk_overrides(&self, q: &HashMap<String, f64>, stamps: Option<StampRange>) -> Result<Overrides, KinematicsError> {
        let k = self.scene.kinematics().map_err(|e| e.clone())?;
        let (root, root_stamps, root_superseded) = match self.tf.lookup(&self.root_link) {
            Ok(p) => (p.pose, p.stamps, p.superseded),
            Err(_) => (Isometry3::identity(), None, None),
        };
        // A link's pose is as old (and as new) as its joint positions and the root's transforms.
        let stamps = StampRange::merge_opt(stamps, root_stamps);
        let poses = k.forward_named(q.iter().map(|(n, v)| (n.as_str(), *v)))?;
        let mut o = HashMap::new();
        for (name, p) in poses.iter() {
            o.insert(name.to_string(), (root * p, stamps, root_superseded.clone()));
        }
        Ok(o)
    }

    /// Pose of a frame: given, else from the buffer; `world` that TF does not know is the root
    /// link's frame (the scene's convention for obstacles).
    fn frame_pose(&self, frame: &str, o: &Overrides) -> Result<FramePose, LookupError> {
        if let Some(p) = o.get(frame) {
            return Ok(p.clone());
        }
        match self.tf.lookup(frame) {
            Ok(p) => Ok((p.pose, p.stamps, p.superseded)),
            Err(LookupError::Unknown { .. }) if frame == "world" && !self.root_link.is_empty() => {
                self.frame_pose(&self.root_link.clone(), o)
            }
            Err(e) => Err(e),
        }
    }

    fn body_frame(&self, id: BodyId) -> (String, Isometry3<f64>) {
        match id {
            BodyId::Link(i) => (self.scene.links()[i].name.clone(), Isometry3::identity()),
            BodyId::Obstacle(i) => {
                let ob = &self.scene.obstacles()[i];
                (ob.frame.clone(), ob.origin)
            }
        }
    }

    /// A body's pose in the fixed frame, or its frame and why not. Each transform was checked
    /// against the coordinate range where it entered; a composition of many can still leave
    /// it, and is refused here rather than handed to the geometry, whose rounding would then
    /// exceed the distances it reports. The error (the frame and the reason) is boxed: it is
    /// the rare path, and keeps the cached `Result`s small.
    fn body_pose(&self, id: BodyId, o: &Overrides) -> BodyPose {
        let (frame, origin) = self.body_frame(id);
        let (pose, stamps, superseded) = self.frame_pose(&frame, o).map_err(|e| Box::new((frame.clone(), e.into())))?;
        let pose = pose * origin;
        let t = pose.translation.vector;
        if let Err(error) = check_coordinates([t.x, t.y, t.z]) {
            let position = [t.x, t.y, t.z];
            return Err(Box::new((
                frame,
                PoseMissingReason::OutOfRange { fixed_frame: self.fixed_frame.clone(), position, error },
            )));
        }
        Ok((pose, stamps, superseded))
    }

    /// Evaluates `pairs` and keeps their results as the next warm starts (tracking).
    fn evaluate_with(&mut self, pairs: &[usize], o: &Overrides, at: EvalTime) -> Snapshot {
        let (snap, changes) = self.run(pairs, o, at, self.settings.jacobians);
        for (i, w) in changes {
            self.warm[i] = w;
        }
        snap
    }

    /// Evaluates `pairs`; returns the snapshot and the warm starts that change (pair index, the
    /// new start or none). A FAR pair keeps its start (it was not computed), and is not listed:
    /// a warm start is about 1 KB with its depth seed, and in a large scene most pairs are FAR.
    fn run(&self, pairs: &[usize], o: &Overrides, at: EvalTime, jacobians: bool) -> (Snapshot, WarmChanges) {
        let start = Instant::now();
        let mut reports = Vec::with_capacity(pairs.len());
        let mut next_warm = Vec::with_capacity(pairs.len());
        let mut oldest: Option<i64> = None;
        let (max_age, max_ahead) = (self.settings.max_pose_age, self.settings.max_future_stamp);
        // Each body's pose once per evaluation: a link is in many pairs.
        // Indexed by body (links, then obstacles): a hash per lookup cost more than the lookup.
        let mut body_poses: Vec<Option<BodyPose>> = vec![None; self.moving_links.len()];
        // Link frames of the gradient rows' kinematic chains, each looked up once.
        let kinematic_links = self.scene.kinematics().map_or(0, |k| k.link_names().len());
        let chain_poses: RefCell<Vec<Option<Option<Isometry3<f64>>>>> = RefCell::new(vec![None; kinematic_links]);
        let link_pose = |index: usize, name: &str| -> Option<Isometry3<f64>> {
            if let Some(p) = chain_poses.borrow().get(index).copied().flatten() {
                return p;
            }
            let p = self.frame_pose(name, o).ok().map(|(p, _, _)| p);
            if let Some(slot) = chain_poses.borrow_mut().get_mut(index) {
                *slot = Some(p);
            }
            p
        };
        let velocities = if jacobians { self.velocity_vector(at) } else { None };
        for &i in pairs {
            let p = &self.scene.pairs()[i];
            let (body_a, body_b) = self.pair_bodies[i].clone();
            let approximation_error = self.scene.approximation_error(p.a) + self.scene.approximation_error(p.b);
            let mut pose_age = 0.0;
            let mut pose_of =
                |id: BodyId| body_poses[self.body_slot(id)].get_or_insert_with(|| self.body_pose(id, o)).clone();
            let poses = (pose_of(p.a), pose_of(p.b));
            let mut pair_gradient = None;
            let (outcome, warm) = 'pair: {
                let ((pa, sa, supa), (pb, sb, supb)) = match poses {
                    (Err(missing), _) | (_, Err(missing)) => {
                        let (frame, reason) = *missing;
                        break 'pair (PairOutcome::PoseMissing { frame, reason }, Some(None));
                    }
                    (Ok(a), Ok(b)) => (a, b),
                };
                let stamps = StampRange::merge_opt(sa, sb);
                if let Some(s) = stamps {
                    oldest = Some(oldest.map_or(s.oldest, |o: i64| o.min(s.oldest)));
                }
                if let (EvalTime::At(now), Some(both)) = (at, stamps) {
                    let age = |s: i64| now.saturating_sub(s) as f64 * 1e-9;
                    // Seconds from the oldest transform used; a small negative age (clocks a little
                    // apart, a pose stamped just ahead of the last /clock) reads as 0.
                    pose_age = age(both.oldest).max(0.0);
                    // Too old, else stamped too far ahead; the frame named is the body whose
                    // transforms hold that stamp.
                    let stale = if max_age > 0.0 && age(both.oldest) > max_age {
                        Some((age(both.oldest), if sa.is_some_and(|s| s.oldest == both.oldest) { p.a } else { p.b }))
                    } else if max_ahead > 0.0 && age(both.newest) < -max_ahead {
                        Some((age(both.newest), if sa.is_some_and(|s| s.newest == both.newest) { p.a } else { p.b }))
                    } else {
                        None
                    };
                    if let Some((age, body)) = stale {
                        let frame = self.body_frame(body).0;
                        pose_age = age;
                        break 'pair (PairOutcome::PoseStale { frame, age }, Some(None));
                    }
                    if supa.is_some() || supb.is_some() {
                        // The true age of what is held, ahead of the clock included.
                        pose_age = age(both.oldest);
                    }
                }
                // A pose whose newest transform was refused is not where the body is: no distance
                // from it, whatever its stamp says (issue 10, item 1).
                if let Some(Superseded { frame, reason }) = supa.or(supb) {
                    break 'pair (PairOutcome::PoseSuperseded { frame, reason }, Some(None));
                }
                // The max_distance cut-off: a proven lower bound beyond it, no exact query; the
                // warm start stays for when the pair comes back (docs/thresholds.md).
                if let Some(max) = p.thresholds.max_distance {
                    let lower_bound = self.scene.distance_lower_bound(p.a, &pa, p.b, &pb);
                    if lower_bound > max {
                        break 'pair (PairOutcome::Far { lower_bound }, None);
                    }
                }
                let w = if self.settings.warm_start { self.warm[i] } else { None };
                let result =
                    qldpa_distance(self.scene.hull(p.a), &pa, self.scene.hull(p.b), &pb, &self.settings.params, w);
                let next = WarmStart::from(&result);
                if jacobians {
                    pair_gradient =
                        Some(self.gradient_of(p.a, &pa, p.b, &pb, &result, &link_pose, velocities.as_deref()));
                }
                (PairOutcome::Computed { result: Box::new(result), warm_started: w.is_some() }, Some(Some(next)))
            };
            reports.push(PairReport {
                pair: i,
                body_a,
                body_b,
                outcome,
                pose_age,
                approximation_error,
                gradient: pair_gradient,
            });
            if let Some(w) = warm {
                next_warm.push((i, w));
            }
        }
        let closest = reports
            .iter()
            .enumerate()
            .filter_map(|(k, r)| r.result().map(|res| (k, res.signed_distance)))
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .map(|(k, _)| k);
        let joints = if jacobians { self.joint_snapshot(&link_pose, velocities) } else { None };
        let snap = Snapshot {
            stamp_ns: oldest.unwrap_or(at.stamp_ns()),
            frame_id: self.fixed_frame.clone(),
            pairs: reports,
            closest,
            compute_time: start.elapsed(),
            joints,
        };
        (snap, next_warm)
    }

    fn not_computed(&self, pairs: &[usize], at: EvalTime, reason: NotComputedReason) -> Snapshot {
        let reports = pairs
            .iter()
            .map(|&i| {
                let p = &self.scene.pairs()[i];
                PairReport {
                    pair: i,
                    body_a: self.pair_bodies[i].0.clone(),
                    body_b: self.pair_bodies[i].1.clone(),
                    outcome: PairOutcome::NotComputed { reason: reason.clone() },
                    pose_age: 0.0,
                    approximation_error: self.scene.approximation_error(p.a) + self.scene.approximation_error(p.b),
                    gradient: None,
                }
            })
            .collect();
        Snapshot {
            stamp_ns: at.stamp_ns(),
            frame_id: self.fixed_frame.clone(),
            pairs: reports,
            closest: None,
            compute_time: Duration::ZERO,
            joints: None,
        }
    }

    /// The link a body moves with: its own for a link, its frame for an obstacle whose frame is
    /// a link of the robot (attached); `None` for an obstacle that does not move with the joints.
    fn moving_link(&self, id: BodyId) -> Option<&str> {
        self.moving_links[self.body_slot(id)].as_deref()
    }

    /// Index of a body in the per-body tables: links, then obstacles.
    fn body_slot(&self, id: BodyId) -> usize {
        match id {
            BodyId::Link(i) => i,
            BodyId::Obstacle(i) => self.scene.links().len() + i,
        }
    }

    /// The velocity of every independent joint from the newest `/joint_states` (NaN where it gave
    /// none); `None` without any velocity, or when that message is older than `max_pose_age`
    /// (a joint-state publisher that stopped must not leave its last velocities behind).
    fn velocity_vector(&self, at: EvalTime) -> Option<Vec<f64>> {
        if self.velocities.is_empty() {
            return None;
        }
        if let (EvalTime::At(now), Some(stamp)) = (at, self.joint_stamp_ns) {
            let age = now.saturating_sub(stamp) as f64 * 1e-9;
            if self.settings.max_pose_age > 0.0 && age > self.settings.max_pose_age {
                return None;
            }
        }
        let k = self.scene.kinematics().ok()?;
        Some(k.joint_names().iter().map(|n| self.velocities.get(n).copied().unwrap_or(f64::NAN)).collect())
    }

    /// The gradient row of a computed pair (bodies at `pa`, `pb`).
    #[allow(clippy::too_many_arguments)]
    fn gradient_of(
        &self,
        a: BodyId,
        pa: &Isometry3<f64>,
        b: BodyId,
        pb: &Isometry3<f64>,
        result: &DistanceResult,
        link_pose: LinkPoseOf<'_>,
        velocities: Option<&[f64]>,
    ) -> PairGradient {
        let k = match self.scene.kinematics() {
            Ok(k) => k,
            Err(e) => {
                let reason = format!("the robot's kinematics is unavailable: {e}");
                return PairGradient { status: GradientStatus::Unavailable { reason }, row: Vec::new(), rate: None };
            }
        };
        let (la, lb) = (self.moving_link(a), self.moving_link(b));
        let side_a = la.map(|l| (l, &result.point_a));
        let side_b = lb.map(|l| (l, &result.point_b));
        match k.distance_row(side_a, side_b, &result.normal, link_pose) {
            Ok(row) => {
                let directions = gradient::witness_directions(self.scene.hull(a), pa, self.scene.hull(b), pb, result);
                let smooth = directions.is_empty() || {
                    let omega = |l: Option<&str>| l.map(|l| k.angular_jacobian(l, link_pose)).transpose();
                    match (omega(la), omega(lb)) {
                        (Ok(wa), Ok(wb)) => gradient::row_is_smooth(
                            &directions,
                            wa.as_deref(),
                            wb.as_deref(),
                            &result.normal,
                            row.len(),
                        ),
                        // The same chains as the row's: not reached once the row was formed.
                        _ => false,
                    }
                };
                let rate = velocities.and_then(|v| gradient::distance_rate(&row, v));
                PairGradient { status: gradient::row_status(result, smooth), row, rate }
            }
            Err(e) => PairGradient {
                status: GradientStatus::Unavailable { reason: e.to_string() },
                row: Vec::new(),
                rate: None,
            },
        }
    }

    /// The joints of the rows and their positions at the poses used: `/joint_states` under
    /// joint-state input, else read off the link poses (so they are the positions the rows were
    /// computed at, whatever a `/joint_states` topic says).
    fn joint_snapshot(&self, link_pose: LinkPoseOf<'_>, velocities: Option<Vec<f64>>) -> Option<JointSnapshot> {
        let k = self.scene.kinematics().ok()?;
        let names = k.joint_names().to_vec();
        let (positions, position_source) = match self.settings.input {
            PoseInput::JointStates => (
                names.iter().map(|n| self.joints.get(n).copied().unwrap_or(f64::NAN)).collect(),
                JointPositionSource::JointStates,
            ),
            PoseInput::Tf => (
                k.positions_from_poses(link_pose).into_iter().map(|r| r.unwrap_or(f64::NAN)).collect(),
                JointPositionSource::LinkPoses,
            ),
        };
        Some(JointSnapshot { names, positions, position_source, velocities: velocities.unwrap_or_default() })
    }
}
