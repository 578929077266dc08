//! Forward kinematics against Pinocchio (an independent implementation) on the same URDFs: the
//! demo arm, a fixture tree with rotated origins, unaligned axes and a mimic joint with multiplier
//! and offset, and real robots from example-robot-data. Pinocchio runs in the test venv
//! (`bash scripts/setup-python.sh`); without it these tests FAIL with the set-up command.

mod scene_support;

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};

use link_distance_monitor::scene::{JointKind, Kinematics, KinematicsError, RobotModel};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use rand::{Rng, SeedableRng};
use scene_support as sup;

/// Random configurations within the limits (continuous or unbounded joints in [-π, π]).
fn configurations(k: &Kinematics, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out = vec![vec![0.0; k.joint_names().len()]];
    for _ in 0..n {
        out.push(
            k.joint_limits()
                .iter()
                .map(|&(lo, hi)| {
                    let (lo, hi) = if lo.is_finite() && hi.is_finite() && hi > lo {
                        (lo, hi)
                    } else {
                        (-std::f64::consts::PI, std::f64::consts::PI)
                    };
                    rng.random_range(lo..=hi)
                })
                .collect(),
        );
    }
    out
}

/// Link poses from Pinocchio for each configuration, and whether Pinocchio resolved the mimic
/// joints itself.
fn pinocchio_poses(
    model: &RobotModel,
    urdf: &Path,
    k: &Kinematics,
    configs: &[Vec<f64>],
) -> (Vec<serde_json::Map<String, serde_json::Value>>, bool) {
    // Every moving joint gets a value (mimic joints their followed value: used only when
    // Pinocchio cannot build mimic joints itself).
    let cfgs: Vec<serde_json::Value> = configs
        .iter()
        .map(|q| {
            let mut m = serde_json::Map::new();
            for j in &model.robot.joints {
                if let Some((kind, Some((src, mult, off)))) = k.joint(&j.name) {
                    if kind != JointKind::Fixed {
                        let i = k.joint_names().iter().position(|n| n == src).unwrap();
                        m.insert(j.name.clone(), serde_json::json!(mult * q[i] + off));
                    }
                }
            }
            serde_json::Value::Object(m)
        })
        .collect();
    let req = serde_json::json!({"urdf": urdf, "configs": cfgs});
    let mut child = Command::new(sup::python())
        .arg(sup::repo().join("scripts/pinocchio_fk.py"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the Pinocchio script");
    child.stdin.take().unwrap().write_all(req.to_string().as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "pinocchio_fk.py failed on {}: {}",
        urdf.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON from pinocchio_fk.py");
    let mimic = v["mimic"].as_bool().unwrap();
    let poses = v["poses"].as_array().unwrap().iter().map(|p| p.as_object().unwrap().clone()).collect();
    (poses, mimic)
}

fn iso(v: &serde_json::Value) -> Isometry3<f64> {
    let a: Vec<f64> = v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    Isometry3::from_parts(
        Translation3::new(a[0], a[1], a[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(a[6], a[3], a[4], a[5])),
    )
}

/// Compares every link pose of `n` random configurations; returns (configs, links, mimic by Pinocchio).
fn compare(urdf: &Path, n: usize, seed: u64) -> (usize, usize, bool) {
    let model = RobotModel::from_file(urdf).unwrap_or_else(|e| panic!("{e}"));
    let k = Kinematics::new(&model).unwrap_or_else(|e| panic!("{}: {e}", urdf.display()));
    let configs = configurations(&k, n, seed);
    let (reference, mimic) = pinocchio_poses(&model, urdf, &k, &configs);
    assert_eq!(reference.len(), configs.len());
    let mut worst_t: f64 = 0.0;
    let mut worst_r: f64 = 0.0;
    for (q, refp) in configs.iter().zip(&reference) {
        let poses = k.forward(q).unwrap();
        assert_eq!(poses.len(), model.robot.links.len());
        for (name, pose) in poses.iter() {
            let r = iso(refp
                .get(name)
                .unwrap_or_else(|| panic!("{}: Pinocchio has no frame for link {name}", urdf.display())));
            let dt = (pose.translation.vector - r.translation.vector).norm();
            let dr = pose.rotation.angle_to(&r.rotation);
            worst_t = worst_t.max(dt);
            worst_r = worst_r.max(dr);
            assert!(
                dt < 1e-9 && dr < 1e-9,
                "{}: link {name} at q = {q:?}: translation off by {dt:e} m, rotation by {dr:e} rad",
                urdf.display()
            );
        }
    }
    eprintln!(
        "{}: {} configurations x {} links agree with Pinocchio (worst {worst_t:.1e} m, {worst_r:.1e} rad; mimic by Pinocchio: {mimic})",
        urdf.display(),
        configs.len(),
        model.robot.links.len()
    );
    (configs.len(), model.robot.links.len(), mimic)
}

#[test]
fn demo_arm_matches_pinocchio() {
    let (_, _, mimic) = compare(&sup::demo_urdf(), 40, 1);
    assert!(mimic, "Pinocchio should resolve the demo arm's mimic joint itself");
}

#[test]
fn tree_with_rotated_origins_and_mimic_offset_matches_pinocchio() {
    let (_, links, mimic) = compare(&sup::fixture("kinematics_tree_mimic_rpy.urdf"), 60, 2);
    assert_eq!(links, 8);
    assert!(mimic);
}

#[test]
fn panda_matches_pinocchio() {
    compare(&sup::robot_urdf("panda_description/urdf/panda.urdf"), 40, 3);
}

#[test]
fn ur5_matches_pinocchio() {
    compare(&sup::robot_urdf("ur_description/urdf/ur5_robot.urdf"), 40, 4);
}

#[test]
fn larger_robots_match_pinocchio() {
    for (i, r) in [
        "talos_data/robots/talos_full_v2.urdf",
        "pr2_description/urdf/pr2.urdf",
        "kinova_description/robots/kinova.urdf",
    ]
    .iter()
    .enumerate()
    {
        compare(&sup::robot_urdf(r), 10, 10 + i as u64);
    }
}

#[test]
fn named_positions_mimic_and_errors() {
    let model = RobotModel::from_file(sup::demo_urdf()).unwrap();
    let k = Kinematics::new(&model).unwrap();
    assert_eq!(k.joint_names(), ["j1", "j2", "j3", "j4", "j5"]);
    assert_eq!(k.root_link(), "base_link");
    let p = k.forward_named([("j1", 0.0), ("j2", 0.0), ("j3", 0.0), ("j4", 0.0), ("j5", 0.02)]).unwrap();
    // Fingers: the right one mirrors the left through the mimic joint (multiplier -1).
    let l = p.get("finger_left").unwrap().translation.vector;
    let r = p.get("finger_right").unwrap().translation.vector;
    assert!((l.y - 0.02).abs() < 1e-15 && (r.y + 0.02).abs() < 1e-15, "{l:?} {r:?}");
    // The arm stands straight up at zero: tool0 at 0.1 + 0.16 + 0.40 + 0.35 + 0.15.
    let t = p.get("tool0").unwrap().translation.vector;
    assert!((t.z - 1.16).abs() < 1e-12 && t.x.abs() < 1e-12, "{t:?}");
    assert!(matches!(k.forward_named([("j6", 0.1)]), Err(KinematicsError::MimicSet { .. })));
    assert!(matches!(k.forward_named([("nope", 0.1)]), Err(KinematicsError::UnknownJoint { .. })));
    let e = k.forward_named([("j1", 0.1)]).unwrap_err();
    assert!(matches!(&e, KinematicsError::Missing { missing } if missing.len() == 4), "{e}");
    assert!(matches!(k.forward(&[0.0; 3]), Err(KinematicsError::Count { expected: 5, got: 3, .. })));
    assert!(matches!(k.forward(&[0.0, f64::NAN, 0.0, 0.0, 0.0]), Err(KinematicsError::NonFinite { .. })));
    // A root pose moves everything.
    let root = Isometry3::translation(1.0, 2.0, 3.0);
    let moved = k.forward_from(&[0.0; 5], &root).unwrap();
    assert!((moved.get("tool0").unwrap().translation.vector - (t + root.translation.vector)).norm() < 1e-12);
}

#[test]
fn floating_joints_are_refused_with_their_name() {
    let xml = r#"<robot name="f"><link name="a"/><link name="b"/>
        <joint name="free" type="floating"><parent link="a"/><child link="b"/></joint></robot>"#;
    let model = RobotModel::from_xml(xml, None).unwrap();
    let e = Kinematics::new(&model).unwrap_err();
    assert!(e.to_string().contains("\"free\"") && e.to_string().contains("floating"), "{e}");
}
