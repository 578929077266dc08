//! Issue 10, item 8 over the network: a robot description on `/robot_description` that once
//! aborted the node (20 000 nested elements overflowed the stack) or took a gigabyte (a DTD
//! entity used 10 000 times) is refused with its reason, and the node keeps waiting for a good one.
//! DDS runs in a private network namespace (docs/testing_dds.md).

mod dds_support;

use std::time::Duration;

use dds_support::{
    demo_config_without_urdf, isolated, message_type, ros_context, spinning_node, topic_name, NodeProcess,
};
use link_distance_monitor::msgs::StringMsg;
use ros2_client::qos::{Durability, History};
use ros2_client::QosProfile;

fn repo(p: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// The demo URDF as robot_state_publisher would send it (package:// mesh paths).
fn demo_urdf_as_published() -> String {
    std::fs::read_to_string(repo("robots/demo/demo_arm.urdf"))
        .unwrap()
        .replace("filename=\"meshes/", "filename=\"package://demo_arm/meshes/")
}

/// The demo URDF with `extra` added inside `<robot>` (and `prolog` before it).
fn demo_with(prolog: &str, extra: &str) -> String {
    let urdf = demo_urdf_as_published();
    let at = urdf.rfind("</robot>").expect("the demo URDF ends with </robot>");
    let start = urdf.find("<robot").expect("a <robot> element");
    format!("{prolog}{}{extra}{}", &urdf[start..at], &urdf[at..])
}

#[test]
fn bug_deep_robot_description_aborted_the_node() {
    let Some(_iso) = isolated("bug_deep_robot_description_aborted_the_node") else { return };
    let depth = 20_000;
    let deep = demo_with("", &format!("{}{}", "<x>".repeat(depth), "</x>".repeat(depth)));
    let entity = "A".repeat(100_000);
    let uses: String = (0..10_000).map(|_| "<c v=\"&big;\"/>").collect();
    let bomb = demo_with(&format!("<!DOCTYPE robot [<!ENTITY big \"{entity}\">]>\n"), &uses);
    let good = demo_urdf_as_published();

    let ctx = ros_context();
    let mut peer = spinning_node(&ctx, "bad_descriptions_peer");
    let latched =
        QosProfile::publisher_default().durability(Durability::TransientLocal).history(History::KeepLast { depth: 3 });
    let rd_topic =
        peer.create_topic(&topic_name("/robot_description"), message_type("std_msgs/msg/String"), &latched).unwrap();
    let publisher = peer.create_publisher::<StringMsg>(&rd_topic, None).unwrap();
    for d in [deep, bomb, good] {
        publisher.publish(StringMsg { data: d }).unwrap();
    }
    // A config without `urdf:`, which would come before the topic.
    let config = format!("config_file:={}", demo_config_without_urdf("bug_deep_robot_description").display());
    let mut node = NodeProcess::spawn(&["node", "--ros-args", "-p", &config]);
    let ready = node.wait_ready(Duration::from_secs(60));
    assert!(ready.contains("robot \"demo_arm\""), "{ready}");
    let e = node.stderr();
    assert!(
        e.contains("is nested more than 64 elements deep"),
        "the deep description was not refused by its depth:\n{e}"
    );
    assert!(e.contains("the DTD declares an entity"), "the entity bomb was not refused:\n{e}");
    assert!(e.len() < 20_000, "the refusals echo the descriptions ({} bytes of stderr)", e.len());
    node.interrupt_and_check_exit(Duration::from_secs(10));
}
