//! The node end to end with a bag: `link_distance demo --bag B --speed 8` plays the bag over DDS
//! to the in-process node (use_sim_time, /clock from the bag), collects the distance arrays the
//! node publishes, then replays the same bag offline and compares them by stamp. Here the demo
//! runs as a process inside the test's private network namespace (dds_support::isolated), and
//! its report must say: every live update matched an offline update of the same stamp, with the
//! same distances (to rounding: see check_bag for why not bit for bit and not one per message),
//! and the offline replay made one update per /tf message.
//!
//! The number of pose updates is counted independently, by Python `rosbags` (/tf messages).
//! Every run is bounded (DEMO_TIMEOUT); past it the demo is killed and the test fails.

#[allow(unused_imports)] // bag_support re-exports message structs these tests do not use
mod bag_support;
mod dds_support;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use bag_support as sup;
use dds_support::isolated;

const DEMO_TIMEOUT: Duration = Duration::from_secs(120);

/// `/tf` messages in the bag, by rosbags.
fn tf_messages(bag: &Path) -> u64 {
    let counts = sup::python_json(
        "import json, sys\nfrom rosbags.rosbag2 import Reader\nwith Reader(sys.argv[1]) as r:\n    print(json.dumps({c.topic: c.msgcount for c in r.connections}))",
        &[bag],
    );
    counts["/tf"].as_u64().unwrap_or_else(|| panic!("{}: rosbags topic counts {counts}", bag.display()))
}

/// Runs the demo on `bag` (bounded) and returns its stdout, after checking the exit status.
fn run_demo(bag: &Path, domain: u16, scratch: &Path) -> String {
    let (out_path, err_path) = (scratch.join("demo.stdout"), scratch.join("demo.stderr"));
    let mut child = Command::new(env!("CARGO_BIN_EXE_link_distance"))
        .current_dir(sup::repo())
        .args(["demo", "--bag", bag.to_str().unwrap(), "--speed", "8", "--domain", &domain.to_string()])
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out_path).unwrap())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .expect("start link_distance demo");
    let started = Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().expect("wait for the demo") {
            break st;
        }
        if started.elapsed() > DEMO_TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "link_distance demo --bag {} did not finish within {DEMO_TIMEOUT:?}\n--- stdout\n{}\n--- stderr\n{}",
                bag.display(),
                std::fs::read_to_string(&out_path).unwrap_or_default(),
                std::fs::read_to_string(&err_path).unwrap_or_default()
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let stdout = std::fs::read_to_string(&out_path).unwrap();
    let stderr = std::fs::read_to_string(&err_path).unwrap();
    assert!(
        status.success(),
        "demo on {} exited with {status}\n--- stdout\n{stdout}\n--- stderr\n{stderr}",
        bag.display()
    );
    assert!(!stderr.contains("panicked"), "demo on {}:\n{stderr}", bag.display());
    stdout
}

/// `demo: N of M live updates matched an offline update by stamp; largest distance difference D m`
fn parse_comparison(stdout: &str) -> (u64, u64, f64) {
    let line = stdout
        .lines()
        .find(|l| l.contains("live updates matched an offline update by stamp"))
        .unwrap_or_else(|| panic!("no comparison line in the demo's output:\n{stdout}"));
    let rest = line.strip_prefix("demo: ").unwrap_or_else(|| panic!("{line:?}"));
    let (n, rest) = rest.split_once(" of ").unwrap_or_else(|| panic!("{line:?}"));
    let (m, rest) = rest.split_once(" live updates").unwrap_or_else(|| panic!("{line:?}"));
    let d = rest
        .split_once("largest distance difference ")
        .and_then(|(_, d)| d.strip_suffix(" m"))
        .unwrap_or_else(|| panic!("{line:?}"));
    let num = |s: &str| s.trim().parse::<u64>().unwrap_or_else(|e| panic!("{s:?} in {line:?}: {e}"));
    (num(n), num(m), d.parse::<f64>().unwrap_or_else(|e| panic!("{d:?} in {line:?}: {e}")))
}

fn check_bag(test: &str, domain: u16, bag: &Path) {
    let expected = tf_messages(bag);
    let scratch = sup::scratch(test);
    let stdout = run_demo(bag, domain, &scratch);
    assert!(
        stdout.contains("demo: running in a private network namespace"),
        "the demo did not see the test's namespace as private:\n{stdout}"
    );
    assert!(stdout.contains("demo: node discovered"), "{stdout}");
    let (matched, live, diff) = parse_comparison(&stdout);
    println!("{}: {matched} of {live} live updates matched offline, largest difference {diff:e} m; /tf messages (rosbags): {expected}", bag.display());
    assert_eq!(matched, live, "{}: live updates without an offline update of the same stamp\n{stdout}", bag.display());
    // Every live update has an offline twin with the same distances.
    //
    // Not asserted: one live update per pose message with difference exactly 0. The node
    // coalesces /tf messages that wait while it computes (src/ros/node/mod.rs, MAX_COALESCED): at 8x
    // some pose messages get no evaluation of their own — how many depends on scheduling — and
    // the next evaluation warm-starts from an older update than the offline replay does, which
    // can move a result by rounding (seen: 2.2e-16 m). So the count is bounded, not equal, and
    // the difference is held to rounding level (1e-12 m, far below the 1e-9 m accuracy claim).
    assert!(
        live >= 1 && live <= expected,
        "{}: {live} live updates for {expected} /tf messages (rosbags)\n{stdout}",
        bag.display()
    );
    assert!(diff <= 1e-12, "{}: live and offline distances differ by up to {diff:e} m\n{stdout}", bag.display());
    let offline = stdout
        .lines()
        .find_map(|l| l.strip_prefix("demo: offline replay of the same bag: "))
        .and_then(|r| r.split_whitespace().next())
        .and_then(|n| n.parse::<u64>().ok())
        .unwrap_or_else(|| panic!("no offline replay line:\n{stdout}"));
    assert_eq!(offline, expected, "offline updates vs /tf messages\n{stdout}");
    let _ = std::fs::remove_dir_all(&scratch);
}

#[test]
fn demo_fixture_bag_over_dds_matches_offline_replay() {
    let Some(iso) = isolated("demo_fixture_bag_over_dds_matches_offline_replay") else { return };
    check_bag("e2e_fixture", iso.domain, &sup::fixture("demo_mcap_zstd"));
}

#[test]
fn bundled_bag_over_dds_matches_offline_replay() {
    let Some(iso) = isolated("bundled_bag_over_dds_matches_offline_replay") else { return };
    check_bag("e2e_bundled", iso.domain, &sup::repo().join("bags/demo_arm.mcap"));
}

#[test]
fn comparison_line_parser_reads_the_demo_format() {
    // The parser itself (no DDS): the format printed by src/cli/demo.rs.
    let (n, m, d) = parse_comparison(
        "x\ndemo: 399 of 401 live updates matched an offline update by stamp; largest distance difference 1.5e-3 m\n",
    );
    assert_eq!((n, m, d), (399, 401, 1.5e-3));
    let (_, _, d) = parse_comparison(
        "demo: 5 of 5 live updates matched an offline update by stamp; largest distance difference 0e0 m",
    );
    assert_eq!(d, 0.0);
}
