//! Latency benchmark of the ROS 2 node: `/tf` at 1 kHz (robot_state_publisher style, one
//! `TFMessage` per tick with one transform per movable joint) into the real node runtime
//! (`run_node`, 50 monitored pairs of the demo arm), distances out; end-to-end latency from just
//! before `publish()` of a `/tf` message to the receipt of the `PairDistanceArray` whose
//! `header.stamp` is that message's stamp; the node's own latency (receipt → published); the
//! compute time; lost updates; CPU use. Then the same with markers off, and a 10 kHz overload.
//!
//! ```text
//! cargo run --release --example node_latency [-- --rate 1000 --seconds 20 --out docs/node_latency.md]
//! ```
//!
//! Everything runs in this one process, inside a private network namespace that has only `lo`
//! (the program re-executes itself under `unshare -n`; it refuses to run when that is not
//! possible), and every DDS participant is loopback-only as well.
//! No timing is asserted anywhere: the figures are measured and written down.

mod cpu;
mod report;
mod robot;
mod run;
mod stats;

use crate::{cpu::*, report::*, robot::*, run::*, stats::*};
use clap::Parser;
use futures::{pin_mut, StreamExt};
use link_distance_monitor::msgs::{
    Header, PairDistanceArray, Quaternion, TFMessage, Time, Transform, TransformStamped, Vector3,
};
use link_distance_monitor::ros::dds::{make_context, qos, type_name, DiscoveryScope};
use link_distance_monitor::ros::isolation::{ensure_private_network, interfaces, Isolation};
use link_distance_monitor::ros::node::{run_node, NodeConfig, NodeSummary, Topics};
use link_distance_monitor::ros::params::NodeParams;
use link_distance_monitor::scene::{Kinematics, Scene};
use nalgebra::Isometry3;
use ros2_client::log::LogLevel;
use ros2_client::{Name, NodeName, NodeOptions, Publisher, ServiceMapping, Subscription};
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

const TF: &str = "/tf";
const TF_STATIC: &str = "/tf_static";
const DISTANCES: &str = "/link_distance_monitor/distances";

/// Bounds of the waits (each failure names what was awaited).
const MATCH_TIMEOUT: Duration = Duration::from_secs(20);
const FIRST_REPLY_TIMEOUT: Duration = Duration::from_secs(15);
const DRAIN_QUIET: Duration = Duration::from_millis(300);
const DRAIN_TIMEOUT: Duration = Duration::from_secs(5);
const STOP_TIMEOUT: Duration = Duration::from_secs(10);

#[derive(Parser, Debug, Clone)]
#[command(about = "Latency of the link_distance_monitor node: /tf in, distances out (in a private network namespace)")]
struct Args {
    /// /tf messages per second of the main runs.
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Measured seconds of each main run (after the warm-up).
    #[arg(long, default_value_t = 20.0)]
    seconds: f64,
    /// Warm-up seconds before each main run's measurement (sent, not measured).
    #[arg(long, default_value_t = 2.0)]
    warmup: f64,
    /// /tf messages per second of the overload run.
    #[arg(long, default_value_t = 10000.0)]
    burst_rate: f64,
    /// Seconds of the overload run (measured from its first message; 0: no overload run).
    #[arg(long, default_value_t = 2.0)]
    burst_seconds: f64,
    /// Pairs config (default: config/bench_50_pairs.yaml of this crate).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Run the node with `publish_jacobians` (a gradient row per computed pair).
    #[arg(long)]
    publish_jacobians: bool,
    /// The node's `publish_threshold` (m): pairs at or above it, and FAR pairs, are left out of
    /// the distances (default: every pair is published).
    #[arg(long)]
    publish_threshold: Option<f64>,
    /// Node diagnostics rate (Hz) during the runs (0: none).
    #[arg(long, default_value_t = 1.0)]
    diagnostics_rate: f64,
    /// First ROS domain; run i uses domain + i (all inside the private namespace).
    #[arg(long, default_value_t = 100)]
    domain: u16,
    /// Repetitions of the two main runs (interleaved: markers on, markers off, on, off, ...), so
    /// the report shows how much the figures move with the machine's other load.
    #[arg(long, default_value_t = 1)]
    repeat: u32,
    /// Also write every measured sample as CSV (run, send time since the run's start in s,
    /// end-to-end µs, compute µs; unanswered messages have empty latencies).
    #[arg(long)]
    samples_csv: Option<PathBuf>,
    /// Markdown report to write; "-" for none.
    #[arg(long, default_value = "docs/node_latency.md")]
    out: String,
}

fn main() -> ExitCode {
    // First: a private network namespace with only `lo`, or no benchmark at all.
    match ensure_private_network() {
        Isolation::Private => {}
        Isolation::LoopbackOnly { reason } => {
            eprintln!(
                "node_latency: refusing to run: no private network namespace ({reason}). The benchmark only runs \
                 inside a network namespace whose only interface is lo (it re-executes itself under `unshare -n`); \
                 install util-linux and iproute2, or run it as a user allowed to create namespaces."
            );
            return ExitCode::from(2);
        }
    }
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("node_latency: {e}");
            ExitCode::FAILURE
        }
    }
}

// ------------------------------------------------------------------ main

fn run(args: &Args) -> Result<(), String> {
    if args.repeat == 0 || args.repeat > 50 || args.domain as u32 + 2 * args.repeat + 1 > 232 {
        return Err("--repeat must be 1..=50 and --domain + 2·repeat + 1 at most 232 (ROS domain ids)".into());
    }
    if !(args.rate > 0.0
        && args.seconds > 0.0
        && args.warmup >= 0.0
        && args.burst_rate > 0.0
        && args.burst_seconds >= 0.0)
    {
        return Err(
            "--rate, --seconds and --burst-rate must be positive; --warmup and --burst-seconds not negative".into()
        );
    }
    println!("node_latency: private network namespace, interfaces {:?}", interfaces());
    let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let config = args.config.clone().unwrap_or_else(|| repo.join("config/bench_50_pairs.yaml"));
    let scene =
        Scene::load(None, &config).map_err(|e| format!("cannot load the scene of {}: {e}", config.display()))?;
    let urdf = {
        // The config's `urdf:` entry, relative to the config's folder.
        let text = std::fs::read_to_string(&config).map_err(|e| format!("cannot read {}: {e}", config.display()))?;
        let v: serde_norway::Value = serde_norway::from_str(&text).map_err(|e| format!("{}: {e}", config.display()))?;
        let rel = v
            .get("urdf")
            .and_then(|u| u.as_str())
            .ok_or_else(|| format!("{} has no `urdf:` entry", config.display()))?;
        config.parent().unwrap_or(Path::new(".")).join(rel)
    };
    let robot = Arc::new(Robot::load(&scene, &urdf)?);
    println!(
        "node_latency: {} pairs, {} movable joints on /tf ({} transforms per message), {} fixed on /tf_static",
        scene.pairs().len(),
        robot.movable.len(),
        robot.movable.len(),
        robot.fixed.len()
    );
    let tick = clock_ticks_per_second();
    let warmup = Duration::from_secs_f64(args.warmup);
    let mut specs = Vec::new();
    let measure = Duration::from_secs_f64(args.seconds);
    for k in 1..=args.repeat {
        for (group, markers) in [("markers on", true), ("markers off", false)] {
            let label = if args.repeat > 1 { format!("{group} #{k}") } else { group.to_string() };
            let domain = args.domain + specs.len() as u16;
            specs.push(RunSpec { label, group, rate: args.rate, warmup, measure, markers, domain });
        }
    }
    if args.burst_seconds > 0.0 {
        specs.push(RunSpec {
            label: "overload".into(),
            group: "overload",
            rate: args.burst_rate,
            warmup: Duration::ZERO,
            measure: Duration::from_secs_f64(args.burst_seconds),
            markers: true,
            domain: args.domain + specs.len() as u16,
        });
    }
    let mut results = Vec::new();
    for s in &specs {
        let r = run_one(s, args, &robot, &urdf, &config, tick)?;
        println!(
            "  {} done: e2e p50 {} µs p99 {} µs max {} µs; node-internal p99 {} µs; compute p50 {} µs; {} of {} window updates answered",
            s.label,
            fmt_us(r.e2e_us.p50),
            fmt_us(r.e2e_us.p99),
            fmt_us(r.e2e_us.max),
            fmt_us(r.node.latency.quantile(0.99).as_secs_f64() * 1e6),
            fmt_us(r.compute_us.p50),
            r.sent_window - r.unanswered_window,
            r.sent_window
        );
        results.push(r);
    }
    if let Some(path) = &args.samples_csv {
        let mut csv = String::from("run,send_s,e2e_us,compute_us\n");
        for r in &results {
            for (t, v) in &r.samples {
                match v {
                    Some((e, c)) => csv += &format!("{},{t:.6},{e:.1},{c:.1}\n", r.spec.label),
                    None => csv += &format!("{},{t:.6},,\n", r.spec.label),
                }
            }
        }
        std::fs::write(path, csv).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        println!("node_latency: wrote the samples to {}", path.display());
    }
    let md = report(args, &results, &config, tick);
    println!("\n{md}");
    if args.out != "-" {
        let out = PathBuf::from(&args.out);
        if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        }
        std::fs::write(&out, md).map_err(|e| format!("cannot write {}: {e}", out.display()))?;
        println!("node_latency: wrote {}", out.display());
    }
    Ok(())
}
