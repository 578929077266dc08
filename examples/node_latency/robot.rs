//! The demo robot the runs publish: its scene, kinematics and the /tf messages of a trajectory.

use super::*;

/// One transform of the robot per tick: the movable joints (parent → child), and the fixed ones
/// once on /tf_static, as robot_state_publisher does.
pub(crate) struct Robot {
    pub(crate) kin: Kinematics,
    /// (parent link, child link) of every movable joint, mimic joints included.
    pub(crate) movable: Vec<(String, String)>,
    pub(crate) fixed: Vec<(String, String)>,
    /// Trajectory per independent joint: centre, amplitude, frequency (Hz), phase.
    pub(crate) traj: Vec<(f64, f64, f64, f64)>,
}

impl Robot {
    pub(crate) fn load(scene: &Scene, urdf: &Path) -> Result<Robot, String> {
        let kin = scene.kinematics().map_err(|e| format!("the robot has no usable kinematics: {e}"))?.clone();
        let model = urdf_rs::read_file(urdf).map_err(|e| format!("cannot read {}: {e}", urdf.display()))?;
        let mut movable = Vec::new();
        let mut fixed = Vec::new();
        for j in &model.joints {
            let pc = (j.parent.link.clone(), j.child.link.clone());
            match j.joint_type {
                urdf_rs::JointType::Fixed => fixed.push(pc),
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous | urdf_rs::JointType::Prismatic => {
                    movable.push(pc)
                }
                ref other => {
                    return Err(format!("joint {:?} of type {other:?} is not supported by this benchmark", j.name))
                }
            }
        }
        let freqs = [0.11, 0.17, 0.23, 0.31, 0.5, 0.37, 0.29, 0.13];
        let traj = kin
            .joint_limits()
            .iter()
            .enumerate()
            .map(|(i, &(lo, hi))| {
                let (c, a) = if lo.is_finite() && hi.is_finite() {
                    (0.5 * (lo + hi), 0.45 * (hi - lo))
                } else {
                    (0.0, std::f64::consts::PI)
                };
                (c, a, freqs[i % freqs.len()], 0.7 * i as f64)
            })
            .collect();
        Ok(Robot { kin, movable, fixed, traj })
    }

    pub(crate) fn q(&self, t: f64) -> Vec<f64> {
        self.traj.iter().map(|&(c, a, f, p)| c + a * (std::f64::consts::TAU * f * t + p).sin()).collect()
    }

    pub(crate) fn transforms(&self, joints: &[(String, String)], q: &[f64], stamp: Time) -> Result<TFMessage, String> {
        let poses = self.kin.forward(q).map_err(|e| format!("forward kinematics: {e}"))?;
        let mut transforms = Vec::with_capacity(joints.len());
        for (parent, child) in joints {
            let (Some(p), Some(c)) = (poses.get(parent), poses.get(child)) else {
                return Err(format!("no pose for link {parent:?} or {child:?}"));
            };
            let rel: Isometry3<f64> = p.inverse() * c;
            let (t, r) = (rel.translation.vector, rel.rotation);
            transforms.push(TransformStamped {
                header: Header { stamp, frame_id: parent.clone() },
                child_frame_id: child.clone(),
                transform: Transform {
                    translation: Vector3 { x: t.x, y: t.y, z: t.z },
                    rotation: Quaternion { x: r.i, y: r.j, z: r.k, w: r.w },
                },
            });
        }
        Ok(TFMessage { transforms })
    }
}
