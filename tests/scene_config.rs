//! The pairs config and mesh resolution: only what the pairs need is loaded; groups, adjacency,
//! SRDF and exclusions; obstacles; URDF from a string; package://, file:// and relative paths,
//! explicit search paths, ROS_PACKAGE_PATH and AMENT_PREFIX_PATH forms.

mod scene_support;

use link_distance_monitor::scene::{
    BodyId, PackageSearch, ResolveError, RobotModel, Scene, SceneConfig, SceneError, SourceGeometry,
};
use scene_support as sup;

fn demo_model() -> RobotModel {
    RobotModel::from_file(sup::demo_urdf()).unwrap()
}

fn cfg(yaml: &str) -> SceneConfig {
    SceneConfig::from_yaml(yaml, Some(&sup::repo().join("config")), "test.yaml").unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn only_the_links_of_monitored_pairs_are_loaded() {
    let scene = Scene::build(&demo_model(), &cfg("pairs: [[wrist, shoulder]]"), &sup::demo_search()).unwrap();
    let names: Vec<&str> = scene.links().iter().map(|l| l.name.as_str()).collect();
    assert_eq!(names, ["shoulder", "wrist"], "URDF order, nothing else");
    assert_eq!(scene.report().mesh_files, 1, "only shoulder.stl is read");
    assert_eq!(scene.report().skipped_links, ["base_link", "upper_arm", "forearm", "finger_left", "finger_right"]);
    assert_eq!(scene.pairs().len(), 1);
    // A link whose mesh is missing is fine while no pair needs it.
    let model = RobotModel::from_file(sup::fixture("bad_meshes.urdf")).unwrap();
    let c =
        SceneConfig::from_yaml("pairs: [[base, flat_plate_with_a_box]]", Some(&sup::fixture("")), "t.yaml").unwrap();
    let scene = Scene::build(&model, &c, &PackageSearch::default()).unwrap();
    assert_eq!(scene.links().len(), 2);
    // An obstacle against no link is not loaded either (its mesh does not even exist).
    let c = cfg("pairs: [[wrist, shoulder]]\nobstacles: [{name: ghost, geometry: {mesh: {filename: nowhere.stl}}, against: []}]");
    let scene = Scene::build(&demo_model(), &c, &sup::demo_search()).unwrap();
    assert!(scene.obstacles().is_empty());
    assert_eq!(scene.report().pairs.unused_obstacles, ["ghost"]);
}

#[test]
fn group_options_and_duplicates() {
    let model = demo_model();
    let arm = "[base_link, shoulder, upper_arm, forearm]";
    // All pairs, adjacent ones kept.
    let s =
        Scene::build(&model, &cfg(&format!("groups: [{{links: {arm}, skip_adjacent: false}}]")), &sup::demo_search())
            .unwrap();
    assert_eq!(s.pairs().len(), 6);
    // Adjacent ones dropped: 6 - 3.
    let s = Scene::build(&model, &cfg(&format!("groups: [{{links: {arm}}}]")), &sup::demo_search()).unwrap();
    assert_eq!(s.pairs().len(), 3);
    // With the SRDF (shoulder-forearm is disabled there), unless the group opts out.
    let with_srdf = format!("srdf: ../robots/demo/demo_arm.srdf\ngroups: [{{links: {arm}}}]");
    let s = Scene::build(&model, &cfg(&with_srdf), &sup::demo_search()).unwrap();
    assert_eq!(s.pairs().len(), 2);
    let s = Scene::build(&model, &cfg(&format!("{with_srdf}\n  # \n")), &sup::demo_search()).unwrap();
    assert_eq!(s.pairs().len(), 2);
    let no_srdf = format!("srdf: ../robots/demo/demo_arm.srdf\ngroups: [{{links: {arm}, use_srdf: false}}]");
    assert_eq!(Scene::build(&model, &cfg(&no_srdf), &sup::demo_search()).unwrap().pairs().len(), 3);
    // Exclusions; an explicit pair also in a group counts once.
    let c = format!(
        "pairs: [[forearm, base_link]]\ngroups: [{{name: g, links: {arm}}}]\nexclude: [[upper_arm, base_link]]"
    );
    let s = Scene::build(&model, &cfg(&c), &sup::demo_search()).unwrap();
    assert_eq!(s.pairs().len(), 2);
    let g = &s.report().pairs.groups[0];
    assert_eq!((g.name.as_str(), g.removed_excluded, g.duplicates, g.kept), ("g", 1, 1, 1));
    // A pair of a link with itself.
    let e = Scene::build(&model, &cfg("pairs: [[wrist, wrist]]"), &sup::demo_search()).unwrap_err();
    assert!(e.to_string().contains("itself"), "{e}");
}

#[test]
fn obstacles_in_a_link_frame_follow_the_link() {
    let c = cfg("obstacles:\n  - name: tool\n    frame: tool0\n    origin: {xyz: [0, 0, 0.05]}\n    geometry: {cylinder: {radius: 0.01, length: 0.1}}\n    against: [base_link]\n  - name: shelf\n    geometry: {capsule: {radius: 0.05, length: 0.3}}\n    against: [wrist]");
    let scene = Scene::build(&demo_model(), &c, &sup::demo_search()).unwrap();
    assert_eq!(scene.obstacles().len(), 2);
    let k = scene.kinematics().unwrap();
    let poses = k.forward(&[0.0; 5]).unwrap();
    let tool = BodyId::Obstacle(0);
    let p = scene.body_pose(tool, &poses).unwrap();
    assert!((p.translation.vector.z - (1.16 + 0.05)).abs() < 1e-12, "{p:?}");
    // Default frame: world.
    assert_eq!(scene.obstacle("shelf").unwrap().frame, "world");
    assert!(matches!(scene.obstacle("shelf").unwrap().source.geometry, SourceGeometry::Capsule { .. }));
    // Obstacle names must not shadow links.
    let c = cfg("obstacles: [{name: wrist, geometry: {sphere: {radius: 1}}, against: all}]");
    assert!(Scene::build(&demo_model(), &c, &sup::demo_search()).unwrap_err().to_string().contains("also a link name"));
}

#[test]
fn urdf_from_a_string_with_and_without_a_base_folder() {
    let xml = std::fs::read_to_string(sup::demo_urdf()).unwrap();
    let c = cfg("pairs: [[upper_arm, base_link]]");
    // upper_arm's OBJ is relative to the URDF: needs the base folder.
    let model = RobotModel::from_xml(&xml, Some(&sup::repo().join("robots/demo"))).unwrap();
    Scene::build(&model, &c, &sup::demo_search()).unwrap();
    let model = RobotModel::from_xml(&xml, None).unwrap();
    let e = Scene::build(&model, &c, &sup::demo_search()).unwrap_err();
    assert!(
        matches!(&e, SceneError::MeshNotFound { reason, .. } if matches!(**reason, ResolveError::NoBaseDir)),
        "{e}"
    );
    assert!(e.to_string().contains("upper_arm") && e.to_string().contains("meshes/upper_arm.obj"), "{e}");
}

#[test]
fn package_uris_resolve_through_every_kind_of_search_path() {
    let demo = sup::repo().join("robots/demo");
    let shoulder = demo.join("meshes/shoulder.stl");
    let uri = "package://demo_arm/meshes/shoulder.stl";
    // The folder is the package (its package.xml names it).
    assert_eq!(PackageSearch::new(vec![demo.clone()]).resolve(uri, None).unwrap(), shoulder);
    // A folder that holds packages by name (ROS_PACKAGE_PATH style).
    let d = sup::scratch("pkg_parent");
    std::os::unix::fs::symlink(&demo, d.join("demo_arm")).unwrap();
    let ros = PackageSearch::with_env_values(vec![], Some(&format!("/nonexistent:{}", d.display())), None);
    assert_eq!(ros.resolve(uri, None).unwrap(), d.join("demo_arm/meshes/shoulder.stl"));
    // An ament prefix: PREFIX/share/PKG.
    let prefix = sup::scratch("ament_prefix");
    std::fs::create_dir_all(prefix.join("share")).unwrap();
    std::os::unix::fs::symlink(&demo, prefix.join("share/demo_arm")).unwrap();
    let ament = PackageSearch::with_env_values(vec![], None, Some(prefix.to_str().unwrap()));
    assert_eq!(ament.resolve(uri, None).unwrap(), prefix.join("share/demo_arm/meshes/shoulder.stl"));
    // Explicit paths come first.
    let both = PackageSearch::with_env_values(vec![demo.clone()], None, Some(prefix.to_str().unwrap()));
    assert_eq!(both.resolve(uri, None).unwrap(), shoulder);
    // package:///pkg (three slashes, seen in the wild) reads as package://pkg.
    assert_eq!(
        ament.resolve("package:///demo_arm/meshes/shoulder.stl", None).unwrap(),
        prefix.join("share/demo_arm/meshes/shoulder.stl")
    );
    // file:// and absolute paths, percent-encoding.
    let file_uri = format!("file://{}", shoulder.display());
    assert_eq!(PackageSearch::default().resolve(&file_uri, None).unwrap(), shoulder);
    let spaced = d.join("with space.stl");
    std::fs::copy(&shoulder, &spaced).unwrap();
    let enc = format!("file://{}/with%20space.stl", d.display());
    assert_eq!(PackageSearch::default().resolve(&enc, None).unwrap(), spaced);
    assert_eq!(PackageSearch::default().resolve(shoulder.to_str().unwrap(), None).unwrap(), shoulder);
    // Relative to the URDF's folder.
    assert_eq!(PackageSearch::default().resolve("meshes/shoulder.stl", Some(&demo)).unwrap(), shoulder);
    // Unsupported schemes.
    let e = PackageSearch::default().resolve("https://example.com/a.stl", None).unwrap_err();
    assert!(matches!(e, ResolveError::Scheme { .. }), "{e}");
    // A missing file lists the candidates.
    let e = both.resolve("package://demo_arm/meshes/nope.stl", None).unwrap_err();
    assert_eq!(
        e.tried(),
        [
            demo.join("demo_arm/meshes/nope.stl"),
            demo.join("meshes/nope.stl"),
            prefix.join("share/demo_arm/meshes/nope.stl")
        ]
    );
}

#[test]
fn load_takes_the_urdf_from_the_command_line_or_the_config() {
    let d = sup::scratch("load_urdf");
    let c = d.join("pairs.yaml");
    std::fs::write(
        &c,
        format!(
            "package_paths: [{}]\nuse_ros_env: false\npairs: [[wrist, base_link]]\n",
            sup::repo().join("robots/demo").display()
        ),
    )
    .unwrap();
    let e = Scene::load(None, &c).unwrap_err();
    assert!(matches!(e, SceneError::NoUrdf { .. }) && e.to_string().contains("--urdf"), "{e}");
    let s = Scene::load(Some(&sup::demo_urdf()), &c).unwrap();
    assert_eq!(s.links().len(), 2);
    // Extra package paths (the CLI's --package-path) after the config's.
    std::fs::write(&c, "use_ros_env: false\npairs: [[shoulder, base_link]]\n").unwrap();
    let e = Scene::load(Some(&sup::demo_urdf()), &c).unwrap_err();
    assert!(e.to_string().contains("package://demo_arm/meshes/shoulder.stl"), "{e}");
    Scene::load_with(Some(&sup::demo_urdf()), &c, &[sup::repo().join("robots/demo")]).unwrap();
}
