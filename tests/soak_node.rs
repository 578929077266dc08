//! A memory-bounded soak of the node: two `link_distance node` processes on the demo robot (one
//! taking poses from `/tf`, one from `/joint_states`), both waiting for the URDF on
//! `/robot_description`, are first sent bad descriptions (each must be refused, the node must keep
//! waiting), then the good one, then flooded for a bounded time with a mix of `/tf` (valid, NaN,
//! huge, zero quaternion, out of order, stamped in the future or at 0, and transforms of frames
//! with fresh names in every message), `/joint_states` (valid, NaN, unknown names, mismatched
//! lengths, huge) and `query_distances` requests (good and bad). Their RSS is sampled from
//! `/proc/PID/status` every second.
//!
//! Asserted: both nodes stay up; distances keep coming (in each third of the flood, from each
//! node) and the service keeps answering; after the warm-up the RSS is flat: the largest sample of
//! the last third is at most [`RSS_MARGIN_FRACTION`] plus [`RSS_MARGIN_MIB`] above the largest of
//! the first third. Finally valid poses still give computed distances, and SIGINT stops each node
//! cleanly.
//!
//! Default 120 s of flood (`LDM_SOAK_SECONDS=3600` for an hour: the isolated child's bound is
//! raised to match). A DDS test: it re-runs itself in a private network namespace
//! (tests/dds_support, docs/testing_dds.md).

mod dds_support;

use std::time::{Duration, Instant};

use dds_support::*;
use link_distance_monitor::msgs::{
    Header, JointState, PairDistanceArray, Point, Pose, Quaternion, QueryDistancesRequest as Req,
    QueryDistancesResponse as Resp, StringMsg, TFMessage, Time,
};
use link_distance_monitor::pipeline::tf_buffer::isometry_to_transform as transform;
use link_distance_monitor::scene::{LinkPoses, Scene};
use nalgebra::Isometry3;
use ros2_client::qos::{Durability, History};
use ros2_client::{Client, Publisher, QosProfile, ServiceMapping, ServiceTypeName, Subscription};

/// Flat means: last third's largest RSS <= first third's largest * (1 + this) + [`RSS_MARGIN_MIB`].
const RSS_MARGIN_FRACTION: f64 = 0.10;
const RSS_MARGIN_MIB: f64 = 8.0;
const MATCH_TIMEOUT: Duration = Duration::from_secs(30);
/// Period of the /tf flood (each message one kind of the mix, in turn).
const TF_PERIOD: Duration = Duration::from_millis(5);
/// Fresh frame names in each "unknown frames" message (`LDM_SOAK_FRESH_FRAMES`, default 20; 0
/// leaves out the frame-name flood, to tell its growth from the rest).
fn fresh_frames_per_message() -> usize {
    std::env::var("LDM_SOAK_FRESH_FRAMES").ok().and_then(|v| v.parse().ok()).unwrap_or(20)
}

fn soak_seconds() -> f64 {
    std::env::var("LDM_SOAK_SECONDS").ok().and_then(|v| v.parse().ok()).unwrap_or(120.0)
}

fn wall_ns() -> i64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).expect("clock after 1970").as_nanos() as i64
}

/// VmRSS of `pid` in KiB.
fn rss_kib(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    s.lines().find_map(|l| l.strip_prefix("VmRSS:")).and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}

/// The demo robot: its links' poses (relative to the root) as one TF message.
struct Robot {
    scene: Scene,
    root: String,
    joints: Vec<String>,
}

impl Robot {
    fn load() -> Robot {
        let scene =
            Scene::load(Some(&repo().join("robots/demo/demo_arm.urdf")), &repo().join("config/demo_pairs.yaml"))
                .expect("demo scene");
        let k = scene.kinematics().expect("kinematics");
        let (root, joints) = (k.root_link().to_string(), k.joint_names().to_vec());
        Robot { scene, root, joints }
    }

    fn q(&self, t: f64) -> Vec<f64> {
        (0..self.joints.len()).map(|i| 0.4 * (t * 0.7 + i as f64).sin()).collect()
    }

    fn poses(&self, q: &[f64]) -> LinkPoses {
        self.scene.kinematics().unwrap().forward(q).expect("forward kinematics")
    }

    /// Every link placed directly under the root (a valid TF tree for the node).
    fn tf(&self, q: &[f64], ns: i64) -> TFMessage {
        let poses = self.poses(q);
        TFMessage {
            transforms: poses
                .iter()
                .filter(|(n, _)| *n != self.root)
                .map(|(n, p)| transform(&self.root, n, p, ns))
                .collect(),
        }
    }
}

/// Kinds of /tf message in the flood, in turn.
const TF_KINDS: usize = 8;

fn tf_message(robot: &Robot, n: u64, t: f64) -> TFMessage {
    let now = wall_ns();
    let q = robot.q(t);
    let mut m = robot.tf(&q, now);
    match n % TF_KINDS as u64 {
        0 | 1 => {}
        2 => m.transforms[0].transform.translation.x = f64::NAN,
        3 => m.transforms[0].transform.translation.y = 1e308,
        4 => m.transforms[0].transform.rotation = Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 0.0 },
        // Out of order (a second old), then 0.4 s in the future, then stamped 0.
        5 => m.transforms.iter_mut().for_each(|x| x.header.stamp = Time::from_nanos(now - 1_000_000_000)),
        6 => m = robot.tf(&q, now + 400_000_000),
        _ => {
            m.transforms.iter_mut().for_each(|x| x.header.stamp = Time { sec: 0, nanosec: 0 });
            // Frames nobody needs, with names never seen before.
            for k in 0..fresh_frames_per_message() {
                let iso = Isometry3::translation(0.1, 0.0, k as f64 * 0.01);
                m.transforms.push(transform(
                    &format!("soak_parent_{n}_{k}"),
                    &format!("soak_frame_{n}_{k}"),
                    &iso,
                    now,
                ));
            }
        }
    }
    m
}

fn joint_state(robot: &Robot, n: u64, t: f64) -> JointState {
    let mut js = JointState {
        header: Header { stamp: Time::from_nanos(wall_ns()), frame_id: String::new() },
        name: robot.joints.clone(),
        position: robot.q(t),
        ..Default::default()
    };
    match n % 6 {
        0..=1 => {}
        2 => js.position[0] = f64::NAN,
        3 => js.name = (0..js.name.len()).map(|k| format!("unknown_joint_{n}_{k}")).collect(),
        4 => {
            js.position.pop();
        }
        _ => js.position[0] = 1e300,
    }
    js
}

fn request(robot: &Robot, n: u64) -> Req {
    let names: Vec<String> = robot.scene.kinematics().unwrap().link_names().to_vec();
    let pose = |x: f64| Pose {
        position: Point { x, y: 0.0, z: 0.0 },
        orientation: Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 },
    };
    match n % 5 {
        0 => Req::default(),
        1 => Req { pairs_a: vec!["no_such_link".into()], pairs_b: vec!["base_link".into()], ..Default::default() },
        2 => Req {
            source: Req::SOURCE_LINK_POSES,
            link_poses: names.iter().map(|_| pose(f64::NAN)).collect(),
            link_names: names,
            ..Default::default()
        },
        3 => Req {
            source: Req::SOURCE_JOINT_POSITIONS,
            joint_names: robot.joints.clone(),
            joint_positions: robot.q(n as f64),
            ..Default::default()
        },
        _ => Req { source: 7, ..Default::default() },
    }
}

/// Descriptions the node must refuse while it waits (each with the reason it is bad).
fn bad_descriptions(good: &str) -> Vec<(&'static str, String)> {
    let deep = format!("<robot name=\"deep\">{}{}</robot>", "<link name=\"a\">".repeat(300), "</link>".repeat(300));
    let garbage = format!("<robot name=\"big\">{}</robot>", "<!-- filler -->".repeat(7000));
    vec![
        ("malformed XML", "<robot name='broken'><link name='a'/><joint".to_string()),
        ("not XML", "this is not a robot description".to_string()),
        ("empty", String::new()),
        ("a joint to a missing link", "<robot name='r'><link name='a'/><joint name='j' type='fixed'><parent link='a'/><child link='b'/></joint></robot>".into()),
        ("nested 300 deep", deep),
        ("100 kB of comments, no links", garbage),
        ("the demo robot without the links the config monitors", good.replace("finger_left", "finger_renamed")),
    ]
}

fn count(hay: &str, needle: &str) -> usize {
    hay.matches(needle).count()
}

struct Flooded {
    name: &'static str,
    node: NodeProcess,
    distances: Subscription<PairDistanceArray>,
    client: Client<Req, Resp>,
    /// (seconds since the flood began, RSS KiB).
    rss: Vec<(f64, u64)>,
    /// Seconds since the flood began of each distance array read.
    arrays: Vec<f64>,
    replies: Vec<f64>,
}

impl Flooded {
    fn pump(&mut self, t: f64) {
        while let Ok(Some(_)) = self.distances.take() {
            self.arrays.push(t);
        }
    }
}

fn in_range(v: &[f64], a: f64, b: f64) -> usize {
    v.iter().filter(|&&t| t >= a && t < b).count()
}

#[test]
fn soak_node_rss_flat_under_mixed_flood() {
    if std::env::var_os("LDM_SOAK_SECONDS").is_some() && std::env::var_os("LDM_DDS_TEST_TIMEOUT").is_none() {
        // The isolated child's bound (default 600 s) must cover a long soak. Set before any
        // thread of this test binary but libtest's exists; read once by dds_support.
        std::env::set_var("LDM_DDS_TEST_TIMEOUT", (soak_seconds() + 300.0).to_string());
    }
    let Some(_iso) = isolated("soak_node_rss_flat_under_mixed_flood") else { return };
    let robot = Robot::load();
    let good = std::fs::read_to_string(repo().join("robots/demo/demo_arm.urdf"))
        .unwrap()
        .replace("filename=\"meshes/", "filename=\"package://demo_arm/meshes/");

    let ctx = ros_context();
    let mut peer = spinning_node(&ctx, "soak_peer");
    let latched =
        QosProfile::publisher_default().durability(Durability::TransientLocal).history(History::KeepLast { depth: 1 });
    let volatile =
        QosProfile::publisher_default().durability(Durability::Volatile).history(History::KeepLast { depth: 100 });
    let rd_t =
        peer.create_topic(&topic_name("/robot_description"), message_type("std_msgs/msg/String"), &latched).unwrap();
    let tf_t = peer.create_topic(&topic_name("/tf"), message_type("tf2_msgs/msg/TFMessage"), &volatile).unwrap();
    let js_t =
        peer.create_topic(&topic_name("/joint_states"), message_type("sensor_msgs/msg/JointState"), &volatile).unwrap();
    let rd_pub: Publisher<StringMsg> = peer.create_publisher(&rd_t, None).unwrap();
    let tf_pub: Publisher<TFMessage> = peer.create_publisher(&tf_t, None).unwrap();
    let js_pub: Publisher<JointState> = peer.create_publisher(&js_t, None).unwrap();

    // A config without `urdf:`, which would come before the topic.
    let config = format!("config_file:={}", demo_config_without_urdf("soak_node").display());
    let spawn = |name: &str, joint_states: bool| {
        NodeProcess::spawn(&[
            "node",
            "--ros-args",
            "-r",
            &format!("__node:={name}"),
            "-p",
            &config,
            "-p",
            &format!("use_joint_states:={joint_states}"),
            "-p",
            "max_pose_age:=0.5",
        ])
    };
    let mut nodes = vec![("soak_tf", spawn("soak_tf", false)), ("soak_js", spawn("soak_js", true))];
    for (name, n) in nodes.iter_mut() {
        wait_for(Duration::from_secs(60), &format!("{name} to wait for the URDF"), || {
            n.assert_running("before the URDF");
            n.stderr().contains("waiting for the URDF on /robot_description").then_some(())
        });
    }
    wait_subscribers(&peer, &rd_pub, 2, MATCH_TIMEOUT, "/robot_description (both nodes)");

    // Bad descriptions: each refused by both, which keep waiting.
    for (i, (why, d)) in bad_descriptions(&good).into_iter().enumerate() {
        rd_pub.publish(StringMsg { data: d }).unwrap();
        for (name, n) in nodes.iter_mut() {
            wait_for(Duration::from_secs(30), &format!("{name} to refuse bad description {i} ({why})"), || {
                n.assert_running(&format!("after bad description {i} ({why})"));
                let out = n.stdout();
                assert!(!out.contains(READY_PREFIX), "{name} accepted bad description {i} ({why}):\n{out}");
                (count(&n.stderr(), "is unusable") > i).then_some(())
            });
        }
    }
    rd_pub.publish(StringMsg { data: good }).unwrap();
    for (_, n) in nodes.iter_mut() {
        n.wait_ready(Duration::from_secs(60));
    }

    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().expect("client runtime");
    let mut flooded: Vec<Flooded> = nodes
        .into_iter()
        .map(|(name, node)| {
            let d_t = peer
                .create_topic(
                    &topic_name(&format!("/{name}/distances")),
                    message_type("link_distance_monitor/msg/PairDistanceArray"),
                    &volatile,
                )
                .unwrap();
            let distances = peer.create_subscription::<PairDistanceArray>(&d_t, None).unwrap();
            let client = peer
                .create_client::<Req, Resp>(
                    ServiceMapping::Enhanced,
                    &topic_name(&format!("/{name}/query_distances")),
                    &ServiceTypeName::new("link_distance_monitor", "QueryDistances"),
                    volatile.clone(),
                    volatile.clone(),
                )
                .expect("query client");
            Flooded { name, node, distances, client, rss: Vec::new(), arrays: Vec::new(), replies: Vec::new() }
        })
        .collect();
    for f in &flooded {
        wait_publishers(&peer, &f.distances, 1, MATCH_TIMEOUT, &format!("/{}/distances", f.name));
        wait_for_service(&peer, &f.client, &rt, MATCH_TIMEOUT, &format!("of {}", f.name));
    }
    wait_subscribers(&peer, &tf_pub, 2, MATCH_TIMEOUT, "/tf (both nodes)");
    wait_subscribers(&peer, &js_pub, 1, MATCH_TIMEOUT, "/joint_states (the joint-state node)");

    // The flood.
    let seconds = soak_seconds();
    let start = Instant::now();
    let (mut n_tf, mut n_js, mut n_req) = (0u64, 0u64, 0u64);
    let mut next_sample = 0.0;
    let mut next_request = 0.5;
    let mut next_tf = Duration::ZERO;
    while start.elapsed().as_secs_f64() < seconds {
        let t = start.elapsed().as_secs_f64();
        tf_pub.publish(tf_message(&robot, n_tf, t)).expect("publish /tf");
        n_tf += 1;
        if n_tf % 2 == 0 {
            js_pub.publish(joint_state(&robot, n_js, t)).expect("publish /joint_states");
            n_js += 1;
        }
        for f in flooded.iter_mut() {
            f.pump(t);
        }
        if t >= next_request {
            next_request += 0.5;
            for f in flooded.iter_mut() {
                let req = request(&robot, n_req);
                let r = rt.block_on(async {
                    tokio::time::timeout(Duration::from_secs(2), f.client.async_call_service(req)).await
                });
                if let Ok(Ok(_)) = r {
                    f.replies.push(start.elapsed().as_secs_f64());
                }
            }
            n_req += 1;
        }
        if t >= next_sample {
            next_sample += 1.0;
            for f in flooded.iter_mut() {
                f.node.assert_running(&format!("during the flood, at {t:.0} s"));
                let kib = rss_kib(f.node.pid()).unwrap_or_else(|| panic!("no VmRSS for {}", f.name));
                f.rss.push((t, kib));
            }
        }
        next_tf += TF_PERIOD;
        if let Some(wait) = next_tf.checked_sub(start.elapsed()) {
            std::thread::sleep(wait);
        }
    }
    println!(
        "soak: {seconds:.0} s of flood: {n_tf} /tf messages ({} fresh frame names each eighth), {n_js} /joint_states, {n_req} rounds of \
         service requests",
        fresh_frames_per_message()
    );

    // Distances and replies kept coming; RSS flat after the warm-up.
    let warm = (seconds / 6.0).max(10.0).min(seconds / 2.0);
    let third = (seconds - warm) / 3.0;
    let mut failures = Vec::new();
    for f in flooded.iter_mut() {
        let (a, b, c) = (warm, warm + third, warm + 2.0 * third);
        let arrays = [in_range(&f.arrays, a, b), in_range(&f.arrays, b, c), in_range(&f.arrays, c, seconds + 1.0)];
        let replies = [in_range(&f.replies, a, b), in_range(&f.replies, b, c), in_range(&f.replies, c, seconds + 1.0)];
        let max_in =
            |lo: f64, hi: f64| f.rss.iter().filter(|(t, _)| *t >= lo && *t < hi).map(|&(_, k)| k).max().unwrap_or(0);
        let (first, last) = (max_in(a, b), max_in(c, seconds + 1.0));
        let bound = first as f64 * (1.0 + RSS_MARGIN_FRACTION) + RSS_MARGIN_MIB * 1024.0;
        // The series in 5 s windows (largest sample of each).
        let series: Vec<String> = (0..(seconds / 5.0).ceil() as usize)
            .map(|w| (w as f64 * 5.0, max_in(w as f64 * 5.0, w as f64 * 5.0 + 5.0)))
            .map(|(t, k)| format!("{t:.0}s:{:.1}", k as f64 / 1024.0))
            .collect();
        println!(
            "soak {}: RSS MiB {} | max first third {:.1} MiB, last third {:.1} MiB (bound {:.1}); distance arrays per third {arrays:?}; \
             service replies per third {replies:?}",
            f.name,
            series.join(" "),
            first as f64 / 1024.0,
            last as f64 / 1024.0,
            bound / 1024.0
        );
        if last as f64 > bound {
            failures.push(format!(
                "{}: RSS grew: the last third's largest sample {:.1} MiB is above {:.1} MiB (first third's largest {:.1} MiB + {}% + {} MiB)",
                f.name,
                last as f64 / 1024.0,
                bound / 1024.0,
                first as f64 / 1024.0,
                RSS_MARGIN_FRACTION * 100.0,
                RSS_MARGIN_MIB
            ));
        }
        if arrays.contains(&0) {
            failures.push(format!("{}: no distance array in a third of the flood: {arrays:?}", f.name));
        }
        if replies.contains(&0) {
            failures.push(format!("{}: no service reply in a third of the flood: {replies:?}", f.name));
        }
    }

    // After the flood: a valid pose is still answered with computed distances.
    std::thread::sleep(Duration::from_millis(500));
    let q = robot.q(1.0);
    for f in flooded.iter_mut() {
        while let Ok(Some(_)) = f.distances.take() {}
    }
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut pending: Vec<usize> = (0..flooded.len()).collect();
    while !pending.is_empty() && Instant::now() < deadline {
        tf_pub.publish(robot.tf(&q, wall_ns())).unwrap();
        js_pub
            .publish(JointState {
                header: Header { stamp: Time::from_nanos(wall_ns()), frame_id: String::new() },
                name: robot.joints.clone(),
                position: q.clone(),
                ..Default::default()
            })
            .unwrap();
        std::thread::sleep(Duration::from_millis(50));
        pending.retain(|&i| {
            let mut computed = false;
            while let Ok(Some((m, _))) = flooded[i].distances.take() {
                computed |= m.pairs.iter().all(|p| p.has_distance());
            }
            !computed
        });
    }
    for &i in &pending {
        failures.push(format!("{}: no array with every pair computed within 20 s of the flood's end", flooded[i].name));
    }
    for f in flooded.iter_mut() {
        f.node.interrupt_and_check_exit(Duration::from_secs(15));
    }
    assert!(failures.is_empty(), "soak failed:\n{}", failures.join("\n"));
}
