//! Gradient rows `J_d = n^T (J_b - J_a)` (issue 15) against independent values: central finite
//! differences of the exact signed distance in each joint, Pinocchio's frame Jacobians at the
//! witness points (Python, in the suite's venv), the joint positions that produced the `/tf`
//! transforms, and the finite difference of the distance along a joint-velocity direction.

mod pipeline_support;
mod scene_support;

use std::collections::HashMap;
use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::Arc;

use link_distance_monitor::msgs::{JointState, PairDistance, TFMessage, Time};
use link_distance_monitor::pipeline::{
    EvalTime, GradientStatus, JointPositionSource, Monitor, MonitorSettings, PairOutcome, PoseInput, Snapshot,
};
use link_distance_monitor::scene::kinematics::RecoveryError;
use link_distance_monitor::scene::{JointKind, Kinematics, RobotModel, Scene, SceneConfig};
use nalgebra::Isometry3;
use rand::{Rng, SeedableRng};
use scene_support as sup;

/// Finite-difference step (radians or metres): small enough that the O(h²) error is far below
/// the tolerance, large enough that the distances' rounding (~1e-15 m) over 2h stays ~1e-10.
const H: f64 = 1e-6;

fn row_tolerance(j: f64) -> f64 {
    2e-6 * (1.0 + j.abs())
}

/// A scene of every link pair (adjacent ones skipped) of an example-robot-data robot.
fn robot_scene(rel: &str) -> Arc<Scene> {
    let model = RobotModel::from_file(sup::robot_urdf(rel)).unwrap_or_else(|e| panic!("{e}"));
    let yaml = "groups:\n  - name: all\n    links: all\n    skip_adjacent: true\n";
    let cfg = SceneConfig::from_yaml(yaml, None, "test.yaml").unwrap();
    Arc::new(Scene::build(&model, &cfg, &sup::example_robot_data_search()).unwrap_or_else(|e| panic!("{rel}: {e}")))
}

use pipeline_support::demo_scene;

/// Random configurations within the limits (unbounded joints in [-π, π]).
fn configurations(k: &Kinematics, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            k.joint_limits()
                .iter()
                .map(|&(lo, hi)| {
                    let (lo, hi) = if lo.is_finite() && hi.is_finite() && hi > lo {
                        (lo, hi)
                    } else {
                        (-std::f64::consts::PI, std::f64::consts::PI)
                    };
                    // Keep 2h inside the limits, so q ± h is a valid configuration.
                    rng.random_range(lo + 2.0 * H..=hi - 2.0 * H)
                })
                .collect()
        })
        .collect()
}

fn at(monitor: &Monitor, q: &[f64]) -> Snapshot {
    let k = monitor.scene().kinematics().unwrap();
    let named: Vec<(String, f64)> = k.joint_names().iter().cloned().zip(q.iter().copied()).collect();
    let all: Vec<usize> = (0..monitor.scene().pairs().len()).collect();
    monitor.query_joint_positions(&all, &named, true, EvalTime::ClockNotStarted).unwrap()
}

/// One checked row, kept for the Pinocchio comparison.
struct Case {
    q: Vec<f64>,
    a: Option<(String, [f64; 3])>,
    b: Option<(String, [f64; 3])>,
    normal: [f64; 3],
    row: Vec<f64>,
}

/// What [`check_finite_differences`] compared.
#[derive(Default, Debug)]
struct Tally {
    entries: usize,
    separated: usize,
    penetrating: usize,
    /// Rows skipped because the rows at q ± h differ from the row at q (a feature switch in the
    /// interval, where the central difference averages two one-sided derivatives).
    switch_in_interval: usize,
    feature_switch_status: usize,
    worst: f64,
}

/// Compares every smooth row at each configuration with central differences of the exact
/// signed distance, joint by joint.
fn check_finite_differences(
    scene: &Arc<Scene>,
    configs: &[Vec<f64>],
    min_rows: usize,
    label: &str,
) -> (Tally, Vec<Case>) {
    let monitor = Monitor::new(scene.clone(), MonitorSettings::default());
    let k = scene.kinematics().unwrap();
    let mut tally = Tally::default();
    let mut cases = Vec::new();
    for q in configs {
        let snap = at(&monitor, q);
        let joints = snap.joints.as_ref().expect("rows were asked for");
        assert_eq!(joints.names, k.joint_names(), "{label}");
        assert_eq!(joints.position_source, JointPositionSource::Given);
        assert_eq!(&joints.positions, q, "{label}: the positions asked for");
        let shifted: Vec<(Snapshot, Snapshot)> = (0..q.len())
            .map(|j| {
                let (mut up, mut down) = (q.clone(), q.clone());
                up[j] += H;
                down[j] -= H;
                (at(&monitor, &up), at(&monitor, &down))
            })
            .collect();
        for (i, r) in snap.pairs.iter().enumerate() {
            let (Some(result), Some(g)) = (r.result(), r.gradient.as_ref()) else {
                panic!("{label}: pair {} -- {} has no row: {:?}", r.body_a, r.body_b, r.outcome)
            };
            assert!(result.is_exact(), "{label}: {} -- {} not exact", r.body_a, r.body_b);
            match g.status {
                GradientStatus::Smooth => {}
                GradientStatus::FeatureSwitch => {
                    tally.feature_switch_status += 1;
                    continue;
                }
                ref other => panic!("{label}: {} -- {}: row status {other:?}", r.body_a, r.body_b),
            }
            assert_eq!(g.row.len(), q.len());
            let mut switched = false;
            let mut checked = Vec::new();
            for (j, (up, down)) in shifted.iter().enumerate() {
                let (ru, rd) = (up.pairs[i].result().unwrap(), down.pairs[i].result().unwrap());
                if !same_row(&up.pairs[i], &g.row) || !same_row(&down.pairs[i], &g.row) {
                    switched = true;
                    break;
                }
                let fd = (ru.signed_distance - rd.signed_distance) / (2.0 * H);
                checked.push((j, fd));
            }
            if switched {
                tally.switch_in_interval += 1;
                continue;
            }
            for (j, fd) in checked {
                let err = (fd - g.row[j]).abs();
                tally.worst = tally.worst.max(err);
                assert!(
                    err <= row_tolerance(g.row[j]),
                    "{label}: {} -- {} ({:?}) at q = {q:?}: d/d{} is {} by the row, {fd} by central differences",
                    r.body_a,
                    r.body_b,
                    result.status,
                    k.joint_names()[j],
                    g.row[j]
                );
                tally.entries += 1;
            }
            if result.status.penetrates() {
                tally.penetrating += 1;
            } else {
                tally.separated += 1;
            }
            let side = |id, p: &nalgebra::Point3<f64>| -> Option<(String, [f64; 3])> {
                let name = scene.body_name(id);
                let frame = match id {
                    link_distance_monitor::scene::BodyId::Link(_) => name.plain().to_string(),
                    link_distance_monitor::scene::BodyId::Obstacle(o) => scene.obstacles()[o].frame.clone(),
                };
                k.link_names().contains(&frame).then(|| (frame, [p.x, p.y, p.z]))
            };
            let pair = &scene.pairs()[r.pair];
            cases.push(Case {
                q: q.clone(),
                a: side(pair.a, &result.point_a),
                b: side(pair.b, &result.point_b),
                normal: [result.normal.x, result.normal.y, result.normal.z],
                row: g.row.clone(),
            });
        }
    }
    let rows = tally.separated + tally.penetrating;
    eprintln!("{label}: {tally:?} ({} configurations)", configs.len());
    assert!(rows >= min_rows, "{label}: only {rows} rows compared: {tally:?}");
    assert!(tally.switch_in_interval * 10 <= rows, "{label}: too many feature switches within ±{H}: {tally:?}");
    (tally, cases)
}

/// Whether `r`'s row (at a neighbouring configuration) is `row` to within what the curvature of
/// the distance changes over a step of [`H`]; a feature switch between them changes it by O(1).
fn same_row(r: &link_distance_monitor::pipeline::PairReport, row: &[f64]) -> bool {
    let g = r.gradient.as_ref().expect("rows were asked for");
    g.status == GradientStatus::Smooth && g.row.iter().zip(row).all(|(x, y)| (x - y).abs() <= 1e-3 * (1.0 + y.abs()))
}

/// Pinocchio's row for each case (mimic joints folded into their sources here).
fn check_against_pinocchio(urdf: &Path, scene: &Scene, cases: &[Case], label: &str) {
    let k = scene.kinematics().unwrap();
    let model = RobotModel::from_file(urdf).unwrap();
    let moving: Vec<(String, usize, f64, f64)> = model
        .robot
        .joints
        .iter()
        .filter_map(|j| match k.joint(&j.name) {
            Some((kind, Some((src, m, o)))) if kind != JointKind::Fixed => {
                Some((j.name.clone(), k.joint_names().iter().position(|n| n == src).unwrap(), m, o))
            }
            _ => None,
        })
        .collect();
    let body = |s: &Option<(String, [f64; 3])>| match s {
        Some((link, p)) => serde_json::json!({"link": link, "point": p}),
        None => serde_json::Value::Null,
    };
    let req_cases: Vec<serde_json::Value> = cases
        .iter()
        .map(|c| {
            let q: serde_json::Map<String, serde_json::Value> =
                moving.iter().map(|(n, v, m, o)| (n.clone(), serde_json::json!(m * c.q[*v] + o))).collect();
            serde_json::json!({"q": q, "a": body(&c.a), "b": body(&c.b), "normal": c.normal})
        })
        .collect();
    let req = serde_json::json!({"urdf": urdf, "cases": req_cases});
    let mut child = Command::new(sup::python())
        .arg(sup::repo().join("scripts/pinocchio_jacobian.py"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the Pinocchio script");
    child.stdin.take().unwrap().write_all(req.to_string().as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "pinocchio_jacobian.py failed: {}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON from pinocchio_jacobian.py");
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), cases.len());
    let mut worst: f64 = 0.0;
    for (c, theirs) in cases.iter().zip(rows) {
        let mut folded = vec![0.0; k.joint_names().len()];
        for (name, var, m, _) in &moving {
            let x = theirs[name].as_f64().unwrap_or_else(|| panic!("{label}: Pinocchio gave no entry for {name}"));
            folded[*var] += m * x;
        }
        for (j, (ours, pin)) in c.row.iter().zip(&folded).enumerate() {
            let err = (ours - pin).abs();
            worst = worst.max(err);
            assert!(
                err <= 1e-9 * (1.0 + pin.abs()),
                "{label}: at q = {:?}, d/d{}: ours {ours}, Pinocchio {pin}",
                c.q,
                k.joint_names()[j]
            );
        }
    }
    eprintln!("{label}: {} rows agree with Pinocchio {} (worst {worst:.1e})", cases.len(), v["pinocchio"]);
}

#[test]
fn demo_arm_rows_match_finite_differences_and_pinocchio() {
    let scene = demo_scene();
    let k = scene.kinematics().unwrap();
    // Revolute, continuous, prismatic and a mimic joint (j6 = -j5), obstacles on `world`.
    assert_eq!(k.joint_names(), ["j1", "j2", "j3", "j4", "j5"]);
    let configs = configurations(k, 40, 1);
    let (tally, cases) = check_finite_differences(&scene, &configs, 200, "demo arm");
    assert!(cases.iter().any(|c| c.a.is_none() || c.b.is_none()), "an obstacle pair (one side fixed)");
    assert!(tally.entries > 0);
    check_against_pinocchio(&sup::demo_urdf(), &scene, &cases, "demo arm");
}

#[test]
fn panda_and_ur5_rows_match_finite_differences_and_pinocchio() {
    for (rel, seed) in [("panda_description/urdf/panda.urdf", 2), ("ur_description/urdf/ur5_robot.urdf", 3)] {
        let scene = robot_scene(rel);
        let configs = configurations(scene.kinematics().unwrap(), 8, seed);
        let (_, cases) = check_finite_differences(&scene, &configs, 50, rel);
        check_against_pinocchio(&sup::robot_urdf(rel), &scene, &cases, rel);
    }
}

/// Two boxes: `blade` turns about z and slides along x over `base`; `twin` mimics the slide with
/// multiplier 2. The boxes overlap at small slides and are apart, faces parallel at spin 0,
/// beyond slide 0.05.
const BOXES: &str = r#"<robot name="boxes">
  <link name="base"><collision><geometry><box size="0.2 0.2 0.2"/></geometry></collision></link>
  <link name="turn"/>
  <link name="blade"><collision><origin xyz="0.15 0 0"/><geometry><box size="0.2 0.1 0.1"/></geometry></collision></link>
  <link name="twin"><collision><origin xyz="0 0 0.4"/><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <joint name="spin" type="revolute"><parent link="base"/><child link="turn"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="slide" type="prismatic"><parent link="turn"/><child link="blade"/><axis xyz="1 0 0"/>
    <limit lower="-0.2" upper="0.5" effort="1" velocity="1"/></joint>
  <joint name="twin_slide" type="prismatic"><parent link="base"/><child link="twin"/><axis xyz="1 0 0"/>
    <mimic joint="slide" multiplier="2" offset="0.1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"#;

fn boxes_scene(extra_yaml: &str) -> Arc<Scene> {
    let model = RobotModel::from_xml(BOXES, None).unwrap();
    let yaml = format!("pairs:\n  - [base, blade]\n  - [blade, twin]\n{extra_yaml}");
    let cfg = SceneConfig::from_yaml(&yaml, None, "boxes.yaml").unwrap();
    Arc::new(Scene::build(&model, &cfg, &sup::demo_search()).unwrap())
}

#[test]
fn overlapping_rows_match_finite_differences_of_the_signed_distance() {
    let scene = boxes_scene("");
    // Overlapping at small slides, apart at large ones; spins away from the parallel positions.
    let configs: Vec<Vec<f64>> = [[0.3, 0.0], [0.7, -0.05], [-0.4, 0.02], [0.5, 0.15], [1.1, 0.3], [-2.0, 0.4]]
        .iter()
        .map(|c| c.to_vec())
        .collect();
    let (tally, _) = check_finite_differences(&scene, &configs, 10, "boxes");
    assert!(tally.penetrating >= 3, "{tally:?}");
    assert!(tally.separated >= 3, "{tally:?}");
}

#[test]
fn parallel_faces_are_a_feature_switch_not_a_gradient() {
    let scene = boxes_scene("");
    let monitor = Monitor::new(scene.clone(), MonitorSettings::default());
    // spin 0, slide 0.2: the blade's end face parallel to base's face, 0.15 m apart.
    let snap = at(&monitor, &[0.0, 0.2]);
    let r = &snap.pairs[0];
    assert_eq!((r.body_a.plain(), r.body_b.plain()), ("base", "blade"));
    let res = r.result().unwrap();
    assert!((res.distance - 0.15).abs() < 1e-12, "{}", res.distance);
    let g = r.gradient.as_ref().unwrap();
    assert_eq!(g.status, GradientStatus::FeatureSwitch, "{g:?}");
    // The slide's entry is still the derivative (it moves the faces apart in parallel)...
    assert!((g.row[1] - 1.0).abs() < 1e-12, "{g:?}");
    // ...while the spin's two one-sided derivatives differ: the distance has a kink there.
    let dist = |spin: f64| at(&monitor, &[spin, 0.2]).pairs[0].result().unwrap().signed_distance;
    let (right, left) = ((dist(H) - dist(0.0)) / H, (dist(0.0) - dist(-H)) / H);
    assert!(right < -0.01 && left > 0.01, "one-sided derivatives {left} and {right} should differ in sign");
    // The message says so.
    let m = snap.to_msg();
    assert_eq!(m.pairs[0].jacobian_status, PairDistance::JACOBIAN_FEATURE_SWITCH);
    assert_eq!(m.joint_names, ["spin", "slide"]);
}

#[test]
fn rows_are_off_unless_asked_for_and_empty_for_pairs_without_a_distance() {
    let scene = demo_scene();
    let mut m = Monitor::new(scene.clone(), MonitorSettings::default());
    let (stat, dynamic) = rsp(&scene, &[0.2, 0.3, 0.4, 0.5, 0.01], 1_000_000_000);
    m.apply_tf(&stat, true);
    m.apply_tf(&dynamic, false);
    let off = m.evaluate(1_000_000_000);
    assert!(off.joints.is_none() && off.pairs.iter().all(|r| r.gradient.is_none()));
    let msg = off.to_msg();
    assert!(msg.joint_names.is_empty() && msg.pairs.iter().all(|p| p.jacobian.is_empty()));
    assert!(msg.pairs.iter().all(|p| p.jacobian_status == PairDistance::JACOBIAN_NONE && p.distance_rate.is_nan()));
    // Stale poses: no distance, no row; pairs of static frames alone stay computed, with rows.
    m.set_jacobians(true);
    let stale = m.evaluate(9_000_000_000);
    let count = stale.pairs.iter().filter(|r| matches!(r.outcome, PairOutcome::PoseStale { .. })).count();
    assert!(count > 0, "{:?}", stale.pairs);
    for r in &stale.pairs {
        match r.outcome {
            PairOutcome::PoseStale { .. } => assert!(r.gradient.is_none(), "{r:?}"),
            PairOutcome::Computed { .. } => assert!(r.gradient.is_some(), "{r:?}"),
            _ => panic!("{r:?}"),
        }
    }
    let msg = stale.to_msg();
    for p in &msg.pairs {
        assert_eq!(p.has_distance(), p.jacobian_status != PairDistance::JACOBIAN_NONE, "{p:?}");
        assert_eq!(p.has_distance(), p.jacobian.len() == 5, "{p:?}");
    }
}

/// `(static, dynamic)` TF messages of the demo arm at configuration `q`, as
/// robot_state_publisher sends them.
fn rsp(scene: &Scene, q: &[f64], ns: i64) -> (TFMessage, TFMessage) {
    pipeline_support::rsp_messages(&scene.kinematics().unwrap().forward(q).unwrap(), ns)
}

#[test]
fn joint_positions_read_off_tf_are_the_ones_that_produced_it_and_give_the_same_rows() {
    let scene = demo_scene();
    let k = scene.kinematics().unwrap();
    let settings = MonitorSettings { jacobians: true, max_pose_age: 0.0, ..Default::default() };
    let by_q = Monitor::new(scene.clone(), settings.clone());
    let mut configs = configurations(k, 30, 7);
    // j4 is continuous: positions beyond ±π read back moved by 2π (the poses cannot tell them apart).
    configs.push(vec![0.1, -0.2, 0.3, 4.0, 0.02]);
    for (i, q) in configs.iter().enumerate() {
        let mut tf = Monitor::new(scene.clone(), settings.clone());
        let ns = 1_000_000_000 + i as i64;
        let (stat, dynamic) = rsp(&scene, q, ns);
        tf.apply_tf(&stat, true);
        tf.apply_tf(&dynamic, false);
        let snap = tf.evaluate(ns);
        let joints = snap.joints.as_ref().unwrap();
        assert_eq!(joints.position_source, JointPositionSource::LinkPoses);
        for (j, (got, want)) in joints.positions.iter().zip(q).enumerate() {
            let want = if *want > std::f64::consts::PI { want - std::f64::consts::TAU } else { *want };
            assert!((got - want).abs() < 1e-12, "{}: read {got}, produced by {want}", k.joint_names()[j]);
        }
        // The rows from the TF poses and from the positions agree.
        let reference = at(&by_q, q);
        for (x, y) in snap.pairs.iter().zip(&reference.pairs) {
            let (gx, gy) = (x.gradient.as_ref().unwrap(), y.gradient.as_ref().unwrap());
            assert_eq!(gx.status, gy.status);
            for (a, b) in gx.row.iter().zip(&gy.row) {
                assert!((a - b).abs() < 1e-12, "{} -- {}: {a} vs {b}", x.body_a, x.body_b);
            }
        }
    }
}

#[test]
fn positions_from_poses_of_real_robots_and_a_mismatched_transform() {
    for rel in ["panda_description/urdf/panda.urdf", "ur_description/urdf/ur5_robot.urdf"] {
        let model = RobotModel::from_file(sup::robot_urdf(rel)).unwrap();
        let k = Kinematics::new(&model).unwrap();
        for q in configurations(&k, 20, 11) {
            let poses = k.forward(&q).unwrap();
            let read = k.positions_from_poses(&|_, n| poses.get(n).copied());
            for (j, (r, want)) in read.iter().zip(&q).enumerate() {
                let got = *r.as_ref().unwrap_or_else(|e| panic!("{rel}: {e}"));
                // Revolute joints with limits beyond ±π (UR5: ±2π) read modulo 2π.
                let diff = (got - want).abs();
                let diff = diff.min((diff - std::f64::consts::TAU).abs());
                assert!(diff < 1e-12, "{rel}: {}: read {got}, produced by {want}", k.joint_names()[j]);
            }
        }
    }
    // A child frame off the joint's axis (another URDF in robot_state_publisher): refused, named.
    let model = RobotModel::from_file(sup::demo_urdf()).unwrap();
    let k = Kinematics::new(&model).unwrap();
    let poses = k.forward(&[0.1, 0.2, 0.3, 0.4, 0.01]).unwrap();
    let moved = |_: usize, n: &str| {
        let p = *poses.get(n)?;
        Some(if n == "forearm" { Isometry3::translation(0.0, 0.001, 0.0) * p } else { p })
    };
    let read = k.positions_from_poses(&moved);
    let e = read[2].as_ref().unwrap_err();
    assert!(matches!(e, RecoveryError::Inconsistent { joint, .. } if joint == "j3"), "{e}");
    assert!(e.to_string().contains("do not come from this URDF"), "{e}");
    assert!(read[0].is_ok() && read[1].is_ok(), "the other joints still read");
    let missing = k.positions_from_poses(&|_, n| if n == "wrist" { None } else { poses.get(n).copied() });
    assert!(missing.iter().any(|r| matches!(r, Err(RecoveryError::MissingPose { link, .. }) if link == "wrist")));
}

#[test]
fn distance_rate_matches_the_finite_difference_along_a_trajectory() {
    let scene = demo_scene();
    let k = scene.kinematics().unwrap();
    let settings =
        MonitorSettings { jacobians: true, input: PoseInput::JointStates, max_pose_age: 0.0, ..Default::default() };
    let mut m = Monitor::new(scene.clone(), settings);
    let reference = Monitor::new(scene.clone(), MonitorSettings::default());
    let q0 = [0.3, 0.6, -1.1, 0.2, 0.01];
    let qd = [0.4, -0.3, 0.5, 1.0, 0.005];
    let mut compared = 0;
    for step in 0..20 {
        let t = step as f64 * 0.05;
        let q: Vec<f64> = q0.iter().zip(&qd).map(|(a, v)| a + v * t).collect();
        let ns = 1_000_000_000 + step * 50_000_000;
        let js = JointState {
            header: link_distance_monitor::msgs::Header { stamp: Time::from_nanos(ns), frame_id: String::new() },
            name: k.joint_names().to_vec(),
            position: q.clone(),
            velocity: qd.to_vec(),
            effort: vec![],
        };
        m.apply_joint_state(&js).unwrap();
        let snap = m.evaluate(ns);
        assert_eq!(snap.joints.as_ref().unwrap().velocities, qd);
        let along = |s: f64| -> Snapshot {
            let qs: Vec<f64> = q.iter().zip(&qd).map(|(a, v)| a + v * s).collect();
            at(&reference, &qs)
        };
        let (up, down) = (along(H), along(-H));
        for (i, r) in snap.pairs.iter().enumerate() {
            let g = r.gradient.as_ref().unwrap();
            let rate = g.rate.expect("every velocity is known");
            let (ru, rd) = (up.pairs[i].result().unwrap(), down.pairs[i].result().unwrap());
            if g.status != GradientStatus::Smooth
                || !same_row(&up.pairs[i], &g.row)
                || !same_row(&down.pairs[i], &g.row)
            {
                continue;
            }
            let fd = (ru.signed_distance - rd.signed_distance) / (2.0 * H);
            assert!(
                (fd - rate).abs() <= row_tolerance(rate),
                "{} -- {} at t={t}: rate {rate}, fd {fd}",
                r.body_a,
                r.body_b
            );
            compared += 1;
        }
    }
    assert!(compared >= 100, "{compared} rates compared");
    // A message without velocities drops them: no rate from old ones.
    let js = JointState {
        header: link_distance_monitor::msgs::Header { stamp: Time::from_nanos(9_000_000_000), frame_id: String::new() },
        name: k.joint_names().to_vec(),
        position: q0.to_vec(),
        velocity: vec![],
        effort: vec![],
    };
    m.apply_joint_state(&js).unwrap();
    let snap = m.evaluate(9_000_000_000);
    assert!(snap.joints.as_ref().unwrap().velocities.is_empty());
    assert!(snap.pairs.iter().all(|r| r.gradient.as_ref().unwrap().rate.is_none()));
    assert!(snap.to_msg().pairs.iter().all(|p| p.distance_rate.is_nan()));
}

#[test]
fn an_obstacle_attached_to_a_link_moves_with_it_and_a_world_obstacle_does_not() {
    let extra = "obstacles:\n  - name: held\n    frame: blade\n    origin: {xyz: [0.4, 0, 0]}\n    geometry: {sphere: {radius: 0.03}}\n    against: [base]\n  - name: post\n    frame: base\n    origin: {xyz: [0, 0.6, 0]}\n    geometry: {box: {size: [0.05, 0.05, 0.05]}}\n    against: [blade]\n";
    let scene = boxes_scene(extra);
    let monitor = Monitor::new(scene.clone(), MonitorSettings::default());
    let names: HashMap<(String, String), usize> =
        monitor.pair_names().iter().enumerate().map(|(i, (a, b))| ((a.clone(), b.clone()), i)).collect();
    let snap = at(&monitor, &[0.4, 0.1]);
    let row_of = |a: &str, b: &str| {
        let i = names.get(&(a.to_string(), b.to_string())).or_else(|| names.get(&(b.to_string(), a.to_string())));
        snap.pairs[*i.unwrap_or_else(|| panic!("pair {a} {b} in {names:?}"))].gradient.clone().unwrap()
    };
    // The held ball moves with the blade: both joints move it relative to base.
    let held = row_of("base", "held");
    assert!(held.row[0].abs() > 1e-3 && held.row[1].abs() > 1e-3, "{held:?}");
    // `post` sits on base (the root): a fixed obstacle; the row is the blade's side alone.
    let post = row_of("blade", "post");
    assert!(post.row.iter().any(|x| x.abs() > 1e-3), "{post:?}");
    let configs = vec![vec![0.4, 0.1], vec![-0.3, 0.2], vec![1.2, 0.0]];
    let (tally, _) = check_finite_differences(&scene, &configs, 6, "boxes with obstacles");
    assert!(tally.entries > 0);
}

#[test]
fn replay_with_jacobians_writes_a_column_per_joint_and_counts_row_statuses() {
    let dir = sup::scratch("jacobians_replay");
    let csv = dir.join("rows.csv");
    let json = dir.join("summary.json");
    let out = Command::new(env!("CARGO_BIN_EXE_link_distance"))
        .current_dir(sup::repo())
        .args(["replay", "--config", "config/demo_pairs.yaml", "--bag", "bags/demo_arm.mcap", "--jacobians", "--quiet"])
        .arg("--csv")
        .arg(&csv)
        .arg("--summary-json")
        .arg(&json)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("rows: smooth"), "{stdout}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        header[15..],
        ["jacobian_status", "distance_rate_mps", "dd_dq_j1", "dd_dq_j2", "dd_dq_j3", "dd_dq_j4", "dd_dq_j5"]
    );
    let mut smooth = 0;
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f.len(), header.len(), "{l}");
        // A distance has a row; no distance, no row. No velocities in a TF bag: no rate.
        assert_eq!(f[5].is_empty(), f[15].is_empty(), "{l}");
        assert!(f[16].is_empty(), "{l}");
        if f[15] == "smooth" {
            smooth += 1;
            for x in &f[17..] {
                assert!(x.parse::<f64>().unwrap().is_finite(), "{l}");
            }
        }
    }
    assert!(smooth > 100, "{smooth} smooth rows");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let pairs = summary["pairs"].as_array().unwrap();
    assert!(pairs.iter().any(|p| p["gradient_statuses"]["smooth"].as_u64().unwrap_or(0) > 0));
    // A link on the root against a world obstacle does not move with the joints: norm 0.
    let norms: Vec<f64> = pairs.iter().filter_map(|p| p["max_gradient_norm"].as_f64()).collect();
    assert!(norms.iter().all(|n| *n >= 0.0) && norms.iter().any(|n| *n > 0.1), "{norms:?}");
}

#[test]
fn the_query_service_answers_rows_at_given_joint_positions_when_asked() {
    use link_distance_monitor::msgs::QueryDistancesRequest as Req;
    use link_distance_monitor::pipeline::query::answer;
    let scene = demo_scene();
    let monitor = Monitor::new(scene.clone(), MonitorSettings::default());
    let q = [0.4, 0.9, -0.7, 0.3, 0.015];
    let req = Req {
        source: Req::SOURCE_JOINT_POSITIONS,
        joint_names: ["j1", "j2", "j3", "j4", "j5"].map(String::from).to_vec(),
        joint_positions: q.to_vec(),
        pairs_a: vec!["forearm".into()],
        pairs_b: vec!["table".into()],
        with_jacobians: true,
        ..Default::default()
    };
    let resp = answer(&monitor, &req, EvalTime::ClockNotStarted);
    assert!(resp.success, "{}", resp.message);
    let d = &resp.distances;
    assert_eq!(d.joint_names, ["j1", "j2", "j3", "j4", "j5"]);
    assert_eq!(d.joint_positions, q);
    let p = &d.pairs[0];
    assert_eq!(p.jacobian_status, PairDistance::JACOBIAN_SMOOTH, "{p:?}");
    // The same row as the pipeline's at q, and the finite difference in j2 agrees.
    let reference = at(&monitor, &q);
    let i = monitor
        .pair_names()
        .iter()
        .position(|(a, b)| (a, b) == (&p.body_a, &p.body_b))
        .unwrap_or_else(|| panic!("{} / {} in {:?}", p.body_a, p.body_b, monitor.pair_names()));
    assert_eq!(p.jacobian, reference.pairs[i].gradient.as_ref().unwrap().row);
    let sd = |h: f64| {
        let mut x = q;
        x[1] += h;
        at(&monitor, &x).pairs[i].result().unwrap().signed_distance
    };
    let fd = (sd(H) - sd(-H)) / (2.0 * H);
    assert!((fd - p.jacobian[1]).abs() <= row_tolerance(fd), "{fd} vs {}", p.jacobian[1]);
    // Not asked for: no rows, no joints.
    let plain = answer(&monitor, &Req { with_jacobians: false, ..req }, EvalTime::ClockNotStarted);
    assert!(plain.distances.joint_names.is_empty() && plain.distances.pairs[0].jacobian.is_empty());
}
