//! The private network namespace every DDS test runs in (see the module docs of `dds_support`).

use super::*;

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

pub(crate) fn loopback_is_up() -> bool {
    // IFF_UP is bit 0 of the flags; /sys/class/net/lo exists in every view, but its flags are
    // those of the namespace of the sysfs mount: only trust it once that shows only `lo`.
    match std::fs::read_to_string("/sys/class/net/lo/flags") {
        Ok(s) => u32::from_str_radix(s.trim().trim_start_matches("0x"), 16).is_ok_and(|f| f & 1 == 1),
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

pub(crate) fn find_tool(name: &str) -> Option<PathBuf> {
    ["/usr/sbin", "/sbin", "/usr/bin", "/bin"].iter().map(|d| Path::new(d).join(name)).find(|p| p.is_file())
}

/// Effective uid 0 (from /proc/self/status: no libc dependency).
pub(crate) fn is_root() -> bool {
    let status = std::fs::read_to_string("/proc/self/status").expect("read /proc/self/status");
    let uid = status.lines().find_map(|l| l.strip_prefix("Uid:")).expect("Uid line in /proc/self/status");
    uid.split_whitespace().nth(1) == Some("0")
}

/// Sends `signal` (`INT`, `KILL`, ...) to `target` (a pid, or `-pgid` for a process group) with
/// the `kill` program (no libc dependency). Only for processes these tests started.
pub(crate) fn send_signal(signal: &str, target: &str) -> bool {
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

pub(crate) fn enter_child(test_name: &str) -> Isolation {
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
pub(crate) fn child_timeout() -> Duration {
    let s: f64 = std::env::var("LDM_DDS_TEST_TIMEOUT").ok().and_then(|v| v.parse().ok()).unwrap_or(600.0);
    Duration::from_secs_f64(s)
}

pub(crate) fn run_isolated_child(test_name: &str) {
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

pub(crate) fn collect<R: Read + Send + 'static>(r: R) -> JoinHandle<String> {
    std::thread::spawn(move || {
        let mut s = String::new();
        let _ = BufReader::new(r).read_to_string(&mut s);
        s
    })
}
