//! Bad inputs: each gives its own clear error (naming the file, link, URI, line or field a user
//! needs) and nothing crashes. Huge meshes stay within time and memory bounds that are reported.

mod scene_support;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use link_distance_monitor::geometry::BodyKind;
use link_distance_monitor::scene::{
    mesh, ConfigError, MeshError, MeshLimits, PackageSearch, PrimitiveError, RobotModel, Scene, SceneConfig,
    SceneError, UrdfError,
};
use scene_support as sup;

fn bad_model() -> RobotModel {
    RobotModel::from_file(sup::fixture("bad_meshes.urdf")).unwrap()
}

fn config(yaml: &str) -> SceneConfig {
    SceneConfig::from_yaml(yaml, Some(&sup::fixture("")), "test.yaml").unwrap_or_else(|e| panic!("{e}"))
}

/// Builds the pair (base, link) of the bad-meshes robot.
fn build_pair(link: &str, extra: &str) -> Result<Scene, SceneError> {
    let cfg = config(&format!("pairs: [[base, {link}]]\n{extra}"));
    Scene::build(&bad_model(), &cfg, &PackageSearch::new(vec![sup::fixture("packages")]))
}

fn err_pair(link: &str) -> (SceneError, String) {
    let e = build_pair(link, "").expect_err("a bad mesh must be an error");
    let s = e.to_string();
    eprintln!("{link}: {s}");
    (e, s)
}

#[test]
fn malformed_xml_names_file_line_and_column() {
    let e = RobotModel::from_file(sup::fixture("malformed_xml.urdf")).unwrap_err();
    let s = e.to_string();
    assert!(matches!(e, UrdfError::Xml { line: 7, .. }), "{s}");
    assert!(s.contains("malformed_xml.urdf:7:") && s.contains("malformed XML"), "{s}");
    // From a string: named as such.
    let e = RobotModel::from_xml("<robot name='x'><link name='a'></robot>", None).unwrap_err();
    assert!(e.to_string().starts_with("<URDF string>:1:"), "{e}");
    // Not XML at all, and an unreadable file.
    assert!(matches!(RobotModel::from_xml("", None), Err(UrdfError::Xml { .. })));
    let e = RobotModel::from_file("/no/such/robot.urdf").unwrap_err();
    assert!(matches!(e, UrdfError::Read { .. }) && e.to_string().contains("/no/such/robot.urdf"), "{e}");
}

#[test]
fn xacro_is_reported_as_not_expanded() {
    let e = RobotModel::from_file(sup::fixture("xacro_not_expanded.urdf.xacro")).unwrap_err();
    let s = e.to_string();
    assert!(matches!(e, UrdfError::Xacro { line: 3, .. }), "{s}");
    assert!(s.contains("xacro is not expanded") && s.contains("xacro:property"), "{s}");
    let e = RobotModel::from_file(sup::fixture("xacro_substitution_left.urdf")).unwrap_err();
    let s = e.to_string();
    assert!(matches!(e, UrdfError::Xacro { line: 5, .. }) && s.contains("${width}"), "{s}");
    // A xacro tag whose namespace was never declared.
    let e = RobotModel::from_xml("<robot name='r'><xacro:include filename='a.xacro'/></robot>", None).unwrap_err();
    assert!(matches!(e, UrdfError::Xacro { .. }), "{e}");
}

#[test]
fn broken_robot_structure_is_reported() {
    let e = RobotModel::from_file(sup::fixture("two_roots.urdf")).unwrap_err();
    assert!(matches!(&e, UrdfError::Roots { count: 2, .. }), "{e}");
    let e = RobotModel::from_xml("<robot name='r'><link name='a'/><link name='a'/></robot>", None).unwrap_err();
    assert!(matches!(&e, UrdfError::DuplicateLink { count: 2, .. }), "{e}");
    let e = RobotModel::from_xml(
        "<robot name='r'><link name='a'/><joint name='j' type='fixed'><parent link='a'/><child link='zz'/></joint></robot>",
        None,
    )
    .unwrap_err();
    assert!(e.to_string().contains("\"zz\""), "{e}");
    let e = RobotModel::from_xml("<scene/>", None).unwrap_err();
    assert!(e.to_string().contains("expected <robot>"), "{e}");
}

#[test]
fn unknown_link_in_config_lists_the_valid_names() {
    let e = build_pair("elbow", "").unwrap_err();
    let s = e.to_string();
    match &e {
        SceneError::Config(ConfigError::UnknownLink { field, name, valid, .. }) => {
            assert_eq!(field, "pairs[0][1]");
            assert_eq!(name, "elbow");
            assert!(valid.contains(&"flat_plate".to_string()) && valid.contains(&"base".to_string()));
        }
        other => panic!("{other}"),
    }
    assert!(s.contains("test.yaml") && s.contains("the URDF's links are: base, empty_mesh"), "{s}");
    // A link without collision geometry cannot be a body.
    let e = build_pair("no_collision", "").unwrap_err();
    assert!(matches!(&e, SceneError::Config(ConfigError::NoCollision { .. })), "{e}");
    // In a group and an obstacle's list too, and in an exclusion.
    let cfg = config("groups: [{links: [base, nope]}]");
    let e = Scene::build(&bad_model(), &cfg, &PackageSearch::default()).unwrap_err();
    assert!(e.to_string().contains("groups[0].links[1]"), "{e}");
    let cfg = config("obstacles: [{name: t, frame: nowhere, geometry: {box: {size: [1, 1, 1]}}, against: [base]}]");
    let e = Scene::build(&bad_model(), &cfg, &PackageSearch::default()).unwrap_err();
    assert!(
        matches!(&e, SceneError::Config(ConfigError::UnknownFrame { .. })) && e.to_string().contains("world"),
        "{e}"
    );
}

#[test]
fn missing_mesh_names_link_uri_and_every_place_tried() {
    let (e, s) = err_pair("missing_package_mesh");
    match &e {
        SceneError::MeshNotFound { body, uri, tried, .. } => {
            assert_eq!(body.to_string(), "link \"missing_package_mesh\"");
            assert_eq!(uri, "package://no_such_pkg/meshes/part.stl");
            assert_eq!(tried, &vec![sup::fixture("packages/no_such_pkg/meshes/part.stl")]);
        }
        other => panic!("{other}"),
    }
    assert!(
        s.contains("missing_package_mesh")
            && s.contains("package://no_such_pkg/meshes/part.stl")
            && s.contains("tried:"),
        "{s}"
    );
    // With ROS_PACKAGE_PATH and AMENT_PREFIX_PATH (given as values): every candidate listed.
    let cfg = config("pairs: [[base, missing_package_mesh]]");
    let search = PackageSearch::with_env_values(vec!["/opt/a".into()], Some("/opt/r1:/opt/r2"), Some("/opt/ament"));
    let s = Scene::build(&bad_model(), &cfg, &search).unwrap_err().to_string();
    for p in [
        "/opt/a/no_such_pkg/meshes/part.stl",
        "/opt/r1/no_such_pkg",
        "/opt/r2/no_such_pkg",
        "/opt/ament/share/no_such_pkg/meshes/part.stl",
    ] {
        assert!(s.contains(p), "{p} missing from: {s}");
    }
    // No search path at all: say how to configure one.
    let s = Scene::build(&bad_model(), &cfg, &PackageSearch::default()).unwrap_err().to_string();
    assert!(s.contains("package_paths") && s.contains("ROS_PACKAGE_PATH"), "{s}");
    // A relative path: the place tried is next to the URDF.
    let (e, _) = err_pair("missing_relative_mesh");
    assert_eq!(e_tried(&e), vec![sup::fixture("meshes/no_such_file.stl")]);
}

fn e_tried(e: &SceneError) -> Vec<PathBuf> {
    match e {
        SceneError::MeshNotFound { tried, .. } => tried.clone(),
        other => panic!("{other}"),
    }
}

#[test]
fn empty_and_degenerate_meshes() {
    let (e, s) = err_pair("empty_mesh");
    assert!(matches!(&e, SceneError::Mesh { source, .. } if matches!(**source, MeshError::Empty)), "{s}");
    assert!(s.contains("empty_mesh.stl") && s.contains("no triangles"), "{s}");
    for (link, points) in [("flat_plate", 4), ("single_triangle", 3)] {
        let (e, s) = err_pair(link);
        match &e {
            SceneError::Degenerate { kind, points: p, .. } => {
                assert_eq!(*kind, BodyKind::Polygon);
                assert_eq!(*p, points);
            }
            other => panic!("{other}"),
        }
        assert!(s.contains("allow_degenerate") && s.contains(link), "{s}");
    }
    // Allowed on request: a flat body.
    let scene = build_pair("flat_plate", "allow_degenerate: true").unwrap();
    assert_eq!(scene.link("flat_plate").unwrap().hull.kind(), BodyKind::Polygon);
    // A flat plate with a box on top is a solid: fine without the option.
    let scene = build_pair("flat_plate_with_a_box", "").unwrap();
    assert_eq!(scene.link("flat_plate_with_a_box").unwrap().hull.kind(), BodyKind::Solid);
    // A zero scale flattens a mesh: refused before the hull.
    let (e, _) = err_pair("zero_scale");
    assert!(matches!(&e, SceneError::Scale { .. }), "{e}");
    let (e, _) = err_pair("negative_radius");
    assert!(matches!(&e, SceneError::Primitive { source: PrimitiveError::Negative { .. }, .. }), "{e}");
}

#[test]
fn unsupported_format_and_corrupt_files() {
    let (e, s) = err_pair("unsupported_format");
    assert!(matches!(&e, SceneError::Mesh { source, .. } if matches!(**source, MeshError::Unsupported { .. })), "{s}");
    assert!(s.contains(".ply") && s.contains(".stl, .dae, .obj"), "{s}");
    let (e, s) = err_pair("truncated_collada");
    assert!(
        matches!(&e, SceneError::Mesh { source, .. } if matches!(**source, MeshError::Parse { format: "COLLADA", .. })),
        "{s}"
    );
    let (e, s) = err_pair("truncated_binary");
    assert!(
        matches!(&e, SceneError::Mesh { source, .. } if matches!(**source, MeshError::Parse { .. } | MeshError::Empty)),
        "{s}"
    );
}

#[test]
fn nan_in_a_mesh_is_refused_with_its_place() {
    let (e, s) = err_pair("nan_vertex");
    assert!(
        matches!(&e, SceneError::Mesh { source, .. } if matches!(**source, MeshError::NonFinite { triangle: 1, .. })),
        "{s}"
    );
    assert!(s.contains("nan_vertex.stl") && s.contains("not finite"), "{s}");
    // ASCII STL with "nan" written out.
    let d = sup::scratch("nan_ascii");
    let p = d.join("nan.stl");
    std::fs::write(&p, "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex nan 1 0\nendloop\nendfacet\nendsolid x\n").unwrap();
    let e = mesh::load_mesh_points(&p, &MeshLimits::default()).unwrap_err();
    assert!(matches!(e, MeshError::NonFinite { .. } | MeshError::Parse { .. }), "{e}");
}

#[test]
fn bad_yaml_and_bad_values_name_line_or_field() {
    let e = SceneConfig::from_yaml("pairs:\n  - [a, b]\n  - [c\n", None, "c.yaml").unwrap_err();
    assert!(matches!(&e, ConfigError::Yaml { line: Some(_), .. }), "{e}");
    assert!(e.to_string().contains("c.yaml") && e.to_string().contains("line"), "{e}");
    let e = SceneConfig::from_yaml("pairs: [[a, b]]\ntolerence: 0.1\n", None, "c.yaml").unwrap_err();
    assert!(e.to_string().contains("unknown field `tolerence`"), "{e}");
    let e = SceneConfig::from_yaml("pairs: [[a, b]]\ntolerance: -1\n", None, "c.yaml").unwrap_err();
    assert!(e.to_string().contains("tolerance"), "{e}");
    let e = SceneConfig::from_yaml("pairs: [[a, b]]\nsimplify: {max_vertices: 3}\n", None, "c.yaml").unwrap_err();
    assert!(e.to_string().contains("simplify.max_vertices"), "{e}");
    let e = SceneConfig::from_yaml(
        "obstacles: [{name: t, geometry: {box: {size: [1,1,1]}, sphere: {radius: 1}}, against: all}]",
        None,
        "c.yaml",
    )
    .unwrap_err();
    assert!(e.to_string().contains("exactly one of box"), "{e}");
    let e = SceneConfig::from_yaml("groups: [{links: most}]", None, "c.yaml").unwrap_err();
    assert!(e.to_string().contains("`all`"), "{e}");
    let e = SceneConfig::from_yaml("{}", None, "c.yaml").unwrap_err();
    assert!(matches!(e, ConfigError::NothingToMonitor { .. }), "{e}");
    let e = SceneConfig::from_file("/no/such/config.yaml").unwrap_err();
    assert!(e.to_string().contains("/no/such/config.yaml"), "{e}");
    // A malformed SRDF: file and line.
    let d = sup::scratch("bad_srdf");
    std::fs::write(d.join("r.srdf"), "<robot name='r'>\n<disable_collisions link1='a'/>\n</robot>").unwrap();
    let cfg = SceneConfig::from_yaml("srdf: r.srdf\ngroups: [{links: all}]", Some(&d), "c.yaml").unwrap();
    let e = Scene::build(&bad_model(), &cfg, &PackageSearch::default()).unwrap_err();
    assert!(e.to_string().contains("r.srdf:2"), "{e}");
}

/// Peak resident memory of this process (kB), from /proc.
fn peak_rss_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines().find(|l| l.starts_with("VmHWM:"))?.split_whitespace().nth(1)?.parse().ok()
}

#[test]
fn huge_mesh_stays_within_time_and_memory_bounds() {
    let d = sup::scratch("huge_mesh");
    // A dense sphere: ~500k triangles, a 25 MB binary STL; every distinct vertex is on the hull.
    let tris = sup::uv_sphere(0.1, 350);
    let path = d.join("huge_sphere.stl");
    sup::write_binary_stl(&path, &tris);
    drop(tris);
    let bytes = std::fs::metadata(&path).unwrap().len();

    // Over the file-size limit: refused before it is read.
    let small = MeshLimits { max_file_bytes: 1 << 20, ..MeshLimits::default() };
    let t = Instant::now();
    let e = mesh::load_mesh_points(&path, &small).unwrap_err();
    assert!(matches!(e, MeshError::TooLarge { limit: 1048576, .. }), "{e}");
    assert!(t.elapsed() < Duration::from_millis(100), "refusal took {:?}", t.elapsed());
    assert!(e.to_string().contains("max_file_bytes"), "{e}");
    // Over the vertex limit: refused after parsing.
    let e = mesh::load_mesh_points(&path, &MeshLimits { max_vertices: 100_000, ..MeshLimits::default() }).unwrap_err();
    assert!(matches!(e, MeshError::TooManyVertices { .. }) && e.to_string().contains("max_vertices"), "{e}");

    // Within the limits: the scene is built, and the time and size are reported.
    let urdf = sup::one_body_urdf(&format!(
        "<collision><geometry><mesh filename=\"{}\"/></geometry></collision>",
        path.display()
    ));
    let model = RobotModel::from_xml(&urdf, None).unwrap();
    let cfg = SceneConfig::from_yaml("pairs: [[base, body]]", None, "c.yaml").unwrap();
    let rss_before = peak_rss_kb();
    let t = Instant::now();
    let scene = Scene::build(&model, &cfg, &PackageSearch::default()).unwrap();
    let took = t.elapsed();
    let rss_after = peak_rss_kb();
    let body = scene.link("body").unwrap();
    let mesh_src = &body.sources[0];
    let file = match &mesh_src.geometry {
        link_distance_monitor::scene::SourceGeometry::Mesh { file, .. } => file.clone(),
        g => panic!("{g}"),
    };
    assert_eq!(file.file_bytes, bytes);
    assert_eq!(file.triangles, 4 * 350 * 350);
    eprintln!(
        "huge mesh: {} bytes, {} triangles, {} distinct vertices, read in {:?}, scene built in {took:?}, hull {} vertices / {} faces; peak RSS {:?} -> {:?} kB",
        file.file_bytes,
        file.triangles,
        file.distinct_vertices,
        file.load_time,
        body.hull.num_vertices(),
        body.hull.num_faces(),
        rss_before,
        rss_after
    );
    assert!(took < Duration::from_secs(60), "a 25 MB mesh took {took:?}");
    if let (Some(a), Some(b)) = (rss_before, rss_after) {
        // Parsing holds the file, mesh-loader's arrays and our points: well under 20x the file.
        assert!((b.saturating_sub(a)) * 1024 < 20 * bytes, "peak memory grew by {} kB for a {bytes} byte file", b - a);
    }
    // The hull contains the mesh.
    let worst = body.hull.vertices().iter().map(|v| v.coords.norm()).fold(0.0, f64::max);
    assert!(worst <= 0.1 + 1e-6, "{worst}");
}
