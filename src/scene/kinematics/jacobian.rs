//! First-order kinematics: how a point fixed to a link moves when the joints move, the row
//! `d(signed distance)/dq` of a pair, and the joint positions that a set of link poses implies.
//!
//! Everything here works from link poses in one fixed frame (from TF, or from
//! [`Kinematics::forward`]), not from `q`: a joint's axis in the fixed frame is its child link's
//! rotation applied to the URDF axis, and it passes through the child link's frame origin,
//! whatever the joint's position (the joint's own motion leaves its axis where it is). So the
//! Jacobian at the poses the distance was computed from needs no joint positions at all, and
//! cannot disagree with those poses.
//!
//! Columns are over the independent joints ([`Kinematics::joint_names`]): a mimic joint
//! `q_m = k q_s + c` adds `k` times its own column to its source's.

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

use super::{JointKind, Kinematics};

/// Why a point's Jacobian could not be formed.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum JacobianError {
    #[error("{link:?} is not a link of the robot")]
    UnknownLink { link: String },
    /// A link frame whose joint moves `of` has no pose (a TF frame not received yet).
    #[error("no pose for link {link:?} (on the kinematic chain of {of:?}), so its joint's axis is unknown")]
    MissingPose { link: String, of: String },
}

/// Why a joint position could not be read off the link poses.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RecoveryError {
    #[error("joint {joint:?}: no pose for link {link:?}")]
    MissingPose { joint: String, link: String },
    /// The child's pose relative to the parent is not the joint origin moved along or about the
    /// URDF axis: the poses come from another description of the robot (a different URDF in
    /// robot_state_publisher), or the frames were not published by one.
    #[error(
        "joint {joint:?}: the pose of {child:?} relative to {parent:?} is {translation_m:.3e} m and {rotation_rad:.3e} \
         rad away from any position of the joint (tolerance {tolerance:e}): the transforms do not come from this URDF"
    )]
    Inconsistent { joint: String, parent: String, child: String, translation_m: f64, rotation_rad: f64, tolerance: f64 },
}

/// A link's pose in the fixed frame, asked for by index (in [`Kinematics::link_names`]) and
/// name: a caller can cache by index, the other by name.
pub type LinkPoseOf<'a> = &'a dyn Fn(usize, &str) -> Option<Isometry3<f64>>;

/// Largest mismatch (metres, radians) between the link poses and the joint's motion that still
/// reads as a position of the joint: rounding of float64 poses composed along a chain is ~1e-15;
/// poses sent as float32 or through a lossy bridge are still within this.
pub const RECOVERY_TOLERANCE: f64 = 1e-6;

impl Kinematics {
    /// Indices (in `self.joints`) of the moving joints between the root and `link`, listed from
    /// `link` upwards.
    fn moving_chain(&self, link: usize) -> Vec<usize> {
        let mut chain = Vec::new();
        let mut l = link;
        while let Some(j) = self.parent_joint[l] {
            if self.joints[j].source.is_some() {
                chain.push(j);
            }
            l = self.joints[j].parent;
        }
        chain
    }

    /// The translational Jacobian, in the fixed frame of `pose_of`, of the point fixed to `link`
    /// that is at `point` (fixed frame) now: column `v` is `d point / d q_v` for each independent
    /// joint (mimic joints folded in). `pose_of(index, name)` gives a link's pose in the fixed frame;
    /// it is asked for the child link of each moving joint above `link`. The root link's pose
    /// is taken as fixed: a moving base that is not a joint of the URDF is not a column.
    pub fn point_jacobian(
        &self,
        link: &str,
        point: &Point3<f64>,
        pose_of: LinkPoseOf<'_>,
    ) -> Result<Vec<Vector3<f64>>, JacobianError> {
        let &l = self.link_index.get(link).ok_or_else(|| JacobianError::UnknownLink { link: link.to_string() })?;
        let mut columns = vec![Vector3::zeros(); self.variables.len()];
        for ji in self.moving_chain(l) {
            let j = &self.joints[ji];
            let child = &self.links[j.child];
            let pose = pose_of(j.child, child)
                .ok_or_else(|| JacobianError::MissingPose { link: child.clone(), of: link.to_string() })?;
            let axis = pose.rotation * j.axis.into_inner();
            let (v, multiplier, _) = j.source.expect("the moving chain holds moving joints");
            let column = match j.kind {
                JointKind::Revolute | JointKind::Continuous => {
                    axis.cross(&(point - Point3::from(pose.translation.vector)))
                }
                JointKind::Prismatic => axis,
                JointKind::Fixed => unreachable!("fixed joints have no source"),
            };
            columns[v] += multiplier * column;
        }
        Ok(columns)
    }

    /// The angular Jacobian of `link`, in the fixed frame of `pose_of`: column `v` is the
    /// angular velocity of the link per unit velocity of independent joint `v` (the sum of the
    /// revolute and continuous joints' axes above it that `v` drives, times their multipliers).
    pub fn angular_jacobian(&self, link: &str, pose_of: LinkPoseOf<'_>) -> Result<Vec<Vector3<f64>>, JacobianError> {
        let &l = self.link_index.get(link).ok_or_else(|| JacobianError::UnknownLink { link: link.to_string() })?;
        let mut columns = vec![Vector3::zeros(); self.variables.len()];
        for ji in self.moving_chain(l) {
            let j = &self.joints[ji];
            if !matches!(j.kind, JointKind::Revolute | JointKind::Continuous) {
                continue;
            }
            let child = &self.links[j.child];
            let pose = pose_of(j.child, child)
                .ok_or_else(|| JacobianError::MissingPose { link: child.clone(), of: link.to_string() })?;
            let (v, multiplier, _) = j.source.expect("the moving chain holds moving joints");
            columns[v] += multiplier * (pose.rotation * j.axis.into_inner());
        }
        Ok(columns)
    }

    /// The row `J_d = n^T (J_b(p_b) - J_a(p_a))`: how the signed distance of a pair changes with
    /// each independent joint, for witness points `p_a`, `p_b` (fixed frame) and the unit normal
    /// `n` from A to B. A side given as `None` does not move with the joints (an obstacle not
    /// attached to a link): its Jacobian is zero.
    pub fn distance_row(
        &self,
        a: Option<(&str, &Point3<f64>)>,
        b: Option<(&str, &Point3<f64>)>,
        normal: &Vector3<f64>,
        pose_of: LinkPoseOf<'_>,
    ) -> Result<Vec<f64>, JacobianError> {
        let mut row = vec![0.0; self.variables.len()];
        for (side, sign) in [(a, -1.0), (b, 1.0)] {
            let Some((link, point)) = side else { continue };
            for (r, c) in row.iter_mut().zip(self.point_jacobian(link, point, pose_of)?) {
                *r += sign * normal.dot(&c);
            }
        }
        Ok(row)
    }

    /// The position of each independent joint that the link poses imply: the child's pose
    /// relative to the parent is the joint origin times the joint's motion (what
    /// robot_state_publisher sends), so a revolute or continuous joint's angle is the rotation
    /// about its axis and a prismatic joint's position the travel along it. A rotation is read
    /// in (-π, π] and moved by 2π into the joint's limits when that is the only way to be
    /// within them (the poses cannot tell q from q + 2π). Each entry says why not when it
    /// cannot be read (a pose missing, or poses that no position of the joint explains).
    pub fn positions_from_poses(&self, pose_of: LinkPoseOf<'_>) -> Vec<Result<f64, RecoveryError>> {
        self.variables
            .iter()
            .enumerate()
            .map(|(v, name)| {
                let j = &self.joints[self.joint_by_name[name]];
                let (parent, child) = (&self.links[j.parent], &self.links[j.child]);
                let missing = |link: &String| RecoveryError::MissingPose { joint: name.clone(), link: link.clone() };
                let p = pose_of(j.parent, parent).ok_or_else(|| missing(parent))?;
                let c = pose_of(j.child, child).ok_or_else(|| missing(child))?;
                // The joint's motion: origin⁻¹ · parent⁻¹ · child.
                let motion = j.origin.inverse() * p.inverse() * c;
                let axis = j.axis.into_inner();
                let (value, expected) = match j.kind {
                    JointKind::Revolute | JointKind::Continuous => {
                        let r = motion.rotation;
                        let angle = 2.0 * r.imag().dot(&axis).atan2(r.scalar());
                        let angle = match angle {
                            a if a > std::f64::consts::PI => a - std::f64::consts::TAU,
                            a if a <= -std::f64::consts::PI => a + std::f64::consts::TAU,
                            a => a,
                        };
                        let expected =
                            Isometry3::from_parts(Default::default(), UnitQuaternion::from_axis_angle(&j.axis, angle));
                        (self.wrap_into_limits(v, angle), expected)
                    }
                    JointKind::Prismatic => {
                        let s = motion.translation.vector.dot(&axis);
                        (s, Isometry3::from_parts((axis * s).into(), UnitQuaternion::identity()))
                    }
                    JointKind::Fixed => unreachable!("independent joints move"),
                };
                let residual = expected.inverse() * motion;
                let (translation_m, rotation_rad) = (residual.translation.vector.norm(), residual.rotation.angle());
                if !(translation_m <= RECOVERY_TOLERANCE && rotation_rad <= RECOVERY_TOLERANCE) {
                    return Err(RecoveryError::Inconsistent {
                        joint: name.clone(),
                        parent: parent.clone(),
                        child: child.clone(),
                        translation_m,
                        rotation_rad,
                        tolerance: RECOVERY_TOLERANCE,
                    });
                }
                Ok(value)
            })
            .collect()
    }

    /// `angle` (in (-π, π]) moved by a multiple of 2π into variable `v`'s limits when it is
    /// outside them and a shifted value is inside; unchanged otherwise.
    fn wrap_into_limits(&self, v: usize, angle: f64) -> f64 {
        let (lo, hi) = self.variable_limits[v];
        if angle >= lo && angle <= hi {
            return angle;
        }
        [angle + std::f64::consts::TAU, angle - std::f64::consts::TAU]
            .into_iter()
            .find(|a| *a >= lo && *a <= hi)
            .unwrap_or(angle)
    }
}
