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

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use clap::Parser;
use futures::{pin_mut, StreamExt};
use nalgebra::Isometry3;
use ros2_client::log::LogLevel;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{MessageTypeName, Name, NodeName, NodeOptions, Publisher, QosProfile, ServiceMapping, Subscription};

use link_distance_monitor::msgs::{
    Header, PairDistanceArray, Quaternion, RosMessage, TFMessage, Time, Transform, TransformStamped, Vector3,
};
use link_distance_monitor::ros::dds::{make_context, DiscoveryScope};
use link_distance_monitor::ros::isolation::{ensure_private_network, interfaces, Isolation};
use link_distance_monitor::ros::node::{run_node, NodeConfig, NodeSummary, Topics};
use link_distance_monitor::ros::params::NodeParams;
use link_distance_monitor::scene::{Kinematics, Scene};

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

// ------------------------------------------------------------------ the robot

/// One transform of the robot per tick: the movable joints (parent → child), and the fixed ones
/// once on /tf_static, as robot_state_publisher does.
struct Robot {
    kin: Kinematics,
    /// (parent link, child link) of every movable joint, mimic joints included.
    movable: Vec<(String, String)>,
    fixed: Vec<(String, String)>,
    /// Trajectory per independent joint: centre, amplitude, frequency (Hz), phase.
    traj: Vec<(f64, f64, f64, f64)>,
}

impl Robot {
    fn load(scene: &Scene, urdf: &Path) -> Result<Robot, String> {
        let kin = scene.kinematics().map_err(|e| format!("the robot has no usable kinematics: {e}"))?.clone();
        let model = urdf_rs::read_file(urdf).map_err(|e| format!("cannot read {}: {e}", urdf.display()))?;
        let mut movable = Vec::new();
        let mut fixed = Vec::new();
        for j in &model.joints {
            let pc = (j.parent.link.clone(), j.child.link.clone());
            match j.joint_type {
                urdf_rs::JointType::Fixed => fixed.push(pc),
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous | urdf_rs::JointType::Prismatic => {
                    movable.push(pc)
                }
                ref other => {
                    return Err(format!("joint {:?} of type {other:?} is not supported by this benchmark", j.name))
                }
            }
        }
        let freqs = [0.11, 0.17, 0.23, 0.31, 0.5, 0.37, 0.29, 0.13];
        let traj = kin
            .joint_limits()
            .iter()
            .enumerate()
            .map(|(i, &(lo, hi))| {
                let (c, a) = if lo.is_finite() && hi.is_finite() {
                    (0.5 * (lo + hi), 0.45 * (hi - lo))
                } else {
                    (0.0, std::f64::consts::PI)
                };
                (c, a, freqs[i % freqs.len()], 0.7 * i as f64)
            })
            .collect();
        Ok(Robot { kin, movable, fixed, traj })
    }

    fn q(&self, t: f64) -> Vec<f64> {
        self.traj.iter().map(|&(c, a, f, p)| c + a * (std::f64::consts::TAU * f * t + p).sin()).collect()
    }

    fn transforms(&self, joints: &[(String, String)], q: &[f64], stamp: Time) -> Result<TFMessage, String> {
        let poses = self.kin.forward(q).map_err(|e| format!("forward kinematics: {e}"))?;
        let mut transforms = Vec::with_capacity(joints.len());
        for (parent, child) in joints {
            let (Some(p), Some(c)) = (poses.get(parent), poses.get(child)) else {
                return Err(format!("no pose for link {parent:?} or {child:?}"));
            };
            let rel: Isometry3<f64> = p.inverse() * c;
            let (t, r) = (rel.translation.vector, rel.rotation);
            transforms.push(TransformStamped {
                header: Header { stamp, frame_id: parent.clone() },
                child_frame_id: child.clone(),
                transform: Transform {
                    translation: Vector3 { x: t.x, y: t.y, z: t.z },
                    rotation: Quaternion { x: r.i, y: r.j, z: r.k, w: r.w },
                },
            });
        }
        Ok(TFMessage { transforms })
    }
}

// ------------------------------------------------------------------ CPU accounting

/// utime + stime (clock ticks) of every thread of this process, with its name.
fn thread_times() -> HashMap<u32, (String, u64)> {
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
fn parse_stat_ticks(stat: &str) -> Option<u64> {
    let rest = &stat[stat.rfind(')')? + 1..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    Some(f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?)
}

fn process_ticks() -> Option<u64> {
    parse_stat_ticks(&std::fs::read_to_string("/proc/self/stat").ok()?)
}

/// Machine-wide CPU ticks from the first line of /proc/stat: (busy, total, steal), all cores.
fn machine_ticks() -> Option<(u64, u64, u64)> {
    let text = std::fs::read_to_string("/proc/stat").ok()?;
    let f: Vec<u64> = text.lines().next()?.split_whitespace().skip(1).filter_map(|v| v.parse().ok()).collect();
    // user nice system idle iowait irq softirq steal (guest times are inside user).
    let total: u64 = f.iter().take(8).sum();
    let idle = f.get(3)? + f.get(4).unwrap_or(&0);
    Some((total - idle, total, *f.get(7).unwrap_or(&0)))
}

fn clock_ticks_per_second() -> f64 {
    std::process::Command::new("getconf")
        .arg("CLK_TCK")
        .output()
        .ok()
        .and_then(|o| String::from_utf8_lossy(&o.stdout).trim().parse::<f64>().ok())
        .filter(|&v| v > 0.0)
        .unwrap_or(100.0)
}

#[derive(Clone, Copy, Debug, Default)]
struct Cpu {
    /// CPU seconds over the window.
    process: f64,
    node: f64,
    harness: f64,
    /// The node's share split: its tokio runtime (the node task, its spinner) and its DDS threads.
    node_runtime: f64,
    node_dds: f64,
}

/// Who a thread belongs to: the node (its runtime threads, named here, and the DDS threads that
/// appeared when the node started), or the harness (everything else).
fn classify_cpu(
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

// ------------------------------------------------------------------ statistics

/// Nearest-rank quantile of sorted values.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1]
}

#[derive(Clone, Copy, Debug)]
struct Quantiles {
    n: usize,
    p50: f64,
    p90: f64,
    p99: f64,
    p999: f64,
    max: f64,
}

fn quantiles(mut v: Vec<f64>) -> Quantiles {
    v.sort_by(f64::total_cmp);
    Quantiles {
        n: v.len(),
        p50: quantile(&v, 0.5),
        p90: quantile(&v, 0.9),
        p99: quantile(&v, 0.99),
        p999: quantile(&v, 0.999),
        max: v.last().copied().unwrap_or(f64::NAN),
    }
}

// ------------------------------------------------------------------ one run

#[derive(Clone, Debug)]
struct RunSpec {
    label: String,
    /// "markers on", "markers off" or "overload".
    group: &'static str,
    rate: f64,
    warmup: Duration,
    measure: Duration,
    markers: bool,
    domain: u16,
}

/// One received distances message.
struct Reply {
    stamp: i64,
    at: Instant,
    compute_s: f64,
    computed: usize,
    pairs: usize,
}

struct RunResult {
    spec: RunSpec,
    /// /tf messages sent in all, and in the measured window.
    sent_total: u64,
    sent_window: u64,
    window_wall_s: f64,
    /// Distances messages the harness received in all.
    received_total: u64,
    /// End-to-end latencies (µs) of the window's /tf messages whose distances arrived.
    e2e_us: Quantiles,
    /// Compute time (µs) of those distances messages.
    compute_us: Quantiles,
    /// e2e − compute (µs), per message: transport both ways plus the node's overhead.
    e2e_minus_compute_us: Quantiles,
    /// Answered window messages with an end-to-end latency above 1 ms.
    over_1ms: u64,
    /// Window /tf messages with no distances message of their stamp.
    unanswered_window: u64,
    /// Distances messages whose stamp matched no /tf message sent, or repeated one.
    unmatched_replies: u64,
    /// Pairs per message / computed pairs per message (minimum over the window).
    pairs_per_msg: usize,
    min_computed: usize,
    node: NodeSummary,
    cpu: Cpu,
    /// Machine-wide over the window: busy and steal, % of all cores.
    machine_busy_pct: f64,
    machine_steal_pct: f64,
    /// (send time since the run's start in s, end-to-end µs and compute µs if answered).
    samples: Vec<(f64, Option<(f64, f64)>)>,
    load_before: String,
    load_after: String,
}

fn qos(reliable: bool, transient_local: bool, depth: usize) -> QosProfile {
    let q = QosProfile::subscription_default().history(History::KeepLast { depth });
    let q = if reliable {
        q.reliability(Reliability::Reliable { when_full: WhenFull::DEFAULT })
    } else {
        q.reliability(Reliability::BestEffort)
    };
    q.durability(if transient_local { Durability::TransientLocal } else { Durability::Volatile })
}

fn type_name<T: RosMessage>() -> MessageTypeName {
    let parts: Vec<&str> = T::TYPE_NAME.split('/').collect();
    MessageTypeName::new(parts[0], parts[parts.len() - 1])
}

fn topic_name(full: &str) -> Result<Name, String> {
    Name::parse(full).map_err(|e| format!("topic name {full:?}: {e:?}"))
}

fn wall_ns() -> i64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_nanos() as i64).unwrap_or(0)
}

/// Waits (polling) until `f` holds, or fails naming `what`.
fn wait_until(timeout: Duration, what: &str, mut f: impl FnMut() -> bool) -> Result<(), String> {
    let deadline = Instant::now() + timeout;
    while !f() {
        if Instant::now() > deadline {
            return Err(format!("timeout ({timeout:?}) waiting for {what}"));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}

fn node_config(spec: &RunSpec, urdf: &Path, config: &Path, diagnostics_rate: f64) -> NodeConfig {
    NodeConfig {
        node_name: "link_distance_monitor".into(),
        namespace: "/".into(),
        domain_id: spec.domain,
        discovery: DiscoveryScope::Localhost,
        service_mapping: ServiceMapping::Enhanced,
        topics: Topics {
            tf: TF.into(),
            tf_static: TF_STATIC.into(),
            joint_states: "/joint_states".into(),
            robot_description: "/robot_description".into(),
            clock: "/clock".into(),
            distances: DISTANCES.into(),
            markers: "/link_distance_monitor/markers".into(),
            diagnostics: "/diagnostics".into(),
            query_service: "/link_distance_monitor/query_distances".into(),
        },
        urdf_file: Some(urdf.to_path_buf()),
        config_file: config.to_path_buf(),
        params: NodeParams {
            publish_markers: spec.markers,
            marker_hulls: true,
            warn_distance: 0.05,
            diagnostics_rate,
            ..NodeParams::default()
        },
        log_level: LogLevel::Info,
        declared_parameters: Vec::new(),
        print_status: false,
    }
}

/// The /tf publisher: one message per tick at `period_ns` (changeable while running), stamped
/// with the send time; returns (stamp, instant just before publish) of every message.
fn publisher_thread(
    robot: Arc<Robot>,
    tf_pub: Publisher<TFMessage>,
    period_ns: Arc<AtomicU64>,
    sent: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
) -> std::thread::JoinHandle<Result<Vec<(i64, Instant)>, String>> {
    std::thread::Builder::new()
        .name("bench-pub".into())
        .spawn(move || {
            let mut log = Vec::with_capacity(1 << 16);
            let t0 = wall_ns();
            let mut last_stamp = 0i64;
            let mut cur = 0u64;
            let mut base = Instant::now();
            let mut k = 0u32;
            let mut publish_errors = 0u64;
            while !stop.load(Ordering::Relaxed) {
                let p = period_ns.load(Ordering::Relaxed);
                if p != cur {
                    cur = p;
                    base = Instant::now();
                    k = 0;
                }
                let period = Duration::from_nanos(cur);
                let deadline = base + period * k;
                let now = Instant::now();
                if now < deadline {
                    std::thread::sleep(deadline - now);
                } else if now - deadline > period {
                    // Late by more than a tick: skip the missed ticks (a timer would), no burst.
                    base = now;
                    k = 0;
                }
                k += 1;
                let stamp = wall_ns().max(last_stamp + 1);
                last_stamp = stamp;
                let q = robot.q((stamp - t0) as f64 * 1e-9);
                let msg = robot.transforms(&robot.movable, &q, Time::from_nanos(stamp))?;
                let before = Instant::now();
                match tf_pub.publish(msg) {
                    Ok(()) => {
                        log.push((stamp, before));
                        sent.fetch_add(1, Ordering::Relaxed);
                    }
                    Err(e) => {
                        publish_errors += 1;
                        if publish_errors == 1 || publish_errors % 1000 == 0 {
                            eprintln!("node_latency: publishing /tf failed ({publish_errors} so far): {e:?}");
                        }
                    }
                }
            }
            Ok(log)
        })
        .expect("spawn the /tf publisher thread")
}

/// The distances receiver: records every message with its arrival time until `stop` fires.
fn receiver_thread(
    sub: Subscription<PairDistanceArray>,
    received: Arc<AtomicU64>,
    stop: tokio::sync::oneshot::Receiver<()>,
) -> std::thread::JoinHandle<Result<Vec<Reply>, String>> {
    std::thread::Builder::new()
        .name("bench-rx".into())
        .spawn(move || {
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .map_err(|e| format!("receiver runtime: {e}"))?;
            rt.block_on(async move {
                let mut replies = Vec::with_capacity(1 << 16);
                let stream = sub.async_stream();
                pin_mut!(stream);
                tokio::pin!(stop);
                loop {
                    tokio::select! {
                        biased;
                        m = stream.next() => {
                            let at = Instant::now();
                            match m {
                                Some(Ok((msg, _))) => {
                                    received.fetch_add(1, Ordering::Relaxed);
                                    replies.push(Reply {
                                        stamp: msg.header.stamp.as_nanos(),
                                        at,
                                        compute_s: msg.compute_time,
                                        computed: msg.pairs.iter().filter(|p| p.has_distance()).count(),
                                        pairs: msg.pairs.len(),
                                    });
                                }
                                Some(Err(e)) => eprintln!("node_latency: undecodable message on {DISTANCES}: {e:?}"),
                                None => return Err(format!("the {DISTANCES} stream ended")),
                            }
                        }
                        _ = &mut stop => break,
                    }
                }
                Ok(replies)
            })
        })
        .expect("spawn the distances receiver thread")
}

/// Waits for a thread's result on `rx`, bounded.
fn join_bounded<T>(rx: &mpsc::Receiver<T>, what: &str) -> Result<T, String> {
    rx.recv_timeout(STOP_TIMEOUT).map_err(|_| format!("timeout ({STOP_TIMEOUT:?}) waiting for {what}"))
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_default()
}

fn run_one(
    spec: &RunSpec,
    args: &Args,
    robot: &Arc<Robot>,
    urdf: &Path,
    config: &Path,
    tick: f64,
) -> Result<RunResult, String> {
    println!(
        "== {}: {:.0} Hz /tf, markers {}, warm-up {:.1} s, measured {:.1} s, domain {}",
        spec.label,
        spec.rate,
        if spec.markers { "on" } else { "off" },
        spec.warmup.as_secs_f64(),
        spec.measure.as_secs_f64(),
        spec.domain
    );
    let load_before = loadavg();
    // The harness participant: /tf and /tf_static publishers, distances subscription.
    let ctx = make_context(spec.domain, DiscoveryScope::Localhost).map_err(|e| e.to_string())?;
    let mut bench = ctx
        .new_node(
            NodeName::new("/", "node_latency_bench").map_err(|e| format!("{e:?}"))?,
            NodeOptions::new().enable_rosout(false).start_parameter_services(false),
        )
        .map_err(|e| format!("cannot create the harness node: {e:?}"))?;
    let tf_topic = bench
        .create_topic(&topic_name(TF)?, type_name::<TFMessage>(), &qos(true, false, 100))
        .map_err(|e| format!("topic {TF}: {e}"))?;
    let tf_static_topic = bench
        .create_topic(&topic_name(TF_STATIC)?, type_name::<TFMessage>(), &qos(true, true, 1))
        .map_err(|e| format!("topic {TF_STATIC}: {e}"))?;
    let dist_topic = bench
        .create_topic(&topic_name(DISTANCES)?, type_name::<PairDistanceArray>(), &qos(true, false, 1000))
        .map_err(|e| format!("topic {DISTANCES}: {e}"))?;
    let tf_pub = bench.create_publisher::<TFMessage>(&tf_topic, None).map_err(|e| format!("publisher {TF}: {e}"))?;
    let tf_static_pub = bench
        .create_publisher::<TFMessage>(&tf_static_topic, None)
        .map_err(|e| format!("publisher {TF_STATIC}: {e}"))?;
    let dist_sub = bench
        .create_subscription::<PairDistanceArray>(&dist_topic, None)
        .map_err(|e| format!("subscription {DISTANCES}: {e}"))?;
    let spinner = bench.spinner().map_err(|e| format!("harness spinner: {e}"))?;
    let (spin_done_tx, spin_done) = mpsc::channel();
    std::thread::Builder::new()
        .name("bench-spin".into())
        .spawn(move || {
            let _ = futures::executor::block_on(spinner.spin());
            let _ = spin_done_tx.send(());
        })
        .map_err(|e| format!("spawn the harness spinner: {e}"))?;

    // Threads that exist before the node starts belong to the harness.
    let harness_tids: HashSet<u32> = thread_times().into_keys().collect();

    // The node, on its own multi-threaded tokio runtime (its main future on "ldm-node-main").
    let cfg = node_config(spec, urdf, config, args.diagnostics_rate);
    let (shutdown_tx, shutdown_rx) = tokio::sync::oneshot::channel::<()>();
    let (node_done_tx, node_done) = mpsc::channel();
    std::thread::Builder::new()
        .name("ldm-node-main".into())
        .spawn(move || {
            let r = tokio::runtime::Builder::new_multi_thread()
                .thread_name("ldm-node-rt")
                .enable_all()
                .build()
                .map_err(|e| format!("node runtime: {e}"))
                .and_then(|rt| {
                    rt.block_on(run_node(cfg, async {
                        let _ = shutdown_rx.await;
                    }))
                    .map_err(|e| format!("the node failed: {e}"))
                });
            let _ = node_done_tx.send(r);
        })
        .map_err(|e| format!("spawn the node thread: {e}"))?;

    let node_failed = |node_done: &mpsc::Receiver<Result<NodeSummary, String>>| -> Option<String> {
        match node_done.try_recv() {
            Ok(Err(e)) => Some(e),
            Ok(Ok(_)) => Some("the node stopped before the run".into()),
            Err(_) => None,
        }
    };
    let matched = wait_until(
        MATCH_TIMEOUT,
        &format!("the node's subscriptions to {TF} and {TF_STATIC} and its {DISTANCES} publisher to match the harness"),
        || {
            tf_pub.get_subscription_count(&bench) >= 1
                && tf_static_pub.get_subscription_count(&bench) >= 1
                && dist_sub.get_publisher_count(&bench) >= 1
        },
    );
    if let Err(e) = matched {
        let _ = shutdown_tx.send(());
        return Err(node_failed(&node_done).unwrap_or(e));
    }

    let received = Arc::new(AtomicU64::new(0));
    let (rx_stop_tx, rx_stop) = tokio::sync::oneshot::channel();
    let rx = receiver_thread(dist_sub, received.clone(), rx_stop);

    // /tf_static once (fixed joints; transient local), then /tf.
    let static_msg = robot.transforms(&robot.fixed, &robot.q(0.0), Time::from_nanos(wall_ns()))?;
    tf_static_pub.publish(static_msg).map_err(|e| format!("publishing {TF_STATIC}: {e:?}"))?;

    let sent = Arc::new(AtomicU64::new(0));
    let stop = Arc::new(AtomicBool::new(false));
    let period_ns = Arc::new(AtomicU64::new((1e9 / args.rate) as u64));
    let publisher = publisher_thread(robot.clone(), tf_pub, period_ns.clone(), sent.clone(), stop.clone());

    // Priming at the base rate until the node answers.
    let primed = wait_until(
        FIRST_REPLY_TIMEOUT,
        &format!("the first PairDistanceArray on {DISTANCES} after {TF} started"),
        || received.load(Ordering::Relaxed) > 0,
    );
    if let Err(e) = primed {
        stop.store(true, Ordering::Relaxed);
        let _ = publisher.join();
        let _ = rx_stop_tx.send(());
        let _ = shutdown_tx.send(());
        return Err(node_failed(&node_done).unwrap_or(e));
    }
    period_ns.store((1e9 / spec.rate) as u64, Ordering::Relaxed);
    let run_start = Instant::now();
    let win_start = run_start + spec.warmup;
    let win_end = win_start + spec.measure;
    let total = (spec.warmup + spec.measure).as_secs_f64();

    let mut cpu_before: Option<(HashMap<u32, (String, u64)>, u64, Instant)> = None;
    let mut machine_before = None;
    if spec.warmup.is_zero() {
        cpu_before = Some((thread_times(), process_ticks().unwrap_or(0), Instant::now()));
        machine_before = machine_ticks();
    }
    let mut next_progress = run_start + Duration::from_secs(1);
    let (mut last_sent, mut last_recv) = (sent.load(Ordering::Relaxed), received.load(Ordering::Relaxed));
    loop {
        let now = Instant::now();
        if cpu_before.is_none() && now >= win_start {
            cpu_before = Some((thread_times(), process_ticks().unwrap_or(0), now));
            machine_before = machine_ticks();
        }
        if now >= win_end {
            break;
        }
        if now >= next_progress {
            let (s, r) = (sent.load(Ordering::Relaxed), received.load(Ordering::Relaxed));
            let el = (now - run_start).as_secs_f64();
            println!(
                "  {}: {:5.1}/{:.1} s{}: sent {s} (+{}), distances received {r} (+{})",
                spec.label,
                el,
                total,
                if now < win_start { " (warm-up)" } else { "" },
                s - last_sent,
                r - last_recv
            );
            (last_sent, last_recv) = (s, r);
            next_progress += Duration::from_secs(1);
        }
        if let Some(e) = node_failed(&node_done) {
            stop.store(true, Ordering::Relaxed);
            let _ = publisher.join();
            let _ = rx_stop_tx.send(());
            return Err(e);
        }
        let wake = [win_end, next_progress, if cpu_before.is_none() { win_start } else { win_end }]
            .into_iter()
            .min()
            .unwrap_or(win_end);
        std::thread::sleep(wake.saturating_duration_since(Instant::now()).min(Duration::from_millis(100)));
    }
    let cpu_after = (thread_times(), process_ticks().unwrap_or(0), Instant::now());
    let machine_after = machine_ticks();
    let (machine_busy_pct, machine_steal_pct) = match (machine_before, machine_after) {
        (Some((b0, t0, s0)), Some((b1, t1, s1))) if t1 > t0 => {
            let dt = (t1 - t0) as f64;
            (100.0 * (b1 - b0) as f64 / dt, 100.0 * (s1 - s0) as f64 / dt)
        }
        _ => (f64::NAN, f64::NAN),
    };
    stop.store(true, Ordering::Relaxed);
    let sent_log = publisher.join().map_err(|_| "the /tf publisher thread panicked".to_string())??;

    // Let the last answers arrive: until nothing came for DRAIN_QUIET (bounded).
    let drain_deadline = Instant::now() + DRAIN_TIMEOUT;
    let mut last = received.load(Ordering::Relaxed);
    let mut quiet_since = Instant::now();
    while Instant::now() < drain_deadline {
        std::thread::sleep(Duration::from_millis(20));
        let r = received.load(Ordering::Relaxed);
        if r != last {
            last = r;
            quiet_since = Instant::now();
        } else if quiet_since.elapsed() >= DRAIN_QUIET {
            break;
        }
    }
    let _ = rx_stop_tx.send(());
    let replies = rx.join().map_err(|_| "the distances receiver thread panicked".to_string())??;
    let _ = shutdown_tx.send(());
    let node = join_bounded(&node_done, "the node to stop after shutdown")??;
    bench.stop_spinner();
    if join_bounded(&spin_done, "the harness spinner to stop").is_err() {
        eprintln!("node_latency: the harness spinner did not stop within {STOP_TIMEOUT:?}; going on");
    }
    let load_after = loadavg();

    // Match by stamp.
    let (cb, pb, t_cpu0) = cpu_before.ok_or("the measurement window never started")?;
    let (ca, pa, t_cpu1) = cpu_after;
    let window_wall = (t_cpu1 - t_cpu0).as_secs_f64();
    let mut cpu = classify_cpu(&cb, &ca, &harness_tids, tick);
    cpu.process = pa.saturating_sub(pb) as f64 / tick;

    let sent_stamps: HashMap<i64, Instant> = sent_log.iter().copied().collect();
    let mut first_reply: HashMap<i64, &Reply> = HashMap::with_capacity(replies.len());
    let mut unmatched = 0u64;
    for r in &replies {
        if !sent_stamps.contains_key(&r.stamp) || first_reply.contains_key(&r.stamp) {
            unmatched += 1;
        } else {
            first_reply.insert(r.stamp, r);
        }
    }
    let (mut e2e, mut comp, mut e2e_c) = (Vec::new(), Vec::new(), Vec::<f64>::new());
    let mut sent_window = 0u64;
    let mut unanswered = 0u64;
    let (mut pairs_per_msg, mut min_computed) = (0usize, usize::MAX);
    let mut samples = Vec::new();
    for (stamp, at) in &sent_log {
        if *at < t_cpu0 || *at >= t_cpu1 {
            continue;
        }
        sent_window += 1;
        match first_reply.get(stamp) {
            Some(r) => {
                let us = (r.at - *at).as_secs_f64() * 1e6;
                e2e.push(us);
                comp.push(r.compute_s * 1e6);
                e2e_c.push(us - r.compute_s * 1e6);
                samples.push(((*at - run_start).as_secs_f64(), Some((us, r.compute_s * 1e6))));
                pairs_per_msg = pairs_per_msg.max(r.pairs);
                min_computed = min_computed.min(r.computed);
            }
            None => {
                unanswered += 1;
                samples.push(((*at - run_start).as_secs_f64(), None));
            }
        }
    }
    if e2e.is_empty() {
        return Err(format!("{}: no /tf message of the measured window got its distances back", spec.label));
    }
    Ok(RunResult {
        spec: spec.clone(),
        sent_total: sent_log.len() as u64,
        sent_window,
        window_wall_s: window_wall,
        received_total: replies.len() as u64,
        over_1ms: e2e.iter().filter(|&&v| v > 1000.0).count() as u64,
        e2e_us: quantiles(e2e),
        compute_us: quantiles(comp),
        e2e_minus_compute_us: quantiles(e2e_c),
        unanswered_window: unanswered,
        unmatched_replies: unmatched,
        pairs_per_msg,
        min_computed,
        node,
        cpu,
        machine_busy_pct,
        machine_steal_pct,
        samples,
        load_before,
        load_after,
    })
}

// ------------------------------------------------------------------ the report

fn machine() -> (String, usize, String) {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = cpuinfo
        .lines()
        .find_map(|l| l.strip_prefix("model name").and_then(|r| r.split_once(':')).map(|(_, v)| v.trim().to_string()))
        .unwrap_or_else(|| "unknown".into());
    let cores = cpuinfo.lines().filter(|l| l.starts_with("processor")).count();
    let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease")
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "unknown".into());
    (model, cores, kernel)
}

fn utc_now() -> String {
    let secs = SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_secs() as i64).unwrap_or(0);
    let (days, rem) = (secs.div_euclid(86400), secs.rem_euclid(86400));
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719468;
    let era = z.div_euclid(146097);
    let doe = z - era * 146097;
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + if m <= 2 { 1 } else { 0 };
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC", rem / 3600, rem / 60 % 60, rem % 60)
}

fn fmt_us(v: f64) -> String {
    if !v.is_finite() {
        "–".into()
    } else if v >= 100.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.1}")
    }
}

fn q_row(name: &str, q: &Quantiles) -> String {
    format!(
        "| {name} | {} | {} | {} | {} | {} | {} |",
        q.n,
        fmt_us(q.p50),
        fmt_us(q.p90),
        fmt_us(q.p99),
        fmt_us(q.p999),
        fmt_us(q.max)
    )
}

fn node_row(l: &link_distance_monitor::ros::latency::LatencyStats) -> String {
    let us = |q: f64| l.quantile(q).as_secs_f64() * 1e6;
    format!(
        "| node-internal (receipt → distances published)¹ | {} | {} | {} | {} | {} | {} |",
        l.count(),
        fmt_us(us(0.5)),
        fmt_us(us(0.9)),
        fmt_us(us(0.99)),
        fmt_us(us(0.999)),
        fmt_us(us(1.0))
    )
}

fn run_section(r: &RunResult) -> String {
    let s = &r.spec;
    let mut o = String::new();
    let answered = r.sent_window - r.unanswered_window;
    o += &format!(
        "### {} — {:.0} Hz /tf, markers {}, {} s measured{}\n\n",
        s.label,
        s.rate,
        if s.markers { "on" } else { "off" },
        fmt_secs(s.measure.as_secs_f64()),
        if s.warmup.is_zero() {
            " from the first overload message (no warm-up)".to_string()
        } else {
            format!(" after {} s warm-up", fmt_secs(s.warmup.as_secs_f64()))
        }
    );
    o += "| latency (µs) | samples | p50 | p90 | p99 | p99.9 | max |\n|---|---:|---:|---:|---:|---:|---:|\n";
    o += &q_row("end-to-end (before /tf publish → distances received)", &r.e2e_us);
    o += "\n";
    o += &node_row(&r.node.latency);
    o += "\n";
    o += &q_row("compute (`compute_time` of the message)", &r.compute_us);
    o += "\n";
    o += &q_row("end-to-end − compute, per message", &r.e2e_minus_compute_us);
    o += "\n\n";
    let rate_sent = r.sent_window as f64 / r.window_wall_s;
    o += "| counts | |\n|---|---:|\n";
    o += &format!("| /tf sent in the window (achieved rate) | {} ({:.0} Hz) |\n", r.sent_window, rate_sent);
    o += &format!(
        "| … whose distances came back (by stamp) | {} ({:.2} %) |\n",
        answered,
        100.0 * answered as f64 / r.sent_window.max(1) as f64
    );
    o += &format!(
        "| … lost or coalesced | {} ({:.2} %) |\n",
        r.unanswered_window,
        100.0 * r.unanswered_window as f64 / r.sent_window.max(1) as f64
    );
    o += &format!(
        "| whole run: /tf sent / received by the node / distances published by the node / received by the harness | {} / {} / {} / {} |\n",
        r.sent_total, r.node.tf_messages, r.node.published, r.received_total
    );
    o += &format!(
        "| distances messages not matching a sent stamp (static-TF, watchdog or repeats) | {} |\n",
        r.unmatched_replies
    );
    o += &format!("| pairs per message (fewest with a distance) | {} ({}) |\n", r.pairs_per_msg, r.min_computed);
    o += &format!(
        "| rejected transforms / undecodable messages (node) | {} / {} |\n\n",
        r.node.rejected_transforms, r.node.undecodable_messages
    );
    let c = &r.cpu;
    let pct = |x: f64| 100.0 * x / r.window_wall_s;
    let per = |x: f64| if answered > 0 { x / answered as f64 * 1e6 } else { f64::NAN };
    o += "| CPU over the window | % of one core | µs CPU per answered update |\n|---|---:|---:|\n";
    o += &format!("| whole process (/proc/self/stat) | {:.1} | {} |\n", pct(c.process), fmt_us(per(c.process)));
    o += &format!(
        "| node: runtime threads (node task, its spinner) | {:.1} | {} |\n",
        pct(c.node_runtime),
        fmt_us(per(c.node_runtime))
    );
    o += &format!("| node: its DDS participant's threads | {:.1} | {} |\n", pct(c.node_dds), fmt_us(per(c.node_dds)));
    o += &format!("| node total | {:.1} | {} |\n", pct(c.node), fmt_us(per(c.node)));
    o += &format!(
        "| harness (publisher, receiver, its DDS participant) | {:.1} | {} |\n\n",
        pct(c.harness),
        fmt_us(per(c.harness))
    );
    o += &format!(
        "Machine over the window (all processes, /proc/stat): {:.1} % of all {} cores busy, of which this process {:.1} %; steal {:.1} %. Load average (1/5/15 min) before / after the run: {} / {}.\n\n",
        r.machine_busy_pct,
        machine().1,
        100.0 * c.process / r.window_wall_s / machine().1.max(1) as f64,
        r.machine_steal_pct,
        r.load_before,
        r.load_after
    );
    o
}

fn fmt_secs(v: f64) -> String {
    if v.fract() == 0.0 {
        format!("{v:.0}")
    } else {
        format!("{v}")
    }
}

fn report(args: &Args, runs: &[RunResult], config: &Path, tick: f64) -> String {
    let (model, cores, kernel) = machine();
    let cmdline: Vec<String> = std::env::args().skip(1).collect();
    let mut o = String::new();
    o += "# Node latency: /tf in, distances out\n\n";
    o += "Generated by `examples/node_latency.rs`; every figure below is measured by that run. Regenerate with\n\n";
    o += &format!(
        "```\ncargo run --release --example node_latency{}\n```\n\n",
        if cmdline.is_empty() { String::new() } else { format!(" -- {}", cmdline.join(" ")) }
    );
    o += &format!("- Date: {}\n", utc_now());
    o +=
        &format!("- Machine: {model}, {cores} cores (shared with other work: see the load averages), Linux {kernel}\n");
    o += &format!(
        "- Scene: `{}` (demo arm, {} monitored pairs), rustc/profile: release\n",
        config.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default(),
        runs.first().map_or(0, |r| r.pairs_per_msg)
    );
    o += &format!(
        "- Setup: one process, in a private network namespace (only `lo`), loopback-only RustDDS participants (ros2-client 0.12 / RustDDS 0.15): \
         the node (`run_node` on a multi-threaded tokio runtime, `publish_rate: 0` = publish on every complete update, diagnostics {} Hz, \
         QoS as the node sets them: `/tf` reliable keep-last 100) and a harness participant that sends `/tf_static` once (fixed joints) and \
         `/tf` as robot_state_publisher does (one `TFMessage` per tick, one transform per movable joint, parent → child, from a smooth \
         joint trajectory through `Kinematics`, stamped with the send time), and receives the distances (reliable keep-last 1000).\n",
        args.diagnostics_rate
    );
    o += "- End-to-end latency: from just before `publish()` of a `/tf` message to the receipt of the `PairDistanceArray` whose `header.stamp` equals that message's stamp, for the messages sent in the measured window (warm-up excluded).\n";
    o += &format!("- CPU: utime + stime deltas over the window from `/proc/self/stat` and `/proc/self/task/*/stat` (clock tick {:.0} Hz, so ±{:.0} ms per thread); \"node\" threads are its tokio runtime threads and the DDS threads that appeared when it started.\n\n", tick, 1000.0 / tick);

    // Verdict.
    o += "## Result\n\n";
    let main_runs: Vec<&RunResult> = runs.iter().filter(|r| r.spec.group != "overload").collect();
    for group in ["markers on", "markers off"] {
        let g: Vec<&&RunResult> = main_runs.iter().filter(|r| r.spec.group == group).collect();
        if g.len() < 2 {
            continue;
        }
        let met = g.iter().filter(|r| r.e2e_us.p99 < 1000.0).count();
        let p99s: Vec<String> = g.iter().map(|r| fmt_us(r.e2e_us.p99)).collect();
        o += &format!(
            "- **{group}, {} runs**: end-to-end p99 per run {} µs — p99 < 1 ms met in **{met} of {}** runs.\n",
            g.len(),
            p99s.join(", "),
            g.len()
        );
    }
    for r in &main_runs {
        let met = r.e2e_us.p99 < 1000.0;
        o += &format!(
            "- **{}**: end-to-end p99 = {} µs (p50 {} µs) — the target p99 < 1 ms is **{}**; node-internal p99 = {} µs; {:.2} % of the updates lost or coalesced; node CPU {:.1} % of one core ({} µs per update).\n",
            r.spec.label,
            fmt_us(r.e2e_us.p99),
            fmt_us(r.e2e_us.p50),
            if met { "met" } else { "not met" },
            fmt_us(r.node.latency.quantile(0.99).as_secs_f64() * 1e6),
            100.0 * r.unanswered_window as f64 / r.sent_window.max(1) as f64,
            100.0 * r.cpu.node / r.window_wall_s,
            fmt_us(r.cpu.node / (r.sent_window - r.unanswered_window).max(1) as f64 * 1e6),
        );
    }
    if let Some(r) = main_runs.first() {
        let c = r.compute_us.p50;
        let n = r.node.latency.quantile(0.5).as_secs_f64() * 1e6;
        let e = r.e2e_us.p50;
        let dominant = if c >= (e - c) {
            "the distance computation dominates the median"
        } else {
            "the distance computation is the smaller part of the median: DDS delivery and the node's message handling dominate"
        };
        o += &format!(
            "- What dominates ({}; medians): compute {} µs of the {} µs end-to-end; the rest of the node's own path (TF update, message building, serialisation, `publish`) {} µs; DDS delivery both ways (e2e − node-internal, including deserialisation and thread wake-ups) {} µs. So {}. The tail (p99 and above) comes from scheduling: the cores are shared by the node, the harness, both participants' DDS threads and the other work on the machine (load averages below).\n",
            r.spec.label,
            fmt_us(c),
            fmt_us(e),
            fmt_us(n - c),
            fmt_us(e - n),
            dominant
        );
    }
    {
        let range = |v: Vec<f64>| -> String {
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if v.is_empty() {
                "–".into()
            } else {
                format!("{lo:.0}–{hi:.0} %")
            }
        };
        let (ok, bad): (Vec<&&RunResult>, Vec<&&RunResult>) = main_runs.iter().partition(|r| r.e2e_us.p99 < 1000.0);
        if !ok.is_empty() && !bad.is_empty() {
            o += &format!(
                "- Tail against machine load: the {} main runs with p99 < 1 ms ran while the machine (all processes) was {} busy; the {} with p99 ≥ 1 ms while it was {} busy (this benchmark process itself: {}).\n",
                ok.len(),
                range(ok.iter().map(|r| r.machine_busy_pct).collect()),
                bad.len(),
                range(bad.iter().map(|r| r.machine_busy_pct).collect()),
                range(main_runs.iter().map(|r| 100.0 * r.cpu.process / r.window_wall_s / machine().1.max(1) as f64).collect()),
            );
        }
    }
    for r in runs.iter().filter(|r| r.spec.group == "overload") {
        let answered = r.sent_window - r.unanswered_window;
        o += &format!(
            "- **{}** ({:.0} Hz offered for {} s, {:.0} Hz achieved): no crash; {:.1} % of the /tf messages got their distances ({:.0} updates/s published), over the whole run {} were sent, {} taken by the node ({} never reached it: overwritten in the keep-last queues), {} published (the node takes every waiting /tf message and evaluates once: the rest are coalesced, not lost); end-to-end p50 {} µs, p99 {} µs; node-internal p50 {} µs.\n",
            r.spec.label,
            r.spec.rate,
            fmt_secs(r.spec.measure.as_secs_f64()),
            r.sent_window as f64 / r.window_wall_s,
            100.0 * answered as f64 / r.sent_window.max(1) as f64,
            answered as f64 / r.window_wall_s,
            r.sent_total,
            r.node.tf_messages,
            r.sent_total.saturating_sub(r.node.tf_messages),
            r.node.published,
            fmt_us(r.e2e_us.p50),
            fmt_us(r.e2e_us.p99),
            fmt_us(r.node.latency.quantile(0.5).as_secs_f64() * 1e6),
        );
    }
    o += "\n¹ Node-internal figures come from `NodeSummary.latency`, which records every published update of the run (priming and warm-up included; it cannot be split) from the DDS reception stamp of the `/tf` sample (or, when the middleware gives none, the instant the node's stream yielded it) to just after the distances `publish()` returned (before the markers are built and published).\n\n";
    o += "## Summary of the runs (in the order run)\n\n";
    o += "| run | /tf Hz | e2e p50 µs | e2e p99 µs | e2e p99.9 µs | e2e max µs | e2e > 1 ms | node-internal p99 µs | compute p50 µs | answered | node CPU % of a core | machine busy % (this process %) | load avg before |\n";
    o += "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n";
    for r in runs {
        let answered = r.sent_window - r.unanswered_window;
        o += &format!(
            "| {} | {:.0} | {} | {} | {} | {} | {:.2} % | {} | {} | {:.2} % | {:.1} | {:.0} ({:.0}) | {} |\n",
            r.spec.label,
            r.sent_window as f64 / r.window_wall_s,
            fmt_us(r.e2e_us.p50),
            fmt_us(r.e2e_us.p99),
            fmt_us(r.e2e_us.p999),
            fmt_us(r.e2e_us.max),
            100.0 * r.over_1ms as f64 / answered.max(1) as f64,
            fmt_us(r.node.latency.quantile(0.99).as_secs_f64() * 1e6),
            fmt_us(r.compute_us.p50),
            100.0 * answered as f64 / r.sent_window.max(1) as f64,
            100.0 * r.cpu.node / r.window_wall_s,
            r.machine_busy_pct,
            100.0 * r.cpu.process / r.window_wall_s / machine().1.max(1) as f64,
            r.load_before
        );
    }
    o += "\n## Runs\n\n";
    for r in runs {
        o += &run_section(r);
    }
    o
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
