//! Issue 10, the pose pipeline under adversarial input: one regression test per item (1, 2, 3,
//! 10 and 11 for TF), each named after the bug it reproduces. The replay cases read fixture bags
//! written by Python `rosbags` (scripts/make_fixture_bags.py: future_stamped_link, zero_stamps).

use std::path::Path;
use std::sync::Arc;

mod pipeline_support;
use pipeline_support::{demo_scene, repo, rsp_messages};

use link_distance_monitor::geometry::exhaustive_distance;
use link_distance_monitor::msgs::{Header, JointState, Quaternion, TFMessage, Time, Vector3};
use link_distance_monitor::pipeline::tf_buffer::isometry_to_transform as transform;
use link_distance_monitor::pipeline::tf_buffer::{MAX_FRAME_ID_BYTES, MAX_HELD_TRANSLATION_M, MAX_SPARE_TF_FRAMES};
use link_distance_monitor::pipeline::{
    JointStateError, Monitor, MonitorSettings, PairOutcome, Snapshot, TfBuffer, TfRejected,
};
use link_distance_monitor::replay::run::{replay, ReplayObserver, ReplayOptions};
use link_distance_monitor::scene::kinematics::JointKind;
use link_distance_monitor::scene::{BodyId, LinkPoses, Scene};
use nalgebra::Isometry3;

const S: i64 = 1_000_000_000;
const MS: i64 = 1_000_000;

fn poses_at(scene: &Scene, q: &[f64]) -> LinkPoses {
    scene.kinematics().unwrap().forward(q).unwrap()
}

/// Every pair of `snap` computed and equal to the exhaustive oracle at `poses`.
fn assert_matches_oracle(scene: &Scene, snap: &Snapshot, poses: &LinkPoses, what: &str) {
    for r in &snap.pairs {
        let p = &scene.pairs()[r.pair];
        let (pa, pb) = (scene.body_pose(p.a, poses).unwrap(), scene.body_pose(p.b, poses).unwrap());
        let oracle = exhaustive_distance(scene.hull(p.a), &pa, scene.hull(p.b), &pb);
        let got =
            r.result().unwrap_or_else(|| panic!("{what}: {:?}/{:?} not computed: {:?}", r.body_a, r.body_b, r.outcome));
        assert!(
            (got.distance - oracle.distance).abs() <= 1e-9,
            "{what}: {:?}/{:?}: {} vs oracle {}",
            r.body_a,
            r.body_b,
            got.distance,
            oracle.distance
        );
    }
}

/// Whether the pair has a body on or below the link `link` of the demo arm's chain.
fn hangs_below(scene: &Scene, pair: usize, below: &[&str]) -> bool {
    let p = &scene.pairs()[pair];
    [p.a, p.b].iter().any(|&b| matches!(b, BodyId::Link(i) if below.contains(&scene.links()[i].name.as_str())))
}

/// Item 1. Before: one transform of a link stamped 0.49 s ahead of the clock (within
/// max_future_stamp) made every later, correct transform of that link "out of order" until
/// the clock passed its stamp; the pairs kept the frozen pose, computed, exact, with a fresh
/// age. Now a stamp ahead of the clock is ordered as if stamped at the clock's time.
#[test]
fn bug_future_stamped_transform_froze_its_link_and_pairs_looked_fresh() {
    let scene = demo_scene();
    let n = scene.kinematics().unwrap().joint_names().len();
    let mut m = Monitor::new(scene.clone(), MonitorSettings { max_pose_age: 0.5, ..Default::default() });
    let t0 = 100 * S;
    let (stat, dyn0) = rsp_messages(&poses_at(&scene, &vec![0.3; n]), t0);
    m.apply_tf_at(&stat, true, t0);
    assert_eq!(m.apply_tf_at(&dyn0, false, t0).rejected_count, 0);
    // At t0 + 10 ms the wrist's transform arrives stamped 0.49 s ahead (the arm moved on).
    let (_, dyn1) = rsp_messages(&poses_at(&scene, &vec![0.6; n]), t0 + 490 * MS);
    let ahead = TFMessage { transforms: dyn1.transforms.into_iter().filter(|t| t.child_frame_id == "wrist").collect() };
    assert_eq!(ahead.transforms.len(), 1);
    assert_eq!(m.apply_tf_at(&ahead, false, t0 + 10 * MS).accepted, 1);
    // Then, 10 ms apart, correct transforms of other configurations, stamped by the clock
    // (the last two 5 ms before it: they took that long to arrive).
    for (k, q) in [0.1, -0.2, 0.45].into_iter().enumerate() {
        let now = t0 + (20 + 10 * k as i64) * MS;
        let poses = poses_at(&scene, &vec![q; n]);
        let (_, dynamic) = rsp_messages(&poses, if k == 0 { now } else { now - 5 * MS });
        let u = m.apply_tf_at(&dynamic, false, now);
        assert_eq!(u.rejected_count, 0, "at +{} ms: {:?}", 20 + 10 * k, u.rejected);
        let snap = m.evaluate(now);
        assert_matches_oracle(&scene, &snap, &poses, &format!("q = {q}"));
        assert_eq!(m.tf_buffer().out_of_order_count(), 0);
    }
}

/// Item 1, in `replay`: the same through a bag written by rosbags. The bag's /joint_states are
/// correct throughout, so the TF input must give the joint-state input's distances at every
/// update (before: the 9 updates after the post-dated tick used the frozen wrist, up to
/// centimetres off).
#[test]
fn bug_future_stamped_transform_froze_its_link_in_replay() {
    let scene = demo_scene();
    let bag = repo("tests/fixtures/bags/future_stamped_link");
    let (tf_report, by_tf) = run_replay(&scene, &bag, false);
    let (_, by_js) = run_replay(&scene, &bag, true);
    assert_eq!(by_tf.len(), by_js.len(), "{:?}", tf_report.warnings);
    assert_eq!(by_tf.len(), 41);
    let mut compared = 0;
    for ((t_tf, a), (t_js, b)) in by_tf.iter().zip(&by_js) {
        assert_eq!(t_tf, t_js);
        for (x, y) in a.pairs.iter().zip(&b.pairs) {
            let (dx, dy) = (x.result().unwrap().distance, y.result().unwrap().distance);
            assert!(
                (dx - dy).abs() <= 1e-9,
                "at {t_tf} ns {:?}/{:?}: TF {dx} vs joint states {dy}",
                x.body_a,
                x.body_b
            );
            compared += 1;
        }
    }
    assert!(compared > 1000, "{compared}");
    assert!(tf_report.summary.dropped.refused_transforms.is_empty(), "{:?}", tf_report.summary.dropped);
}

/// Item 2. Before: a translation of 1e308 (finite) was taken, and the pairs of the link came
/// out `inf` with status touching, or, both bodies displaced by 1e15, "overlapping" from
/// rounding. Now such a transform, joint position or composed pose is refused at the input
/// with the coordinate range named, and the pairs say their pose is superseded or missing.
#[test]
fn bug_huge_translation_gave_an_inf_distance_with_status_touching() {
    let scene = demo_scene();
    let n = scene.kinematics().unwrap().joint_names().len();
    let t0 = 100 * S;
    let poses = poses_at(&scene, &vec![0.2; n]);
    let (stat, dynamic) = rsp_messages(&poses, t0);
    for offset in [1e308, 1e15, -2e6] {
        let mut m = Monitor::new(scene.clone(), MonitorSettings::default());
        m.apply_tf_at(&stat, true, t0);
        m.apply_tf_at(&dynamic, false, t0);
        let mut moved = dynamic.clone();
        for t in moved.transforms.iter_mut() {
            t.header.stamp = Time::from_nanos(t0 + 10 * MS);
            if t.child_frame_id == "shoulder" {
                t.transform.translation.x += offset;
            }
        }
        let u = m.apply_tf_at(&moved, false, t0 + 10 * MS);
        // Squares that overflow are refused on arrival; a transform merely beyond the range is
        // held (it may lie above the common ancestor, never composed: a UTM map), and refused
        // where a body's pose would be composed of it.
        let held = offset.abs() <= MAX_HELD_TRANSLATION_M;
        if held {
            assert_eq!(u.rejected.len(), 0, "{offset}: {u:?}");
        } else {
            assert_eq!(u.rejected.len(), 1, "{offset}: {u:?}");
            assert!(
                matches!(&u.rejected[0], TfRejected::OutOfRange { child, .. } if child == "shoulder"),
                "{:?}",
                u.rejected
            );
            assert!(u.rejected[0].to_string().contains("coordinate range"), "{}", u.rejected[0]);
        }
        let snap = m.evaluate(t0 + 10 * MS);
        for r in &snap.pairs {
            if let Some(res) = r.result() {
                assert!(res.distance.is_finite(), "{offset}: {r:?}");
                assert!(
                    !hangs_below(
                        &scene,
                        r.pair,
                        &["shoulder", "upper_arm", "forearm", "wrist", "finger_left", "finger_right"]
                    ),
                    "{r:?}"
                );
            } else if held {
                assert!(
                    matches!(&r.outcome, PairOutcome::PoseMissing { reason, .. } if reason.to_string().contains("coordinate range") && reason.to_string().contains("shoulder")),
                    "{offset}: {r:?}"
                );
            } else {
                assert!(
                    matches!(&r.outcome, PairOutcome::PoseSuperseded { frame, .. } if frame == "shoulder"),
                    "{offset}: {r:?}"
                );
            }
        }
    }
    // A transform beyond the range above the common ancestor (an `earth -> map` at 6.4e6 m,
    // with the fixed frame the robot's root) is held, never composed, and costs no pair.
    let mut m = Monitor::new(scene.clone(), MonitorSettings::default());
    m.apply_tf_at(&stat, true, t0);
    m.apply_tf_at(&dynamic, false, t0);
    let root = scene.kinematics().unwrap().root_link().to_string();
    let mut above = TFMessage::default();
    let mut earth = dynamic.transforms[0].clone();
    earth.header.frame_id = "earth".into();
    earth.child_frame_id = "map".into();
    earth.transform.translation = Vector3 { x: 6.4e6, y: 0.0, z: 0.0 };
    earth.transform.rotation = Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 };
    let mut map_root = earth.clone();
    map_root.header.frame_id = "map".into();
    map_root.child_frame_id = root.clone();
    map_root.transform.translation = Vector3 { x: 1.0, y: 2.0, z: 0.0 };
    above.transforms = vec![earth, map_root];
    assert_eq!(m.apply_tf_at(&above, false, t0).rejected_count, 0);
    assert!(m.evaluate(t0).pairs.iter().all(|r| r.result().is_some()), "a far frame above the root cost a pair");
    // A chain of in-range transforms composing to a pose beyond the range: refused where the
    // body's pose is formed.
    let mut m = Monitor::new(scene.clone(), MonitorSettings::default());
    m.apply_tf_at(&stat, true, t0);
    let far = TFMessage {
        transforms: dynamic
            .transforms
            .iter()
            .map(|t| {
                let mut t = t.clone();
                t.transform.translation = Vector3 { x: 9e5, y: 0.0, z: 0.0 };
                t.transform.rotation = Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 };
                t
            })
            .collect(),
    };
    assert_eq!(m.apply_tf_at(&far, false, t0).rejected_count, 0);
    let snap = m.evaluate(t0);
    let beyond: Vec<_> = snap.pairs.iter().filter(|r| matches!(&r.outcome, PairOutcome::PoseMissing { reason, .. } if reason.to_string().contains("coordinate range"))).collect();
    assert!(!beyond.is_empty(), "{snap:?}");
    assert!(
        snap.pairs.iter().all(|r| r.result().is_none_or(|x| x.distance.is_finite() && x.distance < 1e7)),
        "{snap:?}"
    );

    // Joint positions: refused whole, the last good ones stay.
    let names = scene.kinematics().unwrap().joint_names().to_vec();
    let mut js = Monitor::new(
        scene.clone(),
        MonitorSettings { input: link_distance_monitor::pipeline::PoseInput::JointStates, ..Default::default() },
    );
    let msg = |v: f64| JointState {
        header: Header { stamp: Time::from_nanos(t0), frame_id: String::new() },
        name: names.clone(),
        position: vec![v; names.len()],
        ..Default::default()
    };
    js.apply_joint_state(&msg(0.2)).unwrap();
    let good = js.evaluate(t0);
    for v in [1e308, 1e15] {
        let e = js.apply_joint_state(&msg(v)).unwrap_err();
        assert!(matches!(e, JointStateError::OutOfRange { .. }), "{e:?}");
        assert!(e.to_string().contains("coordinate range"), "{e}");
    }
    let after = js.evaluate(t0);
    for (g, a) in good.pairs.iter().zip(&after.pairs) {
        assert_eq!(g.result().unwrap().distance, a.result().unwrap().distance);
    }
    // Review finding: angles are not lengths, and names that are not the robot's are ignored
    // before any value is judged. A continuous joint at 2e6 rad (a wheel after a day) and
    // another robot's joint at 1e308 leave the message accepted.
    let k = scene.kinematics().unwrap();
    let continuous = names
        .iter()
        .position(|n| matches!(k.joint(n), Some((JointKind::Continuous, _))))
        .expect("the demo arm has a continuous joint");
    let mut m = msg(0.2);
    m.position[continuous] = 2e6;
    m.name.push("other_robot_joint".into());
    m.position.push(1e308);
    assert_eq!(js.apply_joint_state(&m).unwrap(), 1, "one name ignored");
    assert!(js.evaluate(t0).pairs.iter().all(|p| p.result().is_some()));
}

/// Item 3. Before: /tf stamped 0 (unset) or negative was taken silently and its pairs went
/// stale at once (age = the whole epoch), so a replay lost those updates without a word. Now
/// a /tf transform or joint-state message without a time is refused with the reason and
/// counted; /tf_static, whose stamps do not count, may carry 0 (robot_state_publisher's does).
#[test]
fn bug_messages_stamped_zero_or_negative_silently_produced_no_update() {
    let scene = demo_scene();
    let n = scene.kinematics().unwrap().joint_names().len();
    let poses = poses_at(&scene, &vec![0.2; n]);
    for stamp in [0, -S] {
        let (stat, dynamic) = rsp_messages(&poses, stamp);
        let mut m = Monitor::new(scene.clone(), MonitorSettings::default());
        let u = m.apply_tf_at(&stat, true, 10 * S);
        assert_eq!((u.accepted, u.rejected.len()), (stat.transforms.len(), 0), "static at {stamp}: {u:?}");
        let u = m.apply_tf_at(&dynamic, false, 10 * S);
        assert_eq!(u.rejected.len(), dynamic.transforms.len(), "{stamp}: {u:?}");
        for r in &u.rejected {
            assert!(matches!(r, TfRejected::Undated { stamp_ns, .. } if *stamp_ns == stamp), "{r:?}");
            assert!(r.to_string().contains("/tf_static"), "says where such a transform belongs: {r}");
        }
        assert_eq!(m.tf_buffer().refused_counts().get("undated").copied(), Some(dynamic.transforms.len() as u64));
        let js = JointState {
            header: Header { stamp: Time::from_nanos(stamp), frame_id: String::new() },
            name: scene.kinematics().unwrap().joint_names().to_vec(),
            position: vec![0.2; n],
            ..Default::default()
        };
        assert_eq!(m.apply_joint_state(&js), Err(JointStateError::Undated { stamp_ns: stamp }));
    }
}

/// Item 3, in `replay`: every undated message is counted in the summary and warned about, and
/// each tick still gives an update (the refused ones say the poses are superseded).
#[test]
fn bug_messages_stamped_zero_silently_produced_no_update_in_replay() {
    let scene = demo_scene();
    let bag = repo("tests/fixtures/bags/zero_stamps");
    let facts: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(bag.join("fixture.json")).unwrap()).unwrap();
    let undated = facts["undated_ticks"].as_array().unwrap().len() as u64;
    let movable = facts["movable_joints"].as_array().unwrap().len() as u64;
    assert!(undated >= 5);
    let (report, updates) = run_replay(&scene, &bag, false);
    assert_eq!(
        report.summary.dropped.refused_transforms.get("undated").copied(),
        Some(undated * movable),
        "{:?}",
        report.summary.dropped
    );
    assert!(report.warnings.iter().any(|w| w.contains("stamped 0 ns")), "{:?}", report.warnings);
    assert!(
        report.summary.to_text(5).contains(&format!("{} transforms refused (undated)", undated * movable)),
        "{}",
        report.summary.to_text(5)
    );
    // Tick 0's transforms are refused with nothing held to supersede: no update for it (they
    // are counted above). Every other tick is an update; the undated ones say which pose is
    // superseded instead of a distance from it.
    assert_eq!(updates.len(), 40, "one update per tick but the first");
    let superseded = updates
        .iter()
        .filter(|(_, s)| s.pairs.iter().any(|r| matches!(r.outcome, PairOutcome::PoseSuperseded { .. })))
        .count();
    assert_eq!(superseded as u64, undated - 1, "{:?}", report.summary.dropped);

    let (report, _) = run_replay(&scene, &bag, true);
    assert_eq!(report.summary.dropped.refused_joint_states, undated, "{:?}", report.summary.dropped);
    assert!(
        report.warnings.iter().any(|w| w.contains("joint_states: the message is stamped")),
        "{:?}",
        report.warnings
    );
}

/// Item 10. Before: every frame name ever received was kept (60 000 names: +66 MB), however
/// long (1-8 MB names), whether or not the scene needed it. Now the frames the scene needs and
/// their ancestors are kept (an ancestor latched on /tf_static before its child arrives too),
/// at most MAX_SPARE_TF_FRAMES others, names up to MAX_FRAME_ID_BYTES; the rest is counted.
#[test]
fn bug_tf_buffer_kept_every_frame_name_forever() {
    let scene = demo_scene();
    let n = scene.kinematics().unwrap().joint_names().len();
    let t0 = 100 * S;
    let poses = poses_at(&scene, &vec![0.2; n]);
    let (stat, dynamic) = rsp_messages(&poses, t0);
    // Fixed frame "map": map -> odom arrives on /tf_static first, odom -> base_link later.
    let mut m = Monitor::new(scene.clone(), MonitorSettings { fixed_frame: Some("map".into()), ..Default::default() });
    let id = Isometry3::translation(1.0, 2.0, 0.0);
    let ancestors = TFMessage {
        transforms: vec![
            transform("earth", "map", &id, 0),
            transform("map", "odom", &id, 0),
            transform("map", "other_robot", &id, 0),
        ],
    };
    m.apply_tf_at(&ancestors, true, t0);
    m.apply_tf_at(&stat, true, t0);
    // 60 000 names nobody needs, in messages of 10 000 transforms, plus 1 MB names.
    let spare_before = m.tf_buffer().spare_frame_count();
    assert!(spare_before >= 2, "map -> odom and map -> other_robot are not needed yet");
    let mut refused_junk = 0;
    for k in 0..6 {
        let junk = TFMessage {
            transforms: (0..10_000).map(|i| transform("odom", &format!("junk_{k}_{i}"), &id, t0)).collect(),
        };
        let u = m.apply_tf_at(&junk, false, t0);
        refused_junk += u.rejected_count;
        assert!(u.rejected.len() <= 16, "refusals listed one by one stay few: {}", u.rejected.len());
    }
    let long = "x".repeat(1 << 20);
    let u = m.apply_tf_at(
        &TFMessage { transforms: vec![transform("odom", &long, &id, t0), transform(&long, "odom", &id, t0)] },
        false,
        t0,
    );
    assert_eq!(u.rejected_count, 2);
    assert!(
        u.rejected.iter().all(|r| matches!(r, TfRejected::FrameIdTooLong { .. }) && r.to_string().len() < 400),
        "{:?}",
        u.rejected.iter().map(|r| r.to_string().len()).collect::<Vec<_>>()
    );
    // The robot's own transforms arrive only now.
    let base = TFMessage { transforms: vec![transform("odom", "base_link", &id, t0)] };
    assert_eq!(m.apply_tf_at(&base, false, t0).rejected_count, 0);
    assert_eq!(m.apply_tf_at(&dynamic, false, t0).rejected_count, 0);
    let held = m.tf_buffer().frames().count();
    assert!(held <= MAX_SPARE_TF_FRAMES + 20, "{held} frames held");
    assert!(m.tf_buffer().frames().all(|f| f.len() <= MAX_FRAME_ID_BYTES));
    assert_eq!(
        refused_junk,
        60_000 - (MAX_SPARE_TF_FRAMES - spare_before),
        "every junk frame beyond the spare room refused"
    );
    assert_eq!(m.tf_buffer().refused_counts().get("not_needed").copied(), Some(refused_junk as u64));
    // map -> odom, latched before anything proved it needed, is still there: the poses resolve.
    // (Distances do not depend on the frame they are expressed in.)
    let snap = m.evaluate(t0);
    assert_matches_oracle(&scene, &snap, &poses, "in map");
    let p = m.tf_buffer().lookup("base_link").unwrap();
    assert!((p.pose.translation.vector - nalgebra::Vector3::new(2.0, 4.0, 0.0)).norm() < 1e-12, "{p:?}");
}

/// Item 11. Before: a TF chain of N frames cost O(N^2) (each insert walked the whole chain
/// above it to refuse loops; N = 1e4: 3.1 s, 3e4: 21 s). Now a transform that keeps its
/// parent, or whose child has no children, needs no walk. Work is counted, not timed.
#[test]
fn bug_tf_chain_of_n_frames_took_quadratic_work() {
    let chain = |n: usize, ns: i64| TFMessage {
        transforms: (0..n)
            .map(|i| transform(&format!("f{i}"), &format!("f{}", i + 1), &Isometry3::translation(1e-3, 0.0, 0.0), ns))
            .collect(),
    };
    let work_for = |n: usize, top_down: bool| {
        let mut b = TfBuffer::for_frames("f0", [format!("f{n}")]);
        let mut msg = chain(n, S);
        if !top_down {
            msg.transforms.reverse();
        }
        let u = b.apply_at(&msg, false, Some(S));
        assert_eq!(u.rejected_count, 0, "{:?}", u.rejected);
        // The steady state: the same chain again, newer.
        let u = b.apply_at(&chain(n, 2 * S), false, Some(2 * S));
        assert_eq!(u.rejected_count, 0);
        let p = b.lookup(&format!("f{n}")).unwrap();
        assert!((p.pose.translation.x - n as f64 * 1e-3).abs() < 1e-9);
        b.work()
    };
    for top_down in [true, false] {
        let (small, large) = (work_for(2_000, top_down), work_for(16_000, top_down));
        // Linear: 8x the frames, about 8x the work (quadratic would be 64x).
        assert!(large <= 10 * small, "top_down {top_down}: {small} steps for 2 000 frames, {large} for 16 000");
        assert!(large <= 10 * 16_000, "top_down {top_down}: {large} steps for 16 000 frames");
    }
}

#[derive(Default)]
struct Capture(Vec<(i64, Snapshot)>);
impl ReplayObserver for Capture {
    fn update(&mut self, s: &Snapshot, t: i64) {
        self.0.push((t, s.clone()));
    }
}

fn run_replay(
    scene: &Arc<Scene>,
    bag: &Path,
    joint_states: bool,
) -> (link_distance_monitor::replay::run::ReplayReport, Vec<(i64, Snapshot)>) {
    let opts = ReplayOptions {
        bag: bag.to_path_buf(),
        out: None,
        tf_topic: "/tf".into(),
        tf_static_topic: "/tf_static".into(),
        joint_states_topic: joint_states.then(|| "/joint_states".to_string()),
        distances_topic: "/link_distance_monitor/distances".into(),
        markers_topic: None,
        marker_max_distance: 0.3,
        threshold: 0.01,
        settings: MonitorSettings::default(),
    };
    let mut cap = Capture::default();
    let report = replay(scene.clone(), &opts, &mut cap).unwrap_or_else(|e| panic!("replay of {}: {e}", bag.display()));
    (report, cap.0)
}
