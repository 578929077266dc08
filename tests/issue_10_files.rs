//! Issue 10, input files: every input file bounded and regular-only, robot descriptions held to
//! size/node/depth limits with no DTD entities, mesh paths confined to their roots, and the
//! `query` input loop ended by a read error instead of retrying it forever.
//!
//! Each `bug_*` test reproduces a failure of the code before the fix. Processes that could grow
//! without bound on the old code run as children with a 2 GB address-space limit and a generous
//! timeout, so a regression fails the test instead of taking the machine down.

use std::io::{BufRead, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use link_distance_monitor::cli::query::{run_query, QueryOptions};
use link_distance_monitor::scene::{PackageSearch, RobotModel, SceneConfig};
use serde_json::Value;

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// A fresh folder for one test, removed when the test ends (FIFOs and symbolic links included).
struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = PathBuf;
    fn deref(&self) -> &PathBuf {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn temp_dir(name: &str) -> Scratch {
    let d = std::env::temp_dir().join(format!("ldm_issue10_files_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    Scratch(d)
}

fn mkfifo(path: &Path) {
    let ok = Command::new("mkfifo").arg(path).status().expect("run mkfifo").success();
    assert!(ok, "mkfifo {} failed", path.display());
}

/// Runs `link_distance ARGS` with at most 2 GB of address space, killed after `limit`.
/// Returns its output, or panics naming what it was doing when the limit passed.
fn run_bounded(args: &[&str], stdin: Option<&str>, limit: Duration) -> Output {
    let mut child = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 2000000; exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_link_distance"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdin(if stdin.is_some() { Stdio::piped() } else { Stdio::null() })
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start link_distance");
    if let Some(text) = stdin {
        child.stdin.take().unwrap().write_all(text.as_bytes()).unwrap();
    }
    // Drain the pipes on threads so a chatty child can neither block on a full pipe nor be
    // stopped by a closed one; the first MiB of each is kept.
    let out_t = std::thread::spawn({
        let out = child.stdout.take().unwrap();
        move || keep_first_mib(out)
    });
    let err_t = std::thread::spawn({
        let err = child.stderr.take().unwrap();
        move || keep_first_mib(err)
    });
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("link_distance {args:?} still running after {limit:?} (killed)");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Output { status, stdout: out_t.join().unwrap(), stderr: err_t.join().unwrap() }
}

fn keep_first_mib(mut from: impl Read) -> Vec<u8> {
    let mut kept = Vec::new();
    let _ = from.by_ref().take(1 << 20).read_to_end(&mut kept);
    let _ = std::io::copy(&mut from, &mut std::io::sink());
    kept
}

fn stderr_of(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const ONE_MINUTE: Duration = Duration::from_secs(60);

/// A config of one pair of the two box links of [`two_box_urdf`].
fn pair_config(dir: &Path) -> PathBuf {
    let p = dir.join("pairs.yaml");
    std::fs::write(&p, "pairs: [[a, b]]\n").unwrap();
    p
}

/// Two box links joined by a fixed joint, with `extra` inside `<robot>`.
fn two_box_urdf(extra: &str) -> String {
    let box_link = |n: &str, x: f64| {
        format!("<link name=\"{n}\"><collision><origin xyz=\"{x} 0 0\"/><geometry><box size=\"0.1 0.1 0.1\"/></geometry></collision></link>")
    };
    format!(
        "<robot name=\"boxes\">{}{}<joint name=\"j\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint>{extra}</robot>",
        box_link("a", 0.0),
        box_link("b", 1.0)
    )
}

fn nested(depth: usize) -> String {
    format!("{}{}", "<x>".repeat(depth), "</x>".repeat(depth))
}

// ---- item 5: the query input loop ----

#[test]
fn bug_query_on_directory_looped_forever() {
    let dir = temp_dir("query_dir");
    let o = run_bounded(&["query", dir.to_str().unwrap()], None, ONE_MINUTE);
    let e = stderr_of(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("is a directory"), "{e}");
    assert!(o.stdout.is_empty(), "no answer lines for an unreadable input: {}", String::from_utf8_lossy(&o.stdout));
}

/// A reader that gives `first` and then fails every read, counting the attempts.
struct FailingAfter {
    first: Vec<u8>,
    reads_after: usize,
}

impl Read for FailingAfter {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if !self.first.is_empty() {
            let n = buf.len().min(self.first.len());
            buf[..n].copy_from_slice(&self.first[..n]);
            self.first.drain(..n);
            return Ok(n);
        }
        self.reads_after += 1;
        assert!(self.reads_after < 1000, "a failing read was retried 1000 times");
        Err(std::io::Error::other("device gone"))
    }
}

#[test]
fn bug_query_read_error_was_retried_forever() {
    let case = r#"{"id": "ok", "a": {"vertices": [[0,0,0],[1,0,0],[0,1,0],[0,0,1]]}, "b": {"vertices": [[3,0,0],[4,0,0],[3,1,0],[3,0,1]]}}"#;
    let reader = std::io::BufReader::new(FailingAfter { first: format!("{case}\n").into_bytes(), reads_after: 0 });
    let mut out = Vec::new();
    let r = run_query(reader, &mut out, &QueryOptions::default());
    let err = r.expect_err("a read error ends the run with an error");
    assert!(err.to_string().contains("line 2") && err.to_string().contains("device gone"), "{err}");
    let lines: Vec<Value> = out.as_slice().lines().map(|l| serde_json::from_str(&l.unwrap()).unwrap()).collect();
    assert_eq!(lines.len(), 1, "the line before the failure is answered");
    assert_eq!(lines[0]["id"], "ok");
}

/// An endless line without a newline, failing the test if more than 64 MiB are asked of it.
struct EndlessLine {
    given: usize,
}

impl Read for EndlessLine {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        assert!(self.given < 64 << 20, "read 64 MiB of one line without stopping");
        buf.fill(b' ');
        self.given += buf.len();
        Ok(buf.len())
    }
}

#[test]
fn bug_query_line_without_newline_grew_without_bound() {
    let mut out = Vec::new();
    let err = run_query(std::io::BufReader::new(EndlessLine { given: 0 }), &mut out, &QueryOptions::default())
        .expect_err("too long");
    assert!(err.to_string().contains("line 1") && err.to_string().contains("longer than the limit"), "{err}");
}

#[test]
fn query_reads_a_fifo_and_answers_bad_utf8_lines_without_stopping() {
    let dir = temp_dir("query_fifo");
    let fifo = dir.join("cases.fifo");
    mkfifo(&fifo);
    let case = r#"{"id": "c", "a": {"vertices": [[0,0,0],[1,0,0],[0,1,0],[0,0,1]]}, "b": {"vertices": [[3,0,0],[4,0,0],[3,1,0],[3,0,1]]}}"#;
    let writer = {
        let fifo = fifo.clone();
        let case = case.to_string();
        std::thread::spawn(move || {
            let mut f = std::fs::OpenOptions::new().write(true).open(fifo).unwrap();
            f.write_all(b"\xff\xfe not utf-8\n").unwrap();
            writeln!(f, "{case}").unwrap();
        })
    };
    let o = run_bounded(&["query", fifo.to_str().unwrap()], None, ONE_MINUTE);
    writer.join().unwrap();
    let lines: Vec<Value> =
        String::from_utf8(o.stdout).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 2, "{}", String::from_utf8_lossy(&o.stderr));
    assert!(lines[0]["error"].as_str().unwrap().contains("line 1: not UTF-8"), "{}", lines[0]);
    assert_eq!(lines[1]["id"], "c");
    assert!((lines[1]["distance"].as_f64().unwrap() - 2.0).abs() < 1e-12);
}

// ---- item 2 for `query`: coordinates beyond the documented range ----

#[test]
fn bug_query_pose_translated_by_1e308_said_internal_error() {
    let cube = "[[0,0,0],[1,0,0],[0,1,0],[0,0,1],[1,1,1]]";
    let input = [
        format!(r#"{{"id": "far", "a": {{"vertices": {cube}}}, "b": {{"vertices": {cube}}}, "pose_a": [1e308,0,0,0,0,0,1], "pose_b": [1e308,0,2,0,0,0,1]}}"#),
        format!(r#"{{"id": "far_b", "a": {{"vertices": {cube}}}, "b": {{"vertices": {cube}}}, "pose_b": [0,-2e6,0,0,0,0,1]}}"#),
        format!(r#"{{"id": "vertex", "a": {{"vertices": [[0,0,0],[1,0,0],[0,1,0],[0,0,1e300]]}}, "b": {{"vertices": {cube}}}}}"#),
        format!(r#"{{"id": "edge", "a": {{"vertices": {cube}}}, "b": {{"vertices": {cube}}}, "pose_b": [1e6,0,0,0,0,0,1]}}"#),
    ]
    .join("\n");
    let o = run_bounded(&["query"], Some(&input), ONE_MINUTE);
    let lines: Vec<Value> =
        String::from_utf8(o.stdout).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 4, "{}", String::from_utf8_lossy(&o.stderr));
    let error = |i: usize| {
        lines[i]["error"].as_str().unwrap_or_else(|| panic!("line {} answered: {}", i + 1, lines[i])).to_string()
    };
    let e = error(0);
    assert!(
        e.starts_with("line 1: pose_a[0] (translation x)") && e.contains("beyond the accepted coordinate range"),
        "{e}"
    );
    assert!(!e.contains("internal error"), "{e}");
    assert!(error(1).starts_with("line 2: pose_b[1] (translation y)"), "{}", error(1));
    assert!(error(2).starts_with("line 3: a.vertices[3][2]"), "{}", error(2));
    // At the edge of the range the case is answered.
    assert_eq!(lines[3]["id"], "edge");
    assert!(lines[3]["distance"].as_f64().unwrap().is_finite(), "{}", lines[3]);
    assert_eq!(o.status.code(), Some(1), "failed lines make exit 1");
}

// ---- item 7: input files are regular and bounded ----

#[test]
fn bug_urdf_from_dev_zero_or_a_fifo_grew_or_blocked() {
    let dir = temp_dir("urdf_special");
    let cfg = pair_config(&dir);
    let fifo = dir.join("robot.urdf");
    mkfifo(&fifo);
    for (urdf, says) in [
        (Path::new("/dev/zero"), "is a character device"),
        (fifo.as_path(), "is a FIFO"),
        (dir.as_path(), "is a directory"),
    ] {
        let o = run_bounded(
            &["hull", "--urdf", urdf.to_str().unwrap(), "--config", cfg.to_str().unwrap()],
            None,
            ONE_MINUTE,
        );
        let e = stderr_of(&o);
        assert_eq!(o.status.code(), Some(1), "{}: {e}", urdf.display());
        assert!(e.contains("URDF") && e.contains(says), "{}: {e}", urdf.display());
    }
}

#[test]
fn bug_srdf_and_config_from_dev_zero_or_a_fifo_grew_or_blocked() {
    let dir = temp_dir("srdf_special");
    let urdf = dir.join("robot.urdf");
    std::fs::write(&urdf, two_box_urdf("")).unwrap();
    let fifo = dir.join("robot.srdf");
    mkfifo(&fifo);
    for srdf in ["/dev/zero", fifo.to_str().unwrap()] {
        let cfg = dir.join("with_srdf.yaml");
        std::fs::write(&cfg, format!("srdf: {srdf}\npairs: [[a, b]]\n")).unwrap();
        let o = run_bounded(
            &["hull", "--urdf", urdf.to_str().unwrap(), "--config", cfg.to_str().unwrap()],
            None,
            ONE_MINUTE,
        );
        let e = stderr_of(&o);
        assert_eq!(o.status.code(), Some(1), "{srdf}: {e}");
        assert!(e.contains("SRDF") && e.contains("not a regular file"), "{srdf}: {e}");
    }
    let cfg_fifo = dir.join("pairs.yaml");
    mkfifo(&cfg_fifo);
    for cfg in ["/dev/zero", cfg_fifo.to_str().unwrap()] {
        let o = run_bounded(&["hull", "--urdf", urdf.to_str().unwrap(), "--config", cfg], None, ONE_MINUTE);
        let e = stderr_of(&o);
        assert_eq!(o.status.code(), Some(1), "{cfg}: {e}");
        assert!(e.contains("config file") && e.contains("not a regular file"), "{cfg}: {e}");
    }
}

#[test]
fn bug_params_file_from_dev_zero_or_a_fifo_grew_or_blocked() {
    let dir = temp_dir("params_special");
    let fifo = dir.join("params.yaml");
    mkfifo(&fifo);
    for params in ["/dev/zero", fifo.to_str().unwrap()] {
        let o = run_bounded(&["node", "--ros-args", "--params-file", params], None, ONE_MINUTE);
        let e = stderr_of(&o);
        assert_ne!(o.status.code(), Some(0), "{params}: {e}");
        assert!(o.status.code().is_some(), "{params}: killed by a signal: {e}");
        assert!(e.contains("parameters file") && e.contains("not a regular file"), "{params}: {e}");
    }
}

#[test]
fn oversized_input_files_are_refused_with_their_limit() {
    let dir = temp_dir("oversized");
    let big_urdf = dir.join("big.urdf");
    // A valid document just over 4 MiB: a comment pads it.
    std::fs::write(&big_urdf, format!("{}<!--{}-->", two_box_urdf(""), " ".repeat(4 << 20))).unwrap();
    let e = RobotModel::from_file(&big_urdf).unwrap_err().to_string();
    assert!(e.contains("more than the limit of 4194304 bytes"), "{e}");
    let e = RobotModel::from_xml(&format!("{}<!--{}-->", two_box_urdf(""), " ".repeat(4 << 20)), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("more than the limit of 4194304 bytes"), "{e}");
    let big_cfg = dir.join("big.yaml");
    std::fs::write(&big_cfg, format!("pairs: [[a, b]]\n#{}\n", " ".repeat(1 << 20))).unwrap();
    let e = SceneConfig::from_file(&big_cfg).unwrap_err().to_string();
    assert!(e.contains("more than the limit of 1048576 bytes"), "{e}");
}

// ---- item 8: robot descriptions: depth, size, entities ----

#[test]
fn bug_urdf_nested_20000_deep_overflowed_the_stack() {
    let dir = temp_dir("deep");
    let cfg = pair_config(&dir);
    let urdf = dir.join("deep.urdf");
    std::fs::write(&urdf, two_box_urdf(&nested(20_000))).unwrap();
    let o =
        run_bounded(&["hull", "--urdf", urdf.to_str().unwrap(), "--config", cfg.to_str().unwrap()], None, ONE_MINUTE);
    let e = stderr_of(&o);
    assert_eq!(o.status.code(), Some(1), "exit 1 with an error, not a signal: {e}");
    assert!(e.contains("line 1: <x> is nested more than 64 elements deep"), "{e}");
}

#[test]
fn urdf_depth_limit_keeps_real_descriptions() {
    // 64 levels is the limit: robot (1) > link (2) > collision (3) > ... nests the rest.
    let deepest_ok = two_box_urdf(&format!("<gazebo>{}</gazebo>", nested(62)));
    RobotModel::from_xml(&deepest_ok, None).expect("63 levels below <robot> are accepted");
    let too_deep = two_box_urdf(&format!("<gazebo>{}</gazebo>", nested(63)));
    let e = RobotModel::from_xml(&too_deep, None).unwrap_err().to_string();
    assert!(e.contains("nested more than 64 elements deep"), "{e}");
    let demo = std::fs::read_to_string(repo("robots/demo/demo_arm.urdf")).unwrap();
    RobotModel::from_xml(&demo, None).expect("the demo robot");
    let e = link_distance_monitor::scene::srdf::parse_srdf(&format!("<robot>{}</robot>", nested(100)), "t.srdf")
        .unwrap_err()
        .to_string();
    assert!(e.contains("t.srdf: refused: line 1: <x> is nested more than 64"), "{e}");
}

#[test]
fn bug_urdf_entity_used_10000_times_took_a_gigabyte() {
    let entity = "A".repeat(100_000);
    let uses: String = (0..10_000).map(|_| "<c v=\"&big;\"/>").collect();
    let xml =
        format!("<?xml version=\"1.0\"?>\n<!DOCTYPE robot [<!ENTITY big \"{entity}\">]>\n{}", two_box_urdf(&uses));
    let e = RobotModel::from_xml(&xml, None).unwrap_err().to_string();
    assert!(e.contains("line 2: the DTD declares an entity"), "{e}");
    assert!(e.len() < 1000, "the message does not echo the description: {} bytes", e.len());
    let srdf = format!("<!DOCTYPE robot [<!ENTITY big \"{entity}\">]><robot>{uses}</robot>");
    let e = link_distance_monitor::scene::srdf::parse_srdf(&srdf, "t.srdf").unwrap_err().to_string();
    assert!(e.contains("declares an entity"), "{e}");
    // A DTD without entity declarations (some exporters write one) is still read.
    RobotModel::from_xml(&format!("<!DOCTYPE robot>\n{}", two_box_urdf("")), None).expect("a plain DOCTYPE");
}

#[test]
fn urdf_with_too_many_nodes_is_refused() {
    let many: String = "<x/>".repeat(120_000);
    let e = RobotModel::from_xml(&two_box_urdf(&many), None).unwrap_err().to_string();
    assert!(e.contains("more than 100000 XML nodes"), "{e}");
}

/// 90 000 elements after a 3 MB comment (under every limit): the well-formedness pass looked up
/// the line of every element by scanning from the start of the text (80 000 elements alone took
/// 25 s, this document would take hours); now the lines are counted once, for an error.
#[test]
fn bug_urdf_of_many_elements_was_read_in_quadratic_time() {
    let dir = temp_dir("wide");
    let cfg = pair_config(&dir);
    let urdf = dir.join("wide.urdf");
    let padded = format!("<!--{}--><gazebo>{}</gazebo>", " ".repeat(3_000_000), "<x/>".repeat(90_000));
    std::fs::write(&urdf, two_box_urdf(&padded)).unwrap();
    let o =
        run_bounded(&["hull", "--urdf", urdf.to_str().unwrap(), "--config", cfg.to_str().unwrap()], None, ONE_MINUTE);
    assert_eq!(o.status.code(), Some(0), "{}", stderr_of(&o));
}

#[test]
fn long_names_are_clipped_in_urdf_errors() {
    let name = "n".repeat(1 << 20);
    let xml = format!("<robot name=\"r\"><link name=\"{name}\"/><link name=\"{name}\"/></robot>");
    let e = RobotModel::from_xml(&xml, None).unwrap_err().to_string();
    assert!(e.contains("(1048512 bytes left out)") && e.len() < 1000, "{} bytes: {}", e.len(), &e[..200.min(e.len())]);
    let roots: String = (0..5000).map(|i| format!("<link name=\"l{i}\"/>")).collect();
    let e = RobotModel::from_xml(&format!("<robot name=\"r\">{roots}</robot>"), None).unwrap_err().to_string();
    assert!(e.contains("5000 root links") && e.contains("and 4990 more") && e.len() < 1000, "{e}");
}

// ---- item 13: mesh paths confined to their roots; special files named ----

/// A package root `pkgs/kuka` and a mesh outside it, `outside/x.stl`.
fn package_tree(name: &str) -> (Scratch, PathBuf) {
    let dir = temp_dir(name);
    std::fs::create_dir_all(dir.join("pkgs/kuka/meshes")).unwrap();
    std::fs::create_dir_all(dir.join("outside")).unwrap();
    let stl = repo("robots/demo/meshes/post.stl");
    std::fs::copy(&stl, dir.join("outside/x.stl")).unwrap();
    std::fs::copy(&stl, dir.join("pkgs/kuka/meshes/in.stl")).unwrap();
    let outside = dir.join("outside/x.stl");
    (dir, outside)
}

#[test]
fn bug_package_uri_escaped_the_package_root() {
    let (dir, outside) = package_tree("escape");
    let search = PackageSearch::new(vec![dir.join("pkgs")]);
    let inside = search.resolve("package://kuka/meshes/in.stl", None).expect("a mesh inside the package");
    assert_eq!(inside, dir.join("pkgs/kuka/meshes/in.stl"));
    let abs = format!("package://kuka/{}", outside.display());
    for uri in [
        "package://kuka/../../outside/x.stl",
        "package://../outside/x.stl",
        "package://kuka/meshes/../../../outside/x.stl",
        abs.as_str(),
    ] {
        let r = search.resolve(uri, None);
        let e = match r {
            Ok(p) => panic!("{uri} resolved to {} outside the package", p.display()),
            Err(e) => e.to_string(),
        };
        assert!(e.contains("would leave"), "{uri}: {e}");
    }
    // A URDF string (as from /robot_description) may not climb out of its base folder either.
    let base = dir.join("pkgs/kuka");
    let e = search.resolve("../../outside/x.stl", Some(&base)).unwrap_err().to_string();
    assert!(e.contains("would leave its base folder"), "{e}");
    // `..` that stays inside the package is fine.
    assert_eq!(
        search.resolve("package://kuka/urdf/../meshes/in.stl", None).unwrap(),
        dir.join("pkgs/kuka/meshes/in.stl")
    );
}

#[test]
fn bug_robot_description_mesh_outside_the_package_was_loaded() {
    let (dir, _) = package_tree("escape_scene");
    // The config's folder is the base of the description's relative paths.
    std::fs::create_dir_all(dir.join("cfg")).unwrap();
    let cfg = dir.join("cfg/pairs.yaml");
    std::fs::write(
        &cfg,
        format!("package_paths: [{}]\nuse_ros_env: false\npairs: [[a, b]]\n", dir.join("pkgs").display()),
    )
    .unwrap();
    for uri in ["package://kuka/../../outside/x.stl", "../outside/x.stl"] {
        let xml = two_box_urdf("").replace("<box size=\"0.1 0.1 0.1\"/>", &format!("<mesh filename=\"{uri}\"/>"));
        let r = link_distance_monitor::scene::Scene::load_urdf_xml(&xml, &cfg, &[]);
        let e = match r {
            Ok(_) => panic!("{uri}: the scene loaded a mesh outside its root"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains("would leave"), "{uri}: {e}");
    }
}

#[test]
fn bug_special_mesh_files_were_reported_not_found() {
    let (dir, _) = package_tree("special_mesh");
    let meshes = dir.join("pkgs/kuka/meshes");
    std::fs::create_dir_all(meshes.join("folder.stl")).unwrap();
    mkfifo(&meshes.join("pipe.stl"));
    std::os::unix::fs::symlink("/dev/zero", meshes.join("zero.stl")).unwrap();
    let search = PackageSearch::new(vec![dir.join("pkgs")]);
    for (file, says) in
        [("folder.stl", "is a directory"), ("pipe.stl", "is a FIFO"), ("zero.stl", "a symbolic link to /dev/zero")]
    {
        let uri = format!("package://kuka/meshes/{file}");
        let e = search.resolve(&uri, None).unwrap_err().to_string();
        assert!(e.contains(says) && !e.contains("not found"), "{uri}: {e}");
    }
    let e = search.resolve("package://kuka/meshes/none.stl", None).unwrap_err().to_string();
    assert!(e.contains("not found; tried"), "{e}");
}

#[test]
fn package_xml_fifo_does_not_block_the_search() {
    let (dir, _) = package_tree("package_xml_fifo");
    // A search folder that is not named like the package and whose package.xml is a FIFO.
    let other = dir.join("other");
    std::fs::create_dir_all(other.join("meshes")).unwrap();
    mkfifo(&other.join("package.xml"));
    let search = PackageSearch::new(vec![other, dir.join("pkgs")]);
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        tx.send(search.resolve("package://kuka/meshes/in.stl", None).map_err(|e| e.to_string())).unwrap()
    });
    let r = rx.recv_timeout(ONE_MINUTE).expect("the search finished");
    assert_eq!(r.unwrap(), dir.join("pkgs/kuka/meshes/in.stl"));
}

#[test]
fn scene_error_names_the_special_mesh() {
    let (dir, _) = package_tree("special_scene");
    mkfifo(&dir.join("pkgs/kuka/meshes/pipe.stl"));
    let urdf = dir.join("pkgs/kuka/robot.urdf");
    std::fs::write(
        &urdf,
        two_box_urdf("").replacen("<box size=\"0.1 0.1 0.1\"/>", "<mesh filename=\"meshes/pipe.stl\"/>", 1),
    )
    .unwrap();
    let cfg = pair_config(&dir);
    let o =
        run_bounded(&["hull", "--urdf", urdf.to_str().unwrap(), "--config", cfg.to_str().unwrap()], None, ONE_MINUTE);
    let e = stderr_of(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("link \"a\": collision 0: mesh \"meshes/pipe.stl\"") && e.contains("is a FIFO"), "{e}");
    assert!(!e.contains("not found"), "{e}");
}

#[test]
fn bug_config_errors_listed_every_link_of_a_huge_description() {
    let links: String = (0..5000)
        .map(|i| {
            format!("<link name=\"l{i}\"><collision><geometry><box size=\"1 1 1\"/></geometry></collision></link>")
        })
        .collect();
    let joints: String = (1..5000)
        .map(|i| format!("<joint name=\"j{i}\" type=\"fixed\"><parent link=\"l0\"/><child link=\"l{i}\"/></joint>"))
        .collect();
    let model = RobotModel::from_xml(&format!("<robot name=\"star\">{links}{joints}</robot>"), None)
        .expect("a star of 5000 links");
    let cfg = SceneConfig::from_yaml("pairs: [[l0, nope]]\n", None, "pairs.yaml").unwrap();
    let e =
        link_distance_monitor::scene::Scene::build(&model, &cfg, &PackageSearch::default()).unwrap_err().to_string();
    assert!(e.contains("unknown link \"nope\"") && e.contains("and 4960 more"), "{}", &e[..300.min(e.len())]);
    assert!(e.len() < 2000, "{} bytes", e.len());
}
