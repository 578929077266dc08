//! Distances between scene bodies, as the pipeline's monitor computes them: QLDPA on the demo
//! arm's pairs agrees with the exhaustive oracle, never exceeds the distance between the true
//! collision points, and for the ball obstacle (a sphere primitive) lies within its stated error
//! below the true clearance.

mod scene_support;

use std::sync::Arc;

use link_distance_monitor::geometry::{exhaustive_distance, ContactStatus};
use link_distance_monitor::msgs::{Header, JointState, Time};
use link_distance_monitor::pipeline::{Monitor, MonitorSettings, PairOutcome, PoseInput};
use link_distance_monitor::scene::{
    link_collision_points, simplify::distance_to_hull, BodyId, BuildOptions, MeshCache, RobotModel, Scene, SceneConfig,
};
use nalgebra::Point3;
use rand::{Rng, SeedableRng};
use scene_support as sup;

fn demo() -> (Arc<Scene>, RobotModel, SceneConfig) {
    let cfg = SceneConfig::from_file(sup::demo_config()).unwrap();
    let model = RobotModel::from_file(sup::demo_urdf()).unwrap();
    (Arc::new(Scene::build(&model, &cfg, &sup::demo_search()).unwrap()), model, cfg)
}

#[test]
fn pair_distances_agree_with_the_oracle_and_are_conservative() {
    let (scene, model, cfg) = demo();
    let k = scene.kinematics().unwrap();
    let cache = MeshCache::default();
    let opts = BuildOptions::from_config(&cfg);
    let points: Vec<Vec<Point3<f64>>> = scene
        .links()
        .iter()
        .map(|l| link_collision_points(&model, &l.name, &sup::demo_search(), &opts, &cache).unwrap().points)
        .collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    // Joint states in, each update warm-started from the previous one's results (staleness off:
    // the stamps are made up).
    let settings = MonitorSettings {
        input: PoseInput::JointStates,
        max_pose_age: 0.0,
        max_future_stamp: 0.0,
        ..Default::default()
    };
    let mut monitor = Monitor::new(scene.clone(), settings);
    for step in 0..25 {
        let q: Vec<f64> = k
            .joint_limits()
            .iter()
            .map(
                |&(lo, hi)| {
                    if lo.is_finite() && hi > lo {
                        rng.random_range(lo..=hi)
                    } else {
                        rng.random_range(-3.0..3.0)
                    }
                },
            )
            .collect();
        let poses = k.forward(&q).unwrap();
        let ns = (step + 1) * 10_000_000;
        let header = Header { stamp: Time::from_nanos(ns), frame_id: String::new() };
        monitor
            .apply_joint_state(&JointState {
                header,
                name: k.joint_names().to_vec(),
                position: q,
                ..Default::default()
            })
            .unwrap();
        let snapshot = monitor.evaluate(ns);
        assert_eq!(snapshot.pairs.len(), scene.pairs().len());
        for report in &snapshot.pairs {
            let pair = &scene.pairs()[report.pair];
            let PairOutcome::Computed { result: r, warm_started } = &report.outcome else {
                panic!("step {step}: {report:?}")
            };
            assert_eq!(*warm_started, step > 0, "step {step}: warm start from the previous update");
            let (pa, pb) = (scene.body_pose(pair.a, &poses).unwrap(), scene.body_pose(pair.b, &poses).unwrap());
            let oracle = exhaustive_distance(scene.hull(pair.a), &pa, scene.hull(pair.b), &pb);
            let what = format!("step {step} {} -- {}", scene.body_name(pair.a), scene.body_name(pair.b));
            assert!(
                (r.distance - oracle.distance).abs() <= 1e-9,
                "{what}: qldpa {} oracle {}",
                r.distance,
                oracle.distance
            );
            // Hulls contain the collision points: the hull distance is at most the points' distance.
            if let (BodyId::Link(a), BodyId::Link(b)) = (pair.a, pair.b) {
                let wa: Vec<Point3<f64>> = points[a].iter().map(|p| pa * p).collect();
                let wb: Vec<Point3<f64>> = points[b].iter().map(|p| pb * p).collect();
                let mut best = f64::INFINITY;
                for x in &wa {
                    for y in &wb {
                        best = best.min((x - y).norm());
                    }
                }
                assert!(r.distance <= best + 1e-12, "{what}: hull distance {} > point distance {best}", r.distance);
            }
        }
    }
}

#[test]
fn sphere_obstacle_distance_is_within_its_error_below_the_true_clearance() {
    let (scene, _, _) = demo();
    let k = scene.kinematics().unwrap();
    let ball = scene.obstacles().iter().position(|o| o.name == "ball").unwrap();
    let err = scene.obstacles()[ball].approximation_error;
    let (center, radius) = (Point3::new(0.35, 0.25, 0.3), 0.08);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
    let mut checked = 0;
    for _ in 0..30 {
        let q: Vec<f64> = (0..5).map(|i| if i == 4 { 0.01 } else { rng.random_range(-1.5..1.5) }).collect();
        let poses = k.forward(&q).unwrap();
        let results = sup::monitor_distances(&scene, &poses).unwrap();
        for (pair, r) in scene.pairs().iter().zip(&results) {
            let (BodyId::Obstacle(o), BodyId::Link(l)) = (pair.a, pair.b) else { continue };
            if o != ball {
                continue;
            }
            // True clearance between the ball and the link's hull: dist(centre, hull) - radius.
            let pl = scene.body_pose(pair.b, &poses).unwrap();
            let c_local = pl.inverse() * center;
            let d_center = distance_to_hull(&scene.links()[l].hull, &c_local);
            let truth = (d_center - radius).max(0.0);
            assert!(
                r.distance <= truth + 1e-12,
                "ball -- {}: reported {} overstates the clearance {truth}",
                scene.links()[l].name,
                r.distance
            );
            assert!(
                r.distance >= truth - err - 1e-12,
                "ball -- {}: reported {} more than the error {err} below {truth}",
                scene.links()[l].name,
                r.distance
            );
            checked += 1;
        }
    }
    assert!(checked >= 30 * 7);
}

#[test]
fn closed_gripper_fingers_touch() {
    let cfg = SceneConfig::from_yaml("pairs: [[finger_left, finger_right]]", None, "t.yaml").unwrap();
    let model = RobotModel::from_file(sup::demo_urdf()).unwrap();
    let scene = Arc::new(Scene::build(&model, &cfg, &sup::demo_search()).unwrap());
    let k = scene.kinematics().unwrap();
    let closed = sup::monitor_distances(&scene, &k.forward(&[0.0, 0.0, 0.0, 0.0, 0.0]).unwrap()).unwrap();
    assert!(closed[0].distance.abs() < 1e-12 && closed[0].status == ContactStatus::Touching, "{:?}", closed[0]);
    let open = sup::monitor_distances(&scene, &k.forward(&[0.0, 0.0, 0.0, 0.0, 0.015]).unwrap()).unwrap();
    assert!((open[0].distance - 0.03).abs() < 1e-9, "{}", open[0].distance);
}
