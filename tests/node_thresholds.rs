//! The node with distance thresholds (docs/thresholds.md), over DDS with a Rust peer: a pairs
//! config with `max_distance` on its group and `publish_threshold` set, poses from
//! `/joint_states`. What the node publishes is what the in-process monitor gives at the same
//! joint positions with the same filter (FAR pairs and pairs at or above the threshold left
//! out), and every published distance matches the exhaustive oracle.
//! A DDS test: it re-runs itself in a private network namespace (tests/dds_support).

mod dds_support;

use std::sync::Arc;
use std::time::Duration;

use dds_support::{
    isolated, message_type, node_scratch, ros_context, spinning_node, take_within, topic_name, wait_publishers,
    wait_subscribers, NodeProcess,
};
use link_distance_monitor::geometry::exhaustive_distance;
use link_distance_monitor::msgs::{Header, JointState, PairDistance, PairDistanceArray, Time};
use link_distance_monitor::pipeline::{Monitor, MonitorSettings, PairOutcome, PoseInput};
use link_distance_monitor::scene::Scene;
use ros2_client::qos::{Durability, History};
use ros2_client::QosProfile;

const PUBLISH_THRESHOLD: f64 = 0.2;
const MAX_DISTANCE: f64 = 0.1;

fn repo(p: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

#[test]
fn node_leaves_far_and_distant_pairs_out() {
    let Some(_iso) = isolated("node_leaves_far_and_distant_pairs_out") else { return };
    // The demo config, paths absolute, the arm group cut at MAX_DISTANCE.
    let text = std::fs::read_to_string(repo("config/demo_pairs.yaml"))
        .unwrap()
        .replace("../robots/", &format!("{}/robots/", repo(".").display()))
        .replace("    use_srdf: true\n", &format!("    use_srdf: true\n    max_distance: {MAX_DISTANCE}\n"));
    let config = node_scratch("node_thresholds").join("pairs.yaml");
    std::fs::write(&config, text).unwrap();
    let scene = Arc::new(Scene::load(None, &config).expect("the config loads"));
    let k = scene.kinematics().expect("kinematics");

    let ctx = ros_context();
    let mut peer = spinning_node(&ctx, "thresholds_peer");
    let volatile =
        QosProfile::publisher_default().durability(Durability::Volatile).history(History::KeepLast { depth: 100 });
    let js_topic =
        peer.create_topic(&topic_name("/joint_states"), message_type("sensor_msgs/msg/JointState"), &volatile).unwrap();
    let d_topic = peer
        .create_topic(
            &topic_name("/link_distance_monitor/distances"),
            message_type("link_distance_monitor/msg/PairDistanceArray"),
            &volatile,
        )
        .unwrap();
    let js_pub = peer.create_publisher::<JointState>(&js_topic, None).unwrap();
    let d_sub = peer.create_subscription::<PairDistanceArray>(&d_topic, None).unwrap();
    let config_param = format!("config_file:={}", config.display());
    let threshold_param = format!("publish_threshold:={PUBLISH_THRESHOLD}");
    let mut node = NodeProcess::spawn(&[
        "node",
        "--ros-args",
        "-p",
        &config_param,
        "-p",
        "use_joint_states:=true",
        "-p",
        "max_pose_age:=0.0",
        "-p",
        &threshold_param,
    ]);
    node.wait_ready(Duration::from_secs(30));
    // MAX_DISTANCE is below PUBLISH_THRESHOLD: the node says what absence then means.
    dds_support::wait_for(Duration::from_secs(10), "the publish_threshold caveat", || {
        node.stderr().contains("publish_threshold 0.2 m is above the max_distance of").then_some(())
    });
    wait_subscribers(&peer, &js_pub, 1, Duration::from_secs(20), "/joint_states");
    wait_publishers(&peer, &d_sub, 1, Duration::from_secs(20), "/link_distance_monitor/distances");

    let settings = MonitorSettings { max_pose_age: 0.0, input: PoseInput::JointStates, ..Default::default() };
    let mut reference = Monitor::new(scene.clone(), settings);
    let (mut far_seen, mut left_out) = (0, 0);
    for (step, q) in
        [vec![0.3, -0.4, 0.9, 0.2, 0.01, 0.012], vec![-1.1, 0.7, -0.5, 1.4, 0.0, 0.02]].into_iter().enumerate()
    {
        let q: Vec<f64> = q[..k.joint_names().len()].to_vec();
        let stamp = Time { sec: 100 + step as i32, nanosec: 0 };
        let js = JointState {
            header: Header { stamp, frame_id: String::new() },
            name: k.joint_names().to_vec(),
            position: q.clone(),
            ..Default::default()
        };
        js_pub.publish(js.clone()).unwrap();
        let msg = (0..50)
            .find_map(|_| {
                let m = take_within(&d_sub, Duration::from_secs(10), "a distance array").expect("decodes");
                (m.header.stamp.as_nanos() == stamp.as_nanos()).then_some(m)
            })
            .unwrap_or_else(|| panic!("step {step}: no distance array stamped {}", stamp.as_nanos()));
        // The same input through the in-process monitor, filtered the same way.
        reference.apply_joint_state(&js).unwrap();
        let snap = reference.evaluate(stamp.as_nanos());
        far_seen += snap.pairs.iter().filter(|r| matches!(r.outcome, PairOutcome::Far { .. })).count();
        let want = snap.to_msg_below(PUBLISH_THRESHOLD);
        left_out += snap.pairs.len() - want.pairs.len();
        let names = |m: &PairDistanceArray| -> Vec<(String, String, u8)> {
            m.pairs.iter().map(|p| (p.body_a.clone(), p.body_b.clone(), p.status)).collect()
        };
        assert_eq!(names(&msg), names(&want), "step {step}: published pairs");
        assert_eq!(msg.closest_index, want.closest_index, "step {step}");
        let poses = k.forward(&q).unwrap();
        for p in &msg.pairs {
            assert!(p.has_distance() && p.signed_distance < PUBLISH_THRESHOLD, "step {step}: {p:?}");
            assert_ne!(p.status, PairDistance::STATUS_FAR);
            let sp = scene
                .pairs()
                .iter()
                .find(|sp| scene.body_name(sp.a).plain() == p.body_a && scene.body_name(sp.b).plain() == p.body_b)
                .unwrap();
            let (pa, pb) = (scene.body_pose(sp.a, &poses).unwrap(), scene.body_pose(sp.b, &poses).unwrap());
            let o = exhaustive_distance(scene.hull(sp.a), &pa, scene.hull(sp.b), &pb);
            assert!(
                (p.distance - o.distance).abs() <= 1e-9,
                "step {step} {}/{}: {} vs {}",
                p.body_a,
                p.body_b,
                p.distance,
                o.distance
            );
            assert_eq!(p.distance_lower_bound, p.distance);
        }
    }
    assert!(far_seen > 0 && left_out > far_seen, "FAR pairs {far_seen}, left out {left_out}: the test must see both");
    node.interrupt_and_check_exit(Duration::from_secs(10));
}
