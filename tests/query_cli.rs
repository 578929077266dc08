//! The `link_distance query` command end to end: real process, JSON Lines in and out, bad lines.

use std::io::Write;
use std::process::{Command, Stdio};

use link_distance_monitor::cli::query::parse_pose;
use link_distance_monitor::geometry::penetration::exhaustive_depth;
use link_distance_monitor::geometry::{self, certify, convex_hull, ConvexPolyhedron, Method, QueryParams};
use nalgebra::{Point3, Vector3};
use serde_json::Value;

fn run(input: &str, args: &[&str]) -> (Vec<Value>, i32, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_link_distance"))
        .arg("query")
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start link_distance");
    child.stdin.take().unwrap().write_all(input.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    let lines = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("every output line is JSON"))
        .collect();
    (lines, out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

const CUBE: &str = "[[-0.5,-0.5,-0.5],[0.5,-0.5,-0.5],[-0.5,0.5,-0.5],[0.5,0.5,-0.5],[-0.5,-0.5,0.5],[0.5,-0.5,0.5],[-0.5,0.5,0.5],[0.5,0.5,0.5]]";

fn case(id: &str, pose_b: &str, extra: &str) -> String {
    format!(
        r#"{{"id": "{id}", "a": {{"vertices": {CUBE}}}, "b": {{"vertices": {CUBE}}}, "pose_a": [0,0,0,0,0,0,1], "pose_b": {pose_b}{extra}}}"#
    )
}

#[test]
fn answers_every_method_and_reports_statuses() {
    let input = [
        case("sep", "[2.5,0,0,0,0,0,1]", ""),
        case("touch", "[1.0,0.2,0,0,0,0,1]", ""),
        case("over", "[0.5,0,0,0,0,0,1]", r#", "method": "exhaustive""#),
        case("sa", "[3,0,0,0,0,0,1]", r#", "method": "sa""#),
    ]
    .join("\n");
    let (lines, code, stderr) = run(&input, &["--repeat", "3", "--certify"]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(lines.len(), 4);
    assert_eq!(lines[0]["id"], "sep");
    assert!((lines[0]["distance"].as_f64().unwrap() - 1.5).abs() < 1e-14);
    assert_eq!(lines[0]["status"], "separated");
    assert_eq!(lines[0]["normal"][0].as_f64().unwrap(), 1.0);
    assert!(lines[0]["polygon_distances"].as_u64().unwrap() >= 1);
    assert!(lines[0]["time_ns"].as_u64().is_some());
    assert_eq!(lines[0]["certificate"]["holds"], true);
    assert_eq!(lines[0]["signed_distance"], lines[0]["distance"], "separated: signed distance = distance");
    assert!(lines[0].get("depth").is_none(), "no depth bounds when apart: {}", lines[0]);
    assert_eq!(lines[1]["status"], "touching");
    assert_eq!(lines[1]["signed_distance"], lines[1]["distance"], "touching: signed distance = distance");
    assert_eq!(lines[2]["status"], "overlapping");
    assert_eq!(lines[2]["distance"].as_f64().unwrap(), 0.0);
    // Unit cubes 0.5 apart along x: depth 0.5, pushed out along +x, the deepest points 0.5 apart.
    assert!((lines[2]["signed_distance"].as_f64().unwrap() + 0.5).abs() < 1e-14, "{}", lines[2]);
    assert_eq!(lines[2]["normal"], serde_json::json!([1.0, 0.0, 0.0]), "{}", lines[2]);
    let gap = vec3(&lines[2]["point_b"]) - vec3(&lines[2]["point_a"]);
    assert!((gap - Vector3::new(-0.5, 0.0, 0.0)).norm() < 1e-14, "point_b - point_a = {gap:?}");
    assert!(lines[2]["depth"]["lower"].as_f64().unwrap() <= 0.5 + 1e-14, "{}", lines[2]);
    assert!((lines[2]["depth"]["upper"].as_f64().unwrap() - 0.5).abs() < 1e-14, "{}", lines[2]);
    assert!(lines[2]["depth"]["exit"].is_string(), "{}", lines[2]);
    assert_eq!(lines[2]["certificate"]["holds"], true, "the depth is certified: {}", lines[2]);
    assert_eq!(lines[3]["method"], "sa");
    assert!((lines[3]["distance"].as_f64().unwrap() - 2.0).abs() < 1e-9);
}

#[test]
fn bad_lines_get_errors_and_the_rest_is_answered() {
    let input = [
        "this is not json".to_string(),
        case("bad-quat", "[0,0,0,0,0,0,0]", ""),
        r#"{"id": 7, "a": {"vertices": []}, "b": {"vertices": [[0,0,0]]}}"#.to_string(),
        r#"{"id": "nan", "a": {"vertices": [[0,0,0],[1,0,0]]}, "b": {"vertices": [[0,0,"x"]]}}"#.to_string(),
        case("bad-method", "[3,0,0,0,0,0,1]", r#", "method": "gjk""#),
        case("short-pose", "[3,0,0]", ""),
        case("good", "[3,0,0,0,0,0,1]", ""),
    ]
    .join("\n");
    let (lines, code, stderr) = run(&input, &[]);
    assert_eq!(code, 1, "a failed line makes the exit code non-zero");
    assert!(stderr.contains("1 cases answered, 6 failed"), "{stderr}");
    assert_eq!(lines.len(), 7);
    assert!(lines[0]["error"].as_str().unwrap().contains("not valid JSON"));
    assert_eq!(lines[1]["id"], "bad-quat");
    assert!(lines[1]["error"].as_str().unwrap().contains("quaternion"), "{}", lines[1]);
    assert_eq!(lines[2]["id"], 7);
    assert!(lines[2]["error"].as_str().unwrap().contains("body \"a\""), "{}", lines[2]);
    assert_eq!(lines[3]["id"], "nan");
    assert!(lines[4]["error"].as_str().unwrap().contains("unknown method"));
    assert!(lines[5]["error"].as_str().unwrap().contains("7 numbers"));
    assert_eq!(lines[6]["id"], "good");
    assert!((lines[6]["distance"].as_f64().unwrap() - 2.0).abs() < 1e-14);
}

#[test]
fn reads_the_bundled_example_files() {
    let run_file = |name: &str| {
        let out = Command::new(env!("CARGO_BIN_EXE_link_distance"))
            .args(["query", &format!("{}/examples/{name}", env!("CARGO_MANIFEST_DIR"))])
            .output()
            .unwrap();
        let text = String::from_utf8(out.stdout).unwrap();
        let lines: Vec<Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
        (lines, out.status.code())
    };
    // The README's run command: every case answered, exit code 0.
    let (lines, code) = run_file("cases.jsonl");
    assert_eq!(code, Some(0));
    assert_eq!(lines.len(), 8);
    let by_id = |id: &str| lines.iter().find(|l| l["id"] == id).unwrap().clone();
    assert_eq!(by_id("contained")["status"], "contained");
    assert_eq!(by_id("contained")["contained"], "b_in_a");
    assert_eq!(by_id("touching")["status"], "touching");
    assert_eq!(by_id("overlapping")["status"], "overlapping");
    assert!((by_id("gap-1e-9")["distance"].as_f64().unwrap() - 1e-9).abs() < 1e-15);
    assert_eq!(by_id("swap-baseline")["method"], "sa");
    // The bad examples: each line an error naming the problem, exit code 1.
    let (lines, code) = run_file("bad_cases.jsonl");
    assert_eq!(code, Some(1));
    assert_eq!(lines.len(), 2);
    assert!(lines[0]["error"].as_str().unwrap().contains("quaternion"));
    assert!(lines[1]["error"].as_str().unwrap().contains("unknown method"));
}

fn vec3(v: &Value) -> Vector3<f64> {
    let c = |i: usize| v[i].as_f64().unwrap_or_else(|| panic!("not a 3-vector: {v}"));
    Vector3::new(c(0), c(1), c(2))
}

fn scaled_cube(h: f64) -> Vec<[f64; 3]> {
    let mut v = Vec::new();
    for i in 0..8 {
        v.push([[-h, h][i & 1], [-h, h][(i >> 1) & 1], [-h, h][(i >> 2) & 1]]);
    }
    v
}

fn hull(v: &[[f64; 3]]) -> ConvexPolyhedron {
    convex_hull(&v.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect::<Vec<_>>()).unwrap()
}

/// (id, half size of cube a, half size of cube b, pose_b, status, contained).
type NestCase = (&'static str, f64, f64, [f64; 7], &'static str, Option<&'static str>);

/// Overlapping and nested bodies (both ways, off-centre, rotated, shallow), with every method:
/// each line's signed distance is minus the depth of the exhaustive oracle, the normal its unit
/// direction, the witness points on the boundaries with `point_b - point_a = signed_distance ·
/// normal`, the depth bounds around the depth, and `--certify` the library's certificate of that
/// very result, passed through unchanged.
#[test]
fn overlaps_and_containment_carry_the_signed_distance_by_the_rule() {
    let s20 = (10f64.to_radians().sin(), 10f64.to_radians().cos());
    let cases: Vec<NestCase> = vec![
        ("rotated", 0.5, 0.5, [0.75, 0.1, 0.05, 0.0, 0.0, s20.0, s20.1], "overlapping", None),
        ("shallow", 0.5, 0.5, [0.999_999, 0.2, -0.1, 0.0, 0.0, 0.0, 1.0], "overlapping", None),
        ("b-in-a", 0.5, 0.1, [0.2, 0.1, 0.0, 0.0, 0.0, 0.0, 1.0], "contained", Some("b_in_a")),
        ("a-in-b", 0.1, 0.5, [-0.25, 0.0, 0.1, 0.0, 0.0, 0.0, 1.0], "contained", Some("a_in_b")),
    ];
    let mut input = Vec::new();
    for (id, ha, hb, pose_b, ..) in &cases {
        for m in ["qldpa", "exhaustive", "sa"] {
            input.push(
                serde_json::json!({
                    "id": format!("{id}/{m}"), "a": {"vertices": scaled_cube(*ha)}, "b": {"vertices": scaled_cube(*hb)},
                    "pose_a": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], "pose_b": pose_b, "method": m,
                })
                .to_string(),
            );
        }
    }
    let (lines, code, stderr) = run(&input.join("\n"), &["--certify"]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(lines.len(), cases.len() * 3);
    for (k, l) in lines.iter().enumerate() {
        let (id, ha, hb, pose_b, status, contained) = &cases[k / 3];
        let ctx = format!("{id}: {l}");
        assert_eq!(l["status"], *status, "{ctx}");
        assert_eq!(l["contained"].as_str(), *contained, "{ctx}");
        let (a, b) = (hull(&scaled_cube(*ha)), hull(&scaled_cube(*hb)));
        let pa = parse_pose(None, "pose_a").unwrap();
        let pb = parse_pose(Some(pose_b), "pose_b").unwrap();
        let (depth, dir) = exhaustive_depth(&a, &pa, &b, &pb);
        assert!(depth > 0.0, "{ctx}: the oracle says they do not overlap");
        let sd = l["signed_distance"].as_f64().unwrap();
        assert!((sd + depth).abs() <= 1e-12, "{ctx}: signed distance {sd:e}, oracle depth {depth:e}");
        assert_eq!(l["distance"].as_f64(), Some(0.0), "{ctx}");
        let n = vec3(&l["normal"]);
        assert!((n.norm() - 1.0).abs() <= 1e-12, "{ctx}: normal not unit");
        assert!((n - dir).norm() <= 1e-9, "{ctx}: normal {n:?}, oracle direction {dir:?}");
        let (wa, wb) = (Point3::from(vec3(&l["point_a"])), Point3::from(vec3(&l["point_b"])));
        assert!(((wb - wa) - sd * n).norm() <= 1e-12, "{ctx}: point_b - point_a is not signed_distance · normal");
        let (h_a, h_b) =
            (a.max_face_height(&pa.inverse_transform_point(&wa)), b.max_face_height(&pb.inverse_transform_point(&wb)));
        assert!(
            h_a.abs() <= 1e-12 && h_b.abs() <= 1e-12,
            "{ctx}: witness points off the boundaries ({h_a:e}, {h_b:e})"
        );
        let (lower, upper) = (l["depth"]["lower"].as_f64().unwrap(), l["depth"]["upper"].as_f64().unwrap());
        assert!(lower <= depth + 1e-12 && depth <= upper + 1e-12 && (upper + sd).abs() <= 1e-15, "{ctx}: depth bounds");
        let exit = l["depth"]["exit"].as_str().unwrap();
        assert!(["polytope_converged", "candidate_scan", "iteration_limit"].contains(&exit), "{ctx}: depth exit");
        assert_eq!(l["exact"], exit != "iteration_limit", "{ctx}: exact");
        // The certificate is the library's, of the same result, and it holds for exact depths.
        if exit != "iteration_limit" {
            assert_eq!(l["certificate"]["holds"], true, "{ctx}: certificate {}", l["certificate"]);
        }
        let method = match l["method"].as_str().unwrap() {
            "qldpa" => Method::Qldpa,
            "exhaustive" => Method::Exhaustive,
            _ => Method::Sa,
        };
        let r = geometry::distance(&a, &pa, &b, &pb, method, &QueryParams::default(), None);
        assert_eq!(r.signed_distance, sd, "{ctx}: the library's result");
        assert_eq!(
            l["certificate"],
            serde_json::to_value(certify(&a, &pa, &b, &pb, &r)).unwrap(),
            "{ctx}: certificate"
        );
    }
}
