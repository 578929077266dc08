//! A private network namespace for the demo and the benchmarks: the process re-executes itself
//! under `unshare -n` (or `unshare -rn` for an ordinary user) with only loopback up, so no DDS
//! packet can leave the machine whatever the DDS configuration. Where namespaces are not
//! available the caller falls back to loopback-only DDS, and says so.

use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Command, Stdio};

/// Set in the re-executed child.
pub const MARKER: &str = "LDM_PRIVATE_NETNS";

/// Where this process stands.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Isolation {
    /// In a private namespace whose only interface is `lo` (up).
    Private,
    /// Not isolated; DDS must be (and is) limited to loopback. The reason says why.
    LoopbackOnly { reason: String },
}

/// Network interfaces of this process's namespace (`/proc/self/net/dev`; `/sys/class/net` may
/// show the namespace that mounted sysfs instead).
pub fn interfaces() -> Vec<String> {
    std::fs::read_to_string("/proc/self/net/dev")
        .unwrap_or_default()
        .lines()
        .skip(2)
        .filter_map(|l| l.split(':').next().map(|s| s.trim().to_string()))
        .filter(|s| !s.is_empty())
        .collect()
}

fn find_tool(name: &str) -> Option<PathBuf> {
    ["/usr/sbin", "/sbin", "/usr/bin", "/bin"].iter().map(|d| PathBuf::from(d).join(name)).find(|p| p.exists())
}

fn is_root() -> bool {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| s.lines().find_map(|l| l.strip_prefix("Uid:")).map(|u| u.split_whitespace().nth(1) == Some("0")))
        .unwrap_or(false)
}

fn bring_loopback_up() -> Result<(), String> {
    let ip = find_tool("ip").ok_or("`ip` not found (apt-get install iproute2)")?;
    let out = Command::new(ip).args(["link", "set", "lo", "up"]).output().map_err(|e| e.to_string())?;
    if out.status.success() {
        Ok(())
    } else {
        Err(String::from_utf8_lossy(&out.stderr).trim().to_string())
    }
}

/// Makes sure this process runs in a private network namespace: returns [`Isolation::Private`]
/// when it already does, otherwise re-executes the program with the same arguments under
/// `unshare` (this call then does not return). When `unshare` is missing or not permitted,
/// returns [`Isolation::LoopbackOnly`] with the reason.
pub fn ensure_private_network() -> Isolation {
    if std::env::var_os(MARKER).is_some() {
        let ifs = interfaces();
        if ifs == ["lo"] {
            return match bring_loopback_up() {
                Ok(()) => Isolation::Private,
                Err(e) => {
                    Isolation::LoopbackOnly { reason: format!("cannot bring lo up in the private namespace: {e}") }
                }
            };
        }
        return Isolation::LoopbackOnly { reason: format!("{MARKER} is set but the namespace has interfaces {ifs:?}") };
    }
    if interfaces() == ["lo"] {
        // Already in a namespace with only loopback (e.g. started by a test harness).
        return match bring_loopback_up() {
            Ok(()) => Isolation::Private,
            Err(e) => Isolation::LoopbackOnly { reason: format!("cannot bring lo up: {e}") },
        };
    }
    let Some(unshare) = find_tool("unshare") else {
        return Isolation::LoopbackOnly { reason: "`unshare` not found (apt-get install util-linux)".into() };
    };
    let flags: &[&str] = if is_root() { &["-n"] } else { &["-r", "-n"] };
    // Try first, so that a refusal leaves us running rather than dead inside `exec`.
    let probe = Command::new(&unshare).args(flags).arg("true").stdout(Stdio::null()).stderr(Stdio::piped()).output();
    match probe {
        Ok(o) if o.status.success() => {}
        Ok(o) => {
            return Isolation::LoopbackOnly {
                reason: format!(
                    "`unshare {}` is not permitted here: {}",
                    flags.join(" "),
                    String::from_utf8_lossy(&o.stderr).trim()
                ),
            }
        }
        Err(e) => return Isolation::LoopbackOnly { reason: format!("cannot run unshare: {e}") },
    }
    let exe = match std::env::current_exe() {
        Ok(e) => e,
        Err(e) => return Isolation::LoopbackOnly { reason: format!("cannot find this program's path: {e}") },
    };
    let err =
        Command::new(&unshare).args(flags).arg("--").arg(exe).args(std::env::args_os().skip(1)).env(MARKER, "1").exec();
    Isolation::LoopbackOnly { reason: format!("cannot re-execute under unshare: {err}") }
}
