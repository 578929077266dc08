//! Support for the DDS tests: network isolation that cannot be forgotten, loopback-only
//! participants, the node binary as a child process, and the Cyclone DDS peer.
//!
//! **Every DDS test calls [`isolated`] first.** DDS sends discovery and data as multicast out of
//! every interface by default, and no packet may leave the machine. [`isolated`] re-runs the
//! calling test alone in a fresh network namespace whose only interface is `lo` (and a private
//! mount namespace, so that `/sys/class/net` can be remounted to show that namespace), then
//! returns `None` in the parent after checking that the child ran the test and passed; in the
//! child it returns the test's [`Isolation`]. Everything that starts DDS here
//! ([`ros_context`], [`NodeProcess::spawn`], [`CyclonePeer::spawn`]) also refuses to run outside
//! such a namespace, and every participant is also configured loopback-only (RustDDS
//! `with_only_networks([127.0.0.1])`, Cyclone `tests/peers/cyclonedds-loopback.xml`).
//!
//! ```ignore
//! #[test]
//! fn my_dds_test() {
//!     let Some(_iso) = dds_support::isolated("my_dds_test") else { return };
//!     // ... from here on, inside the namespace
//! }
//! ```
//!
//! Every wait is bounded and its failure message names what was awaited. See docs/testing_dds.md.
#![allow(dead_code)]

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::IpAddr;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, ExitStatus, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex, Once};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use link_distance_monitor::msgs::{
    Header, PairDistance, PairDistanceArray, Point, Quaternion, TFMessage, Time, Transform, TransformStamped, Vector3,
};
use ros2_client::{
    Client, Context, Message, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, Subscription,
};
use rustdds::DomainParticipantBuilder;
use serde_json::{json, Value};

/// Env marker the parent sets for the isolated child (value: what the child must verify).
const MARKER: &str = "LDM_DDS_ISOLATED";
/// Line the node prints on stdout when it is ready.
pub const READY_PREFIX: &str = "link_distance_monitor ready:";
/// Line the node prints on stdout when it stops on SIGINT/SIGTERM.
pub const STOPPED_PREFIX: &str = "link_distance_monitor stopped:";

/// The repository (crate) root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The loopback-only Cyclone DDS configuration of the tests.
pub fn cyclone_config() -> PathBuf {
    repo().join("tests/peers/cyclonedds-loopback.xml")
}

/// `ROS_DOMAIN_ID` of a test: a hash of its name in 1..=200, so tests that share a network
/// (they don't, each has its own namespace) would still not see each other.
pub fn domain_for(test_name: &str) -> u16 {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in test_name.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    (h % 200) as u16 + 1
}

/// What a test learns inside its namespace.
#[derive(Clone, Debug)]
pub struct Isolation {
    pub test_name: String,
    pub domain: u16,
}

// ---------------------------------------------------------------- isolation

/// Interfaces of this process's network namespace, from `/proc/self/net/dev` (which, unlike
/// `/sys/class/net`, always shows the namespace of the reading process).
pub fn proc_net_interfaces() -> Vec<String> {
    let text = std::fs::read_to_string("/proc/self/net/dev").expect("read /proc/self/net/dev");
    let mut v: Vec<String> =
        text.lines().skip(2).filter_map(|l| l.split_once(':').map(|(n, _)| n.trim().to_string())).collect();
    v.sort();
    v
}

/// Interfaces listed in `/sys/class/net` (the namespace of whoever mounted that sysfs).
pub fn sys_class_net_interfaces() -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir("/sys/class/net")
        .expect("read /sys/class/net")
        .map(|e| e.expect("entry of /sys/class/net").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// True if this process runs in a network namespace whose only interface is `lo`, and that
/// interface is up.
pub fn in_isolated_netns() -> bool {
    proc_net_interfaces() == ["lo"] && loopback_is_up()
}

fn loopback_is_up() -> bool {
    // IFF_UP is bit 0 of the flags; /sys/class/net/lo exists in every view, but its flags are
    // those of the namespace of the sysfs mount: only trust it once that shows only `lo`.
    match std::fs::read_to_string("/sys/class/net/lo/flags") {
        Ok(s) => u32::from_str_radix(s.trim().trim_start_matches("0x"), 16).map_or(false, |f| f & 1 == 1),
        Err(_) => false,
    }
}

/// Panics unless this process is in an isolated namespace (guard of every helper that starts DDS).
pub fn assert_isolated(what: &str) {
    let proc_ifs = proc_net_interfaces();
    let sys_ifs = sys_class_net_interfaces();
    assert!(
        proc_ifs == ["lo"] && sys_ifs == ["lo"] && std::env::var_os(MARKER).is_some(),
        "refusing to start {what} outside an isolated network namespace (interfaces: {proc_ifs:?} in \
         /proc/self/net/dev, {sys_ifs:?} in /sys/class/net, {MARKER} {}): call \
         dds_support::isolated(\"<test name>\") first in every DDS test",
        if std::env::var_os(MARKER).is_some() { "set" } else { "unset" }
    );
}

fn find_tool(name: &str) -> Option<PathBuf> {
    ["/usr/sbin", "/sbin", "/usr/bin", "/bin"].iter().map(|d| Path::new(d).join(name)).find(|p| p.is_file())
}

/// Effective uid 0 (from /proc/self/status: no libc dependency).
fn is_root() -> bool {
    let status = std::fs::read_to_string("/proc/self/status").expect("read /proc/self/status");
    let uid = status.lines().find_map(|l| l.strip_prefix("Uid:")).expect("Uid line in /proc/self/status");
    uid.split_whitespace().nth(1) == Some("0")
}

/// Sends `signal` (`INT`, `KILL`, ...) to `target` (a pid, or `-pgid` for a process group) with
/// the `kill` program (no libc dependency). Only for processes these tests started.
fn send_signal(signal: &str, target: &str) -> bool {
    let kill =
        find_tool("kill").expect("`kill` not found in /usr/sbin, /sbin, /usr/bin, /bin (apt-get install procps)");
    Command::new(kill).args(["-s", signal, "--", target]).stderr(Stdio::null()).status().is_ok_and(|s| s.success())
}

/// Call first in every DDS test, with the test function's name (as `cargo test --exact` takes
/// it). Outside the namespace: runs this test in an isolated child process, passes its output
/// through, asserts that it ran and passed, and returns `None` (the caller returns). Inside:
/// finishes the namespace setup, checks it, and returns `Some`.
#[must_use = "the test must return when this is None (the isolated child has already run it)"]
pub fn isolated(test_name: &str) -> Option<Isolation> {
    if let Some(t) = std::thread::current().name() {
        // libtest names a test's thread after the test; catch a wrong name here rather than
        // have `--exact` match no test.
        if t != "main" {
            assert_eq!(t, test_name, "dds_support::isolated was given {test_name:?} but this test is {t:?}");
        }
    }
    if std::env::var_os(MARKER).is_some() {
        Some(enter_child(test_name))
    } else {
        run_isolated_child(test_name);
        None
    }
}

fn enter_child(test_name: &str) -> Isolation {
    static SETUP: Once = Once::new();
    let proc_ifs = proc_net_interfaces();
    assert_eq!(
        proc_ifs,
        ["lo"],
        "{MARKER} is set but this process's network namespace has interfaces {proc_ifs:?}: not isolated \
         (is {MARKER} exported in your shell? unset it)"
    );
    SETUP.call_once(|| {
        let ip = find_tool("ip").expect("`ip` not found (apt-get install iproute2)");
        let out = Command::new(&ip).args(["link", "set", "lo", "up"]).output().expect("run ip link set lo up");
        assert!(out.status.success(), "`ip link set lo up` failed: {}", String::from_utf8_lossy(&out.stderr));
        if sys_class_net_interfaces() != ["lo"] {
            // /sys was mounted for the parent's namespace: mount one for ours. The mount
            // namespace is private (unshare -m), so the rest of the machine is unaffected.
            let mount = find_tool("mount").expect("`mount` not found (apt-get install mount)");
            let out = Command::new(&mount).args(["-t", "sysfs", "sysfs", "/sys"]).output().expect("run mount");
            assert!(
                out.status.success(),
                "mounting sysfs in the test's namespace failed: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
    });
    let sys_ifs = sys_class_net_interfaces();
    assert_eq!(sys_ifs, ["lo"], "/sys/class/net of the isolated namespace lists {sys_ifs:?}");
    assert!(loopback_is_up(), "lo is not up in the isolated namespace");
    let domain: u16 = std::env::var("ROS_DOMAIN_ID")
        .expect("ROS_DOMAIN_ID is not set in the isolated child")
        .parse()
        .expect("ROS_DOMAIN_ID is not a number");
    assert_eq!(domain, domain_for(test_name), "ROS_DOMAIN_ID of the child is not the one of {test_name}");
    assert_eq!(std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE").as_deref(), Ok("LOCALHOST"));
    let uri = std::env::var("CYCLONEDDS_URI").expect("CYCLONEDDS_URI is not set in the isolated child");
    assert_eq!(uri, format!("file://{}", cyclone_config().display()));
    Isolation { test_name: test_name.to_string(), domain }
}

/// Overall bound of one isolated test (seconds): `LDM_DDS_TEST_TIMEOUT`, default 600.
fn child_timeout() -> Duration {
    let s: f64 = std::env::var("LDM_DDS_TEST_TIMEOUT").ok().and_then(|v| v.parse().ok()).unwrap_or(600.0);
    Duration::from_secs_f64(s)
}

fn run_isolated_child(test_name: &str) {
    let unshare = find_tool("unshare").unwrap_or_else(|| {
        panic!("DDS test {test_name}: `unshare` not found in /usr/sbin, /sbin, /usr/bin, /bin (apt-get install util-linux); \
                DDS tests never run outside an isolated network namespace")
    });
    assert!(
        find_tool("ip").is_some(),
        "DDS test {test_name}: `ip` not found in /usr/sbin, /sbin, /usr/bin, /bin (apt-get install iproute2); \
         it brings lo up in the test's network namespace"
    );
    let exe = std::env::current_exe().expect("current_exe");
    let flags: &[&str] = if is_root() { &["-n", "-m"] } else { &["-r", "-n", "-m"] };
    let domain = domain_for(test_name);
    let mut cmd = Command::new(&unshare);
    cmd.args(flags)
        .arg("--")
        .arg(&exe)
        .args(["--exact", test_name, "--nocapture", "--test-threads=1"])
        .env(MARKER, "1")
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env_remove("ROS_LOCALHOST_ONLY")
        .env_remove("ROS_STATIC_PEERS")
        .env("CYCLONEDDS_URI", format!("file://{}", cyclone_config().display()))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        // Own process group: on timeout the child and everything it started (node, peers) are
        // stopped together.
        .process_group(0);
    let mut child = cmd.spawn().unwrap_or_else(|e| {
        panic!("DDS test {test_name}: cannot start `{} {} -- ...`: {e}", unshare.display(), flags.join(" "))
    });
    let out = collect(child.stdout.take().unwrap());
    let err = collect(child.stderr.take().unwrap());
    let deadline = Instant::now() + child_timeout();
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait for the isolated child") {
            break Some(s);
        }
        if Instant::now() > deadline {
            // The process group we created (pgid = the child's pid): the child, the node, the peers.
            send_signal("KILL", &format!("-{}", child.id()));
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let stdout = out.join().unwrap_or_default();
    let stderr = err.join().unwrap_or_default();
    print!("{stdout}");
    eprint!("{stderr}");
    let Some(status) = status else {
        panic!(
            "DDS test {test_name}: the isolated child did not finish within {:?} (LDM_DDS_TEST_TIMEOUT)",
            child_timeout()
        );
    };
    if !status.success() && stderr.contains("unshare:") {
        panic!(
            "DDS test {test_name}: could not create the network namespace ({status}): {}\n`unshare {}` needs root or \
             unprivileged user namespaces (sysctl kernel.unprivileged_userns_clone=1); DDS tests never run un-isolated",
            stderr.trim(),
            flags.join(" ")
        );
    }
    assert!(
        status.success(),
        "DDS test {test_name} failed in its isolated network namespace ({status}); its output is above"
    );
    assert!(
        stdout.contains("test result: ok. 1 passed"),
        "DDS test {test_name}: the isolated child exited 0 but did not run exactly this one test (wrong name given to \
         dds_support::isolated?)"
    );
}

fn collect<R: Read + Send + 'static>(r: R) -> JoinHandle<String> {
    std::thread::spawn(move || {
        let mut s = String::new();
        let _ = BufReader::new(r).read_to_string(&mut s);
        s
    })
}

// ---------------------------------------------------------------- waits

/// Polls `f` until it returns `Some` or `timeout` passes; then panics naming `what`.
pub fn wait_for<T>(timeout: Duration, what: &str, mut f: impl FnMut() -> Option<T>) -> T {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(v) = f() {
            return v;
        }
        if Instant::now() > deadline {
            panic!("timeout ({timeout:?}) waiting for {what}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

// ---------------------------------------------------------------- ros2-client

/// A loopback-only ros2-client context on `ROS_DOMAIN_ID` (set by [`isolated`]).
pub fn ros_context() -> Context {
    assert_isolated("a RustDDS participant");
    let domain: u16 = std::env::var("ROS_DOMAIN_ID").expect("ROS_DOMAIN_ID").parse().expect("ROS_DOMAIN_ID");
    let dp = DomainParticipantBuilder::new(domain)
        .with_only_networks([IpAddr::from([127, 0, 0, 1])])
        .build()
        .expect("create the loopback-only DomainParticipant");
    Context::from_domain_participant(dp).expect("ros2-client context")
}

/// A node of `ctx` (no parameter services) with its spinner running on a thread: discovery and
/// the match counts need it.
pub fn spinning_node(ctx: &Context, name: &str) -> Node {
    let mut node = ctx
        .new_node(
            NodeName::new("/", name).expect("node name"),
            NodeOptions::new().enable_rosout(false).start_parameter_services(false),
        )
        .expect("create node");
    let spinner = node.spinner().expect("spinner");
    std::thread::spawn(move || {
        let _ = futures::executor::block_on(spinner.spin());
    });
    node
}

/// `pkg/msg/Type` → ros2-client's type name.
pub fn message_type(type_name: &str) -> MessageTypeName {
    let parts: Vec<&str> = type_name.split('/').collect();
    assert_eq!(parts.len(), 3, "type name {type_name:?} is not pkg/msg/Type");
    MessageTypeName::new(parts[0], parts[2])
}

/// An absolute ROS topic name (`/tf`, `/link_distance_monitor/distances`).
pub fn topic_name(absolute: &str) -> Name {
    let (ns, base) = absolute.rsplit_once('/').expect("absolute topic name");
    Name::new(if ns.is_empty() { "/" } else { ns }, base).expect("topic name")
}

/// Waits until `publisher` has at least `n` matched subscriptions.
pub fn wait_subscribers<M: serde::Serialize>(
    node: &Node,
    publisher: &Publisher<M>,
    n: usize,
    timeout: Duration,
    what: &str,
) {
    wait_for(timeout, &format!("{n} subscription(s) matching {what}"), || {
        (publisher.get_subscription_count(node) >= n).then_some(())
    });
}

/// Waits until `subscription` has at least `n` matched publishers.
pub fn wait_publishers<M: 'static>(
    node: &Node,
    subscription: &Subscription<M>,
    n: usize,
    timeout: Duration,
    what: &str,
) {
    wait_for(timeout, &format!("{n} publisher(s) matching {what}"), || {
        (subscription.get_publisher_count(node) >= n).then_some(())
    });
}

/// Waits until `client`'s service is matched both ways, within `timeout`.
///
/// Why not one `Client::wait_for_service`: ros2-client 0.12 reads the match state once, then
/// wakes only on a graph event declaring a *new* remote entity. When the server's endpoints were
/// discovered before the client existed (a test that waited for topics first), its match comes
/// with no such event and the wait never ends (seen in CI: 20 s timeout while matched). Short
/// waits in a loop re-read the state each time.
pub fn wait_for_service<Q: Message + 'static, R: Message + 'static>(
    node: &Node,
    client: &Client<Q, R>,
    rt: &tokio::runtime::Runtime,
    timeout: Duration,
    what: &str,
) {
    let deadline = Instant::now() + timeout;
    while rt
        .block_on(async { tokio::time::timeout(Duration::from_millis(250), client.wait_for_service(node)).await })
        .is_err()
    {
        assert!(Instant::now() < deadline, "timeout ({timeout:?}) waiting for the service {what} to be matched");
    }
}

/// Next sample of `subscription` (decode errors are returned as `Err`), within `timeout`.
pub fn take_within<M: 'static + serde::de::DeserializeOwned>(
    subscription: &Subscription<M>,
    timeout: Duration,
    what: &str,
) -> Result<M, String> {
    wait_for(timeout, what, || match subscription.take() {
        Ok(Some((m, _info))) => Some(Ok(m)),
        Ok(None) => None,
        Err(e) => Some(Err(format!("{e:?}"))),
    })
}

// ---------------------------------------------------------------- the node

/// The node binary, started with `args`, stdout and stderr collected line by line.
pub struct NodeProcess {
    child: Child,
    stdout: Receiver<String>,
    stdout_lines: Vec<String>,
    stderr: Arc<Mutex<Vec<String>>>,
    exited: Option<ExitStatus>,
}

impl NodeProcess {
    /// Starts `link_distance` with `args` (e.g. `["node", "--ros-args", "-p", ...]`) in the repo
    /// root, inheriting the isolated environment.
    pub fn spawn(args: &[&str]) -> NodeProcess {
        Self::spawn_with_env(args, &[])
    }

    /// As [`NodeProcess::spawn`], with extra environment variables.
    pub fn spawn_with_env(args: &[&str], envs: &[(&str, &str)]) -> NodeProcess {
        assert_isolated("the node");
        let mut child = Command::new(env!("CARGO_BIN_EXE_link_distance"))
            .args(args)
            .envs(envs.iter().copied())
            .current_dir(repo())
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start the link_distance binary");
        let (tx, stdout) = mpsc::channel();
        let out = child.stdout.take().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let stderr = Arc::new(Mutex::new(Vec::new()));
        let sink = stderr.clone();
        let err = child.stderr.take().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                sink.lock().unwrap().push(line);
            }
        });
        NodeProcess { child, stdout, stdout_lines: Vec::new(), stderr, exited: None }
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Everything the node printed on stderr so far.
    pub fn stderr(&self) -> String {
        self.stderr.lock().unwrap().join("\n")
    }

    /// Everything the node printed on stdout so far.
    pub fn stdout(&mut self) -> String {
        self.stdout_lines.extend(self.stdout.try_iter());
        self.stdout_lines.join("\n")
    }

    /// True while the process runs.
    pub fn is_running(&mut self) -> bool {
        if self.exited.is_none() {
            self.exited = self.child.try_wait().expect("try_wait on the node");
        }
        self.exited.is_none()
    }

    /// Panics (with the node's output) unless it is still running.
    pub fn assert_running(&mut self, when: &str) {
        if !self.is_running() {
            let (out, err) = (self.stdout(), self.stderr());
            panic!("the node exited {when} ({:?})\nstdout:\n{out}\nstderr:\n{err}", self.exited);
        }
    }

    /// Waits for the first stdout line starting with `prefix`; panics (with stderr) on timeout
    /// or if the node exits first.
    pub fn wait_line(&mut self, prefix: &str, timeout: Duration) -> String {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(l) = self.stdout_lines.iter().find(|l| l.starts_with(prefix)) {
                return l.clone();
            }
            let left = deadline.saturating_duration_since(Instant::now());
            match self.stdout.recv_timeout(left.min(Duration::from_millis(100))) {
                Ok(line) => self.stdout_lines.push(line),
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => {
                    let _ = self.child.wait().map(|s| self.exited = Some(s));
                    panic!(
                        "the node closed stdout ({:?}) before printing a line starting with {prefix:?}\nstdout:\n{}\nstderr:\n{}",
                        self.exited,
                        self.stdout_lines.join("\n"),
                        self.stderr()
                    );
                }
            }
            if Instant::now() > deadline {
                panic!(
                    "timeout ({timeout:?}) waiting for the node's line starting with {prefix:?}\nstdout:\n{}\nstderr:\n{}",
                    self.stdout_lines.join("\n"),
                    self.stderr()
                );
            }
        }
    }

    /// Waits for the ready line.
    pub fn wait_ready(&mut self, timeout: Duration) -> String {
        self.wait_line(READY_PREFIX, timeout)
    }

    /// Sends SIGINT and checks that the node exits 0 within `timeout`, printing the stopped line.
    pub fn interrupt_and_check_exit(&mut self, timeout: Duration) {
        self.assert_running("before SIGINT");
        // The process we started (its pid is still ours: not yet reaped).
        assert!(send_signal("INT", &self.child.id().to_string()), "sending SIGINT to the node failed");
        let status = wait_for(timeout, "the node to exit after SIGINT", || self.child.try_wait().expect("try_wait"));
        self.exited = Some(status);
        // stdout closes at exit: read the rest.
        let rest_deadline = Instant::now() + Duration::from_secs(5);
        while let Ok(line) = self.stdout.recv_timeout(rest_deadline.saturating_duration_since(Instant::now())) {
            self.stdout_lines.push(line);
        }
        assert!(
            status.success(),
            "the node exited with {status} after SIGINT (expected 0)\nstdout:\n{}\nstderr:\n{}",
            self.stdout_lines.join("\n"),
            self.stderr()
        );
        assert!(
            self.stdout_lines.iter().any(|l| l.starts_with(STOPPED_PREFIX)),
            "the node exited 0 but printed no line starting with {STOPPED_PREFIX:?}\nstdout:\n{}",
            self.stdout_lines.join("\n")
        );
    }
}

impl Drop for NodeProcess {
    fn drop(&mut self) {
        if self.exited.is_none() && matches!(self.child.try_wait(), Ok(None)) {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

// ---------------------------------------------------------------- Python / Cyclone peer

/// The Python of the test suite: `LDM_PYTHON`, else `<repo>/.venv/bin/python`; panics (the
/// test fails, it is not skipped) when missing or without `cyclonedds`.
pub fn python() -> PathBuf {
    let py = std::env::var_os("LDM_PYTHON").map(PathBuf::from).unwrap_or_else(|| repo().join(".venv/bin/python"));
    assert!(
        py.exists(),
        "no Python at {} for the Cyclone DDS peer: run `bash scripts/setup-python.sh` (or set LDM_PYTHON)",
        py.display()
    );
    let out = Command::new(&py).args(["-c", "import cyclonedds.domain"]).output().expect("run python");
    assert!(
        out.status.success(),
        "{} cannot import cyclonedds: run `bash scripts/setup-python.sh`\n{}",
        py.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    py
}

/// The Cyclone DDS peer (`tests/peers/cyclone_peer.py`): commands as JSON lines on its stdin,
/// events as JSON lines from its stdout. Samples it reads are kept in [`CyclonePeer::samples`];
/// the other events are answered in order by [`CyclonePeer::expect`].
pub struct CyclonePeer {
    child: Child,
    stdin: Option<ChildStdin>,
    events_rx: Receiver<Value>,
    events: VecDeque<Value>,
    samples: Vec<Value>,
    stderr: Arc<Mutex<String>>,
}

impl CyclonePeer {
    /// Starts the peer with `args` (`--pub KIND=TOPIC`, `--sub KIND=TOPIC`, ...) and waits for
    /// its ready event.
    pub fn spawn(args: &[&str]) -> CyclonePeer {
        assert_isolated("the Cyclone DDS peer");
        let script = repo().join("tests/peers/cyclone_peer.py");
        let mut child = Command::new(python())
            .arg("-u")
            .arg(&script)
            .args(["--max-seconds", "300"])
            .args(args)
            .current_dir(repo().join("tests/peers"))
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start the Cyclone DDS peer");
        let (tx, events_rx) = mpsc::channel();
        let out = child.stdout.take().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                let v: Value = serde_json::from_str(&line)
                    .unwrap_or_else(|e| json!({"event": "unparsable", "line": line, "error": e.to_string()}));
                if tx.send(v).is_err() {
                    break;
                }
            }
        });
        let stderr = Arc::new(Mutex::new(String::new()));
        let sink = stderr.clone();
        let err = child.stderr.take().unwrap();
        std::thread::spawn(move || {
            let mut s = String::new();
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                s.push_str(&line);
                s.push('\n');
                *sink.lock().unwrap() = s.clone();
            }
        });
        let stdin = child.stdin.take();
        let mut peer = CyclonePeer { child, stdin, events_rx, events: VecDeque::new(), samples: Vec::new(), stderr };
        peer.expect("ready", Duration::from_secs(30));
        peer
    }

    pub fn stderr(&self) -> String {
        self.stderr.lock().unwrap().clone()
    }

    fn route(&mut self, v: Value) {
        match v["event"].as_str() {
            Some("sample") => self.samples.push(v),
            Some("error") | Some("unparsable") => {
                panic!("Cyclone peer reported: {v}\npeer stderr:\n{}", self.stderr())
            }
            _ => self.events.push_back(v),
        }
    }

    /// Moves what the peer printed so far into the queues, waiting at most `wait`.
    pub fn pump(&mut self, wait: Duration) {
        match self.events_rx.recv_timeout(wait) {
            Ok(v) => self.route(v),
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => {
                let status = self.child.try_wait().ok().flatten();
                panic!("the Cyclone peer exited ({status:?})\npeer stderr:\n{}", self.stderr());
            }
        }
        while let Ok(v) = self.events_rx.try_recv() {
            self.route(v);
        }
    }

    /// Sends one command.
    pub fn send(&mut self, cmd: Value) {
        let stdin = self.stdin.as_mut().expect("peer stdin");
        writeln!(stdin, "{cmd}")
            .and_then(|_| stdin.flush())
            .unwrap_or_else(|e| panic!("cannot send {cmd} to the Cyclone peer: {e}\npeer stderr:\n{}", self.stderr()));
    }

    /// The next non-sample event; panics unless it is `event` (or on timeout).
    pub fn expect(&mut self, event: &str, timeout: Duration) -> Value {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(v) = self.events.pop_front() {
                assert_eq!(v["event"], event, "Cyclone peer: expected a {event:?} event, got {v}");
                return v;
            }
            if Instant::now() > deadline {
                panic!(
                    "timeout ({timeout:?}) waiting for the Cyclone peer's {event:?} event\npeer stderr:\n{}",
                    self.stderr()
                );
            }
            self.pump(Duration::from_millis(50));
        }
    }

    /// Waits until the peer's `direction` ("pub" or "sub") entity `entity` has `count` matches.
    pub fn wait_matched(&mut self, entity: &str, direction: &str, count: usize, timeout: Duration) {
        self.send(json!({"cmd": "wait_matched", "entity": entity, "direction": direction, "count": count, "timeout": timeout.as_secs_f64()}));
        self.expect("matched", timeout + Duration::from_secs(5));
    }

    /// Publishes `samples` on `entity`, `period` apart; returns each sample as sent.
    pub fn publish(&mut self, entity: &str, samples: Vec<Value>, period: Duration) -> Vec<Value> {
        let n = samples.len();
        self.send(json!({"cmd": "publish", "entity": entity, "samples": samples, "period": period.as_secs_f64()}));
        let bound = period * n as u32 + Duration::from_secs(10);
        (0..n).map(|_| self.expect("published", bound)["data"].clone()).collect()
    }

    /// Waits until every matched reader acknowledged what `entity` wrote.
    pub fn wait_acked(&mut self, entity: &str, timeout: Duration) {
        self.send(json!({"cmd": "wait_acked", "entity": entity, "timeout": timeout.as_secs_f64()}));
        self.expect("acked", timeout + Duration::from_secs(5));
    }

    /// Brings the peer's reader of `publisher`'s topic into sync before a test sends the samples
    /// it checks: publishes `probe` every 20 ms until the peer has read two probes (`is_probe`
    /// on a sample's `data`, whichever reader read it: give the peer one reader of the topic),
    /// then returns. Tests filter probes out of `samples()`.
    ///
    /// Why: a volatile Cyclone reader takes the first HEARTBEAT it gets from a non-Cyclone
    /// writer as the start of the stream and skips every sequence number up to that heartbeat's
    /// last one (`gap_end_seq = lastseq + 1` in Cyclone's `handle_Heartbeat`; its matching code
    /// says "the first samples written after matching the reader may be lost"). RustDDS ends
    /// each datagram of batched DATA with a heartbeat announcing everything written so far, so
    /// a burst written right after matching loses the samples that did not fit in the first
    /// datagram. That was a CI failure of `rust_tf_to_cyclone` (2 of 3 samples read);
    /// `rust_burst_to_cyclone_after_sync` shows the stream is reliable once in sync. The first
    /// probe read proves a heartbeat came with it (RustDDS puts one after every reliable DATA);
    /// the second, read from the same socket after it, proves that heartbeat was processed.
    pub fn sync_reader<M: serde::Serialize + Clone + std::fmt::Debug>(
        &mut self,
        publisher: &Publisher<M>,
        probe: &M,
        is_probe: impl Fn(&Value) -> bool,
        timeout: Duration,
    ) {
        let deadline = Instant::now() + timeout;
        let mut published = 0;
        loop {
            publisher.publish(probe.clone()).expect("publish a sync probe");
            published += 1;
            let next = Instant::now() + Duration::from_millis(20);
            while let Some(left) = next.checked_duration_since(Instant::now()) {
                self.pump(left);
            }
            let read = self.samples.iter().filter(|s| is_probe(&s["data"])).count();
            if read >= 2 {
                return;
            }
            if Instant::now() > deadline {
                panic!(
                    "timeout ({timeout:?}) bringing the Cyclone reader into sync: {read} of {published} probe(s) read\npeer stderr:\n{}",
                    self.stderr()
                );
            }
        }
    }

    /// Samples read so far (each `{"event": "sample", "entity", "topic", "data"}`).
    pub fn samples(&mut self) -> &[Value] {
        self.pump(Duration::ZERO);
        &self.samples
    }

    /// Waits until `done(samples so far)` holds; panics naming `what` on timeout.
    pub fn wait_samples(&mut self, timeout: Duration, what: &str, mut done: impl FnMut(&[Value]) -> bool) {
        let deadline = Instant::now() + timeout;
        loop {
            self.pump(Duration::from_millis(20));
            if done(&self.samples) {
                return;
            }
            if Instant::now() > deadline {
                panic!(
                    "timeout ({timeout:?}) waiting for {what}; {} sample(s) read\npeer stderr:\n{}",
                    self.samples.len(),
                    self.stderr()
                );
            }
        }
    }

    /// Asks the peer to quit and checks it exits 0.
    pub fn quit(mut self) {
        self.send(json!({"cmd": "quit"}));
        self.stdin.take();
        let status = wait_for(Duration::from_secs(10), "the Cyclone peer to exit after quit", || {
            self.child.try_wait().expect("try_wait")
        });
        let stderr = self.stderr();
        assert!(status.success(), "the Cyclone peer exited with {status}\npeer stderr:\n{stderr}");
    }
}

impl Drop for CyclonePeer {
    fn drop(&mut self) {
        if matches!(self.child.try_wait(), Ok(None)) {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

// ---------------------------------------------------------------- JSON of the peer

/// A float for the peer: a JSON number when finite (serde_json writes the shortest exact
/// decimal), else `"nan"`, `"inf"`, `"-inf"`.
pub fn f64_to_json(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else if x.is_nan() {
        json!("nan")
    } else if x > 0.0 {
        json!("inf")
    } else {
        json!("-inf")
    }
}

/// The field `key` of `v`; panics naming it when missing (every field must be there).
pub fn field<'a>(v: &'a Value, key: &str) -> &'a Value {
    v.get(key).unwrap_or_else(|| panic!("field {key:?} missing in {v}"))
}

/// A float field as the peer writes it: a string (its exact repr, or nan / inf / -inf).
/// serde_json's own number parsing is not exact to the last bit, so numbers are refused.
pub fn json_f64(v: &Value, key: &str) -> f64 {
    let x = field(v, key);
    match x.as_str() {
        Some(s) => s.parse().unwrap_or_else(|e| panic!("field {key:?} = {s:?} is not a float: {e}")),
        None => panic!("field {key:?} is not a float string: {x}"),
    }
}

fn json_u64(v: &Value, key: &str) -> u64 {
    field(v, key).as_u64().unwrap_or_else(|| panic!("field {key:?} is not an unsigned integer: {v}"))
}

fn json_i64(v: &Value, key: &str) -> i64 {
    field(v, key).as_i64().unwrap_or_else(|| panic!("field {key:?} is not an integer: {v}"))
}

fn json_bool(v: &Value, key: &str) -> bool {
    field(v, key).as_bool().unwrap_or_else(|| panic!("field {key:?} is not a bool: {v}"))
}

fn json_str(v: &Value, key: &str) -> String {
    field(v, key).as_str().unwrap_or_else(|| panic!("field {key:?} is not a string: {v}")).to_string()
}

fn point_from_json(v: &Value) -> Point {
    Point { x: json_f64(v, "x"), y: json_f64(v, "y"), z: json_f64(v, "z") }
}

fn vector_from_json(v: &Value) -> Vector3 {
    Vector3 { x: json_f64(v, "x"), y: json_f64(v, "y"), z: json_f64(v, "z") }
}

pub fn header_from_json(v: &Value) -> Header {
    let s = field(v, "stamp");
    Header {
        stamp: Time { sec: json_i64(s, "sec") as i32, nanosec: json_u64(s, "nanosec") as u32 },
        frame_id: json_str(v, "frame_id"),
    }
}

fn quaternion_from_json(v: &Value) -> Quaternion {
    Quaternion { x: json_f64(v, "x"), y: json_f64(v, "y"), z: json_f64(v, "z"), w: json_f64(v, "w") }
}

/// A `TFMessage` from the peer's JSON (every field required).
pub fn tf_message_from_json(v: &Value) -> TFMessage {
    TFMessage {
        transforms: field(v, "transforms")
            .as_array()
            .expect("transforms is an array")
            .iter()
            .map(|t| {
                let tr = field(t, "transform");
                TransformStamped {
                    header: header_from_json(field(t, "header")),
                    child_frame_id: json_str(t, "child_frame_id"),
                    transform: Transform {
                        translation: vector_from_json(field(tr, "translation")),
                        rotation: quaternion_from_json(field(tr, "rotation")),
                    },
                }
            })
            .collect(),
    }
}

/// A `PairDistance` from the peer's JSON (every field required).
pub fn pair_distance_from_json(v: &Value) -> PairDistance {
    PairDistance {
        body_a: json_str(v, "body_a"),
        body_b: json_str(v, "body_b"),
        body_a_is_obstacle: json_bool(v, "body_a_is_obstacle"),
        body_b_is_obstacle: json_bool(v, "body_b_is_obstacle"),
        status: json_u64(v, "status") as u8,
        a_inside_b: json_bool(v, "a_inside_b"),
        exact: json_bool(v, "exact"),
        exit: json_str(v, "exit"),
        distance: json_f64(v, "distance"),
        point_a: point_from_json(field(v, "point_a")),
        point_b: point_from_json(field(v, "point_b")),
        normal: vector_from_json(field(v, "normal")),
        approximation_error: json_f64(v, "approximation_error"),
        pose_age: json_f64(v, "pose_age"),
        polygon_distances: json_u64(v, "polygon_distances") as u32,
        projections: json_u64(v, "projections") as u32,
        swap_iterations: json_u64(v, "swap_iterations") as u32,
        descent_steps: json_u64(v, "descent_steps") as u32,
        warm_started: json_bool(v, "warm_started"),
    }
}

/// A `PairDistanceArray` from the peer's JSON (every field required).
pub fn pair_distance_array_from_json(v: &Value) -> PairDistanceArray {
    PairDistanceArray {
        header: header_from_json(field(v, "header")),
        pairs: field(v, "pairs").as_array().expect("pairs is an array").iter().map(pair_distance_from_json).collect(),
        closest_index: json_i64(v, "closest_index") as i32,
        compute_time: json_f64(v, "compute_time"),
    }
}

fn point_to_json(p: &Point) -> Value {
    json!({"x": f64_to_json(p.x), "y": f64_to_json(p.y), "z": f64_to_json(p.z)})
}

fn vector_to_json(p: &Vector3) -> Value {
    json!({"x": f64_to_json(p.x), "y": f64_to_json(p.y), "z": f64_to_json(p.z)})
}

/// The peer's JSON of a `PairDistanceArray` (for it to publish).
pub fn pair_distance_array_to_json(m: &PairDistanceArray) -> Value {
    json!({
        "header": {"stamp": {"sec": m.header.stamp.sec, "nanosec": m.header.stamp.nanosec}, "frame_id": m.header.frame_id},
        "pairs": m.pairs.iter().map(|p| json!({
            "body_a": p.body_a, "body_b": p.body_b,
            "body_a_is_obstacle": p.body_a_is_obstacle, "body_b_is_obstacle": p.body_b_is_obstacle,
            "status": p.status, "a_inside_b": p.a_inside_b, "exact": p.exact, "exit": p.exit,
            "distance": f64_to_json(p.distance),
            "point_a": point_to_json(&p.point_a), "point_b": point_to_json(&p.point_b), "normal": vector_to_json(&p.normal),
            "approximation_error": f64_to_json(p.approximation_error), "pose_age": f64_to_json(p.pose_age),
            "polygon_distances": p.polygon_distances, "projections": p.projections,
            "swap_iterations": p.swap_iterations, "descent_steps": p.descent_steps,
            "warm_started": p.warm_started,
        })).collect::<Vec<_>>(),
        "closest_index": m.closest_index,
        "compute_time": f64_to_json(m.compute_time),
    })
}

/// Bitwise float equality (NaN equals NaN): what a lossless decode must give.
pub fn same_f64(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// Asserts two `PairDistanceArray`s equal field by field (floats bitwise, NaN = NaN).
pub fn assert_pair_distance_arrays_equal(got: &PairDistanceArray, want: &PairDistanceArray) {
    assert_eq!(got.header, want.header, "header");
    assert_eq!(got.closest_index, want.closest_index, "closest_index");
    assert!(
        same_f64(got.compute_time, want.compute_time),
        "compute_time {} vs {}",
        got.compute_time,
        want.compute_time
    );
    assert_eq!(got.pairs.len(), want.pairs.len(), "number of pairs");
    for (i, (g, w)) in got.pairs.iter().zip(&want.pairs).enumerate() {
        let floats = |p: &PairDistance| {
            [
                p.distance,
                p.point_a.x,
                p.point_a.y,
                p.point_a.z,
                p.point_b.x,
                p.point_b.y,
                p.point_b.z,
                p.normal.x,
                p.normal.y,
                p.normal.z,
                p.approximation_error,
                p.pose_age,
            ]
        };
        for (k, (x, y)) in floats(g).iter().zip(floats(w)).enumerate() {
            assert!(same_f64(*x, y), "pair {i}: float field #{k} {x:e} vs {y:e}\ngot  {g:?}\nwant {w:?}");
        }
        let mut g2 = g.clone();
        let mut w2 = w.clone();
        for p in [&mut g2, &mut w2] {
            p.distance = 0.0;
            p.point_a = Point::default();
            p.point_b = Point::default();
            p.normal = Vector3::default();
            p.approximation_error = 0.0;
            p.pose_age = 0.0;
        }
        assert_eq!(g2, w2, "pair {i}: non-float fields");
    }
}

/// As [`ros_context`], with the participant's requested `SO_RCVBUF` set to `bytes` (RustDDS
/// asks for 8 MiB by default; the kernel clamps it to `net.core.rmem_max`, doubled): for the
/// experiments on samples larger than the receive buffer (tests/issue_10_dds_fragments.rs).
pub fn ros_context_with_receive_buffer(bytes: usize) -> Context {
    assert_isolated("a RustDDS participant");
    let domain: u16 = std::env::var("ROS_DOMAIN_ID").expect("ROS_DOMAIN_ID").parse().expect("ROS_DOMAIN_ID");
    let dp = DomainParticipantBuilder::new(domain)
        .with_only_networks([IpAddr::from([127, 0, 0, 1])])
        .socket_receive_buffer_size(bytes)
        .build()
        .expect("create the loopback-only DomainParticipant");
    Context::from_domain_participant(dp).expect("ros2-client context")
}
