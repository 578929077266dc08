//! The `link_distance query` command end to end: real process, JSON Lines in and out, bad lines.

use std::io::Write;
use std::process::{Command, Stdio};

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
    assert_eq!(lines[1]["status"], "touching");
    assert_eq!(lines[2]["status"], "overlapping");
    assert_eq!(lines[2]["distance"].as_f64().unwrap(), 0.0);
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
