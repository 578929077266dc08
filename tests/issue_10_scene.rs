//! Issue 10, the scene's part: numbers in a URDF or config that cannot place a body are refused
//! naming the joint, link or obstacle and the attribute (item 4); primitive tessellation is
//! bounded (item 6); what a mesh hands the hull builder is bounded (item 9); a long URDF chain
//! loads in near-linear time (item 11). Each `bug_` test failed on the code before its fix.

mod scene_support;

use std::sync::mpsc;
use std::time::Duration;

use link_distance_monitor::scene::primitives::MAX_CYLINDER_POINTS;
use link_distance_monitor::scene::{
    mesh, Kinematics, KinematicsError, MeshError, MeshLimits, PackageSearch, PrimitiveError, RobotModel, Scene,
    SceneConfig, SceneError,
};
use scene_support as sup;

/// Runs `f` on its own thread and fails the test if it has not returned within `limit` (the
/// bugs here were hangs; the bound is generous, not a speed assertion).
fn within<T: Send + 'static>(what: &str, limit: Duration, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(limit).unwrap_or_else(|_| panic!("{what}: no result within {limit:?} (the hang is back)"))
}

fn build(urdf: &str, yaml: &str) -> Result<Scene, SceneError> {
    let model = RobotModel::from_xml(urdf, None).unwrap_or_else(|e| panic!("the URDF itself is well-formed: {e}"));
    let cfg = SceneConfig::from_yaml(yaml, None, "c.yaml").unwrap_or_else(|e| panic!("the config is valid: {e}"));
    Scene::build(&model, &cfg, &PackageSearch::default())
}

/// Two boxes joined by one joint whose element `joint_inner` (origin, axis, limit, ...) is
/// given; `extra` joints and links are appended.
fn two_links(joint_type: &str, joint_inner: &str, extra: &str) -> String {
    format!(
        r#"<robot name="t">
  <link name="a"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <link name="b"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <joint name="j_bad" type="{joint_type}"><parent link="a"/><child link="b"/>{joint_inner}</joint>
  {extra}
</robot>"#
    )
}

const PAIR: &str = "pairs: [[a, b]]";

#[test]
fn bug_urdf_joint_values_nan_inf_1e308_accepted_silently() {
    let limit = r#"<limit lower="-1" upper="1" effort="1" velocity="1"/>"#;
    let cases: Vec<(&str, String, &str)> = vec![
        ("fixed", r#"<origin xyz="nan 0 0.2"/>"#.into(), "origin xyz"),
        ("fixed", r#"<origin xyz="0 inf 0.2"/>"#.into(), "origin xyz"),
        ("fixed", r#"<origin xyz="0 0 1e308"/>"#.into(), "origin xyz"),
        ("fixed", r#"<origin xyz="0 0 -1e14"/>"#.into(), "origin xyz"),
        ("fixed", r#"<origin xyz="0 0 0.2" rpy="0 nan 0"/>"#.into(), "origin rpy"),
        ("fixed", r#"<origin xyz="0 0 0.2" rpy="-inf 0 0"/>"#.into(), "origin rpy"),
        ("revolute", format!(r#"<origin xyz="0 0 0.2"/><axis xyz="0 nan 1"/>{limit}"#), "axis xyz"),
        ("revolute", format!(r#"<origin xyz="0 0 0.2"/><axis xyz="0 0 1e300"/>{limit}"#), "axis xyz"),
        (
            "prismatic",
            r#"<origin xyz="0 0 0.2"/><axis xyz="0 0 1"/><limit lower="nan" upper="1" effort="1" velocity="1"/>"#
                .into(),
            "limit lower",
        ),
        (
            "prismatic",
            r#"<origin xyz="0 0 0.2"/><axis xyz="0 0 1"/><limit lower="0" upper="1e300" effort="1" velocity="1"/>"#
                .into(),
            "limit upper",
        ),
    ];
    for (kind, inner, attribute) in cases {
        let urdf = two_links(kind, &inner, "");
        let e = build(&urdf, PAIR).err().unwrap_or_else(|| panic!("{kind} joint with {inner} was accepted"));
        let s = e.to_string();
        assert!(matches!(&e, SceneError::Kinematics(k) if k.is_invalid_value()), "{inner}: {s}");
        assert!(
            s.contains("\"j_bad\"") && s.contains(attribute),
            "{inner}: the message must name the joint and {attribute}: {s}"
        );
    }

    // Mimic multiplier and offset: the mimic joint is named.
    let moving = format!(r#"<origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>{limit}"#);
    for (mimic, attribute) in [
        (r#"<mimic joint="j_bad" multiplier="nan"/>"#, "mimic multiplier"),
        (r#"<mimic joint="j_bad" multiplier="1" offset="inf"/>"#, "mimic offset"),
        (r#"<mimic joint="j_bad" multiplier="1e300"/>"#, "mimic multiplier"),
    ] {
        let extra = format!(
            r#"<link name="c"/><joint name="j_mimic" type="revolute"><parent link="b"/><child link="c"/>
               <origin xyz="0 0 0.1"/><axis xyz="1 0 0"/>{limit}{mimic}</joint>"#
        );
        let urdf = two_links("revolute", &moving, &extra);
        let e = build(&urdf, PAIR).err().unwrap_or_else(|| panic!("{mimic} was accepted"));
        let s = e.to_string();
        assert!(s.contains("\"j_mimic\"") && s.contains(attribute), "{mimic}: {s}");
    }

    // An unsupported joint type is still not fatal (TF can place the links), and is not hidden
    // behind a value error.
    let scene = build(&two_links("floating", r#"<origin xyz="0 0 0.2"/>"#, ""), PAIR).unwrap();
    assert!(matches!(scene.kinematics(), Err(KinematicsError::Unsupported { .. })));
}

#[test]
fn bug_offset_1e14_gap_0_009375_reported_0_025_separated_exact() {
    // Both boxes displaced by 1e14 m with a true gap of 0.009375 m between them. At 1e14 m one
    // ulp is 1.6 cm: the old code built this scene and reported 0.025 m, separated, exact.
    let gap = 0.009375;
    let far = |offset: &str| {
        format!(
            r#"<robot name="t">
  <link name="world"/>
  <link name="a"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <link name="b"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <joint name="to_a" type="fixed"><parent link="world"/><child link="a"/><origin xyz="{offset} 0 0"/></joint>
  <joint name="a_to_b" type="fixed"><parent link="a"/><child link="b"/><origin xyz="{} 0 0"/></joint>
</robot>"#,
            0.1 + gap
        )
    };
    // Every path that places a body is covered: the URDF chain ...
    let e = build(&far("1e14"), PAIR).expect_err("a joint 1e14 m out must be refused");
    let s = e.to_string();
    assert!(s.contains("\"to_a\"") && s.contains("origin xyz") && s.contains("1e14"), "{s}");

    // ... a collision element's origin ...
    let urdf = sup::one_body_urdf(
        r#"<collision><origin xyz="1e14 0 0"/><geometry><box size="0.1 0.1 0.1"/></geometry></collision>"#,
    );
    let e = build(&urdf, "pairs: [[base, body]]").expect_err("a collision origin 1e14 m out must be refused");
    assert!(matches!(&e, SceneError::OriginRange { attribute: "xyz", .. }), "{e}");
    assert!(e.to_string().contains("link \"body\": collision 0"), "{e}");

    // ... a config obstacle's pose ...
    let yaml = "obstacles:\n  - {name: wall, frame: world, origin: {xyz: [1.0e14, 0, 0]}, geometry: {box: {size: [1, 1, 1]}}, against: [a]}";
    let e = build(&two_links("fixed", r#"<origin xyz="0.2 0 0"/>"#, ""), yaml)
        .expect_err("an obstacle 1e14 m out must be refused");
    assert!(
        matches!(&e, SceneError::PlacementRange { attribute: "xyz", .. })
            && e.to_string().contains("obstacle \"wall\""),
        "{e}"
    );

    // ... and links that joint positions would move out of range (a prismatic joint).
    let prismatic = two_links(
        "prismatic",
        r#"<origin xyz="0.2 0 0"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>"#,
        "",
    );
    let scene = build(&prismatic, PAIR).unwrap();
    let k = scene.kinematics().unwrap();
    let e = k.forward(&[1e14]).unwrap_err();
    assert!(matches!(&e, KinematicsError::PoseOutOfRange { link, .. } if link == "b"), "{e}");
    assert!(k.forward_from(&[0.0], &nalgebra::Isometry3::translation(1e14, 0.0, 0.0)).is_err());

    // Within the range, the same gap comes out right.
    let scene = std::sync::Arc::new(build(&far("1e5"), PAIR).unwrap());
    let poses = scene.kinematics().unwrap().forward(&[]).unwrap();
    let d = &sup::monitor_distances(&scene, &poses).unwrap()[0];
    assert!((d.distance - gap).abs() < 1e-9, "at 1e5 m the gap {gap} came out {}", d.distance);
}

#[test]
fn bug_mesh_scale_out_of_range_accepted() {
    let path = sup::scratch("issue10_scale").join("tri.stl");
    sup::write_binary_stl(&path, &sup::uv_sphere(0.1, 8));
    let urdf = sup::one_body_urdf(&format!(
        r#"<collision><geometry><mesh filename="{}" scale="1e14 1e14 1e14"/></geometry></collision>"#,
        path.display()
    ));
    let e = build(&urdf, "pairs: [[base, body]]").expect_err("a mesh scaled to 1e13 m must be refused");
    assert!(matches!(&e, SceneError::MeshRange { .. }), "{e}");
    assert!(e.to_string().contains("link \"body\"") && e.to_string().contains("coordinate range"), "{e}");
}

/// A sphere, cylinder or capsule in a URDF, built with `tolerance`.
fn primitive_scene(geometry: &str, tolerance: &str) -> Result<Scene, SceneError> {
    let urdf = sup::one_body_urdf(&format!("<collision><geometry>{geometry}</geometry></collision>"));
    build(&urdf, &format!("tolerance: {tolerance}\npairs: [[base, body]]"))
}

#[test]
fn bug_sphere_tolerance_1e_9_never_ended_memory_grew() {
    // A cylinder of radius 0.1 m meets 1e-7 m with 2 222 sides, within the limit: built.
    let scene = within("a cylinder at 1e-7", Duration::from_secs(60), || {
        primitive_scene(r#"<cylinder radius="0.1" length="0.5"/>"#, "1e-7").map_err(|e| e.to_string())
    })
    .unwrap();
    let body = scene.link("body").unwrap();
    assert!(
        body.collision_points <= MAX_CYLINDER_POINTS && body.approximation_error <= 1e-7,
        "{} {:e}",
        body.collision_points,
        body.approximation_error
    );
    let cases = [
        (r#"<sphere radius="0.1"/>"#, "1e-9"),
        (r#"<capsule radius="0.1" length="0.5"/>"#, "1e-9"),
        (r#"<cylinder radius="0.1" length="0.5"/>"#, "1e-9"),
        (r#"<cylinder radius="0.1" length="0.5"/>"#, "1e-12"),
    ];
    let tiny = ["1e-12", "1e-300"]
        .into_iter()
        .flat_map(|t| [r#"<sphere radius="0.1"/>"#, r#"<capsule radius="0.1" length="0.5"/>"#].map(|g| (g, t)));
    let tiny_cylinder = [(r#"<cylinder radius="0.1" length="0.5"/>"#, "1e-300")];
    for (geometry, tolerance) in cases.into_iter().chain(tiny).chain(tiny_cylinder) {
        {
            let what = format!("{geometry} at tolerance {tolerance}");
            let r = within(&what, Duration::from_secs(60), move || primitive_scene(geometry, tolerance).map(|_| ()));
            let e = r.expect_err(&what);
            let s = e.to_string();
            match &e {
                SceneError::Primitive { source: PrimitiveError::TooManyPoints { needed, limit, fits, .. }, .. } => {
                    assert!(*needed > *limit as u64 && *fits > 0.0, "{what}: {s}");
                    // The numbers a user needs are in the message.
                    assert!(s.contains(&limit.to_string()) && s.contains(&needed.to_string()), "{what}: {s}");
                }
                _ => panic!("{what}: {s}"),
            }
        }
    }
    // A huge radius is out of the coordinate range, whatever the tolerance.
    for geometry in [
        r#"<sphere radius="1e300"/>"#,
        r#"<cylinder radius="1e300" length="1"/>"#,
        r#"<capsule radius="0.1" length="1e300"/>"#,
    ] {
        let r = within(geometry, Duration::from_secs(60), move || primitive_scene(geometry, "0.001").map(|_| ()));
        let e = r.expect_err(geometry);
        assert!(
            matches!(&e, SceneError::Primitive { source: PrimitiveError::Coordinate { .. }, .. }),
            "{geometry}: {e}"
        );
    }
    // The tolerance the message proposes works.
    let e = primitive_scene(r#"<sphere radius="0.1"/>"#, "1e-9").err().unwrap();
    let SceneError::Primitive { source: PrimitiveError::TooManyPoints { fits, .. }, .. } = e else { unreachable!() };
    let scene = primitive_scene(r#"<sphere radius="0.1"/>"#, &format!("{fits:e}")).unwrap();
    assert!(scene.link("body").unwrap().approximation_error <= fits);
}

/// `points` points on a sphere of radius 0.1, three distinct points a triangle (as the issue's
/// 15M-point mesh): every point is a hull vertex.
fn sphere_cloud_stl(name: &str, points: usize) -> std::path::PathBuf {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut point = || loop {
        let v = [next(), next(), next()];
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if n > 0.1 && n <= 1.0 {
            return [(0.1 * v[0] / n) as f32, (0.1 * v[1] / n) as f32, (0.1 * v[2] / n) as f32];
        }
    };
    let tris: Vec<[[f32; 3]; 3]> = (0..points / 3).map(|_| [point(), point(), point()]).collect();
    let path = sup::scratch(name).join("cloud.stl");
    sup::write_binary_stl(&path, &tris);
    path
}

#[test]
fn bug_sphere_mesh_of_distinct_points_ran_minutes_over_4_gb() {
    // 450 000 distinct points on a sphere, a 7.5 MB STL, far under the file and corner limits:
    // the old code built a 450 000-vertex hull (about 20 s and 500 MB, growing faster than the
    // points: the issue's 15M points ran for more than 4 minutes and over 4 GB).
    let path = sphere_cloud_stl("issue10_cloud", 450_000);
    let urdf = sup::one_body_urdf(&format!(
        r#"<collision><geometry><mesh filename="{}"/></geometry></collision>"#,
        path.display()
    ));
    let e =
        within("the sphere cloud", Duration::from_secs(120), move || build(&urdf, "pairs: [[base, body]]").map(|_| ()))
            .expect_err("a hull of 450 000 points must be refused under the default limits");
    let limit = MeshLimits::default().max_hull_points;
    match &e {
        SceneError::TooManyHullPoints { points, limit: l, .. } => assert!(*points > limit && *l == limit, "{e}"),
        _ => panic!("{e}"),
    }
    let s = e.to_string();
    assert!(s.contains("link \"body\"") && s.contains("max_hull_points") && s.contains(&limit.to_string()), "{s}");

    // The limit is the config's: raised, the same mesh builds.
    let small = sphere_cloud_stl("issue10_cloud_small", 30_000);
    let urdf = sup::one_body_urdf(&format!(
        r#"<collision><geometry><mesh filename="{}"/></geometry></collision>"#,
        small.display()
    ));
    let e = build(&urdf, "limits: {max_hull_points: 20000}\npairs: [[base, body]]").expect_err("over a lowered limit");
    assert!(matches!(e, SceneError::TooManyHullPoints { limit: 20000, .. }), "{e}");
    assert!(build(&urdf, "limits: {max_hull_points: 40000}\npairs: [[base, body]]").is_ok());
}

#[test]
fn binary_stl_corner_count_is_refused_from_its_header() {
    let path = sphere_cloud_stl("issue10_header", 3_000);
    let limits = MeshLimits { max_vertices: 2_999, ..MeshLimits::default() };
    let e = mesh::load_mesh_points(&path, &limits).unwrap_err();
    assert!(matches!(e, MeshError::TooManyVertices { count: 3000, limit: 2999 }), "{e}");
}

#[test]
fn bug_mesh_fifo_blocked_forever() {
    let dir = sup::scratch("issue10_fifo");
    let fifo = dir.join("pipe.stl");
    let _ = std::fs::remove_file(&fifo);
    let ok = std::process::Command::new("mkfifo").arg(&fifo).status().expect("run mkfifo").success();
    assert!(ok, "mkfifo {}", fifo.display());
    let f = fifo.clone();
    let e = within("a mesh that is a FIFO", Duration::from_secs(30), move || {
        mesh::load_mesh_points(&f, &MeshLimits::default())
    })
    .expect_err("a FIFO is not a mesh");
    assert!(e.to_string().contains("FIFO"), "{e}");
    let folder = dir.join("folder.stl");
    std::fs::create_dir_all(&folder).unwrap();
    let e = mesh::load_mesh_points(&folder, &MeshLimits::default()).unwrap_err();
    assert!(e.to_string().contains("a directory"), "{e}");
}

/// A chain of `n` links `l0 .. l{n-1}` with revolute joints; every `mimic_every`-th joint mimics
/// the one before it (0: none).
fn chain_urdf(n: usize, mimic_every: usize) -> String {
    let mut s = String::from("<robot name=\"chain\">\n");
    for i in 0..n {
        let geometry = if i == 0 || i == n - 1 {
            r#"<collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>"#
        } else {
            ""
        };
        s.push_str(&format!("<link name=\"l{i}\">{geometry}</link>\n"));
    }
    for i in 1..n {
        let mimic = if mimic_every > 0 && i > 1 && i % mimic_every != 0 {
            format!(r#"<mimic joint="j{}" multiplier="1" offset="0.001"/>"#, i - 1)
        } else {
            String::new()
        };
        s.push_str(&format!(
            r#"<joint name="j{i}" type="revolute"><parent link="l{}"/><child link="l{i}"/><origin xyz="0 0 0.2"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>{mimic}</joint>
"#,
            i - 1
        ));
    }
    s.push_str("</robot>\n");
    s
}

#[test]
fn bug_urdf_chain_of_10000_links_took_over_30_s() {
    // The old code took 6 s for 4 000 links and 321 s for 20 000 (an XML position computed from
    // the start of the text for every element): about 30 s for 9 000. Now about 0.5 s; 20 s is
    // generous for near-linear work. 9 000 links (about 100 000 XML nodes with the mimic
    // elements) stay within the URDF limits (docs/reliability.md).
    let n = 9_000;
    let urdf = chain_urdf(n, 0);
    let yaml = format!("pairs: [[l0, l{}]]", n - 1);
    let scene =
        within("a 9 000-link chain", Duration::from_secs(20), move || build(&urdf, &yaml).map_err(|e| e.to_string()))
            .unwrap_or_else(|e| panic!("{e}"));
    let k = scene.kinematics().unwrap();
    assert_eq!(k.joint_names().len(), n - 1);
    let poses = k.forward(&vec![0.0; n - 1]).unwrap();
    let top = poses.get(&format!("l{}", n - 1)).unwrap().translation.vector;
    assert!((top.z - 0.2 * (n - 1) as f64).abs() < 1e-6, "{top:?}");

    // Mimic chains and named positions on a long chain: every joint mimics the previous one
    // except every 1000th, and each mimic adds 0.001 rad to its source.
    let urdf = chain_urdf(n, 1000);
    let (k, names) = within("a 9 000-link mimic chain", Duration::from_secs(20), move || {
        let model = RobotModel::from_xml(&urdf, None).unwrap();
        let k = Kinematics::new(&model).unwrap();
        let names = k.joint_names().to_vec();
        (k, names)
    });
    assert_eq!(names.len(), 1 + (n - 1) / 1000, "{names:?}");
    let (_, source) = k.joint("j999").unwrap();
    let (var, m, o) = source.unwrap();
    assert_eq!((var, m), ("j1", 1.0));
    assert!((o - 0.998).abs() < 1e-9, "j999 follows j1 with offset 998 · 0.001, got {o}");
    let poses = within("named positions", Duration::from_secs(20), move || {
        let positions: Vec<(String, f64)> = names.iter().map(|n| (n.clone(), 0.0)).collect();
        k.forward_named(positions.iter().map(|(n, v)| (n.as_str(), *v))).map(|p| p.len())
    });
    assert_eq!(poses.unwrap(), n);
}

#[test]
fn obj_corner_count_is_refused_from_a_scan_before_parsing() {
    // 2 million `f 1 2 3` lines (16 MB): 6 million corners, refused from a scan of the text
    // before parsing (a 240 MB file of them took 2.8 GB of memory before the check after parsing).
    let path = sup::scratch("issue10_obj").join("faces.obj");
    let mut text = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    text.push_str(&"f 1 2 3\n".repeat(2_000_000));
    text.push_str("f 1 2 3 1 2\n");
    std::fs::write(&path, text).unwrap();
    let limits = MeshLimits { max_vertices: 6_000_008, ..MeshLimits::default() };
    let e = mesh::load_mesh_points(&path, &limits).unwrap_err();
    assert!(matches!(e, MeshError::TooManyVertices { count: 6_000_009, limit: 6_000_008 }), "{e}");
    // Within the limit it is read (the count is the parser's).
    let limits = MeshLimits { max_vertices: 6_000_009, ..MeshLimits::default() };
    let m = mesh::load_mesh_points(&path, &limits).unwrap();
    assert_eq!((m.raw_vertices, m.points.len()), (6_000_009, 3));
}
