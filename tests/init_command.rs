//! `link_distance init`: the generated config loads as `hull`, `replay` and the node load it, and
//! every decision written in it is checked independently: at configurations the test draws with
//! its own generator, with parry3d's GJK distance (not QLDPA), a pair excluded as proven far is
//! never within `keep_below`, a pair excluded as always in contact is in contact, and a monitored
//! pair's recorded closest configuration really is that close. The kinematic motion bound the
//! proofs stand on is checked against displacements of forward kinematics. Runs on the demo arm
//! and on example-robot-data robots (the Panda and the UR5 with their SRDFs).

mod scene_support;

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use link_distance_monitor::cli::init::{run_init, InitOptions, InitOutcome};
use link_distance_monitor::geometry::ConvexPolyhedron;
use link_distance_monitor::scene::{BodyId, Kinematics, RobotModel, Scene};
use link_distance_monitor::survey::proof::ProofOutcome;
use link_distance_monitor::survey::srdf_compare::SrdfFinding;
use link_distance_monitor::survey::survey_ranges;
use link_distance_monitor::survey::{PairSurvey, SurveyOptions, Verdict};
use nalgebra::Isometry3;
use scene_support as sup;

/// The test's own configuration generator (xorshift64*, unrelated to the ChaCha stream `init`
/// samples with), uniform within `ranges`.
struct TestSampler(u64);

impl TestSampler {
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn config(&mut self, ranges: &[(f64, f64)]) -> Vec<f64> {
        ranges.iter().map(|&(lo, hi)| lo + (hi - lo) * self.unit()).collect()
    }
}

fn parry_shape(h: &ConvexPolyhedron) -> parry3d_f64::shape::ConvexPolyhedron {
    let pts: Vec<_> = h.vertices().iter().map(|p| parry3d_f64::math::Vector::new(p.x, p.y, p.z)).collect();
    parry3d_f64::shape::ConvexPolyhedron::from_convex_hull(&pts).expect("parry builds the hull")
}

fn parry_pose(p: &Isometry3<f64>) -> parry3d_f64::math::Pose {
    let (t, q) = (p.translation.vector, p.rotation.quaternion());
    parry3d_f64::math::Pose::from_parts(
        parry3d_f64::math::Vector::new(t.x, t.y, t.z),
        parry3d_f64::math::Rotation::from_xyzw(q.i, q.j, q.k, q.w),
    )
}

/// parry3d's distance of two links' hulls at `q` (0 when they intersect).
struct Oracle<'a> {
    scene: &'a Scene,
    kin: &'a Kinematics,
    shapes: Vec<parry3d_f64::shape::ConvexPolyhedron>,
}

impl<'a> Oracle<'a> {
    fn new(scene: &'a Scene) -> Self {
        let kin = scene.kinematics().expect("kinematics");
        Oracle { scene, kin, shapes: scene.links().iter().map(|l| parry_shape(&l.hull)).collect() }
    }
    fn index(&self, name: &str) -> usize {
        self.scene.links().iter().position(|l| l.name == name).unwrap_or_else(|| panic!("no body {name}"))
    }
    fn distance(&self, a: &str, b: &str, q: &[f64]) -> f64 {
        let poses = self.kin.forward(q).expect("forward kinematics");
        let (ia, ib) = (self.index(a), self.index(b));
        let pa = parry_pose(poses.get(a).unwrap());
        let pb = parry_pose(poses.get(b).unwrap());
        parry3d_f64::query::distance(&pa, &self.shapes[ia], &pb, &self.shapes[ib]).expect("parry distance").distance
    }
}

/// parry's GJK stops within about this of the true distance.
const PARRY_TOL: f64 = 1e-6;

fn scratch(name: &str) -> PathBuf {
    let d = sup::scratch(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn options(urdf: &Path, out: &Path, samples: usize) -> InitOptions {
    InitOptions {
        urdf: urdf.to_path_buf(),
        srdf: None,
        no_srdf: false,
        out: Some(out.to_path_buf()),
        force: false,
        package_paths: Vec::new(),
        survey: SurveyOptions { samples, seed: 5, ..Default::default() },
        drop_far: false,
        keep_unproven_contact: false,
        use_srdf: false,
        report: None,
        quiet: true,
        command_line: "link_distance init (test)".into(),
    }
}

fn key(a: &str, b: &str) -> (String, String) {
    if a <= b {
        (a.into(), b.into())
    } else {
        (b.into(), a.into())
    }
}

/// Loads the generated config as every other command does and checks every decision in it.
fn check_outcome(out: &Path, outcome: &InitOutcome, extra_package_paths: &[PathBuf], test_samples: usize) {
    let scene = Scene::load_with(None, out, extra_package_paths).unwrap_or_else(|e| panic!("the config loads: {e}"));
    let loaded: HashSet<(String, String)> =
        scene.pairs().iter().map(|p| key(scene.body_name(p.a).plain(), scene.body_name(p.b).plain())).collect();
    let monitored: HashSet<(String, String)> = outcome.monitored.iter().map(|(a, b)| key(a, b)).collect();
    assert_eq!(loaded, monitored, "the loaded config monitors exactly the pairs init decided");
    assert!(scene.pairs().iter().all(|p| matches!((p.a, p.b), (BodyId::Link(_), BodyId::Link(_)))));

    let urdf = std::fs::canonicalize(outcome_urdf(out)).unwrap();
    let model = RobotModel::from_file(&urdf).unwrap();
    for (a, b) in model.adjacent_pairs() {
        assert!(!monitored.contains(&key(a, b)), "adjacent pair [{a}, {b}] is not monitored");
    }
    // The survey of every pair, on a scene of all candidates (the monitored scene lacks the
    // excluded links' partners).
    let all = init_scene(out, extra_package_paths);
    let oracle = Oracle::new(&all);
    // The survey's ranges (the limits; continuous joints over the turn that covers their motion).
    let ranges = outcome.survey.ranges.clone();
    let mut rng = TestSampler(0x9e37_79b9_7f4a_7c15);
    let configs: Vec<Vec<f64>> = (0..test_samples).map(|_| rng.config(&ranges)).collect();
    let keep = outcome.survey.keep_below;
    let mut checked = [0usize; 4];
    for p in &outcome.survey.pairs {
        match p.verdict {
            Verdict::NeverWithin { proven: true } => {
                checked[0] += 1;
                for q in &configs {
                    let d = oracle.distance(&p.a, &p.b, q);
                    assert!(
                        d >= keep - PARRY_TOL,
                        "[{}, {}] proven never within {keep} m, but {d} m at {q:?}",
                        p.a,
                        p.b
                    );
                }
            }
            Verdict::AlwaysInContact { .. } => {
                checked[1] += 1;
                for q in &configs {
                    let d = oracle.distance(&p.a, &p.b, q);
                    assert!(
                        d <= PARRY_TOL,
                        "[{}, {}] excluded as always in contact, but {d} m apart at {q:?}",
                        p.a,
                        p.b
                    );
                }
            }
            Verdict::FixedRelativePose => {
                checked[2] += 1;
                for q in configs.iter().take(50) {
                    let d = oracle.distance(&p.a, &p.b, q);
                    assert!(
                        (d - p.closest).abs() <= PARRY_TOL,
                        "[{}, {}] fixed at {} m, but {d} m",
                        p.a,
                        p.b,
                        p.closest
                    );
                }
            }
            Verdict::Monitor => {
                checked[3] += 1;
                // Its recorded closest configuration is really that close (or in contact).
                let d = oracle.distance(&p.a, &p.b, &p.closest_at);
                assert!(
                    d < keep + PARRY_TOL,
                    "[{}, {}] monitored: closest {} at {:?}, parry {d}",
                    p.a,
                    p.b,
                    p.closest,
                    p.closest_at
                );
                if p.closest > 0.0 {
                    assert!(
                        (d - p.closest).abs() <= PARRY_TOL,
                        "[{}, {}]: closest {} but parry {d}",
                        p.a,
                        p.b,
                        p.closest
                    );
                } else {
                    assert!(d <= PARRY_TOL, "[{}, {}]: in contact at closest_at, parry {d}", p.a, p.b);
                }
            }
            Verdict::NeverWithin { proven: false } => {
                assert!(p.closest >= keep && p.in_contact == 0);
                assert!(monitored.contains(&key(&p.a, &p.b)), "a pair far in samples only is kept");
            }
        }
        if let Some(r) = &p.proof {
            if let ProofOutcome::Proven { bound, .. } = r.outcome {
                if matches!(p.verdict, Verdict::NeverWithin { .. }) {
                    assert!(bound >= keep && bound <= p.closest + 1e-9, "[{}, {}]: bound {bound}", p.a, p.b);
                }
            }
        }
    }
    eprintln!(
        "{}: checked {} proven-far, {} always-in-contact, {} fixed, {} monitored pairs at {test_samples} configurations",
        outcome.survey.robot, checked[0], checked[1], checked[2], checked[3]
    );
}

/// The config's URDF, as the config names it.
fn outcome_urdf(out: &Path) -> PathBuf {
    let cfg = link_distance_monitor::scene::SceneConfig::from_file(out).unwrap();
    cfg.resolve_path(cfg.urdf.as_ref().unwrap())
}

/// The scene of every candidate pair of the config's robot (its group without `exclude`).
fn init_scene(out: &Path, extra: &[PathBuf]) -> Scene {
    let mut cfg = link_distance_monitor::scene::SceneConfig::from_file(out).unwrap();
    cfg.exclude.clear();
    cfg.srdf = None;
    for g in &mut cfg.groups {
        g.use_srdf = false;
    }
    let model = RobotModel::from_file(outcome_urdf(out)).unwrap();
    let mut paths: Vec<PathBuf> = cfg.package_paths.iter().map(|p| cfg.resolve_path(p)).collect();
    paths.extend(extra.iter().cloned());
    Scene::build(&model, &cfg, &link_distance_monitor::scene::PackageSearch::new(paths)).unwrap()
}

#[test]
fn demo_arm_config_loads_and_every_decision_holds_independently() {
    let dir = scratch("init_demo");
    let out = dir.join("demo_pairs.yaml");
    let mut opts = options(&sup::demo_urdf(), &out, 3000);
    opts.report = Some(dir.join("report.json"));
    let outcome = run_init(&opts, &mut Vec::new()).unwrap_or_else(|e| panic!("{e}"));
    // The demo arm has pairs of each kind the survey can prove far, and the SRDF next to it.
    assert!(outcome.survey.pairs.iter().any(|p| p.verdict == Verdict::NeverWithin { proven: true }));
    let (srdf, cmp) = outcome.srdf.as_ref().expect("demo_arm.srdf is next to the URDF");
    assert!(srdf.ends_with("demo_arm.srdf"));
    assert_eq!(cmp.entries.len(), 3);
    check_outcome(&out, &outcome, &[], 4000);
    // The report carries the same survey.
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["survey"]["pairs"].as_array().unwrap().len(), outcome.survey.pairs.len());
    assert_eq!(report["monitored"].as_array().unwrap().len(), outcome.monitored.len());
}

#[test]
fn example_robot_data_panda_and_ur5_configs_hold_and_their_srdfs_are_compared() {
    let erd = sup::example_robot_data();
    for (urdf, srdf) in [
        ("panda_description/urdf/panda.urdf", "panda_description/srdf/panda.srdf"),
        ("ur_description/urdf/ur5_robot.urdf", "ur_description/srdf/ur5.srdf"),
    ] {
        let name = Path::new(urdf).file_stem().unwrap().to_string_lossy().to_string();
        let dir = scratch(&format!("init_{name}"));
        let out = dir.join("pairs.yaml");
        let mut opts = options(&sup::robot_urdf(urdf), &out, 2000);
        opts.srdf = Some(sup::robot_urdf(srdf));
        opts.package_paths = vec![erd.clone()];
        let outcome = run_init(&opts, &mut Vec::new()).unwrap_or_else(|e| panic!("{name}: {e}"));
        check_outcome(&out, &outcome, std::slice::from_ref(&erd), 1500);

        // The SRDF comparison, checked against the URDF and parry.
        let (_, cmp) = outcome.srdf.as_ref().unwrap();
        let model = RobotModel::from_file(sup::robot_urdf(urdf)).unwrap();
        let adjacent: HashSet<_> = model.adjacent_pairs().into_iter().map(|(a, b)| key(a, b)).collect();
        let all = init_scene(&out, std::slice::from_ref(&erd));
        let oracle = Oracle::new(&all);
        let by_pair: std::collections::HashMap<_, &PairSurvey> =
            outcome.survey.pairs.iter().map(|p| (key(&p.a, &p.b), p)).collect();
        assert!(!cmp.entries.is_empty());
        for e in &cmp.entries {
            let k = key(&e.link1, &e.link2);
            match &e.finding {
                SrdfFinding::Agrees { why } if why == "adjacent" => assert!(adjacent.contains(&k), "{k:?}"),
                SrdfFinding::DisabledButClose { in_contact, closest, .. } => {
                    let p = by_pair[&k];
                    let d = oracle.distance(&e.link1, &e.link2, &p.closest_at);
                    if *in_contact > 0 {
                        assert!(d <= PARRY_TOL, "{k:?}: SRDF-disabled pair in contact per init, parry {d}");
                    } else {
                        assert!((d - closest).abs() <= PARRY_TOL && d < outcome.survey.keep_below, "{k:?}: {d}");
                    }
                }
                _ => {}
            }
        }
    }
}

#[test]
fn the_motion_bound_of_the_proofs_holds_on_real_kinematics() {
    let erd = sup::example_robot_data();
    let robots = [
        (sup::demo_urdf(), vec![sup::repo().join("robots/demo")]),
        (sup::robot_urdf("panda_description/urdf/panda.urdf"), vec![erd.clone()]),
        (sup::robot_urdf("ur_description/urdf/ur5_robot.urdf"), vec![erd.clone()]),
        // A path up and down through the root, a prismatic mimic (negative multiplier, offset)
        // on one side, a continuous mimic (multiplier -2) and a prismatic joint on the other, one
        // variable driving three joints.
        (sup::fixture("init_mimic_chain.urdf"), vec![]),
    ];
    for (urdf, paths) in robots {
        let model = RobotModel::from_file(&urdf).unwrap();
        let kin = Kinematics::new(&model).unwrap();
        let (ranges, _) = survey_ranges(&kin);
        let cfg = link_distance_monitor::scene::SceneConfig::from_yaml(
            "groups: [{name: all, links: all, skip_adjacent: false}]",
            None,
            "test",
        )
        .unwrap();
        let scene = Scene::build(&model, &cfg, &link_distance_monitor::scene::PackageSearch::new(paths)).unwrap();
        let mut rng = TestSampler(42);
        let mut worst: f64 = 0.0;
        for _ in 0..300 {
            let q = rng.config(&ranges);
            // A nearby and a far second configuration.
            let near: Vec<f64> =
                q.iter().zip(&ranges).map(|(v, (lo, hi))| (v + 0.05 * (rng.unit() - 0.5)).clamp(*lo, *hi)).collect();
            let far = rng.config(&ranges);
            let (p0, p1, p2) = (kin.forward(&q).unwrap(), kin.forward(&near).unwrap(), kin.forward(&far).unwrap());
            for a in scene.links() {
                for b in scene.links() {
                    if a.name == b.name {
                        continue;
                    }
                    let radius = b.hull.vertices().iter().map(|v| v.coords.norm()).fold(0.0, f64::max);
                    let rates = kin.relative_motion_rates(&a.name, &b.name, radius, &ranges).unwrap();
                    for (p, q2) in [(&p1, &near), (&p2, &far)] {
                        let rel0 = p0.get(&a.name).unwrap().inverse() * p0.get(&b.name).unwrap();
                        let rel1 = p.get(&a.name).unwrap().inverse() * p.get(&b.name).unwrap();
                        let bound: f64 = rates.iter().zip(q.iter().zip(q2)).map(|(l, (x, y))| l * (x - y).abs()).sum();
                        for v in b.hull.vertices() {
                            let moved = ((rel1 * v) - (rel0 * v)).norm();
                            assert!(
                                moved <= bound + 1e-9,
                                "{}: {} in {}'s frame moved {moved} m, bound {bound}",
                                model.name(),
                                b.name,
                                a.name
                            );
                            if bound > 0.0 {
                                worst = worst.max(moved / bound);
                            }
                        }
                    }
                }
            }
        }
        // The bound is not vacuous: some motion uses a fair share of it.
        assert!(worst > 0.2, "{}: largest displacement / bound only {worst}", model.name());
    }
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_link_distance"))
}

#[test]
fn cli_refuses_to_overwrite_writes_stdout_and_repeats_with_the_seed() {
    let dir = scratch("init_cli");
    let out = dir.join("arm.yaml");
    let urdf = sup::demo_urdf();
    let run = |extra: &[&str]| {
        let mut c = bin();
        c.args(["init", "--urdf"]).arg(&urdf).args(["--samples", "400", "--quiet"]).args(extra);
        c.output().unwrap()
    };
    let o = run(&["--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("wrote") && stdout.contains("next: link_distance hull --config"), "{stdout}");
    let first = std::fs::read_to_string(&out).unwrap();
    // Refused without --force, and the file is untouched.
    let again = run(&["--out", out.to_str().unwrap(), "--seed", "9"]);
    assert_eq!(again.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&again.stderr).contains("exists; pass --force"));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), first);
    // `--out -`: the config on stdout, the same text for the same seed (paths aside: stdout's
    // are relative to the working directory, here the test's).
    let a = run(&["--out", "-"]);
    let b = run(&["--out", "-"]);
    assert!(a.status.success());
    assert_eq!(a.stdout, b.stdout);
    let text = String::from_utf8_lossy(&a.stdout);
    // The command line (line 2) differs in --out.
    let strip = |t: &str| {
        t.lines()
            .enumerate()
            .filter(|(i, l)| *i != 1 && !l.starts_with("urdf:") && !l.starts_with("package_paths:"))
            .map(|(_, l)| l)
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert!(text.lines().nth(1).unwrap().starts_with("#   link_distance init --urdf "), "{text}");
    assert_eq!(strip(&text), strip(&first));
    // Bad values are usage errors.
    let bad = run(&["--out", "-", "--keep-below", "-1"]);
    assert_eq!(bad.status.code(), Some(2));
    let zero = bin().args(["init", "--urdf"]).arg(&urdf).args(["--samples", "0"]).output().unwrap();
    assert_eq!(zero.status.code(), Some(2));
    let missing = bin().args(["init", "--urdf", "/nonexistent/robot.urdf"]).output().unwrap();
    assert_eq!(missing.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("/nonexistent/robot.urdf"));
}

#[test]
fn use_srdf_and_drop_far_change_exactly_the_pairs_they_say() {
    let dir = scratch("init_flags");
    let plain = dir.join("plain.yaml");
    let with_srdf = dir.join("srdf.yaml");
    let base = run_init(&options(&sup::demo_urdf(), &plain, 1500), &mut Vec::new()).unwrap();
    let mut o = options(&sup::demo_urdf(), &with_srdf, 1500);
    o.use_srdf = true;
    o.drop_far = true;
    let flagged = run_init(&o, &mut Vec::new()).unwrap();
    let text = std::fs::read_to_string(&with_srdf).unwrap();
    assert!(text.contains("\nsrdf: ") && text.contains("use_srdf: true"));
    let srdf =
        link_distance_monitor::scene::srdf::read_srdf_file(&sup::repo().join("robots/demo/demo_arm.srdf")).unwrap();
    let disabled: HashSet<_> = srdf.iter().map(|d| key(&d.link1, &d.link2)).collect();
    let far: HashSet<_> = base
        .survey
        .pairs
        .iter()
        .filter(|p| p.verdict == Verdict::NeverWithin { proven: false })
        .map(|p| key(&p.a, &p.b))
        .collect();
    let expected: HashSet<_> =
        base.monitored.iter().map(|(a, b)| key(a, b)).filter(|k| !disabled.contains(k) && !far.contains(k)).collect();
    let got: HashSet<_> = flagged.monitored.iter().map(|(a, b)| key(a, b)).collect();
    assert_eq!(got, expected);
    let scene = Scene::load(None, &with_srdf).unwrap();
    assert_eq!(scene.pairs().len(), expected.len());
}

#[test]
fn a_broken_mesh_leaves_its_link_out_and_a_missing_one_is_an_error() {
    let dir = scratch("init_broken");
    let robot = dir.join("robot");
    std::fs::create_dir_all(robot.join("meshes")).unwrap();
    for f in std::fs::read_dir(sup::repo().join("robots/demo/meshes")).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, robot.join("meshes").join(f.file_name().unwrap())).unwrap();
    }
    std::fs::copy(sup::repo().join("robots/demo/package.xml"), robot.join("package.xml")).unwrap();
    let urdf = robot.join("demo_arm.urdf");
    std::fs::copy(sup::demo_urdf(), &urdf).unwrap();
    // The forearm's mesh is garbage.
    std::fs::write(robot.join("meshes/forearm.dae"), "this is not COLLADA").unwrap();
    let out = dir.join("pairs.yaml");
    let outcome = run_init(&options(&urdf, &out, 500), &mut Vec::new()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(outcome.failed_links.len(), 1);
    assert_eq!(outcome.failed_links[0].0, "forearm");
    assert!(outcome.monitored.iter().all(|(a, b)| a != "forearm" && b != "forearm"));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("# left out: \"forearm\": "), "{text}");
    let scene = Scene::load(None, &out).unwrap();
    assert!(scene.link("forearm").is_none() && scene.link("wrist").is_some());

    // A mesh that is not found at all is an error naming it: no config for part of a robot.
    std::fs::remove_file(robot.join("meshes/finger.stl")).unwrap();
    let out2 = dir.join("pairs2.yaml");
    let err = run_init(&options(&urdf, &out2, 500), &mut Vec::new()).unwrap_err().to_string();
    assert!(err.contains("finger.stl") && err.contains("not found"), "{err}");
    assert!(!out2.exists());
}

#[test]
fn a_pair_in_contact_over_its_joint_ranges_is_proven_and_a_welded_pair_is_fixed() {
    let dir = scratch("init_cases");
    let out = dir.join("pairs.yaml");
    let outcome = run_init(&options(&sup::fixture("init_survey_cases.urdf"), &out, 2000), &mut Vec::new())
        .unwrap_or_else(|e| panic!("{e}"));
    let verdict = |a: &str, b: &str| {
        outcome
            .survey
            .pairs
            .iter()
            .find(|p| key(&p.a, &p.b) == key(a, b))
            .unwrap_or_else(|| panic!("no pair [{a}, {b}]"))
    };
    let reach = verdict("base", "reacher");
    assert_eq!(reach.verdict, Verdict::AlwaysInContact { proven: true }, "{reach:?}");
    assert!(matches!(reach.proof.as_ref().unwrap().outcome, ProofOutcome::Proven { boxes, .. } if boxes > 1));
    assert_eq!(reach.moving_joints, ["j1", "j2"]);
    let welded = verdict("side_left", "side_right");
    assert_eq!(welded.verdict, Verdict::FixedRelativePose);
    assert!((welded.closest - 0.01).abs() < 1e-9, "{}", welded.closest);
    assert_eq!(verdict("slider", "reacher").verdict, Verdict::NeverWithin { proven: true });
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("always in contact: 2000/2000 samples; proven over the whole range of j1, j2"), "{text}");
    assert!(text.contains("fixed relative pose: constant distance 10.0 mm"), "{text}");
    check_outcome(&out, &outcome, &[], 3000);
}

#[test]
fn a_joint_without_limits_is_named_and_never_called_a_whole_range() {
    // j2 loses its <limit>: urdf-rs reads [0, 0], and the survey can only hold it there.
    let dir = scratch("init_nolimit");
    let text = std::fs::read_to_string(sup::fixture("init_survey_cases.urdf")).unwrap();
    let cut = text.replace(r#"<limit lower="-0.2" upper="0.2" effort="1" velocity="1"/>"#, "");
    assert_ne!(cut, text);
    let urdf = dir.join("nolimit.urdf");
    std::fs::write(&urdf, cut).unwrap();
    let out = dir.join("pairs.yaml");
    let mut summary = Vec::new();
    let outcome = run_init(&options(&urdf, &out, 500), &mut summary).unwrap();
    assert_eq!(outcome.survey.frozen_joints, ["j2"]);
    let summary = String::from_utf8(summary).unwrap();
    assert!(summary.contains("WARNING: joints j2 have no range"), "{summary}");
    let config = std::fs::read_to_string(&out).unwrap();
    assert!(config.contains("# WARNING: joints j2 have no range in the URDF"), "{config}");
    // Every pair j2 moves is kept, none proven: the base and the reacher were in contact in
    // every sample (all at j2 = 0), which says nothing about the j2 the robot really takes.
    let reach = outcome.survey.pairs.iter().find(|p| key(&p.a, &p.b) == key("base", "reacher")).unwrap();
    assert!(reach.partial_range);
    assert!(matches!(reach.proof.as_ref().unwrap().outcome, ProofOutcome::NotTried { .. }), "{reach:?}");
    assert!(outcome.monitored.iter().any(|(a, b)| key(a, b) == key("base", "reacher")));
    for p in outcome.survey.pairs.iter().filter(|p| p.moving_joints.iter().any(|j| j == "j2")) {
        assert!(outcome.monitored.iter().any(|(a, b)| key(a, b) == key(&p.a, &p.b)), "[{}, {}] kept", p.a, p.b);
    }
}

#[test]
fn bug_half_speed_mimic_of_continuous_joint_proven_far() {
    // The arm turns at half the motor's speed: over the motor's [-pi, pi] it reaches only half a
    // turn, and the post on the other side was "proven" far. A motor turn of 2 pi puts them in
    // contact.
    let dir = scratch("init_gear");
    let out = dir.join("pairs.yaml");
    let urdf = sup::fixture("bug_half_speed_mimic_of_continuous_joint_proven_far.urdf");
    let outcome = run_init(&options(&urdf, &out, 1000), &mut Vec::new()).unwrap();
    assert_eq!(outcome.survey.unbounded_joints, ["motor_joint"]);
    let pair = outcome.survey.pairs.iter().find(|p| key(&p.a, &p.b) == key("post", "arm")).unwrap();
    assert!(pair.partial_range && !matches!(pair.verdict, Verdict::NeverWithin { proven: true }), "{pair:?}");
    assert!(outcome.monitored.iter().any(|(a, b)| key(a, b) == key("post", "arm")));
    // The widened range reaches the contact: the motor at 2 pi turns the arm onto the post.
    assert!(pair.in_contact > 0, "{pair:?}");
    let scene = init_scene(&out, &[]);
    assert!(Oracle::new(&scene).distance("post", "arm", &[2.0 * std::f64::consts::PI]) <= PARRY_TOL);
    check_outcome(&out, &outcome, &[], 1000);
}

#[test]
fn bug_link_name_with_newline_broke_the_generated_yaml() {
    // Link names with quotes, a colon, '#' and newlines: every name in the file is quoted, in
    // the comments too, so the config loads and monitors what was decided.
    let dir = scratch("init_odd");
    let out = dir.join("pairs.yaml");
    let urdf = sup::fixture("bug_link_name_with_newline_broke_the_generated_yaml.urdf");
    let outcome = run_init(&options(&urdf, &out, 500), &mut Vec::new()).unwrap_or_else(|e| panic!("{e}"));
    assert!(outcome.survey.pairs.iter().any(|p| p.a.contains('\n') || p.b.contains('\n')));
    check_outcome(&out, &outcome, &[], 500);
}
