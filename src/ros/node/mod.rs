//! The ROS 2 node: `/tf`, `/tf_static` (or `/joint_states`) and the URDF in; distances, markers
//! and diagnostics out; the `query_distances` service; logging to the console and `/rosout`.
//!
//! All distance logic lives in [`crate::pipeline`]; this module only moves messages between
//! DDS and the [`Monitor`](crate::pipeline::Monitor), keeps the clock, and decides when to
//! publish. [`run_node`] decides where the URDF comes from ([`UrdfSource`]), creates the node and
//! its endpoints (`endpoints.rs`), loads (or waits for) the robot, then runs the event loop,
//! handing every event to the `NodeApp` (`app.rs`); the parameters that change while it runs are
//! in `live.rs`.

mod app;
mod endpoints;
mod live;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use futures::future::FusedFuture;
use futures::{pin_mut, FutureExt, StreamExt};
use ros2_client::log::LogLevel;
use ros2_client::{Node, NodeName, ParameterValue, ServiceMapping};

use super::dds::{make_context, DiscoveryScope};
use super::latency::LatencyStats;
use super::log::Logger;
use super::params::NodeParams;
use crate::scene::{Scene, SceneConfig, SceneError};
use app::NodeApp;
use endpoints::{create_err, Endpoints};
use live::{node_options, Timers};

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
    /// The `urdf_file` parameter's path; `None` (empty parameter): the config's `urdf:`, or
    /// without one the robot description topic (the order of [`UrdfSource::resolve`]).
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

/// Where the node's URDF comes from, in the order it looks: the `urdf_file` parameter, else the
/// pairs config's `urdf:` key, else the robot description topic. A file named by the operator
/// beats one named in a shared config, and both beat the topic: a URDF file is read at start-up
/// and cannot be replaced by whichever robot_state_publisher publishes first.
#[derive(Clone, Debug, PartialEq)]
pub enum UrdfSource {
    /// The `urdf_file` parameter (relative to the working directory).
    Parameter(PathBuf),
    /// The config's `urdf:` (resolved against the config file's folder), `urdf_file` being empty.
    Config { urdf: PathBuf, config: PathBuf },
    /// Neither: the first usable URDF string on this topic.
    Topic(String),
}

impl UrdfSource {
    /// The source for `urdf_file` (the parameter, `None` when empty), the pairs config at
    /// `config_file` and the robot description `topic`. Reads the config only when `urdf_file`
    /// is empty; a config that cannot be read is an error here, before any DDS traffic, since no
    /// URDF could make a scene with it.
    pub fn resolve(urdf_file: Option<&Path>, config_file: &Path, topic: &str) -> Result<UrdfSource, SceneError> {
        if let Some(u) = urdf_file {
            return Ok(UrdfSource::Parameter(u.to_path_buf()));
        }
        let cfg = SceneConfig::from_file(config_file)?;
        Ok(match &cfg.urdf {
            Some(u) => UrdfSource::Config { urdf: cfg.resolve_path(u), config: config_file.to_path_buf() },
            None => UrdfSource::Topic(topic.to_string()),
        })
    }

    /// The URDF file to read at start-up; `None` for the topic.
    pub fn file(&self) -> Option<&Path> {
        match self {
            UrdfSource::Parameter(p) | UrdfSource::Config { urdf: p, .. } => Some(p),
            UrdfSource::Topic(_) => None,
        }
    }

    /// Short form for the ready line: `parameter urdf_file`, `config urdf:`, `topic /robot_description`.
    pub fn short(&self) -> String {
        match self {
            UrdfSource::Parameter(_) => "parameter urdf_file".into(),
            UrdfSource::Config { .. } => "config urdf:".into(),
            UrdfSource::Topic(t) => format!("topic {t}"),
        }
    }
}

impl std::fmt::Display for UrdfSource {
    /// The start-up log line's account: which source, which file, and why the earlier ones were
    /// passed over.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            UrdfSource::Parameter(p) => write!(f, "the urdf_file parameter: {}", p.display()),
            UrdfSource::Config { urdf, config } => {
                write!(f, "the urdf: of the config {} (urdf_file is empty): {}", config.display(), urdf.display())
            }
            UrdfSource::Topic(t) => write!(f, "the topic {t} (urdf_file is empty and the config has no urdf:)"),
        }
    }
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

/// At most this many waiting `/tf` messages are taken before one evaluation.
const MAX_COALESCED: usize = 1000;

/// Runs the node until `shutdown` resolves. Loads the scene first (from the file, or from the
/// robot description topic), then serves.
pub async fn run_node(
    cfg: NodeConfig,
    shutdown: impl std::future::Future<Output = ()>,
) -> Result<NodeSummary, NodeError> {
    let log = Logger::new(&cfg.node_name, cfg.log_level);
    let source = UrdfSource::resolve(cfg.urdf_file.as_deref(), &cfg.config_file, &cfg.topics.robot_description)?;
    // From here on `urdf_file` is the file the scene is read from (`None`: the topic), which is
    // what the endpoints subscribe by.
    let cfg = NodeConfig { urdf_file: source.file().map(Path::to_path_buf), ..cfg };
    let ctx = make_context(cfg.domain_id, cfg.discovery)?;
    let (options, param_rx) = node_options(&cfg);
    let node_err = |message: String| NodeError::Create { what: "node", name: cfg.node_name.clone(), message };
    let node_name = NodeName::new(&cfg.namespace, &cfg.node_name).map_err(|e| node_err(format!("{e:?}")))?;
    let mut node = ctx.new_node(node_name, options).map_err(|e| node_err(format!("{e:?}")))?;
    let ep = Endpoints::create(&mut node, &cfg)?;
    let spinner = node.spinner().map_err(create_err("spinner", &cfg.node_name))?;
    let spin_task = tokio::spawn(spinner.spin());

    let tf_stream = ep.tf.async_stream().fuse();
    let tf_static_stream = ep.tf_static.async_stream().fuse();
    pin_mut!(tf_stream, tf_static_stream);
    let shutdown = shutdown.fuse();
    pin_mut!(shutdown);

    log.log(Some(&node), LogLevel::Info, &format!("URDF from {source}"));
    // The scene: from the file now, or from the first robot description.
    let scene = match source.file() {
        Some(urdf) => Scene::load(Some(urdf), &cfg.config_file)?,
        None => match wait_for_urdf(&cfg, &ep, &node, &log, &mut shutdown).await {
            Some(scene) => scene,
            None => {
                node.stop_spinner();
                let _ = tokio::time::timeout(Duration::from_secs(2), spin_task).await;
                println!("link_distance_monitor stopped: no URDF had arrived on {}", cfg.topics.robot_description);
                return Ok(NodeSummary::default());
            }
        },
    };
    let mut app = NodeApp::new(&cfg, &node, &ep, log, Arc::new(scene), &source.short());

    let js_stream = futures::stream::iter(ep.joint_states.iter()).flat_map(|s| s.async_stream()).fuse();
    let clock_stream = futures::stream::iter(ep.clock.iter()).flat_map(|s| s.async_stream()).fuse();
    let req_stream = ep.query.receive_request_stream().fuse();
    pin_mut!(js_stream, clock_stream, req_stream);
    let mut timers = Timers::new(app.live());

    loop {
        // Parameter changes accepted by the validator since the last turn.
        while let Ok((param, value)) = param_rx.try_recv() {
            if let Some(retime) = app.apply_parameter(&param, &value) {
                timers.retime(&retime, app.live());
            }
        }
        // When the input that calls for a snapshot arrived, if one does.
        let mut updated: Option<Instant> = None;
        futures::select! {
            _ = shutdown => break,
            m = tf_stream.select_next_some() => {
                let mut received = Some(Instant::now());
                let mut due = app.take_tf(m, &mut received);
                // Coalesce: take every /tf message already waiting, then evaluate once, so a
                // burst never makes the node work through poses that are already old.
                for _ in 0..MAX_COALESCED {
                    match tf_stream.next().now_or_never() {
                        Some(Some(m)) => due |= app.take_tf(m, &mut received),
                        _ => break,
                    }
                }
                if due { updated = received; }
            }
            m = tf_static_stream.select_next_some() => updated = app.take_tf_static(m),
            m = js_stream.select_next_some() => updated = app.take_joint_state(m),
            m = clock_stream.select_next_some() => app.take_clock(m),
            r = req_stream.select_next_some() => app.answer(r),
            _ = timers.publish.tick().fuse() => app.on_publish_timer(),
            _ = timers.watchdog.tick().fuse() => app.on_watchdog(),
            _ = timers.diagnostics.tick().fuse() => app.on_diagnostics_timer(),
            _ = timers.status.tick().fuse() => app.on_status_timer(),
        }
        if let Some(received) = updated {
            app.poses_updated(received);
        }
    }
    let (summary, stopped) = app.finish();
    node.stop_spinner();
    let _ = tokio::time::timeout(Duration::from_secs(2), spin_task).await;
    println!("{stopped}");
    Ok(summary)
}

/// Waits for a usable URDF on the robot description topic (reminding every 5 s that it is
/// waiting); `None` if `shutdown` came first.
async fn wait_for_urdf(
    cfg: &NodeConfig,
    ep: &Endpoints,
    node: &Node,
    log: &Logger,
    mut shutdown: impl FusedFuture<Output = ()> + Unpin,
) -> Option<Scene> {
    let topic = &cfg.topics.robot_description;
    let rd_sub = ep.robot_description.as_ref().expect("subscribed when no urdf_file");
    let rd_stream = rd_sub.async_stream().fuse();
    pin_mut!(rd_stream);
    log.log(
        Some(node),
        LogLevel::Info,
        &format!(
            "no urdf_file parameter and no urdf: in {}: waiting for the URDF on {topic}",
            cfg.config_file.display()
        ),
    );
    let mut reminder = tokio::time::interval(Duration::from_secs(5));
    reminder.tick().await;
    loop {
        futures::select! {
            m = rd_stream.select_next_some() => match m {
                Ok((msg, _)) => match Scene::load_urdf_xml(&msg.data, &cfg.config_file, &[]) {
                    Ok(s) => return Some(s),
                    Err(e) => log.log(Some(node), LogLevel::Error, &format!("the URDF on {topic} is unusable: {e}; waiting for another")),
                },
                Err(e) => log.log(Some(node), LogLevel::Warn, &format!("undecodable message on {topic}: {e}")),
            },
            _ = reminder.tick().fuse() => log.log(Some(node), LogLevel::Warn, &format!("still waiting for the URDF on {topic}")),
            _ = shutdown => return None,
        }
    }
}
