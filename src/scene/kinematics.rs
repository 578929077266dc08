//! Forward kinematics of a URDF tree from joint positions: revolute, continuous, prismatic, fixed
//! and mimic joints (floating, planar and spherical joints are refused: their pose is not one
//! number).
//!
//! Conventions (as URDF and urdfdom): a joint's `origin` (xyz, then rpy as `Rz(yaw)·Ry(pitch)·Rx(roll)`)
//! places the joint frame in the parent link's frame; the child link's frame is the joint frame
//! moved by the joint: a rotation of `q` radians about `axis` (revolute, continuous) or a
//! translation of `q` metres along `axis` (prismatic); `axis` is normalised. A mimic joint takes
//! `multiplier · q_source + offset` (multiplier 1 and offset 0 by default; chains of mimics are
//! followed). The root link is at `root_pose` (identity unless given).
//!
//! Every number of a joint that places a link (origin `xyz` and `rpy`, `axis`, mimic `multiplier`
//! and `offset`, the limits of a moving joint) is checked when the tree is built, against the one
//! coordinate range of [`crate::limits`]: a NaN, an infinity or `xyz="1e308"` is refused naming
//! the joint and the attribute, and so is a link that a configuration would place beyond the
//! range. Beyond it the rounding of the composed poses is larger than the gaps we report, while
//! the distance would still be called exact.

use std::collections::HashMap;
use std::sync::Arc;

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

use super::urdf::RobotModel;
use crate::limits::{check_coordinate, CoordinateError, MAX_COORDINATE_M};

mod jacobian;
pub use jacobian::{JacobianError, LinkPoseOf, RecoveryError, RECOVERY_TOLERANCE};

/// The joint types forward kinematics handles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum JointKind {
    Fixed,
    Revolute,
    Continuous,
    Prismatic,
}

/// Why joint positions could not be turned into link poses.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KinematicsError {
    #[error("joint {joint:?} is of type {kind}, which forward kinematics does not support (revolute, continuous, prismatic, fixed and mimic joints are)")]
    Unsupported { joint: String, kind: String },
    #[error("joint {joint:?} has a zero axis")]
    ZeroAxis { joint: String },
    #[error("joint {joint:?} mimics {target:?}, which is a fixed joint")]
    MimicFixed { joint: String, target: String },
    #[error("joint {joint:?} mimics {target:?}, which is not a joint of the robot")]
    MimicTarget { joint: String, target: String },
    #[error("the mimic joints form a cycle through {joint:?}")]
    MimicCycle { joint: String },
    #[error("expected {expected} joint positions (in the order of joint_names(): {names:?}), got {got}")]
    Count { expected: usize, got: usize, names: Vec<String> },
    #[error("position of joint {joint:?} is not finite: {value}")]
    NonFinite { joint: String, value: f64 },
    #[error("unknown joint {joint:?}; the independent joints are {names:?}")]
    UnknownJoint { joint: String, names: Vec<String> },
    #[error("joint {joint:?} is a mimic joint: its position follows {target:?} and cannot be set")]
    MimicSet { joint: String, target: String },
    #[error("no position given for joints {missing:?}")]
    Missing { missing: Vec<String> },
    #[error("joint {joint:?}: {attribute} = {value} is not a finite number")]
    ValueNotFinite { joint: String, attribute: &'static str, value: f64 },
    #[error(
        "joint {joint:?}: {attribute} = {value:e} {unit} is beyond the accepted range of ±{limit:e} {unit} \
         (docs/reliability.md: beyond it rounding exceeds the distances reported)"
    )]
    ValueOutOfRange { joint: String, attribute: &'static str, value: f64, limit: f64, unit: &'static str },
    #[error(
        "link {link:?} would be placed at ({x:e}, {y:e}, {z:e}) m, beyond the accepted coordinate range of \
         ±{limit:e} m (docs/reliability.md)"
    )]
    PoseOutOfRange { link: String, x: f64, y: f64, z: f64, limit: f64 },
}

impl KinematicsError {
    /// Whether the URDF itself holds a number that cannot be used (NaN, infinite, out of range):
    /// a broken robot description, refused when the scene is built, unlike an unsupported joint
    /// type, which only makes forward kinematics unavailable (TF still places the links).
    pub fn is_invalid_value(&self) -> bool {
        matches!(self, KinematicsError::ValueNotFinite { .. } | KinematicsError::ValueOutOfRange { .. })
    }
}

/// Checks one number of joint `joint` against the coordinate range (`unit` for the message).
fn check_joint_value(
    joint: &str,
    attribute: &'static str,
    unit: &'static str,
    value: f64,
) -> Result<(), KinematicsError> {
    match check_coordinate(value) {
        Ok(_) => Ok(()),
        Err(CoordinateError::NotFinite { value }) => {
            Err(KinematicsError::ValueNotFinite { joint: joint.to_string(), attribute, value })
        }
        Err(CoordinateError::OutOfRange { value, limit }) => {
            Err(KinematicsError::ValueOutOfRange { joint: joint.to_string(), attribute, value, limit, unit })
        }
    }
}

/// Every number of a joint that places its child link. The unit of a prismatic joint's limits
/// and mimic offset is the metre, of a revolute joint's the radian.
fn check_joint_values(j: &urdf_rs::Joint) -> Result<(), KinematicsError> {
    let name = j.name.as_str();
    for v in j.origin.xyz.0 {
        check_joint_value(name, "origin xyz", "m", v)?;
    }
    for v in j.origin.rpy.0 {
        check_joint_value(name, "origin rpy", "rad", v)?;
    }
    let prismatic = matches!(j.joint_type, urdf_rs::JointType::Prismatic);
    let position_unit = if prismatic { "m" } else { "rad" };
    if !matches!(j.joint_type, urdf_rs::JointType::Fixed) {
        for v in j.axis.xyz.0 {
            check_joint_value(name, "axis xyz", "", v)?;
        }
    }
    if matches!(j.joint_type, urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic) {
        check_joint_value(name, "limit lower", position_unit, j.limit.lower)?;
        check_joint_value(name, "limit upper", position_unit, j.limit.upper)?;
    }
    if let Some(m) = &j.mimic {
        if let Some(v) = m.multiplier {
            check_joint_value(name, "mimic multiplier", "", v)?;
        }
        if let Some(v) = m.offset {
            check_joint_value(name, "mimic offset", position_unit, v)?;
        }
    }
    Ok(())
}

/// Where a moving joint's position comes from: independent variable, multiplier, offset.
type PositionSource = (usize, f64, f64);

/// Position source of every joint (URDF order): `None` for a fixed joint, else the independent
/// variable and `(multiplier, offset)` it follows. Each mimic chain is walked once (the joints on
/// it remember their result), so a chain of N mimic joints costs N steps, not N²/2.
fn resolve_sources(
    robot: &urdf_rs::Robot,
    kinds: &[JointKind],
    var_of_joint: &HashMap<usize, usize>,
    joint_index: &HashMap<&str, usize>,
) -> Result<Vec<Option<PositionSource>>, KinematicsError> {
    #[derive(Clone, Copy)]
    enum State {
        Unknown,
        OnPath,
        Done(Option<PositionSource>),
    }
    let mut state = vec![State::Unknown; robot.joints.len()];
    for start in 0..robot.joints.len() {
        let mut path = Vec::new();
        let mut cur = start;
        let mut resolved = loop {
            match state[cur] {
                State::Done(r) => break r,
                State::OnPath => return Err(KinematicsError::MimicCycle { joint: robot.joints[start].name.clone() }),
                State::Unknown => {}
            }
            if kinds[cur] == JointKind::Fixed {
                break None;
            }
            if let Some(&v) = var_of_joint.get(&cur) {
                break Some((v, 1.0, 0.0));
            }
            let mimic = robot.joints[cur].mimic.as_ref().expect("a moving joint without a variable is a mimic");
            let Some(&target) = joint_index.get(mimic.joint.as_str()) else {
                return Err(KinematicsError::MimicTarget {
                    joint: robot.joints[cur].name.clone(),
                    target: mimic.joint.clone(),
                });
            };
            if kinds[target] == JointKind::Fixed {
                return Err(KinematicsError::MimicFixed {
                    joint: robot.joints[cur].name.clone(),
                    target: mimic.joint.clone(),
                });
            }
            state[cur] = State::OnPath;
            path.push(cur);
            cur = target;
        };
        state[cur] = State::Done(resolved);
        // Back along the path: q_j = mult · q_target + off, and q_target = m q + o.
        for &j in path.iter().rev() {
            let mimic = robot.joints[j].mimic.as_ref().expect("only mimic joints are on a path");
            let (mult, off) = (mimic.multiplier.unwrap_or(1.0), mimic.offset.unwrap_or(0.0));
            resolved = resolved.map(|(v, m, o)| (v, mult * m, mult * o + off));
            state[j] = State::Done(resolved);
        }
    }
    Ok(state
        .into_iter()
        .map(|s| match s {
            State::Done(r) => r,
            _ => unreachable!("every joint is resolved"),
        })
        .collect())
}

/// The independent joint a moving joint follows, with multiplier and offset: its position is
/// `multiplier · q + offset` where `q` is the named joint's.
pub type JointSource<'a> = (&'a str, f64, f64);

#[derive(Clone, Debug)]
struct KJoint {
    name: String,
    kind: JointKind,
    parent: usize,
    child: usize,
    origin: Isometry3<f64>,
    axis: Unit<Vector3<f64>>,
    /// Position source: an independent variable index with `multiplier · q + offset`.
    source: Option<(usize, f64, f64)>,
}

/// A URDF kinematic tree ready to evaluate.
#[derive(Clone, Debug)]
pub struct Kinematics {
    links: Arc<[String]>,
    link_index: Arc<HashMap<String, usize>>,
    root: usize,
    /// Joints in topological order (a joint's parent link is placed before it is used).
    joints: Vec<KJoint>,
    /// Index in `joints` by name (lookups by name stay O(1) on robots with many joints).
    joint_by_name: HashMap<String, usize>,
    /// Independent joints (not fixed, not mimic), in URDF order: the layout of `q`.
    variables: Vec<String>,
    /// Index in `variables` by name.
    variable_index: HashMap<String, usize>,
    variable_limits: Vec<(f64, f64)>,
    /// Index in `joints` of the joint whose child each link is (`None` for the root).
    parent_joint: Vec<Option<usize>>,
}

/// Pose of every link (link frame to world) for one configuration.
#[derive(Clone, Debug)]
pub struct LinkPoses {
    poses: Vec<Isometry3<f64>>,
    links: Arc<[String]>,
    link_index: Arc<HashMap<String, usize>>,
}

impl LinkPoses {
    /// Pose of link `name`.
    pub fn get(&self, name: &str) -> Option<&Isometry3<f64>> {
        self.link_index.get(name).map(|&i| &self.poses[i])
    }
    /// (link name, pose) of every link.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &Isometry3<f64>)> {
        self.links.iter().map(|s| s.as_str()).zip(self.poses.iter())
    }
    pub fn len(&self) -> usize {
        self.poses.len()
    }
    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }
}

/// `xyz` and `rpy` of a URDF `<origin>` as an isometry.
pub fn pose_from_urdf(p: &urdf_rs::Pose) -> Isometry3<f64> {
    pose_from_xyz_rpy(p.xyz.0, p.rpy.0)
}

/// Translation `xyz` and rotation `Rz(yaw)·Ry(pitch)·Rx(roll)` (URDF's fixed-axis roll-pitch-yaw).
pub fn pose_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

impl Kinematics {
    /// Builds the tree of a checked URDF.
    pub fn new(model: &RobotModel) -> Result<Self, KinematicsError> {
        let robot = &model.robot;
        for j in &robot.joints {
            check_joint_values(j)?;
        }
        let links: Vec<String> = robot.links.iter().map(|l| l.name.clone()).collect();
        let link_index: HashMap<String, usize> = links.iter().enumerate().map(|(i, n)| (n.clone(), i)).collect();
        let root = link_index[model.root_link()];

        // Kinds and independent variables.
        let mut kinds = Vec::with_capacity(robot.joints.len());
        for j in &robot.joints {
            let kind = match j.joint_type {
                urdf_rs::JointType::Fixed => JointKind::Fixed,
                urdf_rs::JointType::Revolute => JointKind::Revolute,
                urdf_rs::JointType::Continuous => JointKind::Continuous,
                urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                ref other => {
                    return Err(KinematicsError::Unsupported {
                        joint: j.name.clone(),
                        kind: format!("{other:?}").to_lowercase(),
                    })
                }
            };
            kinds.push(kind);
        }
        let joint_index: HashMap<&str, usize> =
            robot.joints.iter().enumerate().map(|(i, j)| (j.name.as_str(), i)).collect();
        let mut variables = Vec::new();
        let mut variable_limits = Vec::new();
        let mut var_of_joint: HashMap<usize, usize> = HashMap::new();
        for (i, j) in robot.joints.iter().enumerate() {
            if kinds[i] != JointKind::Fixed && j.mimic.is_none() {
                var_of_joint.insert(i, variables.len());
                variables.push(j.name.clone());
                variable_limits.push(match kinds[i] {
                    JointKind::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
                    _ => (j.limit.lower, j.limit.upper),
                });
            }
        }
        // Resolve each moving joint to (variable, multiplier, offset), following mimic chains.
        let sources = resolve_sources(robot, &kinds, &var_of_joint, &joint_index)?;

        // Topological order: breadth-first from the root.
        let mut by_parent: HashMap<usize, Vec<usize>> = HashMap::new();
        for (i, j) in robot.joints.iter().enumerate() {
            by_parent.entry(link_index[&j.parent.link]).or_default().push(i);
        }
        let mut order = Vec::with_capacity(robot.joints.len());
        let mut queue = std::collections::VecDeque::from([root]);
        while let Some(l) = queue.pop_front() {
            for &ji in by_parent.get(&l).map(Vec::as_slice).unwrap_or(&[]) {
                order.push(ji);
                queue.push_back(link_index[&robot.joints[ji].child.link]);
            }
        }
        let mut joints = Vec::with_capacity(order.len());
        for ji in order {
            let j = &robot.joints[ji];
            let axis = Vector3::from(j.axis.xyz.0);
            let kind = kinds[ji];
            let axis = if kind == JointKind::Fixed {
                Unit::new_normalize(Vector3::x())
            } else {
                let n = axis.norm();
                if !(n > 0.0 && n.is_finite()) {
                    return Err(KinematicsError::ZeroAxis { joint: j.name.clone() });
                }
                Unit::new_unchecked(axis / n)
            };
            joints.push(KJoint {
                name: j.name.clone(),
                kind,
                parent: link_index[&j.parent.link],
                child: link_index[&j.child.link],
                origin: pose_from_urdf(&j.origin),
                axis,
                source: sources[ji],
            });
        }
        let joint_by_name = joints.iter().enumerate().map(|(i, j)| (j.name.clone(), i)).collect();
        let mut parent_joint = vec![None; links.len()];
        for (i, j) in joints.iter().enumerate() {
            parent_joint[j.child] = Some(i);
        }
        let variable_index = variables.iter().enumerate().map(|(i, n)| (n.clone(), i)).collect();
        Ok(Kinematics {
            links: links.into(),
            link_index: Arc::new(link_index),
            root,
            joints,
            joint_by_name,
            variables,
            variable_index,
            variable_limits,
            parent_joint,
        })
    }

    /// Names of the independent joints (revolute, continuous, prismatic, not mimic), in URDF
    /// order: the layout of the `q` slice of [`Self::forward`].
    pub fn joint_names(&self) -> &[String] {
        &self.variables
    }

    /// (lower, upper) position limits of each independent joint (infinite for continuous joints).
    pub fn joint_limits(&self) -> &[(f64, f64)] {
        &self.variable_limits
    }

    /// Names of all links, in URDF order.
    pub fn link_names(&self) -> &[String] {
        &self.links
    }

    pub fn root_link(&self) -> &str {
        &self.links[self.root]
    }

    /// Kind of joint `name` and, for a moving joint, the independent joint it follows with
    /// multiplier and offset (itself with 1 and 0 unless it is a mimic joint).
    pub fn joint(&self, name: &str) -> Option<(JointKind, Option<JointSource<'_>>)> {
        let j = &self.joints[*self.joint_by_name.get(name)?];
        Some((j.kind, j.source.map(|(v, m, o)| (self.variables[v].as_str(), m, o))))
    }

    /// Link poses for positions `q` (one per [`Self::joint_names`], radians or metres), with the
    /// root link at the identity.
    pub fn forward(&self, q: &[f64]) -> Result<LinkPoses, KinematicsError> {
        self.forward_from(q, &Isometry3::identity())
    }

    /// Link poses for positions `q` with the root link at `root_pose`.
    pub fn forward_from(&self, q: &[f64], root_pose: &Isometry3<f64>) -> Result<LinkPoses, KinematicsError> {
        if q.len() != self.variables.len() {
            return Err(KinematicsError::Count {
                expected: self.variables.len(),
                got: q.len(),
                names: self.variables.clone(),
            });
        }
        if let Some(i) = q.iter().position(|v| !v.is_finite()) {
            return Err(KinematicsError::NonFinite { joint: self.variables[i].clone(), value: q[i] });
        }
        let mut poses = vec![Isometry3::identity(); self.links.len()];
        poses[self.root] = *root_pose;
        check_placement(&self.links[self.root], root_pose)?;
        for j in &self.joints {
            let value = j.source.map(|(v, m, o)| m * q[v] + o).unwrap_or(0.0);
            // A mimic joint's position can overflow even from a finite source position.
            if !value.is_finite() {
                return Err(KinematicsError::NonFinite { joint: j.name.clone(), value });
            }
            let motion = match j.kind {
                JointKind::Fixed => Isometry3::identity(),
                JointKind::Revolute | JointKind::Continuous => {
                    Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&j.axis, value))
                }
                JointKind::Prismatic => {
                    Isometry3::from_parts(Translation3::from(j.axis.into_inner() * value), UnitQuaternion::identity())
                }
            };
            poses[j.child] = poses[j.parent] * j.origin * motion;
            check_placement(&self.links[j.child], &poses[j.child])?;
        }
        Ok(LinkPoses { poses, links: self.links.clone(), link_index: self.link_index.clone() })
    }

    /// Link poses from (joint name, position) pairs; every independent joint must be given once.
    pub fn forward_named<'a>(
        &self,
        positions: impl IntoIterator<Item = (&'a str, f64)>,
    ) -> Result<LinkPoses, KinematicsError> {
        let mut q = vec![f64::NAN; self.variables.len()];
        for (name, value) in positions {
            match self.variable_index.get(name) {
                Some(&i) => q[i] = value,
                None => {
                    if let Some(j) =
                        self.joint_by_name.get(name).map(|&i| &self.joints[i]).filter(|j| j.source.is_some())
                    {
                        let target = &self.variables[j.source.unwrap().0];
                        return Err(KinematicsError::MimicSet { joint: name.to_string(), target: target.clone() });
                    }
                    return Err(KinematicsError::UnknownJoint {
                        joint: name.to_string(),
                        names: self.variables.clone(),
                    });
                }
            }
        }
        let missing: Vec<String> =
            q.iter().zip(&self.variables).filter(|(v, _)| v.is_nan()).map(|(_, n)| n.clone()).collect();
        if !missing.is_empty() {
            return Err(KinematicsError::Missing { missing });
        }
        self.forward(&q)
    }
}

impl Kinematics {
    /// The moving joints that independent joint `variable` drives (itself and its mimics): kind
    /// and multiplier of each.
    pub fn driven_joints(&self, variable: usize) -> Vec<(JointKind, f64)> {
        self.joints.iter().filter_map(|j| j.source.filter(|s| s.0 == variable).map(|(_, m, _)| (j.kind, m))).collect()
    }

    /// Bounds on how fast the points of link `to` move in the frame of link `from` when one
    /// independent joint moves: entry `v` is `L_v` (metres per radian or metre of joint `v`) such
    /// that for any two configurations `q`, `q'` in `ranges` every point `x` of `to` within
    /// `to_radius` of `to`'s frame origin satisfies
    /// `|x(q) - x(q')| <= sum_v L_v |q_v - q'_v|`, measured in `from`'s frame.
    ///
    /// Why it holds: move one variable at a time. A revolute joint turns the far side of the path
    /// about its axis, which passes through its child link's frame origin, so a point moves at
    /// most (its distance to that origin) per radian; that distance is at most the sum of the
    /// link-to-link offsets along the tree path from the joint to `to` (each joint origin's
    /// length, plus a prismatic joint's largest travel in `ranges`) plus `to_radius`, whatever
    /// the other joints do. A prismatic joint moves the far side by its travel. Mimic joints
    /// add `|multiplier|` times their own rate to their source's. Joints off the path do not
    /// move `to` relative to `from`. `None` when a link is unknown.
    pub fn relative_motion_rates(
        &self,
        from: &str,
        to: &str,
        to_radius: f64,
        ranges: &[(f64, f64)],
    ) -> Option<Vec<f64>> {
        let (&a, &b) = (self.link_index.get(from)?, self.link_index.get(to)?);
        let up = |mut l: usize| {
            let mut chain = Vec::new();
            while let Some(j) = self.parent_joint[l] {
                chain.push(j);
                l = self.joints[j].parent;
            }
            chain
        };
        let (mut up_a, mut up_b) = (up(a), up(b));
        // Drop the common part above the lowest common ancestor.
        while let (Some(x), Some(y)) = (up_a.last(), up_b.last()) {
            if x != y {
                break;
            }
            up_a.pop();
            up_b.pop();
        }
        let travel = |j: &KJoint| -> f64 {
            match (j.kind, j.source) {
                (JointKind::Prismatic, Some((v, m, o))) => {
                    let (lo, hi) = ranges[v];
                    (m * lo + o).abs().max((m * hi + o).abs())
                }
                _ => 0.0,
            }
        };
        let length = |ji: usize| {
            let j = &self.joints[ji];
            j.origin.translation.vector.norm() + travel(j)
        };
        let mut rates = vec![0.0; self.variables.len()];
        let down_total: f64 = up_b.iter().map(|&j| length(j)).sum::<f64>();
        // `to`'s side, listed from `to` upwards: the reach from joint k's child origin to `to`
        // is the lengths of the joints below k.
        let mut below = 0.0;
        for &ji in &up_b {
            let j = &self.joints[ji];
            if let Some((v, m, _)) = j.source {
                let rate = match j.kind {
                    JointKind::Prismatic => 1.0,
                    _ => below + to_radius,
                };
                rates[v] += m.abs() * rate;
            }
            below += length(ji);
        }
        // `from`'s side, listed from `from` upwards: the reach from joint k's child origin goes
        // up through k itself, the joints above it on this side, then down to `to`.
        let lengths_a: Vec<f64> = up_a.iter().map(|&j| length(j)).collect();
        for (i, &ji) in up_a.iter().enumerate() {
            let j = &self.joints[ji];
            if let Some((v, m, _)) = j.source {
                let rate = match j.kind {
                    JointKind::Prismatic => 1.0,
                    _ => lengths_a[i..].iter().sum::<f64>() + down_total + to_radius,
                };
                rates[v] += m.abs() * rate;
            }
        }
        Some(rates)
    }
}

/// Refuses a link pose whose translation is beyond the coordinate range (or not finite).
fn check_placement(link: &str, pose: &Isometry3<f64>) -> Result<(), KinematicsError> {
    let t = pose.translation.vector;
    if t.iter().all(|c| c.abs() <= MAX_COORDINATE_M) {
        return Ok(());
    }
    Err(KinematicsError::PoseOutOfRange { link: link.to_string(), x: t.x, y: t.y, z: t.z, limit: MAX_COORDINATE_M })
}
