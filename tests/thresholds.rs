//! Distance cut-offs and thresholds (issue 15, item 4; docs/thresholds.md): the bounding-sphere
//! lower bound against exact distances (the exhaustive face-pair oracle), the max_distance
//! cut-off against the same monitor without it, config validation, publish_threshold filtering,
//! per-pair diagnostics levels, and FAR on the wire.

use std::path::PathBuf;
use std::sync::Arc;

use link_distance_monitor::geometry::{convex_hull, exhaustive_distance, BoundingSphere, ConvexPolyhedron};
use link_distance_monitor::msgs::{DiagnosticStatus, PairDistance};
use link_distance_monitor::pipeline::diagnostics::{diagnostics_with_limits, pair_limits, NodeFigures, PairLimits};
use link_distance_monitor::pipeline::output::publish_threshold_caveat;
use link_distance_monitor::pipeline::{Monitor, MonitorSettings, PairOutcome, Snapshot};
use link_distance_monitor::ros::params::{NodeParams, ParamValue};
use link_distance_monitor::scene::{BodyId, LinkPoses, Scene, SceneConfig};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};

mod pipeline_support;
use pipeline_support::{demo_scene, repo, rsp_messages};

/// The demo pairs config with `extra` YAML appended and `edit` applied to its text, written to
/// a fresh file (paths made absolute) and loaded.
fn demo_config_text(edit: impl Fn(String) -> String, extra: &str) -> String {
    let text = std::fs::read_to_string(repo("config/demo_pairs.yaml")).unwrap();
    let abs = repo("robots").display().to_string();
    edit(text.replace("../robots", &abs)) + "\n" + extra
}

fn write_config(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ldm_thresholds_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn load(name: &str, text: &str) -> Result<Scene, String> {
    Scene::load(None, &write_config(name, text)).map_err(|e| e.to_string())
}

/// The demo scene with the group `arm` given `group_keys` (YAML `key: value` lines) and
/// `extra` appended.
fn demo_with(name: &str, group_keys: &str, extra: &str) -> Result<Scene, String> {
    let keys = group_keys.to_string();
    let text = demo_config_text(
        move |t| t.replace("    use_srdf: true\n", &format!("    use_srdf: true\n{}", indent(&keys, "    "))),
        extra,
    );
    load(name, &text)
}

fn indent(lines: &str, by: &str) -> String {
    lines.lines().map(|l| format!("{by}{l}\n")).collect()
}

fn random_q(scene: &Scene, rng: &mut impl Rng) -> Vec<f64> {
    let k = scene.kinematics().unwrap();
    k.joint_limits()
        .iter()
        .map(|&(lo, hi)| if lo.is_finite() && hi.is_finite() && hi > lo { rng.random_range(lo..hi) } else { 0.0 })
        .collect()
}

fn feed(m: &mut Monitor, scene: &Scene, q: &[f64], ns: i64) -> LinkPoses {
    let poses = scene.kinematics().unwrap().forward(q).unwrap();
    let (stat, dynamic) = rsp_messages(&poses, ns);
    m.apply_tf(&stat, true);
    assert!(m.apply_tf(&dynamic, false).rejected.is_empty());
    poses
}

fn demo_hulls() -> Vec<ConvexPolyhedron> {
    let scene = demo_scene();
    let ids = (0..scene.links().len()).map(BodyId::Link).chain((0..scene.obstacles().len()).map(BodyId::Obstacle));
    ids.map(|id| scene.hull(id).clone()).collect()
}

fn pose_from(t: [f64; 3], axis_angle: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::from_scaled_axis(Vector3::from(axis_angle)),
    )
}

fn random_hull(points: &[[f64; 3]], scale: f64) -> Option<ConvexPolyhedron> {
    let pts: Vec<Point3<f64>> = points.iter().map(|p| Point3::new(p[0] * scale, p[1] * scale, p[2] * scale)).collect();
    convex_hull(&pts).ok()
}

/// The bound of `a` at `pa` and `b` at `pb`, and the exact (exhaustive) hull distance.
fn bound_and_exact(a: &ConvexPolyhedron, pa: &Isometry3<f64>, b: &ConvexPolyhedron, pb: &Isometry3<f64>) -> (f64, f64) {
    let (sa, sb) = (BoundingSphere::enclosing(a.vertices()).unwrap(), BoundingSphere::enclosing(b.vertices()).unwrap());
    (sa.lower_bound(pa, &sb, pb), exhaustive_distance(a, pa, b, pb).distance)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]

    /// Random hulls (4 to 30 random points, 1 mm to 10 m across) at random poses, often just
    /// beyond touching: the bound is never above the exact distance.
    #[test]
    fn far_lower_bound_never_exceeds_the_exact_distance_random_hulls(
        pa in proptest::collection::vec(proptest::array::uniform3(-1.0f64..1.0), 4..30),
        pb in proptest::collection::vec(proptest::array::uniform3(-1.0f64..1.0), 4..30),
        scale_a in 1e-3f64..10.0, scale_b in 1e-3f64..10.0,
        ta in proptest::array::uniform3(-50.0f64..50.0), ra in proptest::array::uniform3(-3.0f64..3.0),
        dir in proptest::array::uniform3(-1.0f64..1.0), rb in proptest::array::uniform3(-3.0f64..3.0),
        gap in 0.0f64..2.0,
    ) {
        let (Some(a), Some(b)) = (random_hull(&pa, scale_a), random_hull(&pb, scale_b)) else { return Ok(()) };
        let pose_a = pose_from(ta, ra);
        // B placed along a random direction at the spheres' touching distance times (1 + gap):
        // the bound is positive and tight-ish in most cases.
        let (sa, sb) = (BoundingSphere::enclosing(a.vertices()).unwrap(), BoundingSphere::enclosing(b.vertices()).unwrap());
        let d = Vector3::from(dir);
        prop_assume!(d.norm() > 1e-3);
        let rot_b = UnitQuaternion::from_scaled_axis(Vector3::from(rb));
        let ca = pose_a * sa.center;
        let cb_world = ca + d.normalize() * (sa.radius + sb.radius) * (1.0 + gap);
        let pose_b = Isometry3::from_parts(Translation3::from(cb_world.coords - rot_b * sb.center.coords), rot_b);
        let (lb, exact) = bound_and_exact(&a, &pose_a, &b, &pose_b);
        prop_assert!(lb <= exact, "bound {lb} above the exact distance {exact}");
        prop_assert!(lb.is_finite());
    }
}

/// The demo arm's real hulls (links and obstacles), every pair of them at many random poses, and
/// placed at their spheres' touching distance: the bound never exceeds the exact distance, and it
/// is positive (informative) in most of the placements beyond touching.
#[test]
fn far_lower_bound_never_exceeds_the_exact_distance_demo_hulls() {
    let hulls = demo_hulls();
    assert!(hulls.len() >= 8, "{} hulls", hulls.len());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(15);
    let (mut checked, mut positive) = (0, 0);
    for i in 0..hulls.len() {
        for j in 0..hulls.len() {
            for _ in 0..60 {
                let (a, b) = (&hulls[i], &hulls[j]);
                let r = |rng: &mut rand_chacha::ChaCha8Rng| [(); 3].map(|_| rng.random_range(-3.0..3.0));
                let pose_a = pose_from([(); 3].map(|_| rng.random_range(-2.0..2.0)), r(&mut rng));
                let rot_b = UnitQuaternion::from_scaled_axis(Vector3::from(r(&mut rng)));
                let (sa, sb) = (
                    BoundingSphere::enclosing(a.vertices()).unwrap(),
                    BoundingSphere::enclosing(b.vertices()).unwrap(),
                );
                let d = Vector3::from([(); 3].map(|_| rng.random_range(-1.0..1.0))).normalize();
                let gap = rng.random_range(-0.5..1.0);
                let cb = pose_a * sa.center + d * (sa.radius + sb.radius) * (1.0 + gap);
                let pose_b = Isometry3::from_parts(Translation3::from(cb.coords - rot_b * sb.center.coords), rot_b);
                let (lb, exact) = bound_and_exact(a, &pose_a, b, &pose_b);
                assert!(lb <= exact, "hulls {i}, {j}: bound {lb} above the exact distance {exact}");
                checked += 1;
                positive += usize::from(lb > 0.0);
            }
        }
    }
    assert!(positive * 3 > checked, "the bound was positive in {positive} of {checked} placements");
}

/// A box 0.1 m wide at 1 m from another: the exact distance 0.9 m, the sphere bound
/// 1 - 2 * sqrt(3) * 0.05 (an independent value), a little less.
#[test]
fn far_lower_bound_of_two_cubes_is_the_sphere_distance() {
    let cube: Vec<Point3<f64>> =
        (0..8).map(|k| Point3::new(bit(k, 0), bit(k, 1), bit(k, 2)).map(|v| v * 0.1 - 0.05)).collect();
    let h = convex_hull(&cube).unwrap();
    let a = Isometry3::identity();
    let b = Isometry3::translation(1.0, 0.0, 0.0);
    let (lb, exact) = bound_and_exact(&h, &a, &h, &b);
    assert!((exact - 0.9).abs() < 1e-12, "{exact}");
    let want = 1.0 - 2.0 * 3f64.sqrt() * 0.05;
    assert!(lb <= want && lb > want - 1e-12, "{lb} vs {want}");
}

fn bit(k: usize, i: usize) -> f64 {
    ((k >> i) & 1) as f64
}

/// The same random walk of the demo arm through a monitor with max_distance cut-offs and one
/// without: a pair the cut-off lets through has the same outcome (a pair that was FAR before
/// may start from an older face pair: the same distance to 1e-12 m); a FAR pair's bound exceeds
/// its max_distance and never the exact distance.
#[test]
fn pairs_under_max_distance_are_identical_to_no_cutoff() {
    let max = 0.12;
    let cut = Arc::new(demo_with("cut.yaml", &format!("max_distance: {max}"), "").expect("scene with the cut-off"));
    let plain = Arc::new(Scene::load(None, &repo("config/demo_pairs.yaml")).unwrap());
    assert_eq!(cut.pairs().len(), plain.pairs().len());
    let settings = MonitorSettings { max_pose_age: 0.0, ..Default::default() };
    let (mut mc, mut mp) = (Monitor::new(cut.clone(), settings.clone()), Monitor::new(plain.clone(), settings));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let mut q = random_q(&cut, &mut rng);
    let mut was_far = vec![false; cut.pairs().len()];
    let (mut far, mut computed, mut back) = (0, 0, 0);
    for step in 0..300 {
        if step % 60 == 0 {
            q = random_q(&cut, &mut rng);
        } else {
            q.iter_mut().for_each(|v| *v += rng.random_range(-0.03..0.03));
        }
        let ns = (step + 1) * 10_000_000;
        feed(&mut mc, &cut, &q, ns);
        feed(&mut mp, &plain, &q, ns);
        let (sc, sp) = (mc.evaluate(ns), mp.evaluate(ns));
        for (rc, rp) in sc.pairs.iter().zip(&sp.pairs) {
            let p = &cut.pairs()[rc.pair];
            let has_cut = p.thresholds.max_distance.is_some();
            let exact = rp.result().expect("no cut-off: computed").distance;
            match &rc.outcome {
                PairOutcome::Far { lower_bound } => {
                    assert!(has_cut, "pair {} has no max_distance", rc.pair);
                    assert!(*lower_bound > max && *lower_bound <= exact, "bound {lower_bound}, exact {exact}");
                    was_far[rc.pair] = true;
                    far += 1;
                }
                PairOutcome::Computed { result, .. } if was_far[rc.pair] => {
                    let r = rp.result().unwrap();
                    assert_eq!(result.status, r.status);
                    assert!((result.signed_distance - r.signed_distance).abs() <= 1e-12);
                    back += 1;
                }
                _ => {
                    assert_eq!(rc.outcome, rp.outcome, "step {step}, pair {}", rc.pair);
                    computed += 1;
                }
            }
        }
        assert_eq!(sc.closest, sp.closest, "FAR pairs are never the closest (they are beyond it)");
    }
    assert!(far > 100 && computed > 100 && back > 0, "far {far}, computed {computed}, back from far {back}");
}

/// A pair keeps its warm start over FAR updates, publishes FAR with NaN distances and its bound,
/// and a snapshot of FAR pairs only is output.
#[test]
fn far_pairs_keep_their_warm_start_and_go_on_the_wire() {
    // Every group pair cut at 0 m: only the pairs whose spheres overlap are computed.
    let scene = Arc::new(demo_with("far0.yaml", "max_distance: 0.0", "").unwrap());
    let mut m = Monitor::new(scene.clone(), MonitorSettings { max_pose_age: 0.0, ..Default::default() });
    let q0 = vec![0.0; scene.kinematics().unwrap().joint_names().len()];
    feed(&mut m, &scene, &q0, 10_000_000);
    let s0 = m.evaluate(10_000_000);
    let far: Vec<usize> =
        (0..s0.pairs.len()).filter(|&k| matches!(s0.pairs[k].outcome, PairOutcome::Far { .. })).collect();
    assert!(!far.is_empty());
    let msg = s0.to_msg();
    for (k, (r, p)) in s0.pairs.iter().zip(&msg.pairs).enumerate() {
        match &r.outcome {
            PairOutcome::Far { lower_bound } => {
                assert_eq!(p.status, PairDistance::STATUS_FAR);
                assert_eq!(p.exit, "far");
                assert!(!p.has_distance());
                assert!(
                    p.distance.is_nan() && p.signed_distance.is_nan() && p.point_a.x.is_nan() && p.normal.z.is_nan()
                );
                assert_eq!(p.distance_lower_bound, *lower_bound);
                assert!(msg.closest_index != k as i32);
            }
            PairOutcome::Computed { result, .. } => assert_eq!(p.distance_lower_bound, result.distance),
            _ => assert!(p.distance_lower_bound.is_nan()),
        }
    }
    assert_eq!(PairDistance::status_name(PairDistance::STATUS_FAR), "far");
    // A snapshot whose pairs are all FAR is output (it says where they are at least).
    let only_far = Snapshot { pairs: far.iter().map(|&k| s0.pairs[k].clone()).collect(), closest: None, ..s0.clone() };
    assert!(only_far.has_output());

    // The same poses again: a FAR pair stays FAR with the same bound; a pair the cut lets
    // through starts warm from the first update.
    let second = m.evaluate(20_000_000);
    for (a, b) in s0.pairs.iter().zip(&second.pairs) {
        match (&a.outcome, &b.outcome) {
            (PairOutcome::Far { lower_bound: x }, PairOutcome::Far { lower_bound: y }) => assert_eq!(x, y),
            (PairOutcome::Computed { .. }, PairOutcome::Computed { warm_started, .. }) => assert!(warm_started),
            other => panic!("{other:?}"),
        }
    }
}

/// A pair computed (warm start held), then FAR for an update, then computed again: it starts
/// from the face pair of before (warm_started true), because FAR kept it.
#[test]
fn warm_start_survives_far_updates() {
    // The ball obstacle against the links: max_distance 0.05 on the ball's pairs only.
    let text = demo_config_text(
        |t| {
            t.replace(
                "    geometry: {sphere: {radius: 0.08}}\n    against: all\n",
                "    geometry: {sphere: {radius: 0.08}}\n    against: all\n    max_distance: 0.05\n",
            )
        },
        "",
    );
    let scene = Arc::new(load("ball.yaml", &text).unwrap());
    let ball: Vec<usize> =
        (0..scene.pairs().len()).filter(|&i| scene.pairs()[i].thresholds.max_distance == Some(0.05)).collect();
    assert!(!ball.is_empty());
    let mut m = Monitor::new(scene.clone(), MonitorSettings { max_pose_age: 0.0, ..Default::default() });
    let n = scene.kinematics().unwrap().joint_names().len();
    // Search joint configurations where some ball pair is computed (bound <= 0.05), and others where it is FAR.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    let configs: Vec<Vec<f64>> = (0..400).map(|_| random_q(&scene, &mut rng)).collect();
    let mut ns = 0;
    let mut eval = |m: &mut Monitor, q: &[f64]| {
        ns += 10_000_000;
        feed(m, &scene, q, ns);
        m.evaluate(ns)
    };
    let mut probe = Monitor::new(scene.clone(), MonitorSettings { max_pose_age: 0.0, ..Default::default() });
    let mut found = None;
    'search: for near in &configs {
        let s = eval(&mut probe, near);
        for &i in &ball {
            if s.pairs[i].result().is_some() {
                for far in &configs {
                    let t = eval(&mut probe, far);
                    if matches!(t.pairs[i].outcome, PairOutcome::Far { .. }) {
                        found = Some((i, near.clone(), far.clone()));
                        break 'search;
                    }
                }
            }
        }
    }
    let (i, near, far) = found.expect("a ball pair computed in one configuration and FAR in another");
    assert_eq!(near.len(), n);
    let s1 = eval(&mut m, &near);
    assert!(matches!(s1.pairs[i].outcome, PairOutcome::Computed { .. }));
    let s2 = eval(&mut m, &far);
    assert!(matches!(s2.pairs[i].outcome, PairOutcome::Far { .. }));
    let s3 = eval(&mut m, &near);
    let PairOutcome::Computed { result, warm_started } = &s3.pairs[i].outcome else { panic!("{:?}", s3.pairs[i]) };
    assert!(*warm_started, "the warm start of update 1 survived the FAR update");
    assert_eq!(result.signed_distance, s1.pairs[i].result().unwrap().signed_distance);
}

/// Pair entries override the group's keys one by one; obstacles carry their own.
#[test]
fn thresholds_resolve_group_obstacle_and_pair() {
    let extra = "pair_thresholds:\n  - {pair: [forearm, base_link], warn_distance: 0.2}\n  - {pair: [table, wrist], stop_distance: 0.01, max_distance: 0.4}\n";
    let text = demo_config_text(
        |t| {
            t.replace(
                "    use_srdf: true\n",
                "    use_srdf: true\n    max_distance: 0.3\n    warn_distance: 0.05\n    stop_distance: 0.02\n",
            )
            .replace(
                "    against: [forearm, wrist, finger_left, finger_right]\n",
                "    against: [forearm, wrist, finger_left, finger_right]\n    warn_distance: 0.03\n",
            )
        },
        extra,
    );
    let scene = load("resolve.yaml", &text).unwrap();
    let find = |a: &str, b: &str| {
        scene
            .pairs()
            .iter()
            .find(|p| {
                let (x, y) = (scene.body_name(p.a).plain().to_string(), scene.body_name(p.b).plain().to_string());
                (x == a && y == b) || (x == b && y == a)
            })
            .unwrap_or_else(|| panic!("{a}/{b} monitored"))
            .thresholds
    };
    let fb = find("forearm", "base_link");
    assert_eq!((fb.max_distance, fb.warn_distance, fb.stop_distance), (Some(0.3), Some(0.2), Some(0.02)));
    let tw = find("table", "wrist");
    assert_eq!((tw.max_distance, tw.warn_distance, tw.stop_distance), (Some(0.4), Some(0.03), Some(0.01)));
    let tf = find("table", "forearm");
    assert_eq!((tf.max_distance, tf.warn_distance, tf.stop_distance), (None, Some(0.03), None));
    let explicit = find("finger_left", "base_link");
    assert_eq!((explicit.max_distance, explicit.warn_distance, explicit.stop_distance), (None, None, None));
    let lim = pair_limits(&scene, 0.07);
    let k = scene.pairs().iter().position(|p| p.thresholds == explicit).unwrap();
    assert_eq!(lim[k], PairLimits { warn_distance: 0.07, stop_distance: None, max_distance: None });
}

#[test]
fn config_validation_errors_name_file_place_and_key() {
    let group = |keys: &str| demo_with("bad.yaml", keys, "").unwrap_err();
    for (keys, key, what) in [
        ("max_distance: -0.1", "max_distance", "got -0.1"),
        ("warn_distance: .nan", "warn_distance", "got NaN"),
        ("stop_distance: .inf", "stop_distance", "got inf"),
        ("warn_distance: 0.05\nstop_distance: 0.1", "stop_distance", "above warn_distance 0.05"),
    ] {
        let e = group(keys);
        assert!(e.contains("bad.yaml") && e.contains("groups[0] (arm)") && e.contains(key) && e.contains(what), "{e}");
    }
    let e = group("max_distanse: 0.1");
    assert!(e.contains("unknown field") && e.contains("max_distanse"), "{e}");
    // An obstacle's keys.
    let text = demo_config_text(|t| t.replace("    against: all\n", "    against: all\n    stop_distance: -1\n"), "");
    let e = load("obst.yaml", &text).unwrap_err();
    assert!(e.contains("obst.yaml") && e.contains("obstacles[1] (ball)") && e.contains("stop_distance"), "{e}");
    // Pair entries: their own values, merged with the group's, unknown and repeated pairs.
    let pair = |group_keys: &str, entries: &str| {
        demo_with("pairs.yaml", group_keys, &format!("pair_thresholds:\n{entries}")).unwrap_err()
    };
    let e = pair("", "  - {pair: [forearm, base_link], max_distance: -2}\n");
    assert!(
        e.contains("pairs.yaml")
            && e.contains("pair_thresholds[0] (forearm / base_link)")
            && e.contains("max_distance"),
        "{e}"
    );
    let e = pair("warn_distance: 0.05", "  - {pair: [forearm, base_link], stop_distance: 0.08}\n");
    assert!(
        e.contains("pair_thresholds[0] (forearm / base_link")
            && e.contains("stop_distance")
            && e.contains("above warn_distance 0.05"),
        "{e}"
    );
    let e = pair("", "  - {pair: [forearm, nosuch], max_distance: 0.1}\n");
    assert!(
        e.contains("pairs.yaml: pair_thresholds[0]") && e.contains("not a monitored pair") && e.contains("nosuch"),
        "{e}"
    );
    let e = pair(
        "",
        "  - {pair: [forearm, base_link], max_distance: 0.1}\n  - {pair: [base_link, forearm], warn_distance: 0.1}\n",
    );
    assert!(e.contains("pair_thresholds[1]") && e.contains("already given in pair_thresholds[0]"), "{e}");
    // Valid edge values load: 0, equal stop and warn.
    demo_with("ok.yaml", "max_distance: 0\nwarn_distance: 0.05\nstop_distance: 0.05", "").unwrap();
    // SceneConfig alone (no URDF) checks the values too.
    let e = SceneConfig::from_yaml("groups: [{links: all, warn_distance: -0.5}]", None, "mem.yaml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("mem.yaml: groups[0]: warn_distance: must be a finite number of metres >= 0, got -0.5"), "{e}");
}

/// A demo snapshot with some pairs FAR, others computed.
fn mixed_snapshot() -> (Arc<Scene>, Snapshot) {
    let scene = Arc::new(demo_with("mixed.yaml", "max_distance: 0.1", "").unwrap());
    let mut m = Monitor::new(scene.clone(), MonitorSettings { max_pose_age: 0.0, ..Default::default() });
    let q = vec![0.3; scene.kinematics().unwrap().joint_names().len()];
    feed(&mut m, &scene, &q, 10_000_000);
    let s = m.evaluate(10_000_000);
    let far = s.pairs.iter().filter(|r| matches!(r.outcome, PairOutcome::Far { .. })).count();
    assert!(far > 0 && far < s.pairs.len(), "{far} of {} FAR", s.pairs.len());
    (scene, s)
}

#[test]
fn publish_threshold_filters_pairs() {
    let (_, s) = mixed_snapshot();
    // NaN fields compare unequal: compare the printed messages.
    assert_eq!(format!("{:?}", s.to_msg_below(f64::INFINITY)), format!("{:?}", s.to_msg()));
    let mut signed: Vec<f64> = s.pairs.iter().filter_map(|r| r.result().map(|x| x.signed_distance)).collect();
    signed.sort_by(f64::total_cmp);
    // Thresholds at, between and around the computed distances.
    let mut thresholds = vec![-1.0, 0.0, signed[0], signed[signed.len() / 2], signed[signed.len() - 1], 10.0];
    thresholds.push((signed[0] + signed[1]) / 2.0);
    for t in thresholds {
        let msg = s.to_msg_below(t);
        let want: Vec<(String, String)> = s
            .pairs
            .iter()
            .filter(|r| match &r.outcome {
                PairOutcome::Computed { result, .. } => result.signed_distance < t,
                PairOutcome::Far { .. } => false,
                _ => true,
            })
            .map(|r| (r.body_a.plain().to_string(), r.body_b.plain().to_string()))
            .collect();
        let got: Vec<(String, String)> = msg.pairs.iter().map(|p| (p.body_a.clone(), p.body_b.clone())).collect();
        assert_eq!(got, want, "threshold {t}");
        assert!(msg.pairs.iter().all(|p| p.status != PairDistance::STATUS_FAR && p.signed_distance < t));
        // closest_index: the smallest signed distance among those published (none: -1).
        let best = msg
            .pairs
            .iter()
            .enumerate()
            .filter(|(_, p)| p.has_distance())
            .min_by(|a, b| a.1.signed_distance.total_cmp(&b.1.signed_distance))
            .map(|(k, _)| k as i32);
        assert_eq!(msg.closest_index, best.unwrap_or(-1), "threshold {t}");
    }
    // At exactly a pair's signed distance the pair is left out (at or above: not published).
    let at = s.to_msg_below(signed[0]);
    assert!(at.pairs.iter().all(|p| p.signed_distance != signed[0]));
}

/// The node warns when publish_threshold is above a pair's max_distance (a FAR pair left out
/// may then be closer than the threshold), and only then.
#[test]
fn publish_threshold_caveat_names_the_pairs_cut_below_it() {
    let (scene, _) = mixed_snapshot();
    let cut = scene.pairs().iter().filter(|p| p.thresholds.max_distance == Some(0.1)).count();
    assert!(cut > 0);
    assert_eq!(publish_threshold_caveat(&scene, f64::INFINITY), None);
    assert_eq!(publish_threshold_caveat(&scene, 0.1), None, "max_distance 0.1 is not below 0.1");
    assert_eq!(publish_threshold_caveat(&scene, 0.05), None);
    let w = publish_threshold_caveat(&scene, 0.3).expect("a caveat");
    assert!(w.contains(&format!("max_distance of {cut} pairs (lowest 0.1 m)")), "{w}");
}

#[test]
fn publish_threshold_parameter() {
    let d = NodeParams::default();
    assert_eq!(d.publish_threshold, f64::INFINITY);
    assert!(NodeParams::list().contains(&"publish_threshold"));
    let mut p = d.clone();
    p.set("publish_threshold", ParamValue::Double(0.05)).unwrap();
    assert_eq!(p.publish_threshold, 0.05);
    p.set("publish_threshold", ParamValue::Double(-0.01)).unwrap();
    for bad in [f64::NAN, f64::NEG_INFINITY] {
        let e = p.clone().set("publish_threshold", ParamValue::Double(bad)).unwrap_err().to_string();
        assert!(e.contains("publish_threshold"), "{e}");
    }
    let e = NodeParams::from_overrides(&[("publish_threshold".into(), ParamValue::Double(f64::NAN))]).unwrap_err();
    assert!(e.to_string().contains("publish_threshold"), "{e}");
    p.set("publish_threshold", ParamValue::Double(f64::INFINITY)).unwrap();
    assert_eq!(p.publish_threshold, f64::INFINITY);
}

#[test]
fn diagnostics_levels_follow_the_pair_thresholds() {
    let (_, s) = mixed_snapshot();
    let computed: Vec<usize> = (0..s.pairs.len()).filter(|&k| s.pairs[k].result().is_some()).collect();
    let clear: Vec<usize> = computed
        .iter()
        .copied()
        .filter(|&k| {
            let r = s.pairs[k].result().unwrap();
            r.is_exact() && !r.status.penetrates() && r.signed_distance > 0.01
        })
        .collect();
    assert!(clear.len() >= 2, "{clear:?}");
    let (stop_pair, warn_pair) = (s.pairs[clear[0]].pair, s.pairs[clear[1]].pair);
    let d_stop = s.pairs[clear[0]].result().unwrap().signed_distance;
    let d_warn = s.pairs[clear[1]].result().unwrap().signed_distance;
    let far_report = s.pairs.iter().find(|r| matches!(r.outcome, PairOutcome::Far { .. })).unwrap();
    let PairOutcome::Far { lower_bound } = far_report.outcome else { unreachable!() };
    let far_pair = far_report.pair;
    let limits = |i: usize| {
        if i == stop_pair {
            // Stop just above the distance: ERROR; at exactly the distance it would be clear.
            PairLimits { warn_distance: d_stop * 2.0, stop_distance: Some(d_stop.next_up()), max_distance: None }
        } else if i == warn_pair {
            PairLimits { warn_distance: d_warn.next_up(), stop_distance: Some(d_warn), max_distance: None }
        } else if i == far_pair {
            // Not proven clear of the warning distance: WARN.
            PairLimits { warn_distance: lower_bound * 2.0, stop_distance: None, max_distance: Some(0.1) }
        } else {
            PairLimits::default()
        }
    };
    let msg = diagnostics_with_limits(&s, "ldm", &limits, &NodeFigures::default(), 1);
    let status = |k: usize| {
        let r = &s.pairs[k];
        msg.status.iter().find(|x| x.name == format!("ldm: {} / {}", r.body_a.plain(), r.body_b.plain())).unwrap()
    };
    let value = |st: &DiagnosticStatus, key: &str| st.values.iter().find(|v| v.key == key).map(|v| v.value.clone());
    let st = status(clear[0]);
    assert_eq!(st.level, DiagnosticStatus::ERROR, "{st:?}");
    assert!(st.message.contains("below the stop distance"), "{}", st.message);
    assert_eq!(value(st, "stop_distance_m"), Some(d_stop.next_up().to_string()));
    let st = status(clear[1]);
    assert_eq!(st.level, DiagnosticStatus::WARN, "{st:?}");
    assert_eq!(value(st, "warn_distance_m"), Some(d_warn.next_up().to_string()));
    assert_eq!(value(st, "stop_distance_m"), Some(d_warn.to_string()));
    let k_far = s.pairs.iter().position(|r| r.pair == far_pair).unwrap();
    let st = status(k_far);
    assert_eq!(st.level, DiagnosticStatus::WARN, "{st:?}");
    assert_eq!(value(st, "distance_lower_bound_m"), Some(format!("{lower_bound:.9}")));
    assert_eq!(value(st, "max_distance_m"), Some("0.1".into()));
    // The same FAR pair with no thresholds above its bound: OK, with its bound.
    let ok = diagnostics_with_limits(&s, "ldm", &|_| PairLimits::default(), &NodeFigures::default(), 1);
    let st = ok.status.iter().find(|x| x.name == status(k_far).name).unwrap();
    assert_eq!(st.level, DiagnosticStatus::OK, "{st:?}");
    assert!(st.message.contains("far: at least"), "{}", st.message);
    assert_eq!(value(st, "stop_distance_m"), Some("none".into()));
    // Every clear computed pair without thresholds is OK; the summary takes the worst level.
    for &k in &clear {
        let name = status(k).name.clone();
        assert_eq!(ok.status.iter().find(|x| x.name == name).unwrap().level, DiagnosticStatus::OK);
    }
    assert_eq!(msg.status[0].level, DiagnosticStatus::ERROR);
}

/// `replay` of the demo bag with a cut-off: FAR rows in the CSV (no distance), FAR counted in the
/// summary's statuses, and every update still output.
#[test]
fn replay_counts_far_pairs() {
    let cfg = write_config(
        "replay.yaml",
        &demo_config_text(|t| t.replace("    use_srdf: true\n", "    use_srdf: true\n    max_distance: 0.05\n"), ""),
    );
    let csv = cfg.with_file_name("replay.csv");
    let summary = cfg.with_file_name("replay.json");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_link_distance"))
        .current_dir(repo("."))
        .args(["replay", "--bag", "bags/demo_arm.mcap", "--config"])
        .arg(&cfg)
        .arg("--csv")
        .arg(&csv)
        .arg("--summary-json")
        .arg(&summary)
        .arg("--quiet")
        .output()
        .expect("start link_distance");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let far_rows: Vec<&str> = text.lines().filter(|l| l.split(',').nth(6) == Some("far")).collect();
    assert!(!far_rows.is_empty(), "no far row in the CSV");
    assert!(far_rows.iter().all(|l| l.split(',').nth(5) == Some("")), "a far row with a distance: {:?}", far_rows[0]);
    // The summary's statuses column counts them: some pair went through `far N`.
    assert!(stdout.lines().any(|l| l.contains(" far ")), "{stdout}");
    assert!(stdout.contains("1601 updates"), "every update is output: {stdout}");
    // Pairs FAR in every update are not a problem: not warned about as "never had a distance".
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    let pairs = json["pairs"].as_array().expect("pairs");
    let always_far = pairs.iter().filter(|p| p["statuses"] == serde_json::json!({"far": 1601})).count();
    assert!(always_far > 0, "{json}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("never had a distance"), "{stderr}");
}
