//! The demo robot as the pipeline tests feed it: its scene, and its link poses turned into TF
//! messages as robot_state_publisher sends them (shared by `pipeline_monitor` and
//! `issue_10_pipeline`).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use link_distance_monitor::msgs::TFMessage;
use link_distance_monitor::pipeline::tf_buffer::isometry_to_transform;
use link_distance_monitor::scene::{LinkPoses, RobotModel, Scene};

pub fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

pub fn demo_scene() -> Arc<Scene> {
    Arc::new(
        Scene::load(Some(&repo("robots/demo/demo_arm.urdf")), &repo("config/demo_pairs.yaml")).expect("demo scene"),
    )
}

/// `(static, dynamic)` TF messages for the demo arm's link poses, one transform per URDF joint,
/// stamped `ns`, as robot_state_publisher sends them.
pub fn rsp_messages(poses: &LinkPoses, ns: i64) -> (TFMessage, TFMessage) {
    let urdf = RobotModel::from_file(repo("robots/demo/demo_arm.urdf")).unwrap();
    let (mut stat, mut dynamic) = (TFMessage::default(), TFMessage::default());
    for j in &urdf.robot.joints {
        let (p, c) = (&j.parent.link, &j.child.link);
        let rel = poses.get(p).unwrap().inverse() * poses.get(c).unwrap();
        let t = isometry_to_transform(p, c, &rel, ns);
        if matches!(j.joint_type, urdf_rs::JointType::Fixed) {
            stat.transforms.push(t);
        } else {
            dynamic.transforms.push(t);
        }
    }
    (stat, dynamic)
}
