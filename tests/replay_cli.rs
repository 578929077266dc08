//! `link_distance replay` end to end, as a process: the bundled bag with every output (output
//! bag, CSV, JSON summary, PNG and SVG plots), then each bad-input fixture, a nonexistent path and
//! garbage files. For every bad input: the exit code, a message that names the problem (the
//! topic, the type, the byte offset, the out-of-order count, the missing frame), and, where the
//! replay can go on, that it did (what came before the damage is in the summary; pairs whose
//! frames exist still have distances).
//!
//! Expected numbers come from the fixtures' own descriptions (fixture.json, truncated_tail.json,
//! written by scripts/make_fixture_bags.py), from the URDF, or from Python `rosbags` — not from
//! running our reader. Needs the test Python (LDM_PYTHON or .venv/bin/python); without it these
//! tests FAIL with the set-up command.

#[allow(unused_imports)] // bag_support re-exports message structs these tests do not use
mod bag_support;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

use bag_support as sup;
use serde_json::Value;

struct Run {
    code: i32,
    stdout: String,
    stderr: String,
}

fn replay(args: &[&str]) -> Run {
    let out = Command::new(env!("CARGO_BIN_EXE_link_distance"))
        .current_dir(sup::repo())
        .arg("replay")
        .args(args)
        .output()
        .expect("start link_distance");
    let r = Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    };
    assert!(!r.stderr.contains("panicked"), "link_distance replay {args:?} panicked:\n{}", r.stderr);
    r
}

impl Run {
    fn ctx(&self) -> String {
        format!("exit {}\n--- stdout\n{}\n--- stderr\n{}", self.code, self.stdout, self.stderr)
    }
    /// `N updates over S s; P pairs; ...` of the summary.
    fn updates(&self) -> u64 {
        let line = self
            .stdout
            .lines()
            .find(|l| l.contains(" updates over "))
            .unwrap_or_else(|| panic!("no summary line: {}", self.ctx()));
        line.split_whitespace().next().unwrap().parse().unwrap_or_else(|e| panic!("{line:?}: {e}"))
    }
    /// The `warning:` lines of stderr.
    fn warnings(&self) -> Vec<&str> {
        self.stderr.lines().filter_map(|l| l.strip_prefix("warning: ")).collect()
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn demo_config() -> PathBuf {
    sup::repo().join("config/demo_pairs.yaml")
}

fn read_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())))
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

const CSV_HEADER: &str =
    "log_time_ns,time_s,pose_stamp_s,body_a,body_b,distance_m,status,exit,ax,ay,az,bx,by,bz,signed_distance_m";

/// A CSV row: (log_time_ns, body_a, body_b, distance or None, status, signed distance or None).
type CsvRow = (i64, String, String, Option<f64>, String, Option<f64>);

/// Parses the CSV, checking every row's shape: a distance comes with its witness points and its
/// signed distance (equal to the distance unless the hulls overlap, then negative).
fn csv_rows(p: &Path) -> Vec<CsvRow> {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(CSV_HEADER), "{}: header", p.display());
    lines
        .enumerate()
        .map(|(i, l)| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 15, "{} row {i}: {l:?}", p.display());
            let d = (!f[5].is_empty())
                .then(|| f[5].parse::<f64>().unwrap_or_else(|e| panic!("row {i} distance {:?}: {e}", f[5])));
            if d.is_some() {
                for c in &f[8..14] {
                    c.parse::<f64>().unwrap_or_else(|e| panic!("row {i} witness coordinate {c:?}: {e}"));
                }
            } else {
                assert!(f[8..15].iter().all(|c| c.is_empty()), "row {i}: no distance but witness points: {l:?}");
            }
            let sd = (!f[14].is_empty())
                .then(|| f[14].parse::<f64>().unwrap_or_else(|e| panic!("row {i} signed distance {:?}: {e}", f[14])));
            assert_eq!(d.is_some(), sd.is_some(), "row {i}: a distance without a signed distance: {l:?}");
            if let (Some(d), Some(sd)) = (d, sd) {
                match f[6] {
                    "overlapping" | "contained" => assert!(d == 0.0 && sd < 0.0, "row {i}: overlap: {l:?}"),
                    _ => assert_eq!(d, sd, "row {i}: apart, the signed distance is the distance: {l:?}"),
                }
            }
            (
                f[0].parse().unwrap_or_else(|e| panic!("row {i} log time {:?}: {e}", f[0])),
                f[3].into(),
                f[4].into(),
                d,
                f[6].into(),
                sd,
            )
        })
        .collect()
}

/// PNG structure checked with Python's zlib: signature, every chunk's CRC, IHDR, the
/// decompressed IDAT size for the image size, and that it is not a blank image.
const PNG_CHECK: &str = r#"
import json, struct, sys, zlib
data = open(sys.argv[1], "rb").read()
out = {"signature": data[:8] == b"\x89PNG\r\n\x1a\n", "chunks": [], "crc_ok": True}
pos, idat = 8, b""
while pos < len(data):
    n, kind = struct.unpack(">I4s", data[pos:pos + 8])
    body = data[pos + 8:pos + 8 + n]
    crc = struct.unpack(">I", data[pos + 8 + n:pos + 12 + n])[0]
    out["crc_ok"] &= zlib.crc32(kind + body) == crc
    out["chunks"].append(kind.decode())
    if kind == b"IHDR":
        w, h, depth, color = struct.unpack(">IIBB", body[:10])
        out.update(width=w, height=h, depth=depth, color=color)
    if kind == b"IDAT":
        idat += body
    pos += 12 + n
raw = zlib.decompress(idat)
channels = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}[out["color"]]
out["raw_len"] = len(raw)
out["expected_len"] = out["height"] * (1 + out["width"] * channels * out["depth"] // 8)
out["distinct_bytes"] = len(set(raw))
print(json.dumps(out))
"#;

#[test]
fn bundled_bag_with_every_output() {
    let dir = sup::scratch("cli_bundled");
    let (out, csv, json, png, svg) =
        (dir.join("out_bag"), dir.join("d.csv"), dir.join("summary.json"), dir.join("plot.png"), dir.join("plot.svg"));
    let bag = sup::repo().join("bags/demo_arm.mcap");
    let r = replay(&[
        "--bag",
        s(&bag),
        "--config",
        s(&demo_config()),
        "--out",
        s(&out),
        "--markers",
        "--csv",
        s(&csv),
        "--summary-json",
        s(&json),
        "--plot",
        s(&png),
    ]);
    assert_eq!(r.code, 0, "{}", r.ctx());
    assert!(r.warnings().is_empty(), "a clean bag gave warnings: {}", r.ctx());

    // How many pose updates there must be: /tf messages, counted by rosbags.
    let counts = sup::python_json(
        "import json, sys\nfrom rosbags.rosbag2 import Reader\nwith Reader(sys.argv[1]) as r:\n    print(json.dumps({c.topic: c.msgcount for c in r.connections}))",
        &[&bag],
    );
    let tf = counts["/tf"].as_u64().unwrap_or_else(|| panic!("rosbags counts {counts}"));
    let pose_messages = tf + counts["/tf_static"].as_u64().unwrap();
    assert_eq!(tf, 1601, "the bundled bag is 16 s at 100 Hz (scripts/make_fixture_bags.py)");
    let pairs = 26;

    // The summary on stdout.
    assert_eq!(r.updates(), tf, "{}", r.ctx());
    assert!(r.stdout.contains(&format!("{tf} updates over 16.000 s; {pairs} pairs; threshold 0.01 m")), "{}", r.ctx());
    assert!(r.stdout.contains("pair                                 min dist m"), "{}", r.ctx());
    assert!(
        r.stdout.contains(&format!("{pose_messages} pose messages, {tf} updates, {} pair distances in", tf * pairs)),
        "{}",
        r.ctx()
    );
    for line in [
        format!("output bag: {}", out.join("out_bag_0.mcap").display()),
        format!("summary: {}", json.display()),
        format!("plot: {}", png.display()),
        format!("csv: {}", csv.display()),
    ] {
        assert!(r.stdout.lines().any(|l| l == line), "missing {line:?}: {}", r.ctx());
    }
    assert!(r.stderr.contains("replay: robot \"demo_arm\", 26 pairs"), "progress header: {}", r.ctx());
    // Progress counts every message of the bag (the /joint_states ones are read and skipped).
    let all: u64 = counts.as_object().unwrap().values().map(|v| v.as_u64().unwrap()).sum();
    assert!(
        r.stderr.contains(&format!("100.0%  {all} / {all} messages read, {tf} updates computed")),
        "final progress line: {}",
        r.ctx()
    );
    // The closest pairs are listed first: the table approach (1 mm) heads the table.
    let first_row = r.stdout.lines().nth(2).unwrap();
    assert!(first_row.starts_with("table / finger_"), "closest pair first: {first_row:?}");

    // CSV: one row per pair per update, in update order.
    let rows = csv_rows(&csv);
    assert_eq!(rows.len() as u64, tf * pairs, "CSV rows = updates x pairs");
    let times: Vec<i64> = rows.iter().map(|r| r.0).collect();
    assert!(times.windows(2).all(|w| w[0] <= w[1]), "CSV log times in order");
    assert_eq!(times.iter().collect::<BTreeSet<_>>().len() as u64, tf, "one log time per update");
    assert!(
        rows.chunks(pairs as usize).all(|c| c.iter().all(|r| r.0 == c[0].0)),
        "each update's {pairs} rows together"
    );
    assert!(rows.iter().all(|r| r.3.is_some() && r.4 == "separated"), "every pair computed and separated in the demo");

    // JSON summary: parses, agrees with the CSV.
    let j = read_json(&json);
    assert_eq!(j["updates"].as_u64(), Some(tf));
    assert_eq!(j["threshold_m"].as_f64(), Some(0.01));
    assert_eq!(j["start_ns"].as_i64(), Some(times[0]));
    assert_eq!(j["end_ns"].as_i64(), Some(*times.last().unwrap()));
    let jp = j["pairs"].as_array().unwrap();
    assert_eq!(jp.len() as u64, pairs);
    let mut csv_min: BTreeMap<(String, String), (f64, i64)> = BTreeMap::new();
    for (t, a, b, d, ..) in &rows {
        let e = csv_min.entry((a.clone(), b.clone())).or_insert((f64::INFINITY, 0));
        if d.unwrap() < e.0 {
            *e = (d.unwrap(), *t);
        }
    }
    for p in jp {
        let key = (p["body_a"].as_str().unwrap().to_string(), p["body_b"].as_str().unwrap().to_string());
        let (d, t) = csv_min[&key];
        let m = p["min_distance_m"].as_f64().unwrap();
        assert!((m - d).abs() <= 1e-11 * m.max(1e-3), "{key:?}: JSON min {m} vs CSV min {d}");
        assert_eq!(p["statuses"]["separated"].as_u64(), Some(tf), "{key:?}");
        assert_eq!(p["inexact_updates"].as_u64(), Some(0), "{key:?}");
        // The time of the minimum is a CSV row of this pair with that distance.
        let t_json = p["min_time_ns"].as_i64().unwrap();
        let row = rows
            .iter()
            .find(|r| r.0 == t_json && r.1 == key.0 && r.2 == key.1)
            .unwrap_or_else(|| panic!("{key:?}: no CSV row at {t_json}"));
        assert!(
            (row.3.unwrap() - m).abs() <= 1e-11 * m.max(1e-3),
            "{key:?}: CSV at the JSON's min time has {:?}, min {m} (CSV min at {t})",
            row.3
        );
        let pa = p["min_point_a"].as_array().unwrap();
        let pb = p["min_point_b"].as_array().unwrap();
        let gap: f64 =
            pa.iter().zip(pb).map(|(x, y)| (x.as_f64().unwrap() - y.as_f64().unwrap()).powi(2)).sum::<f64>().sqrt();
        assert!((gap - m).abs() <= 1e-9, "{key:?}: witness points {gap} apart, min distance {m}");
    }
    let finger_table = jp.iter().find(|p| p["body_a"] == "table" && p["body_b"] == "finger_left").unwrap();
    let ft = finger_table["min_distance_m"].as_f64().unwrap();
    assert!((ft - 0.001).abs() < 2e-4, "table / finger_left designed for 1 mm, got {ft}");
    assert!(finger_table["time_below_threshold_s"].as_f64().unwrap() > 0.5, "{finger_table}");

    // PNG plot.
    let png_info = sup::python_json(PNG_CHECK, &[&png]);
    assert_eq!(png_info["signature"], true, "{png_info}");
    assert_eq!(png_info["crc_ok"], true, "{png_info}");
    assert_eq!(png_info["chunks"][0], "IHDR", "{png_info}");
    assert_eq!(png_info["chunks"].as_array().unwrap().last().unwrap(), "IEND", "{png_info}");
    assert!(png_info["width"].as_u64().unwrap() >= 400 && png_info["height"].as_u64().unwrap() >= 200, "{png_info}");
    assert_eq!(png_info["raw_len"], png_info["expected_len"], "{png_info}");
    assert!(png_info["distinct_bytes"].as_u64().unwrap() > 8, "a blank image: {png_info}");

    // The output bag exists with its metadata (its content is checked in tests/replay_bags.rs).
    assert!(out.join("metadata.yaml").is_file() && out.join("out_bag_0.mcap").is_file());
    // Bags are never overwritten: the same --out again fails and names the folder.
    let again = replay(&["--bag", s(&bag), "--config", s(&demo_config()), "--out", s(&out), "--quiet"]);
    assert_eq!(again.code, 1, "{}", again.ctx());
    assert!(again.stderr.contains(s(&out)) && again.stderr.contains("already exists"), "{}", again.ctx());

    // SVG plot (and --quiet: no progress lines).
    let r =
        replay(&["--bag", s(&bag), "--config", s(&demo_config()), "--plot", s(&svg), "--plot-pairs", "3", "--quiet"]);
    assert_eq!(r.code, 0, "{}", r.ctx());
    assert!(!r.stderr.contains("replay:"), "--quiet printed progress: {}", r.ctx());
    let text = std::fs::read_to_string(&svg).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{}: not XML: {e}", svg.display()));
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    let lines = doc.descendants().filter(|n| matches!(n.tag_name().name(), "polyline" | "path")).count();
    assert!(lines >= 3, "{lines} polylines/paths in the SVG");
    assert!(text.contains("demo_arm"), "plot title names the robot");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_plot_extension_is_refused_by_name() {
    let dir = sup::scratch("cli_plot_ext");
    let p = dir.join("plot.gif");
    let r = replay(&[
        "--bag",
        s(&sup::fixture("demo_sqlite3_humble")),
        "--config",
        s(&demo_config()),
        "--plot",
        s(&p),
        "--quiet",
    ]);
    assert_eq!(r.code, 1, "{}", r.ctx());
    assert!(r.stderr.contains(s(&p)) && r.stderr.contains(".svg or .png"), "{}", r.ctx());
}

#[test]
fn missing_tf_topic_names_the_topic_and_the_way_out() {
    let bag = sup::fixture("missing_tf_topic");
    let r = replay(&["--bag", s(&bag), "--config", s(&demo_config()), "--quiet"]);
    assert_eq!(r.code, 1, "{}", r.ctx());
    let err =
        r.stderr.lines().find(|l| l.starts_with("error: ")).unwrap_or_else(|| panic!("no error line: {}", r.ctx()));
    assert!(err.contains(s(&bag)), "names the bag: {err}");
    assert!(err.contains("no topic \"/tf\""), "names the missing topic: {err}");
    assert!(err.contains("/joint_states (sensor_msgs/msg/JointState)"), "lists what the bag has: {err}");
    assert!(err.contains("--joint-states /joint_states"), "suggests the joint-state input: {err}");
    assert!(!r.stdout.contains("updates over"), "no summary after a fatal error: {}", r.ctx());

    // A mistyped --tf-topic is named the same way.
    let r = replay(&[
        "--bag",
        s(&sup::fixture("demo_mcap_zstd")),
        "--config",
        s(&demo_config()),
        "--tf-topic",
        "/tf_typo",
        "--quiet",
    ]);
    assert_eq!(r.code, 1, "{}", r.ctx());
    assert!(
        r.stderr.contains("no topic \"/tf_typo\"") && r.stderr.contains("/tf (tf2_msgs/msg/TFMessage)"),
        "{}",
        r.ctx()
    );

    // Following the hint works: every tick is an update.
    let facts = read_json(&bag.join("fixture.json"));
    let ticks = (facts["duration_s"].as_f64().unwrap() * facts["rate_hz"].as_f64().unwrap()).round() as u64 + 1;
    let r = replay(&["--bag", s(&bag), "--config", s(&demo_config()), "--joint-states", "/joint_states", "--quiet"]);
    assert_eq!(r.code, 0, "{}", r.ctx());
    assert_eq!(r.updates(), ticks, "{}", r.ctx());
    // No /tf_static there either: nothing needed it with joint states (the root link is the fixed frame).
    assert!(r.warnings().is_empty(), "{}", r.ctx());
}

#[test]
fn unknown_type_names_the_topic_and_both_types() {
    let bag = sup::fixture("unknown_type");
    let r = replay(&["--bag", s(&bag), "--config", s(&demo_config()), "--quiet"]);
    assert_eq!(r.code, 1, "{}", r.ctx());
    let err =
        r.stderr.lines().find(|l| l.starts_with("error: ")).unwrap_or_else(|| panic!("no error line: {}", r.ctx()));
    assert!(err.contains("\"/tf\""), "names the topic: {err}");
    assert!(err.contains("my_robot_msgs/msg/LinkPoses"), "names the type found: {err}");
    assert!(err.contains("tf2_msgs/msg/TFMessage"), "names the type expected: {err}");
    // The bag still has /joint_states: that input works.
    let r = replay(&["--bag", s(&bag), "--config", s(&demo_config()), "--joint-states", "/joint_states", "--quiet"]);
    assert_eq!(r.code, 0, "{}", r.ctx());
    assert_eq!(r.updates(), 41, "{}", r.ctx());
}

#[test]
fn truncated_file_keeps_what_came_before_the_cut() {
    let bag = sup::fixture("truncated_tail.mcap");
    let facts = read_json(&sup::fixture("truncated_tail.json"));
    let cut = facts["cut_at"].as_u64().unwrap();
    let before = facts["complete_messages_before_cut"].as_u64().unwrap();
    let msgs = facts["messages"].as_array().unwrap();
    // Channel 2 is /tf (the note in the JSON): each complete /tf message is one update.
    assert!(facts["note"].as_str().unwrap().contains("\"2\": \"/tf\""), "{}", facts["note"]);
    let tf_times: Vec<i64> =
        msgs.iter().filter(|m| m["channel_id"] == 2).map(|m| m["log_time_ns"].as_i64().unwrap()).collect();
    assert!(tf_times.len() >= 10, "{tf_times:?}");

    let dir = sup::scratch("cli_truncated");
    let (csv, json) = (dir.join("t.csv"), dir.join("t.json"));
    let r = replay(&[
        "--bag",
        s(&bag),
        "--config",
        s(&demo_config()),
        "--csv",
        s(&csv),
        "--summary-json",
        s(&json),
        "--quiet",
    ]);
    assert_eq!(r.code, 0, "the replay goes on with what it could read: {}", r.ctx());
    let damage: Vec<&str> = r.warnings().into_iter().filter(|w| w.contains("damaged MCAP")).collect();
    assert!(!damage.is_empty(), "no damage warning: {}", r.ctx());
    for w in &damage {
        assert!(w.contains(s(&bag)), "names the file: {w}");
        assert!(w.contains(&format!("after byte {cut} of {cut}")), "names the byte offset {cut}: {w}");
        assert!(
            w.contains(&format!("{before} messages of this file read before it")),
            "names the messages before it: {w}"
        );
        assert!(w.contains("ended in the middle of a record"), "says what is wrong: {w}");
    }
    assert!(damage.iter().any(|w| w.ends_with("reading stopped there, results up to it are kept")), "{}", r.ctx());
    // Everything before the cut is in the summary, nothing after it.
    assert_eq!(r.updates(), tf_times.len() as u64, "{}", r.ctx());
    let j = read_json(&json);
    assert_eq!(j["updates"].as_u64(), Some(tf_times.len() as u64));
    assert_eq!(j["start_ns"].as_i64(), Some(tf_times[0]));
    assert_eq!(j["end_ns"].as_i64(), Some(*tf_times.last().unwrap()));
    let rows = csv_rows(&csv);
    let csv_times: BTreeSet<i64> = rows.iter().map(|r| r.0).collect();
    assert_eq!(csv_times, tf_times.iter().copied().collect::<BTreeSet<_>>(), "CSV updates = the complete /tf messages");
    assert!(rows.iter().all(|r| r.3.is_some()), "every pair computed before the cut");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn out_of_order_stamps_are_counted_and_the_replay_goes_on() {
    let bag = sup::fixture("out_of_order_stamps");
    let facts = read_json(&bag.join("fixture.json"));
    let tf = &facts["by_topic"]["/tf"];
    let back = tf["out_of_order_messages"].as_u64().unwrap_or_else(|| panic!("fixture.json by_topic: {facts}"));
    let first = tf["first_log_time_ns"].as_i64().unwrap();
    assert_eq!(facts["by_topic"]["/tf_static"]["out_of_order_messages"], 0);
    assert!(back > 0);
    let ticks = (facts["duration_s"].as_f64().unwrap() * facts["rate_hz"].as_f64().unwrap()).round() as u64 + 1;

    let r = replay(&["--bag", s(&bag), "--config", s(&demo_config()), "--quiet"]);
    assert_eq!(r.code, 0, "{}", r.ctx());
    let w = r.warnings();
    let order = w
        .iter()
        .find(|l| l.contains("log times earlier"))
        .unwrap_or_else(|| panic!("no out-of-order warning: {}", r.ctx()));
    assert!(
        order.contains(&format!("{back} pose messages have log times earlier than a message before them")),
        "names the count {back}: {order}"
    );
    assert!(order.contains(&format!("on /tf at {first} ns")), "names the first one: {order}");
    // The bag's clock (its log time) went back with the stamps: against it the transforms held
    // from before are ahead of the clock, and the ones arriving are current, so they are taken
    // (as tf2 clears its buffer when ROS time jumps back), and every tick is an update. Before
    // issue 10 they were dropped as out of order until the clock passed the old stamps.
    assert!(order.contains("the TF buffer took their transforms"), "{order}");
    assert!(!w.iter().any(|l| l.contains("dropped as out of order")), "{}", r.ctx());
    assert_eq!(r.updates(), ticks, "{}", r.ctx());

    // With joint states (no TF buffer in the way) every tick is an update, and the count is
    // the joint-state topic's.
    let js = &facts["by_topic"]["/joint_states"];
    let r = replay(&["--bag", s(&bag), "--config", s(&demo_config()), "--joint-states", "/joint_states", "--quiet"]);
    assert_eq!(r.code, 0, "{}", r.ctx());
    let w = r.warnings();
    let n = js["out_of_order_messages"].as_u64().unwrap()
        + facts["by_topic"]["/tf_static"]["out_of_order_messages"].as_u64().unwrap();
    assert!(
        w.iter().any(|l| l.contains(&format!("{n} pose messages have log times earlier"))),
        "names the count {n}: {}",
        r.ctx()
    );
    assert_eq!(r.updates(), ticks, "{}", r.ctx());
}

/// Links of the URDF at and below `link` (parsed here from the XML).
fn subtree(urdf: &Path, link: &str) -> BTreeSet<String> {
    let text = std::fs::read_to_string(urdf).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let joints: Vec<(String, String)> = doc
        .descendants()
        .filter(|n| n.has_tag_name("joint"))
        .map(|j| {
            let get =
                |t: &str| j.children().find(|c| c.has_tag_name(t)).unwrap().attribute("link").unwrap().to_string();
            (get("parent"), get("child"))
        })
        .collect();
    let mut set = BTreeSet::from([link.to_string()]);
    loop {
        let more: Vec<String> =
            joints.iter().filter(|(p, c)| set.contains(p) && !set.contains(c)).map(|(_, c)| c.clone()).collect();
        if more.is_empty() {
            return set;
        }
        set.extend(more);
    }
}

#[test]
fn frame_that_never_appears_is_named_and_other_pairs_go_on() {
    let bag = sup::fixture("frame_never_appears");
    let facts = read_json(&bag.join("fixture.json"));
    let missing = facts["missing_child_frames"][0].as_str().unwrap_or_else(|| panic!("{facts}"));
    let cut_off = subtree(&sup::repo().join("robots/demo/demo_arm.urdf"), missing);
    assert!(cut_off.contains("finger_left"), "{cut_off:?}");
    let dir = sup::scratch("cli_frame");
    let json = dir.join("f.json");
    let r = replay(&["--bag", s(&bag), "--config", s(&demo_config()), "--summary-json", s(&json), "--quiet"]);
    assert_eq!(r.code, 0, "{}", r.ctx());
    let j = read_json(&json);
    let updates = j["updates"].as_u64().unwrap();
    assert_eq!(updates, 41, "every tick is an update for the pairs that can be computed");
    let (mut without, mut with) = (Vec::new(), 0);
    for p in j["pairs"].as_array().unwrap() {
        let (a, b) = (p["body_a"].as_str().unwrap(), p["body_b"].as_str().unwrap());
        if cut_off.contains(a) || cut_off.contains(b) {
            assert!(p["min_distance_m"].is_null(), "{a} / {b} has a distance without its frame: {p}");
            assert_eq!(p["statuses"]["pose_missing"].as_u64(), Some(updates), "{a} / {b}: {p}");
            without.push(format!("{a} / {b}"));
        } else {
            assert!(p["min_distance_m"].as_f64().is_some_and(|d| d > 0.0), "{a} / {b} lost its distance: {p}");
            assert_eq!(p["statuses"]["separated"].as_u64(), Some(updates), "{a} / {b}: {p}");
            with += 1;
        }
    }
    assert!(!without.is_empty() && with > 0, "{without:?} / {with}");
    let w = r.warnings();
    let line = w
        .iter()
        .find(|l| l.contains("never had a distance"))
        .unwrap_or_else(|| panic!("no missing-frame warning: {}", r.ctx()));
    assert!(line.contains(&format!("{} pairs never had a distance", without.len())), "{line}");
    for p in &without {
        assert!(line.contains(p.as_str()), "the warning lists {p}: {line}");
    }
    assert!(
        line.contains(&format!("frames never connected to \"base_link\": {missing}")),
        "names the missing frame first: {line}"
    );
    for f in cut_off.iter().filter(|f| without.iter().any(|p| p.contains(f.as_str()))) {
        assert!(line.contains(f.as_str()), "names {f}: {line}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn nonexistent_and_garbage_inputs_fail_with_the_reason() {
    let dir = sup::scratch("cli_garbage");
    let nowhere = dir.join("no/such/bag.mcap");
    let r = replay(&["--bag", s(&nowhere), "--config", s(&demo_config())]);
    assert_eq!(r.code, 1, "{}", r.ctx());
    assert!(r.stderr.contains(&format!("error: {}: no such file or folder", nowhere.display())), "{}", r.ctx());

    // Deterministic garbage (an LCG), once as .mcap and once as .db3.
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    let bytes: Vec<u8> = (0..5000)
        .map(|_| {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (x >> 56) as u8
        })
        .collect();
    let (mcap, db3) = (dir.join("garbage.mcap"), dir.join("garbage.db3"));
    std::fs::write(&mcap, &bytes).unwrap();
    std::fs::write(&db3, &bytes).unwrap();
    let r = replay(&["--bag", s(&mcap), "--config", s(&demo_config())]);
    assert_eq!(r.code, 1, "{}", r.ctx());
    assert!(r.stderr.contains(s(&mcap)) && r.stderr.contains("MCAP magic"), "{}", r.ctx());
    let r = replay(&["--bag", s(&db3), "--config", s(&demo_config())]);
    assert_eq!(r.code, 1, "{}", r.ctx());
    assert!(r.stderr.contains(s(&db3)) && r.stderr.contains("not a readable rosbag2 sqlite3 database"), "{}", r.ctx());

    // A bag folder whose metadata.yaml is garbage.
    let folder = dir.join("bad_meta");
    std::fs::create_dir_all(&folder).unwrap();
    std::fs::write(folder.join("metadata.yaml"), "rosbag2_bagfile_information: [this is: not, {a bag").unwrap();
    let r = replay(&["--bag", s(&folder), "--config", s(&demo_config())]);
    assert_eq!(r.code, 1, "{}", r.ctx());
    assert!(r.stderr.contains("metadata.yaml") && r.stderr.contains("invalid"), "{}", r.ctx());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 12, item 4: the demo bag against a copy of the table raised by 5 mm, so the finger
/// (designed to come within 1 mm of the table) dips about 4 mm into it. The CSV's
/// `signed_distance_m` goes negative (checked row by row in `csv_rows`), the summary gives the
/// minimum signed distance and the deepest overlap with its time (both agreeing with the CSV),
/// the table lists the overlapping pair first, and the plot reaches below 0 with the overlap
/// band.
#[test]
fn an_overlap_in_the_bag_shows_in_the_csv_the_summary_and_the_plot() {
    let dir = sup::scratch("cli_overlap");
    let repo = sup::repo();
    let config = dir.join("raised_table.yaml");
    std::fs::write(
        &config,
        format!(
            "urdf: {}\npackage_paths: [{}]\nobstacles:\n  - name: raised_table\n    frame: world\n    \
             origin: {{xyz: [0.0, 0.0, -0.020], rpy: [0, 0, 0]}}\n    geometry: {{box: {{size: [1.2, 0.8, 0.05]}}}}\n    \
             against: [finger_left]\n",
            repo.join("robots/demo/demo_arm.urdf").display(),
            repo.join("robots/demo").display()
        ),
    )
    .unwrap();
    let (csv, json, svg) = (dir.join("o.csv"), dir.join("o.json"), dir.join("o.svg"));
    let bag = repo.join("bags/demo_arm.mcap");
    let r = replay(&[
        "--bag",
        s(&bag),
        "--config",
        s(&config),
        "--csv",
        s(&csv),
        "--summary-json",
        s(&json),
        "--plot",
        s(&svg),
        "--quiet",
    ]);
    assert_eq!(r.code, 0, "{}", r.ctx());
    let rows = csv_rows(&csv);
    let ours: Vec<&CsvRow> = rows.iter().filter(|r| r.1 == "raised_table" && r.2 == "finger_left").collect();
    assert!(!ours.is_empty(), "no raised_table / finger_left rows");
    let overlapping = ours.iter().filter(|r| r.4 == "overlapping").count() as u64;
    assert!(overlapping > 0 && (overlapping as usize) < ours.len(), "overlapping {overlapping} of {}", ours.len());
    let min_row = ours.iter().min_by(|x, y| x.5.unwrap().total_cmp(&y.5.unwrap())).unwrap();
    let min_signed = min_row.5.unwrap();
    // Designed: 1 mm clearance to the table's top at z = 0, the copy's top at z = 5 mm.
    assert!((min_signed + 0.004).abs() < 2e-4, "deepest overlap {min_signed}, designed -4 mm");

    let j = read_json(&json);
    let p = j["pairs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["body_a"] == "raised_table" && p["body_b"] == "finger_left")
        .unwrap();
    let tol = 1e-11;
    assert!((p["min_signed_distance_m"].as_f64().unwrap() - min_signed).abs() <= tol, "{p}");
    assert!((p["deepest_overlap_m"].as_f64().unwrap() + min_signed).abs() <= tol, "{p}");
    assert_eq!(p["min_distance_m"].as_f64(), Some(0.0), "{p}");
    assert_eq!(p["overlapping_updates"].as_u64(), Some(overlapping), "{p}");
    assert_eq!(p["statuses"]["overlapping"].as_u64(), Some(overlapping), "{p}");
    let t = p["deepest_overlap_time_ns"].as_i64().unwrap();
    let at = ours.iter().find(|r| r.0 == t).unwrap_or_else(|| panic!("no CSV row at the deepest overlap's time {t}"));
    assert!((at.5.unwrap() - min_signed).abs() <= tol, "CSV at the deepest overlap's time: {at:?}");
    assert_eq!(p["min_signed_time_ns"].as_i64(), Some(t), "{p}");

    // The table: the overlapping pair first, its minimum signed distance and deepest overlap shown.
    assert!(r.stdout.contains("min signed m") && r.stdout.contains("deepest overlap m @ s"), "{}", r.ctx());
    let first_row = r.stdout.lines().nth(2).unwrap();
    assert!(first_row.starts_with("raised_table / finger_left"), "deepest overlap first: {first_row:?}");
    assert!(first_row.contains(&format!("{min_signed:.6}")), "{first_row:?}");
    assert!(first_row.contains(&format!("{:.6} @ ", -min_signed)), "{first_row:?}");

    // The plot: the overlap band below 0 (labelled in the legend) and the overlapping samples as dots.
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains(link_distance_monitor::replay::plot::OVERLAP_LABEL), "no overlap band in the plot");
    assert!(text.contains("<circle"), "no overlap dots in the plot");
    assert!(text.contains("minimum signed distance (m)"), "y axis label");
    let _ = std::fs::remove_dir_all(&dir);
}
