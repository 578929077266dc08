//! CPU accounting from /proc: per-thread ticks, split into the node's threads and the harness's.

use super::*;

/// utime + stime (clock ticks) of every thread of this process, with its name.
pub(crate) fn thread_times() -> HashMap<u32, (String, u64)> {
    let mut out = HashMap::new();
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else { return out };
    for e in dir.flatten() {
        let Ok(tid) = e.file_name().to_string_lossy().parse::<u32>() else { continue };
        let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else { continue };
        if let Some(t) = parse_stat_ticks(&stat) {
            let comm = std::fs::read_to_string(e.path().join("comm")).unwrap_or_default().trim().to_string();
            out.insert(tid, (comm, t));
        }
    }
    out
}

/// utime + stime of a `/proc/.../stat` line (fields 14 and 15; the name in parentheses may hold
/// spaces, so count from the last `)`).
pub(crate) fn parse_stat_ticks(stat: &str) -> Option<u64> {
    let rest = &stat[stat.rfind(')')? + 1..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    Some(f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?)
}

pub(crate) fn process_ticks() -> Option<u64> {
    parse_stat_ticks(&std::fs::read_to_string("/proc/self/stat").ok()?)
}

/// Machine-wide CPU ticks from the first line of /proc/stat: (busy, total, steal), all cores.
pub(crate) fn machine_ticks() -> Option<(u64, u64, u64)> {
    let text = std::fs::read_to_string("/proc/stat").ok()?;
    let f: Vec<u64> = text.lines().next()?.split_whitespace().skip(1).filter_map(|v| v.parse().ok()).collect();
    // user nice system idle iowait irq softirq steal (guest times are inside user).
    let total: u64 = f.iter().take(8).sum();
    let idle = f.get(3)? + f.get(4).unwrap_or(&0);
    Some((total - idle, total, *f.get(7).unwrap_or(&0)))
}

pub(crate) fn clock_ticks_per_second() -> f64 {
    std::process::Command::new("getconf")
        .arg("CLK_TCK")
        .output()
        .ok()
        .and_then(|o| String::from_utf8_lossy(&o.stdout).trim().parse::<f64>().ok())
        .filter(|&v| v > 0.0)
        .unwrap_or(100.0)
}

#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Cpu {
    /// CPU seconds over the window.
    pub(crate) process: f64,
    pub(crate) node: f64,
    pub(crate) harness: f64,
    /// The node's share split: its tokio runtime (the node task, its spinner) and its DDS threads.
    pub(crate) node_runtime: f64,
    pub(crate) node_dds: f64,
}

/// Who a thread belongs to: the node (its runtime threads, named here, and the DDS threads that
/// appeared when the node started), or the harness (everything else).
pub(crate) fn classify_cpu(
    before: &HashMap<u32, (String, u64)>,
    after: &HashMap<u32, (String, u64)>,
    harness_tids: &HashSet<u32>,
    tick: f64,
) -> Cpu {
    let mut c = Cpu::default();
    for (tid, (name, t1)) in after {
        let t0 = before.get(tid).map_or(0, |x| x.1);
        let d = t1.saturating_sub(t0) as f64 / tick;
        if name.starts_with("ldm-node") {
            c.node_runtime += d;
        } else if name.starts_with("bench-") || harness_tids.contains(tid) {
            c.harness += d;
        } else {
            c.node_dds += d;
        }
    }
    c.node = c.node_runtime + c.node_dds;
    c
}
