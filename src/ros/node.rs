//! The ROS 2 node: `/tf`, `/tf_static` (or `/joint_states`) and the URDF in; distances, markers
//! and diagnostics out; the `query_distances` service; logging to the console and `/rosout`.
//!
//! All distance logic lives in [`crate::pipeline`]; this module only moves messages between
//! DDS and the [`Monitor`], keeps the clock, and decides when to publish.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use futures::{pin_mut, FutureExt, StreamExt};
use ros2_client::log::LogLevel;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::rosout::RosoutRaw;
use ros2_client::{
    Message, MessageTypeName, Name, Node, NodeName, NodeOptions, ParameterValue, QosProfile, ServiceMapping,
    ServiceTypeName,
};

use super::params::NodeParams;
use crate::msgs::{
    DiagnosticArray, JointState, MarkerArray, PairDistanceArray, QueryDistancesRequest, QueryDistancesResponse,
    RosMessage, StringMsg, TFMessage, Time,
};
use crate::pipeline::diagnostics::{diagnostics, NodeFigures};
use crate::pipeline::markers::{hull_markers, witness_markers};
use crate::pipeline::{query, EvalTime, Monitor, MonitorSettings, PairOutcome, PoseInput, Snapshot};
use crate::scene::Scene;

use super::dds::{make_context, DiscoveryScope};
use super::latency::LatencyStats;

macro_rules! impl_message {
    ($($t:ty),*) => { $(impl Message for $t {})* };
}
impl_message!(TFMessage, JointState, StringMsg, PairDistanceArray, MarkerArray, DiagnosticArray, QueryDistancesRequest, QueryDistancesResponse);

/// `rosgraph_msgs/msg/Clock` (`/clock`, read when `use_sim_time` is true).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Clock {
    pub clock: Time,
}
impl Message for Clock {}

/// Fully qualified names of everything the node reads and writes (remaps applied).
#[derive(Clone, Debug, PartialEq)]
pub struct Topics {
    pub tf: String,
    pub tf_static: String,
    pub joint_states: String,
    pub robot_description: String,
    pub clock: String,
    pub distances: String,
    pub markers: String,
    pub diagnostics: String,
    pub query_service: String,
}

impl Topics {
    /// The names of a node called `node_name` in the root namespace with no remaps.
    pub fn defaults(node_name: &str) -> Topics {
        Topics {
            tf: "/tf".into(),
            tf_static: "/tf_static".into(),
            joint_states: "/joint_states".into(),
            robot_description: "/robot_description".into(),
            clock: "/clock".into(),
            distances: format!("/{node_name}/distances"),
            markers: format!("/{node_name}/markers"),
            diagnostics: "/diagnostics".into(),
            query_service: format!("/{node_name}/query_distances"),
        }
    }
}

/// Everything the node needs to run, resolved from the command line, parameters and environment.
#[derive(Clone, Debug)]
pub struct NodeConfig {
    pub node_name: String,
    /// Absolute namespace (`/` or `/a/b`).
    pub namespace: String,
    pub domain_id: u16,
    pub discovery: DiscoveryScope,
    pub service_mapping: ServiceMapping,
    pub topics: Topics,
    /// The URDF file; `None`: wait for `topics.robot_description`.
    pub urdf_file: Option<PathBuf>,
    pub config_file: PathBuf,
    /// The parameter values (validated); `urdf_file` and `config_file` above are the paths
    /// resolved from them.
    pub params: NodeParams,
    /// Console threshold (`/rosout` gets the same).
    pub log_level: LogLevel,
    /// Parameters to declare (so `ros2 param list/get` see them), with their values.
    pub declared_parameters: Vec<(String, ParameterValue)>,
    /// Print a one-line summary each second on stdout (the demo reads the topic instead).
    pub print_status: bool,
}

/// Why the node could not start.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error(transparent)]
    Dds(#[from] super::dds::DdsError),
    #[error("cannot create {what} {name:?}: {message}")]
    Create { what: &'static str, name: String, message: String },
    #[error("cannot load the robot: {0}")]
    Scene(#[from] crate::scene::SceneError),
}

fn create_err<'a>(what: &'static str, name: &'a str) -> impl FnOnce(String) -> NodeError + 'a {
    move |message| NodeError::Create { what, name: name.to_string(), message }
}

/// What the node did, returned when it stops.
#[derive(Clone, Debug, Default)]
pub struct NodeSummary {
    pub tf_messages: u64,
    pub published: u64,
    pub rejected_transforms: u64,
    /// `/joint_states` messages refused whole (lengths, a position out of range, no stamp).
    pub rejected_joint_states: u64,
    /// Joint names in `/joint_states` messages that are not independent joints of the robot.
    pub ignored_joint_names: u64,
    pub undecodable_messages: u64,
    pub requests: u64,
    pub latency: LatencyStats,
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

fn name(full: &str) -> Result<Name, NodeError> {
    Name::parse(full).map_err(|e| NodeError::Create { what: "topic name", name: full.into(), message: format!("{e:?}") })
}

/// Console + `/rosout` logger with per-key throttling (a 10 kHz stream of bad transforms gives
/// one line per interval, with the count).
pub struct Logger {
    name: String,
    level: LogLevel,
    throttled: HashMap<String, (Instant, u64)>,
}

impl Logger {
    pub const THROTTLE: Duration = Duration::from_secs(5);

    pub fn new(name: &str, level: LogLevel) -> Self {
        Logger { name: name.to_string(), level, throttled: HashMap::new() }
    }

    pub fn log(&self, node: Option<&Node>, level: LogLevel, msg: &str) {
        if (level as u8) < (self.level as u8) {
            return;
        }
        let tag = match level {
            LogLevel::Debug => "DEBUG",
            LogLevel::Info => "INFO",
            LogLevel::Warn => "WARN",
            LogLevel::Error => "ERROR",
            LogLevel::Fatal => "FATAL",
        };
        let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
        eprintln!("[{tag}] [{}.{:09}] [{}]: {msg}", now.as_secs(), now.subsec_nanos(), self.name);
        if let Some(node) = node {
            node.rosout_raw(ros2_client::builtin_interfaces::Time::now(), level, &self.name, msg, file!(), "node", line!());
        }
    }

    /// Logs `msg` under `key` at most once per [`Self::THROTTLE`], with the count of the
    /// suppressed repeats.
    pub fn log_throttled(&mut self, node: Option<&Node>, level: LogLevel, key: &str, msg: &str) {
        let now = Instant::now();
        let entry = self.throttled.entry(key.to_string()).or_insert((now - Self::THROTTLE * 2, 0));
        if now.duration_since(entry.0) >= Self::THROTTLE {
            let suppressed = entry.1;
            *entry = (now, 0);
            let text = if suppressed > 0 { format!("{msg} ({suppressed} more like this since the last report)") } else { msg.to_string() };
            self.log(node, level, &text);
        } else {
            entry.1 += 1;
        }
    }
}

/// Warns (throttled) when `snap` has a pose stamped more than max_future_stamp ahead of the
/// node's clock. Its pairs say stale, but the cause is outside them: the clocks of this machine
/// and the pose publisher disagree, `use_sim_time` differs between the two, or a transform is
/// post-dated by more than max_future_stamp.
fn warn_future_stamps(log: &mut Logger, node: &Node, snap: &Snapshot) {
    let future = snap.pairs.iter().find(|r| matches!(r.outcome, PairOutcome::PoseStale { age, .. } if age < 0.0));
    if let Some(reason) = future.and_then(|r| r.outcome.reason()) {
        let msg = format!(
            "{reason}; check that this machine and the pose publisher agree on the time (clock sync, use_sim_time), \
             or raise max_future_stamp if the transform is post-dated on purpose"
        );
        log.log_throttled(Some(node), LogLevel::Warn, "future-stamp", &msg);
    }
}

/// The values that can change while the node runs (`ros2 param set`), as the main loop sees
/// them.
struct Live {
    params: NodeParams,
}

/// What a parameter change needs besides the new value.
enum Retime {
    Publish,
    Watchdog,
    Diagnostics,
    Hulls,
}

fn period(rate_hz: f64) -> Duration {
    if rate_hz > 0.0 { Duration::from_secs_f64(1.0 / rate_hz) } else { Duration::from_secs(3600) }
}

impl Live {
    fn from(cfg: &NodeConfig) -> Self {
        Live { params: cfg.params.clone() }
    }
    fn publish_period(&self) -> Duration {
        period(self.params.publish_rate)
    }
    fn diagnostics_period(&self) -> Duration {
        period(self.params.diagnostics_rate)
    }
    fn watchdog_period(&self) -> Duration {
        if self.params.max_pose_age > 0.0 { Duration::from_secs_f64((self.params.max_pose_age / 4.0).max(0.01)) } else { Duration::from_secs(3600) }
    }
    fn markers(&self) -> Option<f64> {
        self.params.publish_markers.then_some(self.params.marker_max_distance)
    }

    /// Applies one change the parameter validator accepted (so `set` accepts it too;
    /// read-only parameters never get here), and says what else it needs.
    fn apply(&mut self, name: &str, v: &super::params::ParamValue, monitor: &mut Monitor) -> Option<Retime> {
        self.params.set(name, v.clone()).ok()?;
        match name {
            "publish_rate" => Some(Retime::Publish),
            "max_pose_age" => {
                monitor.set_max_pose_age(self.params.max_pose_age);
                Some(Retime::Watchdog)
            }
            "max_future_stamp" => {
                monitor.set_max_future_stamp(self.params.max_future_stamp);
                None
            }
            "diagnostics_rate" => Some(Retime::Diagnostics),
            "marker_hulls" => Some(Retime::Hulls),
            "eps" | "max_descent_steps" | "max_swap_iterations" | "warm_start" => {
                monitor.set_query(self.params.query_params(), self.params.warm_start);
                None
            }
            _ => None,
        }
    }
}

/// At most this many waiting `/tf` messages are taken before one evaluation.
const MAX_COALESCED: usize = 1000;

/// Takes one `/tf` sample into the monitor, logging what was refused; whether any transform was
/// accepted.
#[allow(clippy::too_many_arguments)]
fn take_tf(
    m: ros2_client::ReadResult<(TFMessage, ros2_client::MessageInfo)>,
    now: EvalTime,
    monitor: &mut Monitor,
    summary: &mut NodeSummary,
    log: &mut Logger,
    node: &Node,
    topic: &str,
    first_received: &mut Option<Instant>,
) -> bool {
    summary.tf_messages += 1;
    match m {
        Ok((msg, info)) => {
            // Count the time the sample waited in the reader queue: from DDS reception, when
            // the middleware stamped it.
            if let Some(r) = info.received_timestamp() {
                let waited = wall_now_ns() - r.to_nanos();
                if waited > 0 {
                    let since = Instant::now().checked_sub(Duration::from_nanos(waited as u64));
                    if let (Some(since), Some(first)) = (since, first_received.as_mut()) {
                        *first = (*first).min(since);
                    }
                }
            }
            let u = monitor.apply_tf_at(&msg, false, now);
            log_tf_update(&u, monitor, summary, log, node, topic);
            monitor.update_due(&u, false)
        }
        Err(e) => {
            summary.undecodable_messages += 1;
            log.log_throttled(Some(node), LogLevel::Warn, "tf-decode", &format!("undecodable message on {topic}: {e}"));
            false
        }
    }
}

/// Counts and logs (throttled, one key per kind: never one per frame name, which a peer
/// chooses) what a TF message's update refused or dropped.
fn log_tf_update(u: &crate::pipeline::TfUpdate, monitor: &Monitor, summary: &mut NodeSummary, log: &mut Logger, node: &Node, topic: &str) {
    summary.rejected_transforms += u.rejected_count as u64;
    for r in &u.rejected {
        let total = monitor.tf_buffer().refused_counts().get(r.kind()).copied().unwrap_or(0);
        log.log_throttled(Some(node), LogLevel::Warn, &format!("tf-reject-{}", r.kind()), &format!("{topic}: {r} ({total} {} so far)", r.kind()));
    }
    if let Some(f) = u.time_jumps.first() {
        log.log_throttled(
            Some(node),
            LogLevel::Warn,
            "tf-jump",
            &format!("{topic}: the clock of frame {f:?} jumped back by more than 1 s; taking the new transforms"),
        );
    }
    if u.evicted > 0 {
        let b = monitor.tf_buffer();
        log.log_throttled(
            Some(node),
            LogLevel::Warn,
            "tf-evicted",
            &format!(
                "{topic}: {} frames the scene does not need were dropped to make room ({} dropped so far; {} frames held, {} of them not needed)",
                u.evicted,
                b.evicted_count(),
                b.frame_count(),
                b.spare_frame_count()
            ),
        );
    }
}

fn wall_now_ns() -> i64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos() as i64).unwrap_or(0)
}

/// The TF refusals by kind, as ` (undated 3, out_of_order 1)`; empty when none.
fn refused_by_kind(monitor: &Monitor) -> String {
    let kinds: Vec<String> = monitor.tf_buffer().refused_counts().iter().map(|(k, v)| format!("{k} {v}")).collect();
    if kinds.is_empty() { String::new() } else { format!(" ({})", kinds.join(", ")) }
}

/// Runs the node until `shutdown` resolves. Loads the scene first (from the file, or from the
/// robot description topic), then serves.
pub async fn run_node(cfg: NodeConfig, shutdown: impl std::future::Future<Output = ()>) -> Result<NodeSummary, NodeError> {
    let mut log = Logger::new(&cfg.node_name, cfg.log_level);
    let ctx = make_context(cfg.domain_id, cfg.discovery)?;
    // Parameter changes: validated against the node's parameter model (read-only ones, types,
    // ranges), then handed to the main loop, which applies the ones that can change live.
    let model = std::sync::Arc::new(std::sync::Mutex::new(cfg.params.clone()));
    let (param_tx, param_rx) = std::sync::mpsc::channel::<(String, ParameterValue)>();
    let initial = cfg.declared_parameters.clone();
    let model_v = model.clone();
    let param_tx = std::sync::Mutex::new(param_tx);
    let mut options = NodeOptions::new()
        .enable_rosout(true)
        .start_parameter_services(true)
        .parameter_validator(Box::new(move |name: &str, value: &ParameterValue| -> Result<(), String> {
            if initial.iter().any(|(n, v)| n == name && v == value) {
                return Ok(()); // the declaration of its start value
            }
            let v = super::params::ParamValue::try_from(value).map_err(|e| e.to_string())?;
            let mut m = model_v.lock().map_err(|_| "parameter model poisoned".to_string())?;
            let mut next = m.clone();
            next.set(name, v).map_err(|e| e.to_string())?;
            *m = next;
            Ok(())
        }))
        .parameter_set_action(Box::new(move |name: &str, value: &ParameterValue| -> Result<(), String> {
            if let Ok(tx) = param_tx.lock() {
                let _ = tx.send((name.to_string(), value.clone()));
            }
            Ok(())
        }));
    for (n, v) in &cfg.declared_parameters {
        options = options.declare_parameter(n, v.clone());
    }
    let node_name = NodeName::new(&cfg.namespace, &cfg.node_name)
        .map_err(|e| NodeError::Create { what: "node", name: cfg.node_name.clone(), message: format!("{e:?}") })?;
    let mut node = ctx
        .new_node(node_name, options)
        .map_err(|e| NodeError::Create { what: "node", name: cfg.node_name.clone(), message: format!("{e:?}") })?;

    let t = &cfg.topics;
    let tf_topic = node.create_topic(&name(&t.tf)?, type_name::<TFMessage>(), &qos(true, false, 100)).map_err(|e| create_err("topic", &t.tf)(e.to_string()))?;
    let tf_static_topic = node
        .create_topic(&name(&t.tf_static)?, type_name::<TFMessage>(), &qos(true, true, 100))
        .map_err(|e| create_err("topic", &t.tf_static)(e.to_string()))?;
    let js_topic = node
        .create_topic(&name(&t.joint_states)?, type_name::<JointState>(), &qos(true, false, 100))
        .map_err(|e| create_err("topic", &t.joint_states)(e.to_string()))?;
    let rd_topic = node
        .create_topic(&name(&t.robot_description)?, type_name::<StringMsg>(), &qos(true, true, 1))
        .map_err(|e| create_err("topic", &t.robot_description)(e.to_string()))?;
    let clock_topic = node
        .create_topic(&name(&t.clock)?, MessageTypeName::new("rosgraph_msgs", "Clock"), &qos(false, false, 10))
        .map_err(|e| create_err("topic", &t.clock)(e.to_string()))?;
    let dist_topic = node
        .create_topic(&name(&t.distances)?, type_name::<PairDistanceArray>(), &qos(true, false, 10))
        .map_err(|e| create_err("topic", &t.distances)(e.to_string()))?;
    let marker_topic = node
        .create_topic(&name(&t.markers)?, type_name::<MarkerArray>(), &qos(true, false, 10))
        .map_err(|e| create_err("topic", &t.markers)(e.to_string()))?;
    let diag_topic = node
        .create_topic(&name(&t.diagnostics)?, type_name::<DiagnosticArray>(), &qos(true, false, 10))
        .map_err(|e| create_err("topic", &t.diagnostics)(e.to_string()))?;

    let tf_sub = node.create_subscription::<TFMessage>(&tf_topic, None).map_err(|e| create_err("subscription", &t.tf)(e.to_string()))?;
    let tf_static_sub =
        node.create_subscription::<TFMessage>(&tf_static_topic, None).map_err(|e| create_err("subscription", &t.tf_static)(e.to_string()))?;
    let js_sub = if cfg.params.use_joint_states {
        Some(node.create_subscription::<JointState>(&js_topic, None).map_err(|e| create_err("subscription", &t.joint_states)(e.to_string()))?)
    } else {
        None
    };
    let rd_sub = if cfg.urdf_file.is_none() {
        Some(node.create_subscription::<StringMsg>(&rd_topic, None).map_err(|e| create_err("subscription", &t.robot_description)(e.to_string()))?)
    } else {
        None
    };
    let clock_sub = if cfg.params.use_sim_time {
        Some(node.create_subscription::<Clock>(&clock_topic, None).map_err(|e| create_err("subscription", &t.clock)(e.to_string()))?)
    } else {
        None
    };
    let dist_pub = node.create_publisher::<PairDistanceArray>(&dist_topic, None).map_err(|e| create_err("publisher", &t.distances)(e.to_string()))?;
    let marker_pub = node.create_publisher::<MarkerArray>(&marker_topic, None).map_err(|e| create_err("publisher", &t.markers)(e.to_string()))?;
    let diag_pub = node.create_publisher::<DiagnosticArray>(&diag_topic, None).map_err(|e| create_err("publisher", &t.diagnostics)(e.to_string()))?;
    let service_qos = qos(true, false, 10);
    let server = node
        .create_server::<QueryDistancesRequest, QueryDistancesResponse>(
            cfg.service_mapping,
            &name(&t.query_service)?,
            &ServiceTypeName::new("link_distance_monitor", "QueryDistances"),
            service_qos.clone(),
            service_qos,
        )
        .map_err(|e| create_err("service", &t.query_service)(e.to_string()))?;

    let spinner = node.spinner().map_err(|e| create_err("spinner", &cfg.node_name)(e.to_string()))?;
    let spin_task = tokio::spawn(spinner.spin());

    let settings = MonitorSettings {
        fixed_frame: (!cfg.params.fixed_frame.is_empty()).then(|| cfg.params.fixed_frame.clone()),
        max_pose_age: cfg.params.max_pose_age,
        max_future_stamp: cfg.params.max_future_stamp,
        params: cfg.params.query_params(),
        warm_start: cfg.params.warm_start,
        input: if cfg.params.use_joint_states { PoseInput::JointStates } else { PoseInput::Tf },
    };

    // The scene: from the file now, or from the first robot description.
    let tf_stream = tf_sub.async_stream().fuse();
    let tf_static_stream = tf_static_sub.async_stream().fuse();
    pin_mut!(tf_stream, tf_static_stream);
    let shutdown = shutdown.fuse();
    pin_mut!(shutdown);
    let mut summary = NodeSummary::default();

    let scene = match &cfg.urdf_file {
        Some(urdf) => Scene::load(Some(urdf), &cfg.config_file)?,
        None => {
            let rd_sub = rd_sub.as_ref().expect("subscribed when no urdf_file");
            let rd_stream = rd_sub.async_stream().fuse();
            pin_mut!(rd_stream);
            log.log(Some(&node), LogLevel::Info, &format!("no urdf_file parameter: waiting for the URDF on {}", t.robot_description));
            let mut reminder = tokio::time::interval(Duration::from_secs(5));
            reminder.tick().await;
            loop {
                futures::select! {
                    m = rd_stream.select_next_some() => match m {
                        Ok((msg, _)) => match Scene::load_urdf_xml(&msg.data, &cfg.config_file, &[]) {
                            Ok(s) => break s,
                            Err(e) => log.log(Some(&node), LogLevel::Error, &format!("the URDF on {} is unusable: {e}; waiting for another", t.robot_description)),
                        },
                        Err(e) => log.log(Some(&node), LogLevel::Warn, &format!("undecodable message on {}: {e}", t.robot_description)),
                    },
                    _ = reminder.tick().fuse() => log.log(Some(&node), LogLevel::Warn, &format!("still waiting for the URDF on {}", t.robot_description)),
                    _ = shutdown => {
                        node.stop_spinner();
                        let _ = tokio::time::timeout(Duration::from_secs(2), spin_task).await;
                        println!("link_distance_monitor stopped: no URDF had arrived on {}", t.robot_description);
                        return Ok(summary);
                    }
                }
            }
        }
    };
    let scene = Arc::new(scene);
    let mut monitor = Monitor::new(scene.clone(), settings);
    let pairs = scene.pairs().len();
    let node_fqn = if cfg.namespace == "/" { format!("/{}", cfg.node_name) } else { format!("{}/{}", cfg.namespace, cfg.node_name) };
    println!(
        "link_distance_monitor ready: node {node_fqn}, robot {:?}, {pairs} pairs, fixed frame {:?}, domain {}, discovery {:?}, publishing {}",
        scene.robot_name(),
        monitor.fixed_frame(),
        cfg.domain_id,
        cfg.discovery,
        t.distances
    );
    log.log(Some(&node), LogLevel::Info, &format!("monitoring {pairs} pairs of robot {:?} in frame {:?}", scene.robot_name(), monitor.fixed_frame()));

    let js_stream = futures::stream::iter(js_sub.iter()).flat_map(|s| s.async_stream()).fuse();
    let clock_stream = futures::stream::iter(clock_sub.iter()).flat_map(|s| s.async_stream()).fuse();
    let req_stream = server.receive_request_stream().fuse();
    // RustDDS 0.15 never delivers a fragmented service reply: keep replies within a datagram.
    let path_mtu = super::dds::smallest_path_mtu(cfg.discovery);
    let reply_limit = query::reply_limit_for_mtu(path_mtu);
    log.log(Some(&node), LogLevel::Info, &format!("{}: replies of at most {reply_limit} bytes (path MTU {path_mtu})", t.query_service));
    pin_mut!(js_stream, clock_stream, req_stream);

    let mut live = Live::from(&cfg);
    let mut publish_timer = tokio::time::interval(live.publish_period());
    let watchdog_period = live.watchdog_period();
    let mut watchdog = tokio::time::interval(watchdog_period);
    let mut diag_timer = tokio::time::interval(live.diagnostics_period());
    let mut status_timer = tokio::time::interval(Duration::from_secs(1));
    for t in [&mut publish_timer, &mut watchdog, &mut diag_timer, &mut status_timer] {
        t.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    }

    let mut sim_now: Option<i64> = None;
    // ROS time: wall time, or with use_sim_time the last /clock (not started before the first).
    let now_ns = |sim_now: &Option<i64>| match (cfg.params.use_sim_time, sim_now) {
        (false, _) => EvalTime::At(wall_now_ns()),
        (true, Some(ns)) => EvalTime::At(*ns),
        (true, None) => EvalTime::ClockNotStarted,
    };
    let mut last_snapshot: Option<Snapshot> = None;
    let mut last_publish = Instant::now();
    let mut pending_since: Option<Instant> = None;
    let mut published_at_last_status = 0u64;
    let mut last_status = Instant::now();
    let mut hulls_sent = false;

    // Publishes one snapshot: distances, then markers.
    // Publishes one snapshot: distances, then the markers (`Some(max distance)` when enabled).
    let publish = |snap: &Snapshot, summary: &mut NodeSummary, received: Option<Instant>, markers: Option<f64>| -> Result<(), String> {
        dist_pub.publish(snap.to_msg()).map_err(|e| format!("{e:?}"))?;
        if let Some(r) = received {
            summary.latency.record(r.elapsed());
        }
        summary.published += 1;
        if let Some(max_distance) = markers {
            marker_pub.publish(witness_markers(snap, max_distance, 0.005)).map_err(|e| format!("{e:?}"))?;
        }
        Ok(())
    };

    loop {
        let mut evaluate_now: Option<Instant> = None;
        // Parameter changes accepted by the validator since the last turn.
        while let Ok((param, value)) = param_rx.try_recv() {
            let Ok(v) = super::params::ParamValue::try_from(&value) else { continue };
            match live.apply(&param, &v, &mut monitor) {
                Some(Retime::Publish) => publish_timer = tokio::time::interval(live.publish_period()),
                Some(Retime::Watchdog) => watchdog = tokio::time::interval(live.watchdog_period()),
                Some(Retime::Diagnostics) => diag_timer = tokio::time::interval(live.diagnostics_period()),
                Some(Retime::Hulls) => hulls_sent = false,
                None => {}
            }
            log.log(Some(&node), LogLevel::Info, &format!("parameter {param} set to {v:?}"));
        }
        futures::select! {
            _ = shutdown => break,
            m = tf_stream.select_next_some() => {
                let mut received = Some(Instant::now());
                let mut accepted = take_tf(m, now_ns(&sim_now), &mut monitor, &mut summary, &mut log, &node, &t.tf, &mut received);
                // Coalesce: take every /tf message already waiting, then evaluate once, so a
                // burst never makes the node work through poses that are already old.
                for _ in 0..MAX_COALESCED {
                    match tf_stream.next().now_or_never() {
                        Some(Some(m)) => accepted |= take_tf(m, now_ns(&sim_now), &mut monitor, &mut summary, &mut log, &node, &t.tf, &mut received),
                        _ => break,
                    }
                }
                if accepted { evaluate_now = received; }
            }
            m = tf_static_stream.select_next_some() => {
                let received = Instant::now();
                match m {
                    Ok((msg, _)) => {
                        let u = monitor.apply_tf_at(&msg, true, now_ns(&sim_now));
                        log_tf_update(&u, &monitor, &mut summary, &mut log, &node, &t.tf_static);
                        if monitor.update_due(&u, true) { evaluate_now = Some(received); }
                    }
                    Err(e) => {
                        summary.undecodable_messages += 1;
                        log.log_throttled(Some(&node), LogLevel::Warn, "tf-static-decode", &format!("undecodable message on {}: {e}", t.tf_static));
                    }
                }
            }
            m = js_stream.select_next_some() => {
                let received = Instant::now();
                match m {
                    Ok((msg, _)) => match monitor.apply_joint_state(&msg) {
                        Ok(ignored) => {
                            evaluate_now = Some(received);
                            if ignored > 0 {
                                summary.ignored_joint_names += ignored as u64;
                                log.log_throttled(Some(&node), LogLevel::Warn, "js-ignored", &format!(
                                    "{}: {ignored} joint names of a message are not independent joints of the robot (mimic joints, other robots): ignored ({} so far)",
                                    t.joint_states, summary.ignored_joint_names));
                            }
                        }
                        Err(e) => {
                            summary.rejected_joint_states += 1;
                            log.log_throttled(Some(&node), LogLevel::Warn, "js-reject", &format!(
                                "{}: {e}; the last good positions stay ({} messages refused so far)", t.joint_states, summary.rejected_joint_states));
                        }
                    },
                    Err(e) => {
                        summary.undecodable_messages += 1;
                        log.log_throttled(Some(&node), LogLevel::Warn, "js-decode", &format!("undecodable message on {}: {e}", t.joint_states));
                    }
                }
            }
            m = clock_stream.select_next_some() => {
                if let Ok((c, _)) = m { sim_now = Some(c.clock.as_nanos()); }
            }
            r = req_stream.select_next_some() => {
                match r {
                    Ok((id, req)) => {
                        summary.requests += 1;
                        let resp = query::answer_within(&monitor, &req, now_ns(&sim_now), reply_limit);
                        if !resp.success {
                            log.log(Some(&node), LogLevel::Warn, &format!("{}: request refused: {}", t.query_service, resp.message));
                        }
                        if let Err(e) = server.send_response(id, resp) {
                            log.log(Some(&node), LogLevel::Error, &format!("{}: cannot send the response: {e:?}", t.query_service));
                        }
                    }
                    Err(e) => {
                        summary.undecodable_messages += 1;
                        log.log_throttled(Some(&node), LogLevel::Warn, "req-decode", &format!("undecodable request on {}: {e}", t.query_service));
                    }
                }
            }
            _ = publish_timer.tick().fuse() => {
                if live.params.publish_rate > 0.0 {
                    if let Some(since) = pending_since.take() {
                        let snap = monitor.evaluate(now_ns(&sim_now));
                        warn_future_stamps(&mut log, &node, &snap);
                        if let Err(e) = publish(&snap, &mut summary, Some(since), live.markers()) {
                            log.log_throttled(Some(&node), LogLevel::Error, "publish", &format!("cannot publish: {e}"));
                        }
                        last_publish = Instant::now();
                        last_snapshot = Some(snap);
                    }
                }
            }
            _ = watchdog.tick().fuse() => {
                // No fresh poses for max_pose_age: say so (pairs go stale), rather than stay silent.
                if live.params.max_pose_age > 0.0 && last_publish.elapsed().as_secs_f64() > live.params.max_pose_age && monitor.tf_buffer().frames().next().is_some() {
                    let snap = monitor.evaluate(now_ns(&sim_now));
                    warn_future_stamps(&mut log, &node, &snap);
                    if let Err(e) = publish(&snap, &mut summary, None, live.markers()) {
                        log.log_throttled(Some(&node), LogLevel::Error, "publish", &format!("cannot publish: {e}"));
                    }
                    let stale: Vec<String> = snap.pairs.iter().filter_map(|r| r.outcome.reason()).take(3).collect();
                    if !stale.is_empty() {
                        log.log_throttled(Some(&node), LogLevel::Warn, "stale", &format!("no fresh poses: {}", stale.join("; ")));
                    }
                    last_publish = Instant::now();
                    last_snapshot = Some(snap);
                }
            }
            _ = diag_timer.tick().fuse() => {
                if live.params.diagnostics_rate > 0.0 {
                    if let Some(snap) = &last_snapshot {
                        let figures = NodeFigures {
                            updates: summary.published,
                            publish_rate_hz: 0.0,
                            latency_p50_s: summary.latency.quantile(0.5).as_secs_f64(),
                            latency_p99_s: summary.latency.quantile(0.99).as_secs_f64(),
                            rejected_transforms: summary.rejected_transforms,
                            out_of_order_transforms: monitor.tf_buffer().out_of_order_count(),
                            refused_transforms_by_kind: monitor.tf_buffer().refused_counts().iter().map(|(k, v)| (k.to_string(), *v)).collect(),
                            tf_frames_held: monitor.tf_buffer().frame_count() as u64,
                            tf_frames_evicted: monitor.tf_buffer().evicted_count(),
                            rejected_joint_states: summary.rejected_joint_states,
                            ignored_joint_names: summary.ignored_joint_names,
                            undecodable_messages: summary.undecodable_messages,
                        };
                        let _ = diag_pub.publish(diagnostics(snap, &cfg.node_name, live.params.warn_distance, &figures, now_ns(&sim_now).stamp_ns()));
                    }
                    if live.params.publish_markers && live.params.marker_hulls && !hulls_sent {
                        hulls_sent = marker_pub.publish(hull_markers(&scene, now_ns(&sim_now).stamp_ns())).is_ok();
                    }
                }
            }
            _ = status_timer.tick().fuse() => {
                if cfg.print_status {
                    let rate = (summary.published - published_at_last_status) as f64 / last_status.elapsed().as_secs_f64();
                    published_at_last_status = summary.published;
                    last_status = Instant::now();
                    if let Some(snap) = &last_snapshot {
                        if let Some(i) = snap.closest {
                            let r = &snap.pairs[i];
                            println!("{:.1} Hz, closest {} / {}: {:.4} m", rate, r.body_a.plain(), r.body_b.plain(), r.result().map_or(f64::NAN, |x| x.distance));
                        }
                    }
                }
            }
        }
        if let Some(received) = evaluate_now {
            if live.params.publish_rate > 0.0 {
                pending_since.get_or_insert(received);
            } else {
                let snap = monitor.evaluate(now_ns(&sim_now));
                warn_future_stamps(&mut log, &node, &snap);
                if snap.has_output() {
                    if let Err(e) = publish(&snap, &mut summary, Some(received), live.markers()) {
                        log.log_throttled(Some(&node), LogLevel::Error, "publish", &format!("cannot publish: {e}"));
                    }
                    last_publish = Instant::now();
                    last_snapshot = Some(snap);
                }
            }
        }
    }
    node.stop_spinner();
    let _ = tokio::time::timeout(Duration::from_secs(2), spin_task).await;
    println!(
        "link_distance_monitor stopped: {} tf messages, {} distance arrays published, {} requests, {} rejected transforms{}, {} refused joint-state messages, {} ignored joint names, {} undecodable messages, latency p50 {:.1} us p99 {:.1} us",
        summary.tf_messages,
        summary.published,
        summary.requests,
        summary.rejected_transforms,
        refused_by_kind(&monitor),
        summary.rejected_joint_states,
        summary.ignored_joint_names,
        summary.undecodable_messages,
        summary.latency.quantile(0.5).as_secs_f64() * 1e6,
        summary.latency.quantile(0.99).as_secs_f64() * 1e6
    );
    Ok(summary)
}
