//! `link_distance demo`: the node on the bundled robot, the bundled pose bag played to it over
//! DDS at its recorded pace, and a live summary of what comes back — no ROS installation needed.
//! At the end the same bag is replayed offline and the two are compared update by update.

use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use futures::StreamExt;
use ros2_client::log::LogLevel;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{MessageTypeName, Name, NodeName, NodeOptions, QosProfile, ServiceMapping};

use crate::bag::{cdr, Bag, TopicFilter};
use crate::msgs::{PairDistance, PairDistanceArray, TFMessage};
use crate::pipeline::{MonitorSettings, Snapshot};
use crate::replay::run::{replay, ReplayObserver, ReplayOptions};
use crate::scene::Scene;

use crate::msgs::Clock;
use crate::ros::dds::{make_context, DiscoveryScope};
use crate::ros::isolation::{ensure_private_network, Isolation};
use crate::ros::latency::LatencyStats;
use crate::ros::node::{run_node, NodeConfig, Topics};
use crate::ros::params::NodeParams;

/// Options of the demo.
#[derive(Clone, Debug)]
pub struct DemoOptions {
    pub bag: PathBuf,
    pub urdf: Option<PathBuf>,
    pub config: PathBuf,
    /// Playback speed (1 = as recorded).
    pub speed: f64,
    /// Skip the private network namespace (DDS stays loopback-only either way).
    pub no_isolation: bool,
    pub domain: Option<u16>,
}

/// Why the demo failed.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    #[error("{0}")]
    Setup(String),
    #[error(transparent)]
    Bag(#[from] crate::bag::BagError),
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    #[error(transparent)]
    Node(#[from] crate::ros::node::NodeError),
    #[error(transparent)]
    Replay(#[from] crate::replay::run::ReplayError),
}

fn qos(transient_local: bool, depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .history(History::KeepLast { depth })
        .reliability(Reliability::Reliable { when_full: WhenFull::DEFAULT })
        .durability(if transient_local { Durability::TransientLocal } else { Durability::Volatile })
}

fn demo_topics() -> Topics {
    Topics::defaults("link_distance_monitor")
}

/// The newest stamp of a TF message (what the node's output header will carry when every
/// transform of the update has the same stamp, as robot_state_publisher sends them).
fn tf_stamp(m: &TFMessage) -> Option<i64> {
    m.transforms.iter().map(|t| t.header.stamp.as_nanos()).min()
}

/// Collects the offline replay's updates by stamp for the comparison.
struct Collect(HashMap<i64, Vec<f64>>);
impl ReplayObserver for Collect {
    fn update(&mut self, s: &Snapshot, _t: i64) {
        self.0.insert(s.stamp_ns, s.to_msg().pairs.iter().map(|p| p.distance).collect());
    }
}

/// Runs the demo; prints as it goes. Returns the process exit code.
pub fn run_demo(opts: &DemoOptions) -> Result<(), DemoError> {
    let isolation = if opts.no_isolation {
        Isolation::LoopbackOnly { reason: "--no-isolation".into() }
    } else {
        ensure_private_network()
    };
    match &isolation {
        Isolation::Private => {
            println!("demo: running in a private network namespace (only loopback): no packet can leave this machine")
        }
        Isolation::LoopbackOnly { reason } => {
            println!("demo: no private network namespace ({reason}); DDS is limited to 127.0.0.1")
        }
    }
    let domain = opts.domain.unwrap_or(match isolation {
        Isolation::Private => 0,
        Isolation::LoopbackOnly { .. } => 77,
    });
    let bag = Bag::open(&opts.bag)?;
    let scene = Arc::new(match &opts.urdf {
        Some(u) => Scene::load(Some(u), &opts.config)?,
        None => Scene::load(None, &opts.config)?,
    });
    println!(
        "demo: robot {:?}, {} monitored pairs; bag {} ({} messages, {:.1} s)",
        scene.robot_name(),
        scene.pairs().len(),
        opts.bag.display(),
        bag.message_count().map_or("?".into(), |c| c.to_string()),
        bag.duration().unwrap_or(0) as f64 * 1e-9
    );
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| DemoError::Setup(e.to_string()))?;
    let topics = demo_topics();
    let cfg = NodeConfig {
        node_name: "link_distance_monitor".into(),
        namespace: "/".into(),
        domain_id: domain,
        discovery: DiscoveryScope::Localhost,
        service_mapping: ServiceMapping::Enhanced,
        topics: topics.clone(),
        urdf_file: opts.urdf.clone().or_else(|| scene_urdf(&opts.config)),
        config_file: opts.config.clone(),
        params: NodeParams {
            marker_max_distance: 0.3,
            warn_distance: 0.01,
            // The bag's stamps are from when it was recorded: like `ros2 bag play --clock`, the
            // player publishes the bag time on /clock and the node runs on it.
            use_sim_time: true,
            ..NodeParams::default()
        },
        log_level: LogLevel::Warn,
        declared_parameters: Vec::new(),
        print_status: false,
    };
    let names: Vec<(String, String)> =
        crate::pipeline::Monitor::new(scene.clone(), MonitorSettings::default()).pair_names().to_vec();
    let received = rt.block_on(async {
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let node_task = tokio::spawn(run_node(cfg, async move {
            let _ = stop_rx.await;
        }));
        let r = play_and_watch(&bag, domain, &topics, &names, opts.speed).await;
        let _ = stop_tx.send(());
        let node_result = node_task.await.map_err(|e| DemoError::Setup(format!("node task: {e}")))?;
        node_result?;
        r
    })?;

    // The same bag offline, through the same pipeline: the numbers must be the same.
    let ropts = ReplayOptions {
        bag: opts.bag.clone(),
        out: None,
        tf_topic: "/tf".into(),
        tf_static_topic: "/tf_static".into(),
        joint_states_topic: None,
        distances_topic: topics.distances.clone(),
        markers_topic: None,
        marker_max_distance: 0.3,
        threshold: 0.01,
        settings: MonitorSettings::default(),
    };
    let mut offline = Collect(HashMap::new());
    let report = replay(scene.clone(), &ropts, &mut offline)?;
    let mut compared = 0;
    let mut max_diff: f64 = 0.0;
    for (stamp, live) in &received {
        if let Some(off) = offline.0.get(stamp) {
            compared += 1;
            for (a, b) in live.iter().zip(off) {
                if a.is_finite() && b.is_finite() {
                    max_diff = max_diff.max((a - b).abs());
                } else if a.is_finite() != b.is_finite() {
                    max_diff = f64::INFINITY;
                }
            }
        }
    }
    println!(
        "\ndemo: offline replay of the same bag: {} updates in {:.3} s",
        report.updates,
        report.wall_time.as_secs_f64()
    );
    println!(
        "demo: {compared} of {} live updates matched an offline update by stamp; largest distance difference {max_diff:e} m",
        received.len()
    );
    println!("\n{}", report.summary.to_text(12));
    Ok(())
}

/// The URDF named in the config (the node needs a file; `Scene::load` read it the same way).
fn scene_urdf(config: &std::path::Path) -> Option<PathBuf> {
    let cfg = crate::scene::SceneConfig::from_file(config).ok()?;
    cfg.urdf.as_ref().map(|u| cfg.resolve_path(u))
}

/// Plays the bag on `/tf` and `/tf_static` at its pace and prints what the node answers.
/// Returns every received update's distances by stamp.
async fn play_and_watch(
    bag: &Bag,
    domain: u16,
    topics: &Topics,
    names: &[(String, String)],
    speed: f64,
) -> Result<BTreeMap<i64, Vec<f64>>, DemoError> {
    let err = |what: &str, e: String| DemoError::Setup(format!("player: {what}: {e}"));
    let ctx = make_context(domain, DiscoveryScope::Localhost).map_err(|e| err("participant", e.to_string()))?;
    let mut node = ctx
        .new_node(
            NodeName::new("/", "link_distance_demo_player").map_err(|e| err("node", format!("{e:?}")))?,
            NodeOptions::new().enable_rosout(false),
        )
        .map_err(|e| err("node", format!("{e:?}")))?;
    let tf_type = MessageTypeName::new("tf2_msgs", "TFMessage");
    let name = |n: &str| Name::parse(n).map_err(|e| err("name", format!("{e:?}")));
    let tf_topic = node
        .create_topic(&name(&topics.tf)?, tf_type.clone(), &qos(false, 100))
        .map_err(|e| err("topic", e.to_string()))?;
    let tfs_topic = node
        .create_topic(&name(&topics.tf_static)?, tf_type, &qos(true, 100))
        .map_err(|e| err("topic", e.to_string()))?;
    let d_topic = node
        .create_topic(
            &name(&topics.distances)?,
            MessageTypeName::new("link_distance_monitor", "PairDistanceArray"),
            &qos(false, 10),
        )
        .map_err(|e| err("topic", e.to_string()))?;
    let clock_topic = node
        .create_topic(
            &name(&topics.clock)?,
            MessageTypeName::new("rosgraph_msgs", "Clock"),
            &QosProfile::subscription_default()
                .reliability(Reliability::BestEffort)
                .history(History::KeepLast { depth: 10 }),
        )
        .map_err(|e| err("topic", e.to_string()))?;
    let clock_pub = node.create_publisher::<Clock>(&clock_topic, None).map_err(|e| err("publisher", e.to_string()))?;
    let tf_pub = node.create_publisher::<TFMessage>(&tf_topic, None).map_err(|e| err("publisher", e.to_string()))?;
    let tfs_pub = node.create_publisher::<TFMessage>(&tfs_topic, None).map_err(|e| err("publisher", e.to_string()))?;
    let d_sub = node
        .create_subscription::<PairDistanceArray>(&d_topic, None)
        .map_err(|e| err("subscription", e.to_string()))?;
    let spinner = node.spinner().map_err(|e| err("spinner", e.to_string()))?;
    tokio::spawn(spinner.spin());

    // Wait (bounded) until the node has subscribed and publishes.
    let deadline = Instant::now() + Duration::from_secs(20);
    while tf_pub.get_subscription_count(&node) == 0
        || clock_pub.get_subscription_count(&node) == 0
        || d_sub.get_publisher_count(&node) == 0
    {
        if Instant::now() > deadline {
            return Err(err("discovery", "the node did not appear within 20 s".into()));
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    println!("demo: node discovered; playing the bag at {speed}x");

    let sent: Arc<std::sync::Mutex<HashMap<i64, Instant>>> = Arc::default();
    let sent_w = sent.clone();
    let messages: Vec<_> = bag.messages(&TopicFilter::topics(["/tf", "/tf_static"])).filter_map(|m| m.ok()).collect();
    let t0 = messages.first().map_or(0, |m| m.log_time_ns);
    let duration_s = messages.last().map_or(0, |m| m.log_time_ns - t0) as f64 * 1e-9;
    let player = async move {
        let start = Instant::now();
        let mut published = 0u64;
        for m in messages {
            let Ok(tf) = cdr::decode::<TFMessage>(&m.data) else { continue };
            let due = Duration::from_secs_f64(((m.log_time_ns - t0) as f64 * 1e-9 / speed).max(0.0));
            if let Some(wait) = due.checked_sub(start.elapsed()) {
                tokio::time::sleep(wait).await;
            }
            let _ = clock_pub.publish(Clock { clock: crate::msgs::Time::from_nanos(m.log_time_ns) });
            if let Some(s) = tf_stamp(&tf) {
                sent_w.lock().unwrap().insert(s, Instant::now());
            }
            let r = if m.topic == "/tf_static" { tfs_pub.publish(tf) } else { tf_pub.publish(tf) };
            if r.is_ok() {
                published += 1;
            }
        }
        published
    };

    let mut latency = LatencyStats::default();
    let mut received: BTreeMap<i64, Vec<f64>> = BTreeMap::new();
    let mut mins: Vec<(f64, i64)> = vec![(f64::INFINITY, 0); names.len()];
    let stream = d_sub.async_stream();
    futures::pin_mut!(stream);
    let player = tokio::spawn(player);
    let mut tick = tokio::time::interval(Duration::from_secs(1));
    tick.tick().await;
    let started = Instant::now();
    let mut last_count = 0usize;
    let mut finished_at: Option<Instant> = None;
    loop {
        tokio::select! {
            m = stream.next() => {
                let Some(Ok((msg, _))) = m else { continue };
                let stamp = msg.header.stamp.as_nanos();
                // First receipt of a stamp only: the node's stale-pose watchdog may repeat an update.
                if let Some(at) = sent.lock().unwrap().remove(&stamp) {
                    latency.record(at.elapsed());
                }
                for (i, p) in msg.pairs.iter().enumerate() {
                    // The signed distance: an overlap (negative) counts as closer than any contact.
                    if p.status <= PairDistance::STATUS_CONTAINED && i < mins.len() && p.signed_distance < mins[i].0 {
                        mins[i] = (p.signed_distance, stamp);
                    }
                }
                received.insert(stamp, msg.pairs.iter().map(|p| p.distance).collect());
            }
            _ = tick.tick() => {
                let rate = received.len() - last_count;
                last_count = received.len();
                let mut order: Vec<usize> = (0..mins.len()).filter(|&i| mins[i].0.is_finite()).collect();
                order.sort_by(|&a, &b| mins[a].0.total_cmp(&mins[b].0));
                let closest: Vec<String> = order.iter().take(3).map(|&i| format!("{}/{} {:.4} m", names[i].0, names[i].1, mins[i].0)).collect();
                println!(
                    "demo: {:5.1}/{duration_s:.1} s  {rate:4} updates/s  latency p50 {:.3} ms p99 {:.3} ms  closest so far: {}",
                    started.elapsed().as_secs_f64().min(duration_s / speed) * speed,
                    latency.quantile(0.5).as_secs_f64() * 1e3,
                    latency.quantile(0.99).as_secs_f64() * 1e3,
                    closest.join(", ")
                );
                if player.is_finished() && finished_at.is_none() {
                    finished_at = Some(Instant::now());
                }
                if finished_at.is_some_and(|f| f.elapsed() > Duration::from_millis(500)) {
                    break;
                }
            }
        }
    }
    let published = player.await.unwrap_or(0);
    println!(
        "demo: played {published} pose messages, received {} distance arrays; latency (pose published -> distances received) p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        received.len(),
        latency.quantile(0.5).as_secs_f64() * 1e3,
        latency.quantile(0.99).as_secs_f64() * 1e3,
        latency.quantile(1.0).as_secs_f64() * 1e3
    );
    Ok(received)
}
