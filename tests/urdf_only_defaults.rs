//! `hull --urdf X` and `replay --urdf X --bag B` without `--config`: the defaults of
//! `SceneConfig::for_urdf` (every link with collision geometry, adjacent pairs skipped, the SRDF
//! next to the URDF if there is one), the line that says which defaults were used, and the error
//! when neither a URDF nor a config is given.
//!
//! The expected pairs come from the same defaults written out as an explicit pairs config
//! (`links: all`, `skip_adjacent`, the SRDF) and loaded through the config loader, and the
//! expected counts from reading the demo arm's URDF and SRDF by hand (see [`DEMO_COUNTS`]).

mod scene_support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use link_distance_monitor::scene::Scene;
use scene_support as sup;

/// The demo arm as read by hand: 7 links with `<collision>` (tool0 has none), 21 pairs of them;
/// the 6 joints j1..j6 join collision links (tool_joint leads to tool0), so 6 adjacent pairs;
/// the SRDF disables 3 pairs, of which base_link/shoulder is adjacent already: 2 more.
/// 21 - 6 - 2 = 13 pairs with the SRDF, 15 without.
const DEMO_COUNTS: (usize, usize, usize) = (7, 6, 2);

/// `link_distance ARGS` in the repository root, with no ROS package path from the environment
/// (the defaults' own search folders must find the meshes).
fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_link_distance"))
        .args(args)
        .current_dir(sup::repo())
        .env_remove("ROS_PACKAGE_PATH")
        .env_remove("AMENT_PREFIX_PATH")
        .output()
        .expect("start link_distance")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn ctx(o: &Output) -> String {
    format!("exit {:?}\n--- stdout\n{}\n--- stderr\n{}", o.status.code(), text(&o.stdout), text(&o.stderr))
}

/// The pairs listed by `hull` (`  a -- b  (why)` lines), in order, with their reason.
fn hull_pairs(stdout: &str) -> Vec<(String, String, String)> {
    stdout
        .lines()
        .filter_map(|l| l.strip_prefix("  "))
        .filter_map(|l| {
            let (names, why) = l.split_once("  (")?;
            let (a, b) = names.split_once(" -- ")?;
            Some((a.to_string(), b.to_string(), why.strip_suffix(')')?.to_string()))
        })
        .collect()
}

/// The pairs of the scene of an explicit config, as `hull` names them.
fn config_pairs(config: &Path) -> Vec<(String, String, String)> {
    let scene = Scene::load(None, config).unwrap_or_else(|e| panic!("{}: {e}", config.display()));
    scene
        .pairs()
        .iter()
        .map(|p| {
            (
                scene.body_name(p.a).plain().to_string(),
                scene.body_name(p.b).plain().to_string(),
                "group all".to_string(),
            )
        })
        .collect()
}

/// The defaults written as a pairs config (absolute paths): what `for_urdf` must be equal to.
fn explicit_defaults(dir: &Path, urdf: &Path, srdf: Option<&Path>, package_paths: &[PathBuf]) -> PathBuf {
    let mut yaml = format!("urdf: {}\n", urdf.display());
    if let Some(s) = srdf {
        yaml.push_str(&format!("srdf: {}\n", s.display()));
    }
    let folders: Vec<String> = package_paths.iter().map(|p| p.display().to_string()).collect();
    yaml.push_str(&format!("package_paths: [{}]\n", folders.join(", ")));
    yaml.push_str("groups:\n  - name: all\n    links: all\n    skip_adjacent: true\n    use_srdf: true\n");
    let path = dir.join("explicit_defaults.yaml");
    std::fs::write(&path, yaml).unwrap();
    path
}

/// A copy of the demo arm laid out as a package `demo_arm` with its URDF in `urdf/` (so only the
/// URDF folder's parent holds the package), every mesh as a `package://demo_arm/` URI, and
/// `srdf` (if given) next to the URDF. Returns the URDF's path.
fn demo_copy(name: &str, srdf: Option<&str>) -> PathBuf {
    let root = sup::scratch(name).join("demo_arm");
    std::fs::create_dir_all(root.join("urdf")).unwrap();
    std::fs::create_dir_all(root.join("meshes")).unwrap();
    for e in std::fs::read_dir(sup::repo().join("robots/demo/meshes")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), root.join("meshes").join(e.file_name())).unwrap();
    }
    let urdf = std::fs::read_to_string(sup::demo_urdf())
        .unwrap()
        .replace("filename=\"meshes/", "filename=\"package://demo_arm/meshes/");
    assert!(!urdf.contains("filename=\"meshes/"), "a relative mesh path is left");
    let path = root.join("urdf/demo_arm.urdf");
    std::fs::write(&path, urdf).unwrap();
    if let Some(s) = srdf {
        std::fs::write(root.join("urdf/demo_arm.srdf"), s).unwrap();
    }
    path
}

#[test]
fn hull_without_config_monitors_the_defaults_of_the_demo_arm() {
    let o = run(&["hull", "--urdf", "robots/demo/demo_arm.urdf"]);
    assert!(o.status.success(), "{}", ctx(&o));
    let stdout = text(&o.stdout);
    let (links, adjacent, srdf) = DEMO_COUNTS;
    let pairs = links * (links - 1) / 2 - adjacent - srdf;
    let want = format!(
        "no --config: monitoring all {links} links with collision geometry of robots/demo/demo_arm.urdf, {pairs} pairs \
         ({adjacent} adjacent pairs skipped), SRDF robots/demo/demo_arm.srdf (found next to the URDF: same folder and \
         stem; {srdf} pairs disabled); package:// searched in robots/demo, robots, then ROS_PACKAGE_PATH and \
         AMENT_PREFIX_PATH; primitive tolerance 0.001 m"
    );
    assert_eq!(stdout.lines().next(), Some(want.as_str()), "{}", ctx(&o));
    assert!(stdout.contains(&format!("robot \"demo_arm\": {links} link hulls, 0 obstacles, {pairs} monitored pairs")));
    assert!(stdout.contains(&format!(
        "group all: {links} links, {} pairs - {adjacent} adjacent - {srdf} SRDF - 0 excluded - 0 duplicates = {pairs}",
        links * (links - 1) / 2
    )));

    let dir = sup::scratch("explicit_demo");
    let repo = sup::repo();
    let explicit = demo_explicit_defaults(&dir, &repo);
    let got = hull_pairs(&stdout);
    assert_eq!(got.len(), pairs, "{stdout}");
    assert_eq!(got, config_pairs(&explicit));
    // The SRDF's non-adjacent entries are not monitored; a pair it does not name is.
    for (a, b) in [("shoulder", "forearm"), ("upper_arm", "wrist"), ("base_link", "shoulder")] {
        assert!(!got.iter().any(|p| (p.0 == a && p.1 == b) || (p.0 == b && p.1 == a)), "{a}/{b} is monitored");
    }
    assert!(got.iter().any(|p| p.0 == "base_link" && p.1 == "wrist"), "{stdout}");
}

#[test]
fn hull_without_config_and_without_srdf_keeps_every_non_adjacent_pair() {
    let urdf = demo_copy("no_srdf", None);
    let u = urdf.to_str().unwrap();
    let o = run(&["hull", "--urdf", u]);
    assert!(o.status.success(), "{}", ctx(&o));
    let stdout = text(&o.stdout);
    let (links, adjacent, _) = DEMO_COUNTS;
    let pairs = links * (links - 1) / 2 - adjacent;
    let srdf = urdf.with_extension("srdf");
    let folder = urdf.parent().unwrap();
    let first = stdout.lines().next().unwrap_or_default();
    for want in [
        format!("no --config: monitoring all {links} links with collision geometry of {u}, {pairs} pairs ({adjacent} adjacent pairs skipped)"),
        format!("no SRDF (looked for {}: same folder and stem as the URDF)", srdf.display()),
        format!("package:// searched in {}, {}, then", folder.display(), folder.parent().unwrap().display()),
    ] {
        assert!(first.contains(&want), "missing {want:?} in the first line:\n{}", ctx(&o));
    }
    let package = folder.parent().unwrap();
    let explicit =
        explicit_defaults(package.parent().unwrap(), &urdf, None, &[folder.to_path_buf(), package.to_path_buf()]);
    let got = hull_pairs(&stdout);
    assert_eq!(got.len(), pairs, "{stdout}");
    assert_eq!(got, config_pairs(&explicit));
}

#[test]
fn the_srdf_next_to_the_urdf_is_the_one_read() {
    // An SRDF of its own beside the copy: it disables wrist/base_link (not the bundled SRDF's
    // pairs), and names a link the URDF does not have (ignored and reported).
    let srdf =
        "<robot name=\"demo_arm\">\n  <disable_collisions link1=\"wrist\" link2=\"base_link\" reason=\"Never\"/>\n  \
                <disable_collisions link1=\"wrist\" link2=\"gripper_cam\" reason=\"Never\"/>\n</robot>\n";
    let urdf = demo_copy("own_srdf", Some(srdf));
    let o = run(&["hull", "--urdf", urdf.to_str().unwrap()]);
    assert!(o.status.success(), "{}", ctx(&o));
    let stdout = text(&o.stdout);
    let (links, adjacent, _) = DEMO_COUNTS;
    let pairs = links * (links - 1) / 2 - adjacent - 1;
    let want = format!(
        "{pairs} pairs ({adjacent} adjacent pairs skipped), SRDF {} (found next to the URDF: same folder and stem; 1 pairs disabled)",
        urdf.with_extension("srdf").display()
    );
    assert!(stdout.lines().next().unwrap_or_default().contains(&want), "missing {want:?}:\n{}", ctx(&o));
    assert!(stdout.contains("SRDF names links the URDF does not have (ignored): gripper_cam"), "{stdout}");
    let got = hull_pairs(&stdout);
    assert!(!got.iter().any(|p| p.0 == "base_link" && p.1 == "wrist"), "{stdout}");
    assert!(got.iter().any(|p| p.0 == "shoulder" && p.1 == "forearm"), "the bundled SRDF was read:\n{stdout}");
    assert_eq!(got.len(), pairs);
}

#[test]
fn a_broken_srdf_next_to_the_urdf_is_named() {
    let urdf = demo_copy("broken_srdf", Some("<robot name=\"demo_arm\">\n  <disable_collisions link1=\"wrist\"/>\n"));
    let o = run(&["hull", "--urdf", urdf.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", ctx(&o));
    let e = text(&o.stderr);
    let srdf = urdf.with_extension("srdf").display().to_string();
    assert!(e.contains("the SRDF found next to the URDF") && e.contains(&srdf), "{}", ctx(&o));
    assert!(e.contains("pass a --config"), "{}", ctx(&o));
}

#[test]
fn defaults_that_leave_no_pair_are_an_error_saying_why() {
    // Two links with collision geometry joined by a joint: their one pair is adjacent.
    let dir = sup::scratch("no_default_pairs");
    let urdf = dir.join("two_links.urdf");
    std::fs::write(&urdf, sup::one_body_urdf("<collision><geometry><sphere radius=\"0.1\"/></geometry></collision>"))
        .unwrap();
    let o = run(&["hull", "--urdf", urdf.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", ctx(&o));
    let want = format!(
        "error: {}: no pair to monitor without a config: its 2 links with collision geometry make 1 pairs, 1 adjacent and 0 disabled by the SRDF",
        urdf.display()
    );
    assert!(text(&o.stderr).contains(&want), "missing {want:?}:\n{}", ctx(&o));
}

/// The demo arm's URDF-only defaults written out as an explicit config.
fn demo_explicit_defaults(dir: &Path, repo: &Path) -> PathBuf {
    explicit_defaults(
        dir,
        &sup::demo_urdf(),
        Some(&repo.join("robots/demo/demo_arm.srdf")),
        &[repo.join("robots/demo"), repo.join("robots")],
    )
}

#[test]
fn replay_without_config_equals_replay_with_the_defaults_written_out() {
    let dir = sup::scratch("replay_defaults");
    let repo = sup::repo();
    let explicit = demo_explicit_defaults(&dir, &repo);
    let (with_defaults, with_config) = (dir.join("defaults.json"), dir.join("config.json"));
    let bag = ["--bag", "bags/demo_arm.mcap", "--quiet", "--summary-json"];
    let o =
        run(&[&["replay", "--urdf", "robots/demo/demo_arm.urdf"][..], &bag, &[with_defaults.to_str().unwrap()]]
            .concat());
    assert!(o.status.success(), "{}", ctx(&o));
    let (links, adjacent, srdf) = DEMO_COUNTS;
    let pairs = links * (links - 1) / 2 - adjacent - srdf;
    let want = format!(
        "replay: no --config: monitoring all {links} links with collision geometry of robots/demo/demo_arm.urdf, {pairs} pairs ({adjacent} adjacent pairs skipped), SRDF robots/demo/demo_arm.srdf"
    );
    assert!(text(&o.stderr).lines().any(|l| l.starts_with(&want)), "missing {want:?}:\n{}", ctx(&o));
    assert!(text(&o.stdout).contains(&format!("; {pairs} pairs; threshold")), "{}", ctx(&o));

    let c = run(
        &[&["replay", "--config", explicit.to_str().unwrap()][..], &bag, &[with_config.to_str().unwrap()]].concat()
    );
    assert!(c.status.success(), "{}", ctx(&c));
    assert!(!text(&c.stderr).contains("no --config"), "a config was given:\n{}", ctx(&c));
    let read = |p: &Path| -> serde_json::Value { serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap() };
    let (d, e) = (read(&with_defaults), read(&with_config));
    assert_eq!(d["pairs"].as_array().map(Vec::len), Some(pairs));
    assert!(d["updates"].as_u64().unwrap() > 1000, "{d}");
    assert_eq!(d, e, "the replay without a config differs from the replay with the defaults written out");
}

#[test]
fn neither_urdf_nor_config_is_an_error_saying_what_to_pass() {
    for args in [&["hull"][..], &["replay", "--bag", "bags/demo_arm.mcap"][..]] {
        let o = run(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", ctx(&o));
        let e = text(&o.stderr);
        assert!(
            e.contains("error: no robot given: pass --urdf ROBOT.urdf") && e.contains("or --config PAIRS.yaml"),
            "{args:?}: {}",
            ctx(&o)
        );
    }
}

#[test]
fn load_optional_is_load_with_when_a_config_is_given() {
    let (scene, defaults) = Scene::load_optional(Some(&sup::demo_urdf()), Some(&sup::demo_config()), &[]).unwrap();
    assert!(defaults.is_none(), "a config was given: no defaults");
    let direct = Scene::load(Some(&sup::demo_urdf()), &sup::demo_config()).unwrap();
    assert_eq!(scene.pairs(), direct.pairs());
    assert_eq!(scene.obstacles().len(), 3);
}
