//! Scene files for the node tests: the demo pairs config without its `urdf:` (a node given it
//! and no `urdf_file` waits for the robot description topic), and the demo URDF as
//! robot_state_publisher sends it, optionally with a link renamed.

use super::*;

/// A scratch folder for `test_name` under the system temp dir (emptied first).
pub fn node_scratch(test_name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ldm_node_tests_{}_{test_name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create the scratch folder");
    d
}

/// A copy of `config/demo_pairs.yaml` in a scratch folder of `test_name`, without its `urdf:`
/// line and with its relative paths (all `../robots/...`) made absolute, so it names the same
/// SRDF, package folder and obstacle mesh as the original.
pub fn demo_config_without_urdf(test_name: &str) -> PathBuf {
    let original = std::fs::read_to_string(repo().join("config/demo_pairs.yaml")).expect("read the demo config");
    let kept: Vec<&str> = original.lines().filter(|l| !l.starts_with("urdf:")).collect();
    assert_eq!(original.lines().count() - kept.len(), 1, "the demo config has one `urdf:` line");
    let relative = "../robots/";
    let text = kept.join("\n").replace(relative, &format!("{}/robots/", repo().display()));
    assert!(!text.contains("../"), "a relative path is left in the copy:\n{text}");
    let path = node_scratch(test_name).join("pairs_without_urdf.yaml");
    std::fs::write(&path, text).expect("write the config copy");
    let cfg = link_distance_monitor::scene::SceneConfig::from_file(&path).expect("the copy loads");
    assert!(cfg.urdf.is_none() && cfg.srdf.as_ref().is_some_and(|s| s.is_file()), "{cfg:?}");
    path
}

/// The demo URDF as robot_state_publisher sends it: mesh paths as `package://demo_arm/` URIs
/// (a URDF string has no file its relative paths could be relative to), with the link
/// `shoulder` (which the demo config names nowhere) called `shoulder_name` instead when given.
pub fn demo_urdf_text(shoulder_name: Option<&str>) -> String {
    let urdf = std::fs::read_to_string(repo().join("robots/demo/demo_arm.urdf"))
        .expect("read the demo URDF")
        .replace("filename=\"meshes/", "filename=\"package://demo_arm/meshes/");
    match shoulder_name {
        None => urdf,
        Some(n) => {
            let renamed = urdf.replace("\"shoulder\"", &format!("\"{n}\""));
            // The link itself, the parent of j2 and the child of j1.
            assert_eq!(urdf.matches("\"shoulder\"").count(), 3, "the demo URDF's shoulder references changed");
            renamed
        }
    }
}
