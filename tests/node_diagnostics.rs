//! The node's `/diagnostics` on the wire: the summary's `publish_rate_hz` is the measured rate of
//! the distance arrays. A Rust peer drives the node binary with `/joint_states` at a known rate
//! (one distance array per message: joint states are not coalesced) and reads the summary; once
//! the input stops, the rate falls to 0 within the node's 5 s window.
//! A DDS test: it re-runs itself in a private network namespace (tests/dds_support).

mod dds_support;

use std::time::{Duration, Instant};

use dds_support::{
    isolated, message_type, repo, ros_context, spinning_node, summary_value, topic_name, wait_for, wait_publishers,
    wait_subscribers, NodeProcess,
};
use link_distance_monitor::msgs::{DiagnosticArray, Header, JointState, Time};
use link_distance_monitor::scene::Scene;
use ros2_client::qos::{Durability, History};
use ros2_client::{QosProfile, Subscription};

/// Joint-state messages per second the peer sends.
const INPUT_HZ: f64 = 40.0;

/// `publish_rate_hz` of the newest summary waiting on `diag`, if any arrived.
fn newest_rate(diag: &Subscription<DiagnosticArray>) -> Option<f64> {
    let mut rate = None;
    while let Ok(Some((d, _))) = diag.take() {
        if let Some(v) = summary_value(&d, "publish_rate_hz") {
            rate = Some(v.parse::<f64>().unwrap_or_else(|e| panic!("publish_rate_hz {v:?}: {e}")));
        }
    }
    rate
}

#[test]
fn diagnostics_report_the_measured_publish_rate() {
    let Some(_iso) = isolated("diagnostics_report_the_measured_publish_rate") else { return };
    let scene = Scene::load(Some(&repo().join("robots/demo/demo_arm.urdf")), &repo().join("config/demo_pairs.yaml"))
        .expect("demo scene");
    let joints: Vec<String> = scene.kinematics().expect("kinematics").joint_names().to_vec();

    let ctx = ros_context();
    let mut peer = spinning_node(&ctx, "diagnostics_peer");
    let volatile =
        QosProfile::publisher_default().durability(Durability::Volatile).history(History::KeepLast { depth: 100 });
    let js_topic =
        peer.create_topic(&topic_name("/joint_states"), message_type("sensor_msgs/msg/JointState"), &volatile).unwrap();
    let diag_topic = peer
        .create_topic(&topic_name("/diagnostics"), message_type("diagnostic_msgs/msg/DiagnosticArray"), &volatile)
        .unwrap();
    let js_pub = peer.create_publisher::<JointState>(&js_topic, None).unwrap();
    let diag = peer.create_subscription::<DiagnosticArray>(&diag_topic, None).unwrap();

    // No watchdog (max_pose_age 0): after the input stops, nothing is published.
    let params = [
        "config_file:=config/demo_pairs.yaml",
        "urdf_file:=robots/demo/demo_arm.urdf",
        "use_joint_states:=true",
        "max_pose_age:=0.0",
        "diagnostics_rate:=4.0",
    ];
    let args: Vec<&str> = ["node", "--ros-args"].into_iter().chain(params.iter().flat_map(|p| ["-p", *p])).collect();
    let mut node = NodeProcess::spawn(&args);
    node.wait_ready(Duration::from_secs(30));
    wait_subscribers(&peer, &js_pub, 1, Duration::from_secs(20), "/joint_states");
    wait_publishers(&peer, &diag, 1, Duration::from_secs(20), "/diagnostics");

    // INPUT_HZ for longer than the node's window, so that the window holds only this rate.
    let start = Instant::now();
    let period = Duration::from_secs_f64(1.0 / INPUT_HZ);
    let mut sent = 0u32;
    while start.elapsed() < Duration::from_secs(7) {
        let due = start + period * sent;
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        let wall = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos() as i64;
        let position: Vec<f64> =
            (0..joints.len()).map(|j| 0.3 + 0.1 * j as f64 + 0.01 * (sent as f64 * 0.1).sin()).collect();
        let msg = JointState {
            header: Header { stamp: Time::from_nanos(wall), frame_id: String::new() },
            name: joints.clone(),
            position,
            ..Default::default()
        };
        js_pub.publish(msg).expect("publish /joint_states");
        sent += 1;
        let _ = newest_rate(&diag);
    }
    let sent_hz = sent as f64 / start.elapsed().as_secs_f64();
    // The summary published next, within a diagnostics period or so.
    let _ = newest_rate(&diag);
    let rate = wait_for(Duration::from_secs(5), "a /diagnostics summary after the input", || newest_rate(&diag));
    println!("sent {sent} joint-state messages at {sent_hz:.1} Hz; the node reports publish_rate_hz {rate}");
    assert!((rate - sent_hz).abs() <= 0.4 * sent_hz, "publish_rate_hz {rate}, input {sent_hz:.1} Hz");

    // Silence: the rate falls to 0 once the window has passed.
    let zero = wait_for(Duration::from_secs(12), "publish_rate_hz 0 after the input stopped", || {
        newest_rate(&diag).filter(|r| *r == 0.0)
    });
    assert_eq!(zero, 0.0);
    node.interrupt_and_check_exit(Duration::from_secs(10));
}
