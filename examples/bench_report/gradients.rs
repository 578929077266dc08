//! Section 10: what gradient rows (`publish_jacobians`, issue 15) cost per pair, on the demo arm
//! and the Panda, cold (a query at random joint positions) and tracking (warm starts along a
//! smooth trajectory). With and without rows are timed interleaved, configuration by
//! configuration, on the same monitor state, so the ratio is not a drift of the machine.

use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use link_distance_monitor::msgs::{Header, JointState, Time};
use link_distance_monitor::pipeline::{EvalTime, Monitor, MonitorSettings, PoseInput};
use link_distance_monitor::scene::Scene;
use rand::{Rng, SeedableRng};

use crate::families::example_robot_data;
use crate::report::machine;

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// (label, scene) of the robots measured.
fn scenes() -> Vec<(String, Result<Arc<Scene>, String>)> {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let demo = Scene::load(Some(&repo.join("robots/demo/demo_arm.urdf")), &repo.join("config/demo_pairs.yaml"))
        .map(Arc::new)
        .map_err(|e| e.to_string());
    let panda = example_robot_data().and_then(|erd| {
        Scene::load_with(
            Some(&erd.join("robots/panda_description/urdf/panda.urdf")),
            &repo.join("tests/fixtures/bags/panda_pairs.yaml"),
            &[erd.parent().map(Path::to_path_buf).unwrap_or_default()],
        )
        .map(Arc::new)
        .map_err(|e| e.to_string())
    });
    vec![("demo arm".into(), demo), ("Panda".into(), panda)]
}

/// Random positions within the limits (unbounded joints in [-π, π]).
fn random_q(scene: &Scene, rng: &mut impl Rng) -> Vec<f64> {
    let k = scene.kinematics().expect("kinematics");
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
        .collect()
}

/// Per-pair times (ns) without and with rows, one entry per configuration.
struct Timing {
    without: Vec<f64>,
    with: Vec<f64>,
    ratios: Vec<f64>,
}

/// Cold: `query_joint_positions` at each random configuration, `batch` calls without rows then
/// `batch` with (order alternating per configuration).
fn cold(scene: &Arc<Scene>, configs: usize, batch: usize) -> Timing {
    let monitor = Monitor::new(scene.clone(), MonitorSettings::default());
    let k = scene.kinematics().unwrap();
    let all: Vec<usize> = (0..scene.pairs().len()).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(15);
    let mut t = Timing { without: vec![], with: vec![], ratios: vec![] };
    for c in 0..configs {
        let q = random_q(scene, &mut rng);
        let named: Vec<(String, f64)> = k.joint_names().iter().cloned().zip(q).collect();
        let time = |rows: bool| {
            let start = Instant::now();
            for _ in 0..batch {
                std::hint::black_box(
                    monitor.query_joint_positions(&all, &named, rows, EvalTime::ClockNotStarted).unwrap(),
                );
            }
            start.elapsed().as_nanos() as f64 / (batch * all.len()) as f64
        };
        let (a, b) = if c % 2 == 0 {
            let a = time(false);
            (a, time(true))
        } else {
            let b = time(true);
            (time(false), b)
        };
        t.without.push(a);
        t.with.push(b);
        t.ratios.push(b / a);
    }
    t
}

/// Tracking: two monitors under joint-state input follow the same smooth trajectory, one with
/// rows; each step is evaluated by both, in alternating order.
fn tracking(scene: &Arc<Scene>, steps: usize) -> Timing {
    let k = scene.kinematics().unwrap();
    let settings = |jacobians| MonitorSettings {
        input: PoseInput::JointStates,
        max_pose_age: 0.0,
        jacobians,
        ..Default::default()
    };
    let (mut plain, mut rows) =
        (Monitor::new(scene.clone(), settings(false)), Monitor::new(scene.clone(), settings(true)));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(16);
    let (q0, q1) = (random_q(scene, &mut rng), random_q(scene, &mut rng));
    let pairs = scene.pairs().len() as f64;
    let mut t = Timing { without: vec![], with: vec![], ratios: vec![] };
    for s in 0..steps {
        let f = s as f64 / steps as f64;
        let q: Vec<f64> = q0.iter().zip(&q1).map(|(a, b)| a + (b - a) * f).collect();
        let ns = 1_000_000_000 + s as i64 * 1_000_000;
        let js = JointState {
            header: Header { stamp: Time::from_nanos(ns), frame_id: String::new() },
            name: k.joint_names().to_vec(),
            position: q,
            velocity: vec![0.1; k.joint_names().len()],
            effort: vec![],
        };
        plain.apply_joint_state(&js).unwrap();
        rows.apply_joint_state(&js).unwrap();
        let time = |m: &mut Monitor| {
            let start = Instant::now();
            std::hint::black_box(m.evaluate(ns));
            start.elapsed().as_nanos() as f64 / pairs
        };
        let (a, b) = if s % 2 == 0 {
            let a = time(&mut plain);
            (a, time(&mut rows))
        } else {
            let b = time(&mut rows);
            (time(&mut plain), b)
        };
        t.without.push(a);
        t.with.push(b);
        t.ratios.push(b / a);
    }
    t
}

/// The report: markdown with a `## Result` section.
pub(crate) fn gradient_report(quick: bool) -> String {
    let (configs, batch, steps) = if quick { (5, 2, 50) } else { (200, 10, 5000) };
    let mut md = String::new();
    writeln!(md, "# Gradient rows: cost per pair\n").unwrap();
    writeln!(md, "Generated by `cargo run --release --example bench_report -- --gradients` (also part of the full run); every figure is measured by that run.\n").unwrap();
    writeln!(md, "- Machine: {}", machine()).unwrap();
    writeln!(md, "- Mode: {}.", if quick { "quick (harness check only)" } else { "full" }).unwrap();
    writeln!(md, "- Cold: `Monitor::query_joint_positions` over every monitored pair at {configs} random configurations, {batch} calls without rows then {batch} with (the order alternating per configuration); the pipeline's whole cost per pair (forward kinematics, QLDPA, and with rows: the row, the angular columns where the witness set is not a point, the joint positions).").unwrap();
    writeln!(md, "- Tracking: two monitors under joint-state input (warm starts) along the same {steps}-step straight-line trajectory between two random configurations, one with rows and joint velocities (so each row also gets its distance rate); each step evaluated by both, in alternating order.").unwrap();
    writeln!(md, "- Figures: medians over configurations (steps) of ns per pair; the ratio column is the median of the per-configuration ratios.\n").unwrap();
    writeln!(md, "## Result\n").unwrap();
    writeln!(md, "| robot | pairs | joints | cold without rows ns/pair | cold with rows ns/pair | cold ratio | tracking without ns/pair | tracking with ns/pair | tracking ratio |").unwrap();
    writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|---:|").unwrap();
    for (label, scene) in scenes() {
        match scene {
            Ok(scene) => {
                let c = cold(&scene, configs, batch);
                let t = tracking(&scene, steps);
                writeln!(
                    md,
                    "| {label} | {} | {} | {:.0} | {:.0} | {:.2} | {:.0} | {:.0} | {:.2} |",
                    scene.pairs().len(),
                    scene.kinematics().map_or(0, |k| k.joint_names().len()),
                    median(c.without),
                    median(c.with),
                    median(c.ratios),
                    median(t.without),
                    median(t.with),
                    median(t.ratios)
                )
                .unwrap();
            }
            Err(e) => writeln!(md, "| {label} | not measured: {e} | | | | | | | |").unwrap(),
        }
    }
    md
}
