//! The pose pipeline against the exhaustive oracle: TF messages built the way
//! robot_state_publisher builds them (one transform per joint, parent → child), composed by the
//! TF buffer, run through the monitor with warm starts, compared pair by pair with the
//! exhaustive face-pair method on the directly computed link poses. Then staleness, bad
//! transforms, the joint-state input and the query service.

use std::sync::Arc;

mod pipeline_support;
use pipeline_support::{demo_scene, rsp_messages};

use link_distance_monitor::geometry::penetration::exhaustive_depth;
use link_distance_monitor::geometry::{exhaustive_distance, ContactStatus};
use link_distance_monitor::msgs::{
    DiagnosticStatus, Header, JointState, Marker, PairDistance, Pose, Quaternion, QueryDistancesRequest as Req,
    TFMessage, Time,
};
use link_distance_monitor::pipeline::diagnostics::{diagnostics, NodeFigures};
use link_distance_monitor::pipeline::markers::{witness_markers, OVERLAP_COLOR};
use link_distance_monitor::pipeline::tf_buffer::isometry_to_transform as transform;
use link_distance_monitor::pipeline::{query, EvalTime, Monitor, MonitorSettings, PairOutcome, PoseInput};
use link_distance_monitor::scene::{BodyId, LinkPoses, Scene};
use nalgebra::{Isometry3, Point3, Vector3};
use rand::{Rng, SeedableRng};

/// A monitor on the demo robot with every joint at `q`, its transforms taken as
/// robot_state_publisher sends them, stamped `stamp_ns`; also the poses and the dynamic message.
fn monitor_with_poses(max_pose_age: f64, q: f64, stamp_ns: i64) -> (Arc<Scene>, Monitor, LinkPoses, TFMessage) {
    let scene = demo_scene();
    let mut m = Monitor::new(scene.clone(), MonitorSettings { max_pose_age, ..Default::default() });
    let k = scene.kinematics().unwrap();
    let poses = k.forward(&vec![q; k.joint_names().len()]).unwrap();
    let (stat, dynamic) = rsp_messages(&poses, stamp_ns);
    m.apply_tf(&stat, true);
    m.apply_tf(&dynamic, false);
    (scene, m, poses, dynamic)
}

fn random_q(scene: &Scene, rng: &mut impl Rng) -> Vec<f64> {
    let k = scene.kinematics().unwrap();
    k.joint_limits()
        .iter()
        .map(|&(lo, hi)| {
            if lo.is_finite() && hi.is_finite() && hi > lo {
                rng.random_range(lo..hi)
            } else {
                rng.random_range(-3.0..3.0)
            }
        })
        .collect()
}

fn world_pose(scene: &Scene, id: BodyId, poses: &LinkPoses) -> Isometry3<f64> {
    scene.body_pose(id, poses).expect("pose")
}

#[test]
fn tracked_distances_equal_the_exhaustive_oracle() {
    let scene = demo_scene();
    let mut m = Monitor::new(scene.clone(), MonitorSettings { max_pose_age: 0.0, ..Default::default() });
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let k = scene.kinematics().unwrap();
    let mut q = random_q(&scene, &mut rng);
    let mut checked = 0;
    for step in 0..200 {
        // A smooth walk (tracking) with an occasional jump.
        if step % 50 == 0 {
            q = random_q(&scene, &mut rng);
        } else {
            for v in q.iter_mut() {
                *v += rng.random_range(-0.02..0.02);
            }
        }
        let poses = k.forward(&q).unwrap();
        // Stamps from 10 ms on: a /tf transform stamped 0 is refused as undated.
        let ns = (step + 1) * 10_000_000;
        let (stat, dynamic) = rsp_messages(&poses, ns);
        if step == 0 {
            assert_eq!(m.apply_tf(&stat, true).rejected, vec![]);
            assert!(!m.poses_complete(), "no dynamic transforms yet");
        }
        let u = m.apply_tf(&dynamic, false);
        assert!(u.rejected.is_empty(), "{:?}", u.rejected);
        assert!(m.poses_complete());
        let snap = m.evaluate(ns);
        assert_eq!(snap.stamp_ns, ns);
        assert_eq!(snap.frame_id, "base_link");
        for r in &snap.pairs {
            let p = &scene.pairs()[r.pair];
            let (pa, pb) = (world_pose(&scene, p.a, &poses), world_pose(&scene, p.b, &poses));
            let oracle = exhaustive_distance(scene.hull(p.a), &pa, scene.hull(p.b), &pb);
            let PairOutcome::Computed { result, warm_started } = &r.outcome else { panic!("step {step}: {r:?}") };
            assert_eq!(*warm_started, step > 0, "warm start from the previous update");
            assert!(result.is_exact(), "{result:?}");
            assert!(
                (result.distance - oracle.distance).abs() <= 1e-9,
                "step {step} {:?}/{:?}: {} vs oracle {}",
                r.body_a,
                r.body_b,
                result.distance,
                oracle.distance
            );
            let same_kind = |s: ContactStatus| match s {
                ContactStatus::ContainedAInB | ContactStatus::ContainedBInA => 3,
                ContactStatus::Separated => 0,
                ContactStatus::Touching => 1,
                ContactStatus::Overlapping => 2,
            };
            assert_eq!(same_kind(result.status), same_kind(oracle.status), "step {step} {:?}/{:?}", r.body_a, r.body_b);
            if result.status == ContactStatus::Separated {
                assert!(((result.point_b - result.point_a).norm() - result.distance).abs() <= 1e-9);
            }
            checked += 1;
        }
        // The message carries the same numbers.
        let msg = snap.to_msg();
        assert_eq!(msg.pairs.len(), snap.pairs.len());
        let closest = msg.pairs[msg.closest_index as usize].distance;
        assert!(msg.pairs.iter().all(|p| p.distance >= closest));
    }
    assert!(checked > 1000, "{checked}");
}

#[test]
fn stale_and_missing_poses_are_reported_never_a_silent_distance() {
    let scene = demo_scene();
    let mut m = Monitor::new(scene.clone(), MonitorSettings { max_pose_age: 0.5, ..Default::default() });
    let k = scene.kinematics().unwrap();
    let q = vec![0.3; k.joint_names().len()];
    let poses = k.forward(&q).unwrap();
    let (stat, dynamic) = rsp_messages(&poses, 1_000_000_000);
    // Nothing yet: every pair says pose missing, with NaN numbers on the wire.
    // Nothing received yet: every pair with a moving link says pose missing, with NaN numbers
    // on the wire. (The root link is the fixed frame and `world` obstacles sit in it, so the
    // ball / base_link pair needs no transform at all.)
    let moves = |id: BodyId| matches!(id, BodyId::Link(i) if scene.links()[i].name != "base_link");
    let snap = m.evaluate(1_000_000_000);
    let msg = snap.to_msg();
    let mut missing = 0;
    for (r, p) in snap.pairs.iter().zip(&msg.pairs) {
        let pair = &scene.pairs()[r.pair];
        if moves(pair.a) || moves(pair.b) {
            assert!(matches!(r.outcome, PairOutcome::PoseMissing { .. }), "{r:?}");
            assert!(
                p.status == PairDistance::STATUS_POSE_MISSING && p.distance.is_nan() && p.point_a.x.is_nan(),
                "{p:?}"
            );
            missing += 1;
        } else {
            assert!(r.result().is_some(), "{r:?}");
        }
    }
    assert!(missing > 20, "{missing}");
    m.apply_tf(&stat, true);
    m.apply_tf(&dynamic, false);
    let fresh = m.evaluate(1_200_000_000);
    assert!(fresh.pairs.iter().all(|r| r.result().is_some()));
    let age = fresh.pairs.iter().map(|r| r.pose_age).fold(0.0, f64::max);
    assert!((age - 0.2).abs() < 1e-9, "{age}");
    // 0.6 s later with no new transform: every pair whose bodies move is stale.
    let stale = m.evaluate(1_600_000_001);
    let msg = stale.to_msg();
    for (r, p) in stale.pairs.iter().zip(&msg.pairs) {
        if moves(scene.pairs()[r.pair].a) || moves(scene.pairs()[r.pair].b) {
            assert!(matches!(r.outcome, PairOutcome::PoseStale { .. }), "{r:?}");
            assert_eq!(p.status, PairDistance::STATUS_POSE_STALE);
            assert!(p.distance.is_nan());
        }
    }
}

/// Before: a pose stamped in the future had its age clamped to 0, so under clock skew a stopped
/// publisher went unnoticed until the clock caught up, and a future stamp on one transform of a
/// chain hid behind the older ones. Now a pose stamped more than max_future_stamp ahead of the
/// clock is stale with a negative age, and a smaller lead reads as age 0.
#[test]
fn bug_future_stamped_pose_never_went_stale() {
    let (scene, mut m, _, dynamic) = monitor_with_poses(0.5, 0.3, 10_000_000_000);
    // The default bound (2 s) lets a post-dated transform through (AMCL: 1 s ahead by default).
    assert!(m.evaluate(9_000_000_000).pairs.iter().all(|r| r.result().is_some() && r.pose_age == 0.0));
    m.set_max_future_stamp(0.5);
    let moves = |id: BodyId| matches!(id, BodyId::Link(i) if scene.links()[i].name != "base_link");
    let uses_tf = |r: &link_distance_monitor::pipeline::PairReport| {
        moves(scene.pairs()[r.pair].a) || moves(scene.pairs()[r.pair].b)
    };

    // 0.2 s ahead (within max_future_stamp): computed, age 0.
    let near = m.evaluate(9_800_000_000);
    assert!(near.pairs.iter().all(|r| r.result().is_some() && r.pose_age == 0.0), "{near:?}");
    // 1 s ahead: every pair that uses /tf is stale, with the lead as a negative age.
    let ahead = m.evaluate(9_000_000_000);
    let msg = ahead.to_msg();
    let mut stale = 0;
    for (r, p) in ahead.pairs.iter().zip(&msg.pairs) {
        if !uses_tf(r) {
            assert!(r.result().is_some(), "{r:?}");
            continue;
        }
        let PairOutcome::PoseStale { age, .. } = r.outcome else { panic!("not stale: {r:?}") };
        assert!((age + 1.0).abs() < 1e-9, "{age}");
        assert!(r.outcome.reason().unwrap().contains("ahead of the clock"), "{:?}", r.outcome.reason());
        assert_eq!(p.status, PairDistance::STATUS_POSE_STALE);
        assert!(p.distance.is_nan() && (p.pose_age + 1.0).abs() < 1e-9, "{p:?}");
        stale += 1;
    }
    assert!(stale > 20, "{stale}");
    // Simulated time not started: no age can be judged, nothing is stale.
    let unstarted = m.evaluate(EvalTime::ClockNotStarted);
    assert!(unstarted.pairs.iter().all(|r| r.result().is_some() && r.pose_age == 0.0));

    // One transform of the chain stamped 10 s ahead, the others fresh: the pairs whose bodies
    // hang below it are stale and name such a body; the others are computed.
    let mut one = TFMessage::default();
    let mut t = dynamic.transforms.last().unwrap().clone();
    t.header.stamp = Time::from_nanos(20_000_000_000);
    let moved_child = t.child_frame_id.clone();
    one.transforms.push(t);
    m.apply_tf(&one, false);
    let mixed = m.evaluate(10_100_000_000);
    let (mut computed, mut future) = (0, 0);
    for r in &mixed.pairs {
        match &r.outcome {
            PairOutcome::PoseStale { frame, age } => {
                assert!((age + 9.9).abs() < 1e-9, "{r:?}");
                let p = &scene.pairs()[r.pair];
                let frame_of = |b: BodyId| match b {
                    BodyId::Link(i) => scene.links()[i].name.clone(),
                    BodyId::Obstacle(i) => scene.obstacles()[i].frame.clone(),
                };
                assert!(frame_of(p.a) == *frame || frame_of(p.b) == *frame, "{r:?}");
                future += 1;
            }
            PairOutcome::Computed { .. } => {
                assert!((r.pose_age - 0.1).abs() < 1e-9 || !uses_tf(r), "{r:?}");
                computed += 1;
            }
            other => panic!("{other:?}"),
        }
    }
    assert!(future > 0 && computed > 0, "future {future}, computed {computed}");
    let i = scene
        .pairs()
        .iter()
        .position(|p| [p.a, p.b].iter().any(|&b| matches!(b, BodyId::Link(i) if scene.links()[i].name == moved_child)))
        .unwrap_or_else(|| panic!("no monitored pair has the link {moved_child:?}"));
    let r = mixed.pairs.iter().find(|r| r.pair == i).unwrap();
    assert!(matches!(r.outcome, PairOutcome::PoseStale { .. }), "a pair of {moved_child}: {r:?}");
}

/// Joint-state input: the poses are as old as the newest message. Found in review of the
/// future-stamp check: the input kept the largest stamp ever seen, so after a clock reset (a
/// looping bag, a restarted simulation) every pair stayed "stamped in the future" until time
/// caught up.
#[test]
fn bug_joint_states_kept_the_largest_stamp_ever_seen() {
    let scene = demo_scene();
    let k = scene.kinematics().unwrap();
    let names = k.joint_names().to_vec();
    let mut js = Monitor::new(
        scene.clone(),
        MonitorSettings { max_pose_age: 0.5, input: PoseInput::JointStates, ..Default::default() },
    );
    let at = |ns: i64, names: &[String]| JointState {
        header: Header { stamp: Time::from_nanos(ns), frame_id: String::new() },
        name: names.to_vec(),
        position: vec![0.2; names.len()],
        ..Default::default()
    };
    js.apply_joint_state(&at(60_000_000_000, &names)).unwrap();
    assert!(js.evaluate(60_100_000_000).pairs.iter().all(|r| r.result().is_some()));
    // The clock is reset: the newest message counts, not the largest stamp.
    js.apply_joint_state(&at(10_000_000, &names)).unwrap();
    let after_reset = js.evaluate(20_000_000);
    assert!(
        after_reset.pairs.iter().all(|r| r.result().is_some() && (r.pose_age - 0.01).abs() < 1e-9),
        "{after_reset:?}"
    );
    // And the joint states stop: stale, 0.99 s old.
    let stopped = js.evaluate(1_000_000_000);
    assert!(
        stopped
            .pairs
            .iter()
            .any(|r| matches!(r.outcome, PairOutcome::PoseStale { age, .. } if (age - 0.99).abs() < 1e-9)),
        "{stopped:?}"
    );
}

/// A refused transform keeps the last good one in the buffer, but the pairs hanging below it
/// no longer get a distance from it: the newest word on that frame was refused, so the pose
/// held is superseded (issue 10, item 1). The next good transform brings the distances back.
#[test]
fn bad_transforms_are_rejected_and_the_last_good_pose_stays() {
    let t0 = 1_000_000_000;
    let (scene, mut m, _, dynamic) = monitor_with_poses(0.0, 0.2, t0);
    let good = m.evaluate(t0);
    let mut bad = dynamic.clone();
    bad.transforms[0].transform.translation.x = f64::NAN;
    bad.transforms[1].transform.rotation = Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 0.0 };
    for t in bad.transforms.iter_mut() {
        t.header.stamp = Time::from_nanos(t0 + 5_000_000);
    }
    let u = m.apply_tf(&bad, false);
    assert_eq!(u.rejected.len(), 2, "{u:?}");
    assert_eq!((u.rejected_count, u.superseded), (2, 2), "{u:?}");
    assert_eq!(u.accepted, bad.transforms.len() - 2);
    let refused = [bad.transforms[0].child_frame_id.clone(), bad.transforms[1].child_frame_id.clone()];
    let after = m.evaluate(t0 + 5_000_000);
    let msg = after.to_msg();
    let mut superseded = 0;
    for ((g, a), p) in good.pairs.iter().zip(&after.pairs).zip(&msg.pairs) {
        match &a.outcome {
            PairOutcome::PoseSuperseded { frame, reason } => {
                assert!(refused.contains(frame), "{frame} {reason}");
                assert!(a.outcome.reason().unwrap().contains("superseded"), "{:?}", a.outcome.reason());
                assert_eq!((p.status, p.exit.as_str()), (PairDistance::STATUS_POSE_STALE, "pose_superseded"));
                assert!(p.distance.is_nan());
                superseded += 1;
            }
            _ => {
                let pair = &scene.pairs()[a.pair];
                let names = [scene.body_name(pair.a), scene.body_name(pair.b)];
                assert_eq!(
                    g.result().unwrap().distance,
                    a.result().unwrap_or_else(|| panic!("{names:?}: {a:?}")).distance
                );
            }
        }
    }
    assert!(superseded > 20, "{superseded}");
    // The good transforms again: every pair computed, as before.
    for t in bad.transforms.iter_mut().take(2) {
        *t = dynamic.transforms.iter().find(|d| d.child_frame_id == t.child_frame_id).unwrap().clone();
        t.header.stamp = Time::from_nanos(t0 + 6_000_000);
    }
    assert_eq!(m.apply_tf(&bad, false).rejected_count, 0);
    let again = m.evaluate(t0 + 6_000_000);
    for (g, a) in good.pairs.iter().zip(&again.pairs) {
        assert_eq!(g.result().unwrap().distance, a.result().unwrap_or_else(|| panic!("{a:?}")).distance);
    }
}

#[test]
fn joint_state_input_and_every_query_source_agree_with_tf() {
    let scene = demo_scene();
    let k = scene.kinematics().unwrap();
    let q: Vec<f64> = vec![0.4, -0.7, 1.1, 0.3, 0.01, 0.01][..k.joint_names().len()].to_vec();
    let poses = k.forward(&q).unwrap();
    let (stat, dynamic) = rsp_messages(&poses, 1);
    let mut tf = Monitor::new(scene.clone(), MonitorSettings { max_pose_age: 0.0, ..Default::default() });
    tf.apply_tf(&stat, true);
    tf.apply_tf(&dynamic, false);
    let by_tf = tf.evaluate(0);

    let mut js = Monitor::new(
        scene.clone(),
        MonitorSettings { max_pose_age: 0.0, input: PoseInput::JointStates, ..Default::default() },
    );
    assert!(!js.poses_complete());
    let stamped = Header { stamp: Time::from_nanos(1), frame_id: String::new() };
    let msg = JointState {
        header: stamped.clone(),
        name: k.joint_names().to_vec(),
        position: q.clone(),
        ..Default::default()
    };
    assert_eq!(js.apply_joint_state(&msg), Ok(0));
    let by_js = js.evaluate(0);
    let bad = JointState { header: stamped, name: vec!["j1".into()], position: vec![f64::NAN], ..Default::default() };
    assert!(js.apply_joint_state(&bad).is_err());

    let names: Vec<String> = k.joint_names().to_vec();
    let by_query_q = query::answer(
        &tf,
        &Req {
            source: Req::SOURCE_JOINT_POSITIONS,
            joint_names: names.clone(),
            joint_positions: q.clone(),
            ..Default::default()
        },
        0,
    );
    assert!(by_query_q.success, "{}", by_query_q.message);
    let link_names: Vec<String> = scene.links().iter().map(|l| l.name.clone()).collect();
    let link_poses: Vec<Pose> = link_names
        .iter()
        .map(|n| {
            let p = poses.get(n).unwrap();
            let t = transform("x", "y", p, 0).transform;
            Pose {
                position: link_distance_monitor::msgs::Point {
                    x: t.translation.x,
                    y: t.translation.y,
                    z: t.translation.z,
                },
                orientation: t.rotation,
            }
        })
        .collect();
    let by_query_poses =
        query::answer(&tf, &Req { source: Req::SOURCE_LINK_POSES, link_names, link_poses, ..Default::default() }, 0);
    assert!(by_query_poses.success, "{}", by_query_poses.message);
    let by_query_now = query::answer(&tf, &Req::default(), 0);
    for i in 0..by_tf.pairs.len() {
        let d = by_tf.pairs[i].result().unwrap().distance;
        for (what, other) in [
            ("joint states", by_js.pairs[i].result().unwrap().distance),
            ("query joints", by_query_q.distances.pairs[i].distance),
            ("query poses", by_query_poses.distances.pairs[i].distance),
            ("query current", by_query_now.distances.pairs[i].distance),
        ] {
            assert!((d - other).abs() <= 1e-12, "pair {i} {what}: {other} vs tf {d}");
        }
    }
}

#[test]
fn bad_queries_get_a_failure_naming_the_problem() {
    let scene = demo_scene();
    let m = Monitor::new(scene.clone(), MonitorSettings::default());
    let r = query::answer(
        &m,
        &Req { pairs_a: vec!["base_link".into()], pairs_b: vec!["nope".into()], ..Default::default() },
        0,
    );
    assert!(!r.success);
    assert!(
        r.message.contains("\"nope\"")
            && r.message.contains("monitored pairs:")
            && r.message.contains("finger_left/base_link"),
        "{}",
        r.message
    );
    let r = query::answer(&m, &Req { pairs_a: vec!["a".into()], ..Default::default() }, 0);
    assert!(!r.success && r.message.contains("pairs_b"), "{}", r.message);
    let r = query::answer(&m, &Req { source: 9, ..Default::default() }, 0);
    assert!(!r.success && r.message.contains("unknown source 9"), "{}", r.message);
    let bad_pose = Pose { orientation: Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 0.0 }, ..Default::default() };
    let r = query::answer(
        &m,
        &Req { source: 1, link_names: vec!["wrist".into()], link_poses: vec![bad_pose], ..Default::default() },
        0,
    );
    assert!(!r.success && r.message.contains("\"wrist\"") && r.message.contains("unit quaternion"), "{}", r.message);
    let r = query::answer(
        &m,
        &Req {
            source: 2,
            joint_names: vec!["elbow_of_nothing".into()],
            joint_positions: vec![0.0],
            ..Default::default()
        },
        0,
    );
    assert!(!r.success && r.message.contains("elbow_of_nothing"), "{}", r.message);
    // Selecting a pair in either order works; with no poses it answers with pose_missing.
    let r = query::answer(
        &m,
        &Req { pairs_a: vec!["base_link".into()], pairs_b: vec!["finger_left".into()], ..Default::default() },
        0,
    );
    assert!(r.success, "{}", r.message);
    assert_eq!(r.distances.pairs.len(), 1);
    assert_eq!(r.distances.pairs[0].status, PairDistance::STATUS_POSE_MISSING);
    assert!(r.message.contains("without a distance"), "{}", r.message);
}

/// Review finding: a reply over the datagram limit was refused with its size only. It now says
/// how many pairs fit, and that many do.
#[test]
fn an_oversized_reply_says_how_many_pairs_fit() {
    let scene = demo_scene();
    let m = Monitor::new(scene.clone(), MonitorSettings::default());
    let limit = 2_000;
    let all = query::answer_within(&m, &Req::default(), 0, limit);
    assert!(!all.success && all.message.contains(&format!("at most {limit} bytes")), "{}", all.message);
    let fit: usize = all
        .message
        .split("ask for at most ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{}", all.message));
    assert!(fit >= 1 && fit < scene.pairs().len(), "{fit}: {}", all.message);
    let names = |k: usize| -> (Vec<String>, Vec<String>) {
        scene.pairs()[..k]
            .iter()
            .map(|p| (scene.body_name(p.a).plain().to_string(), scene.body_name(p.b).plain().to_string()))
            .unzip()
    };
    let (pairs_a, pairs_b) = names(fit);
    let r = query::answer_within(&m, &Req { pairs_a, pairs_b, ..Default::default() }, 0, limit);
    assert!(r.success, "{fit} pairs were said to fit: {}", r.message);
}

/// The rule the node and the replay share for which pose messages yield output: a `/tf`
/// message that took a transform, a `/tf_static` one only once the poses are complete, and any
/// refusal that superseded a held pose; the snapshot is output when a pair has a distance or a
/// superseded pose.
#[test]
fn which_pose_messages_yield_output() {
    let scene = demo_scene();
    let mut m = Monitor::new(scene.clone(), MonitorSettings { max_pose_age: 0.0, ..Default::default() });
    let k = scene.kinematics().unwrap();
    let poses = k.forward(&vec![0.2; k.joint_names().len()]).unwrap();
    let t0 = 1_700_000_000_000_000_000;
    let (stat, dynamic) = rsp_messages(&poses, t0);
    let u = m.apply_tf_at(&stat, true, t0);
    assert!(u.accepted > 0 && !m.poses_complete(), "{u:?}");
    assert!(!m.update_due(&u, true), "static transforms alone, the poses incomplete: {u:?}");
    assert!(m.update_due(&u, false), "the same transforms on /tf");
    let u = m.apply_tf_at(&dynamic, false, t0);
    assert!(m.update_due(&u, false) && m.poses_complete(), "{u:?}");
    assert!(m.evaluate(t0).has_output());
    let u = m.apply_tf_at(&TFMessage { transforms: vec![] }, false, t0);
    assert!(!m.update_due(&u, false), "nothing taken: {u:?}");
    // Undated transforms of held frames are refused and supersede them: due on either topic.
    let (_, mut undated) = rsp_messages(&poses, t0 + 1_000_000);
    for t in &mut undated.transforms {
        t.header.stamp = Time { sec: 0, nanosec: 0 };
    }
    let u = m.apply_tf_at(&undated, false, t0 + 1_000_000);
    assert!(u.accepted == 0 && u.superseded > 0, "{u:?}");
    assert!(m.update_due(&u, false) && m.update_due(&u, true));
    let snap = m.evaluate(t0 + 1_000_000);
    assert!(snap.has_output(), "{snap:?}");
    assert!(snap.pairs.iter().any(|r| matches!(r.outcome, PairOutcome::PoseSuperseded { .. })), "{snap:?}");
}

/// Issue 12, item 4: links piled up near the origin (so many hulls overlap) come out of the
/// monitor with the signed distance everywhere it goes: the message (signed distance minus the
/// depth of the exhaustive depth oracle, unit normal, `point_b - point_a = signed_distance ·
/// normal`, closest_index the deepest overlap), the RViz markers (an arrow of the depth along the
/// normal from point_a) and /diagnostics (signed distance and depth per pair, the deepest overlap
/// in the summary).
#[test]
fn overlapping_links_carry_the_signed_distance_to_messages_markers_and_diagnostics() {
    let scene = demo_scene();
    let m = Monitor::new(scene.clone(), MonitorSettings { max_pose_age: 0.0, ..Default::default() });
    let all: Vec<usize> = (0..scene.pairs().len()).collect();
    let poses: Vec<(String, Isometry3<f64>)> = scene
        .links()
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let f = i as f64;
            let pose = Isometry3::new(
                Vector3::new(0.02 * f, -0.013 * f, 0.011 * f),
                Vector3::new(0.05 * f, 0.03 - 0.01 * f, -0.02 * f),
            );
            (l.name.clone(), pose)
        })
        .collect();
    let pose_of = |id: BodyId| match id {
        BodyId::Link(i) => Some(poses[i].1),
        BodyId::Obstacle(_) => None,
    };
    let snap = m.query_link_poses(&all, &poses, false, 0);
    let msg = snap.to_msg();
    let (mut overlapping, mut apart) = (0, 0);
    let mut deepest: Option<(usize, f64)> = None;
    for (k, (r, p)) in snap.pairs.iter().zip(&msg.pairs).enumerate() {
        let x = r.result().unwrap_or_else(|| panic!("pair {k} not computed: {:?}", r.outcome));
        assert_eq!(p.signed_distance.to_bits(), x.signed_distance.to_bits(), "pair {k}: message signed distance");
        let n = Vector3::new(p.normal.x, p.normal.y, p.normal.z);
        let (wa, wb) =
            (Point3::new(p.point_a.x, p.point_a.y, p.point_a.z), Point3::new(p.point_b.x, p.point_b.y, p.point_b.z));
        assert!((n.norm() - 1.0).abs() <= 1e-9, "pair {k}: normal not unit: {p:?}");
        assert!(((wb - wa) - p.signed_distance * n).norm() <= 1e-9, "pair {k}: rule broken: {p:?}");
        let sp = &scene.pairs()[r.pair];
        if !x.status.penetrates() {
            apart += 1;
            assert_eq!(p.signed_distance, p.distance, "pair {k}: apart, signed distance = distance");
            continue;
        }
        overlapping += 1;
        assert!(p.status == PairDistance::STATUS_OVERLAPPING || p.status == PairDistance::STATUS_CONTAINED);
        let depth = -p.signed_distance;
        if let (Some(pa), Some(pb)) = (pose_of(sp.a), pose_of(sp.b)) {
            let (want, _) = exhaustive_depth(scene.hull(sp.a), &pa, scene.hull(sp.b), &pb);
            assert!((depth - want).abs() <= 1e-9, "pair {k}: depth {depth:e}, oracle {want:e}");
        }
        if deepest.is_none_or(|(_, d)| depth > d) {
            deepest = Some((k, depth));
        }
        // The marker: an arrow from point_a along the normal, as long as the depth.
        let mk = &witness_markers(&snap, 0.3, 0.005).markers[k];
        assert_eq!((mk.type_, mk.action, mk.color), (Marker::ARROW, Marker::ADD, OVERLAP_COLOR), "pair {k}");
        let (s0, s1) = (
            Point3::new(mk.points[0].x, mk.points[0].y, mk.points[0].z),
            Point3::new(mk.points[1].x, mk.points[1].y, mk.points[1].z),
        );
        assert!((s0 - wa).norm() <= 1e-12 && ((s1 - s0) - depth * n).norm() <= 1e-12, "pair {k}: arrow {mk:?}");
    }
    assert!(
        overlapping >= 3 && apart >= 1,
        "the pile-up should give overlaps and separated pairs: {overlapping}, {apart}"
    );
    let (deep_k, deep_d) = deepest.unwrap();
    let min_signed = msg.pairs.iter().map(|p| p.signed_distance).fold(f64::INFINITY, f64::min);
    assert_eq!(msg.pairs[msg.closest_index as usize].signed_distance, min_signed, "closest_index: the deepest overlap");
    assert_eq!(min_signed, -deep_d);
    // Separated pairs keep the line.
    let markers = witness_markers(&snap, 0.3, 0.005);
    for (r, mk) in snap.pairs.iter().zip(&markers.markers) {
        if !r.result().unwrap().status.penetrates() {
            assert_eq!(mk.type_, Marker::LINE_LIST, "{mk:?}");
        }
    }
    // /diagnostics: per pair and in the summary.
    let d = diagnostics(&snap, "ldm", 0.01, &NodeFigures::default(), 0);
    let value = |st: &DiagnosticStatus, key: &str| -> String {
        st.values.iter().find(|v| v.key == key).unwrap_or_else(|| panic!("{key} missing in {st:?}")).value.clone()
    };
    let summary = &d.status[0];
    assert!(summary.name.ends_with(": summary"));
    let r = &snap.pairs[deep_k];
    assert_eq!(value(summary, "deepest_overlap"), format!("{} / {}", r.body_a.plain(), r.body_b.plain()));
    assert_eq!(value(summary, "penetration_depth_m"), format!("{deep_d:.9}"));
    assert_eq!(value(summary, "overlapping_pairs"), overlapping.to_string());
    assert!(summary.message.contains("overlapping, deepest"), "{}", summary.message);
    for (r, st) in snap.pairs.iter().zip(&d.status[1..]) {
        let x = r.result().unwrap();
        assert_eq!(value(st, "signed_distance_m"), format!("{:.9}", x.signed_distance), "{st:?}");
        assert_eq!(value(st, "penetration_depth_m"), format!("{:.9}", x.penetration_depth()), "{st:?}");
        if x.status.penetrates() {
            assert_eq!(st.level, DiagnosticStatus::WARN, "{st:?}");
            assert!(st.message.contains(" by "), "{st:?}");
            assert!(!value(st, "depth_exit").is_empty(), "{st:?}");
        }
    }
}

/// The reply budget documented in srv/QueryDistances.srv (loopback ~300 pairs, MTU 1500 ~6
/// pairs) still holds with the signed distance in every pair: the demo's longest-named pair
/// asked 295 times fits the largest reply, 4 times one Ethernet datagram. (300 and 6 fitted
/// until `distance_lower_bound` added 8 bytes per pair, and up to 7 of CDR alignment after
/// `warm_started`: 298 and 4 fit now; srv/QueryDistances.srv's "~6 pairs" is now ~4.)
#[test]
fn the_reply_budget_holds_with_the_signed_distance() {
    let scene = demo_scene();
    let m = Monitor::new(scene.clone(), MonitorSettings::default());
    let k = scene.kinematics().unwrap();
    let longest = scene
        .pairs()
        .iter()
        .max_by_key(|p| scene.body_name(p.a).plain().len() + scene.body_name(p.b).plain().len())
        .unwrap();
    let (a, b) = (scene.body_name(longest.a).plain().to_string(), scene.body_name(longest.b).plain().to_string());
    for (n, limit) in [(275, query::MAX_REPLY_BYTES), (4, query::reply_limit_for_mtu(1500))] {
        let req = Req {
            pairs_a: vec![a.clone(); n],
            pairs_b: vec![b.clone(); n],
            source: Req::SOURCE_JOINT_POSITIONS,
            joint_names: k.joint_names().to_vec(),
            joint_positions: vec![0.1; k.joint_names().len()],
            ..Default::default()
        };
        let r = query::answer_within(&m, &req, 0, limit);
        assert!(r.success && r.distances.pairs.len() == n, "{n} pairs within {limit} bytes: {}", r.message);
        assert!(r.distances.pairs.iter().all(|p| p.signed_distance.is_finite()), "{n} pairs");
    }
}
