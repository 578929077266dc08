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

use std::collections::HashMap;
use std::sync::Arc;

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

use super::urdf::RobotModel;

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
}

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
    limits: (f64, f64),
}

/// A URDF kinematic tree ready to evaluate.
#[derive(Clone, Debug)]
pub struct Kinematics {
    links: Arc<[String]>,
    link_index: Arc<HashMap<String, usize>>,
    root: usize,
    /// Joints in topological order (a joint's parent link is placed before it is used).
    joints: Vec<KJoint>,
    /// Independent joints (not fixed, not mimic), in URDF order: the layout of `q`.
    variables: Vec<String>,
    variable_limits: Vec<(f64, f64)>,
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
        let joint_index: HashMap<&str, usize> = robot.joints.iter().enumerate().map(|(i, j)| (j.name.as_str(), i)).collect();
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
        let resolve = |start: usize| -> Result<Option<(usize, f64, f64)>, KinematicsError> {
            if kinds[start] == JointKind::Fixed {
                return Ok(None);
            }
            let (mut m, mut o) = (1.0, 0.0);
            let mut cur = start;
            for _ in 0..=robot.joints.len() {
                if let Some(&v) = var_of_joint.get(&cur) {
                    return Ok(Some((v, m, o)));
                }
                let mimic = robot.joints[cur].mimic.as_ref().expect("a moving joint without a variable is a mimic");
                let Some(&target) = joint_index.get(mimic.joint.as_str()) else {
                    return Err(KinematicsError::MimicTarget { joint: robot.joints[cur].name.clone(), target: mimic.joint.clone() });
                };
                if kinds[target] == JointKind::Fixed {
                    return Err(KinematicsError::MimicFixed { joint: robot.joints[cur].name.clone(), target: mimic.joint.clone() });
                }
                // q_cur = mult · q_target + off, and q_target = m' q + o' recursively.
                let (mult, off) = (mimic.multiplier.unwrap_or(1.0), mimic.offset.unwrap_or(0.0));
                o += m * off;
                m *= mult;
                cur = target;
            }
            Err(KinematicsError::MimicCycle { joint: robot.joints[start].name.clone() })
        };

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
                source: resolve(ji)?,
                limits: (j.limit.lower, j.limit.upper),
            });
        }
        Ok(Kinematics { links: links.into(), link_index: Arc::new(link_index), root, joints, variables, variable_limits })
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
    pub fn joint(&self, name: &str) -> Option<(JointKind, Option<(&str, f64, f64)>)> {
        let j = self.joints.iter().find(|j| j.name == name)?;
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
            return Err(KinematicsError::Count { expected: self.variables.len(), got: q.len(), names: self.variables.clone() });
        }
        if let Some(i) = q.iter().position(|v| !v.is_finite()) {
            return Err(KinematicsError::NonFinite { joint: self.variables[i].clone(), value: q[i] });
        }
        let mut poses = vec![Isometry3::identity(); self.links.len()];
        poses[self.root] = *root_pose;
        for j in &self.joints {
            let value = j.source.map(|(v, m, o)| m * q[v] + o).unwrap_or(0.0);
            let motion = match j.kind {
                JointKind::Fixed => Isometry3::identity(),
                JointKind::Revolute | JointKind::Continuous => {
                    Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&j.axis, value))
                }
                JointKind::Prismatic => Isometry3::from_parts(Translation3::from(j.axis.into_inner() * value), UnitQuaternion::identity()),
            };
            poses[j.child] = poses[j.parent] * j.origin * motion;
        }
        Ok(LinkPoses { poses, links: self.links.clone(), link_index: self.link_index.clone() })
    }

    /// Link poses from (joint name, position) pairs; every independent joint must be given once.
    pub fn forward_named<'a>(&self, positions: impl IntoIterator<Item = (&'a str, f64)>) -> Result<LinkPoses, KinematicsError> {
        let mut q = vec![f64::NAN; self.variables.len()];
        for (name, value) in positions {
            match self.variables.iter().position(|v| v == name) {
                Some(i) => q[i] = value,
                None => {
                    if let Some(j) = self.joints.iter().find(|j| j.name == name && j.source.is_some()) {
                        let target = &self.variables[j.source.unwrap().0];
                        return Err(KinematicsError::MimicSet { joint: name.to_string(), target: target.clone() });
                    }
                    return Err(KinematicsError::UnknownJoint { joint: name.to_string(), names: self.variables.clone() });
                }
            }
        }
        let missing: Vec<String> = q.iter().zip(&self.variables).filter(|(v, _)| v.is_nan()).map(|(_, n)| n.clone()).collect();
        if !missing.is_empty() {
            return Err(KinematicsError::Missing { missing });
        }
        self.forward(&q)
    }

    /// Limits of joint `name` as written in the URDF (0, 0 when absent).
    pub fn urdf_limits(&self, name: &str) -> Option<(f64, f64)> {
        self.joints.iter().find(|j| j.name == name).map(|j| j.limits)
    }
}
