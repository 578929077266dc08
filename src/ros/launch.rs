//! `link_distance node`: from the command line launch_ros builds (and the ROS environment) to a
//! running node, with every mistake reported before any DDS traffic starts.

use std::ffi::OsString;
use std::path::PathBuf;
use std::process::ExitCode;

use ros2_client::log::LogLevel as RosLogLevel;
use ros2_client::{ParameterValue, ServiceMapping};

use super::args::{DiscoveryRange, LogLevel, RosArgs, RosEnv, ServiceMappingKind};
use super::dds::DiscoveryScope;
use super::node::{run_node, NodeConfig, Topics};
use super::params::NodeParams;

/// Default node name (launch files and `-r __node:=` change it).
pub const DEFAULT_NODE_NAME: &str = "link_distance_monitor";

/// Why the node did not start.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    #[error("command line: {0}")]
    Args(#[from] super::args::RosArgsError),
    #[error("environment: {0}")]
    Env(#[from] super::args::EnvError),
    #[error("parameter: {0}")]
    Param(#[from] super::params::ParamError),
    #[error(
        "unexpected argument {0:?}: the node takes its options as ROS parameters, e.g. \
         `link_distance node --ros-args -p config_file:=pairs.yaml` (see `link_distance node --help`)"
    )]
    Unexpected(String),
}

/// The text of `link_distance node --help`: usage and every parameter.
pub fn help_text() -> String {
    let mut s = String::from(
        "Run the ROS 2 node (what `ros2 run link_distance_monitor link_distance_monitor_node` starts).\n\n\
         Usage: link_distance node --ros-args [-r __node:=NAME] [-r __ns:=/NS] [-r /tf:=/other/tf]\n\
         \x20                        [-p NAME:=VALUE ...] [--params-file FILE] [--log-level LEVEL]\n\n\
         Environment: ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE (LOCALHOST keeps every packet on\n\
         this machine), ROS_LOCALHOST_ONLY, RMW_IMPLEMENTATION (picks the service mapping).\n\n\
         Publishes ~/distances (link_distance_monitor/msg/PairDistanceArray), ~/markers\n\
         (visualization_msgs/msg/MarkerArray), /diagnostics, /rosout; serves ~/query_distances\n\
         (link_distance_monitor/srv/QueryDistances).\n\n\
         The URDF: the urdf_file parameter if it is set, else the urdf: of the pairs config\n\
         (config_file), else the first usable URDF on robot_description_topic. The start-up log\n\
         and the ready line say which was used.\n\nParameters:\n",
    );
    for d in NodeParams::descriptors() {
        let ro = if d.read_only { ", read-only" } else { "" };
        s.push_str(&format!(
            "  {:<26} {:?} (default {:?}{ro})\n      {}\n",
            d.name, d.param_type, d.default, d.description
        ));
    }
    s
}

fn ros_level(l: LogLevel) -> RosLogLevel {
    match l {
        LogLevel::Debug => RosLogLevel::Debug,
        LogLevel::Unset | LogLevel::Info => RosLogLevel::Info,
        LogLevel::Warn => RosLogLevel::Warn,
        LogLevel::Error => RosLogLevel::Error,
        LogLevel::Fatal => RosLogLevel::Fatal,
    }
}

/// Resolves the command line and the environment into a [`NodeConfig`], plus the notes to print
/// at start-up (deprecations, ignored parameters).
pub fn node_config(args: &RosArgs, env: &RosEnv) -> Result<(NodeConfig, Vec<String>), LaunchError> {
    if let Some(a) = args.program_args.first() {
        return Err(LaunchError::Unexpected(a.clone()));
    }
    let id = args.node_identity(DEFAULT_NODE_NAME, "/")?;
    let overrides = args.parameter_overrides(&id.fqn)?;
    let params = NodeParams::from_overrides(&overrides)?;
    params.validate()?;
    let config_file = params.require_config_file()?.to_path_buf();
    let mut notes: Vec<String> = args.warnings.clone();
    notes.extend(env.notes.iter().cloned());
    for (n, _) in &params.ignored {
        notes.push(format!("parameter {n:?} is accepted and not used by this node"));
    }
    let topics = Topics {
        tf: args.resolve_topic(&id, &params.tf_topic)?,
        tf_static: args.resolve_topic(&id, &params.tf_static_topic)?,
        joint_states: args.resolve_topic(&id, &params.joint_states_topic)?,
        robot_description: args.resolve_topic(&id, &params.robot_description_topic)?,
        clock: args.resolve_topic(&id, "/clock")?,
        distances: args.resolve_topic(&id, "~/distances")?,
        markers: args.resolve_topic(&id, "~/markers")?,
        diagnostics: args.resolve_topic(&id, "/diagnostics")?,
        query_service: args.resolve_service(&id, "~/query_distances")?,
    };
    let discovery = match env.discovery_range {
        DiscoveryRange::Localhost => DiscoveryScope::Localhost,
        DiscoveryRange::Off => {
            notes.push("ROS_AUTOMATIC_DISCOVERY_RANGE=OFF: discovery is limited to this host (loopback)".into());
            DiscoveryScope::Localhost
        }
        DiscoveryRange::Subnet | DiscoveryRange::SystemDefault => DiscoveryScope::Network,
    };
    if !env.static_peers.is_empty() {
        notes.push(format!(
            "ROS_STATIC_PEERS {:?} is not supported by this node's DDS and is ignored",
            env.static_peers
        ));
    }
    let level = args
        .logger_levels
        .iter()
        .rev()
        .find(|(n, _)| *n == id.name || *n == id.fqn.trim_start_matches('/'))
        .map(|(_, l)| *l)
        .or(args.default_log_level)
        .unwrap_or(LogLevel::Info);
    let declared: Vec<(String, ParameterValue)> = NodeParams::list()
        .into_iter()
        .filter_map(|n| params.get(n).map(|v| (n.to_string(), ParameterValue::from(&v))))
        .collect();
    let cfg = NodeConfig {
        node_name: id.name.clone(),
        namespace: id.namespace.clone(),
        domain_id: env.domain_id as u16,
        discovery,
        service_mapping: match env.service_mapping {
            ServiceMappingKind::Enhanced => ServiceMapping::Enhanced,
            ServiceMappingKind::Cyclone => ServiceMapping::Cyclone,
            ServiceMappingKind::Basic => ServiceMapping::Basic,
        },
        topics,
        urdf_file: if params.urdf_file.trim().is_empty() { None } else { Some(PathBuf::from(&params.urdf_file)) },
        config_file,
        params: params.clone(),
        log_level: ros_level(level),
        declared_parameters: declared,
        print_status: false,
    };
    Ok((cfg, notes))
}

/// Waits for Ctrl-C (SIGINT) or SIGTERM.
pub async fn shutdown_signal() {
    let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {}
        _ = async { match term.as_mut() { Some(t) => { t.recv().await; } None => std::future::pending::<()>().await } } => {}
    }
}

/// `link_distance node ARGS...`: exit 0 after a clean shutdown, 2 for a bad command line,
/// parameter or environment, 1 when the node failed.
pub fn node_main(argv: Vec<OsString>) -> ExitCode {
    if argv.iter().any(|a| a == "--help" || a == "-h") && !argv.iter().any(|a| a == "--ros-args") {
        print!("{}", help_text());
        return ExitCode::SUCCESS;
    }
    let parsed = RosArgs::parse_os(argv).map_err(LaunchError::from).and_then(|a| {
        let env = RosEnv::from_process()?;
        node_config(&a, &env)
    });
    let (cfg, notes) = match parsed {
        Ok(c) => c,
        Err(e) => {
            eprintln!("[ERROR] [{DEFAULT_NODE_NAME}]: {e}");
            return ExitCode::from(2);
        }
    };
    for n in notes {
        eprintln!("[WARN] [{}]: {n}", cfg.node_name);
    }
    let rt = match tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build() {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("[FATAL] [{}]: cannot start the async runtime: {e}", cfg.node_name);
            return ExitCode::from(1);
        }
    };
    let name = cfg.node_name.clone();
    match rt.block_on(run_node(cfg, shutdown_signal())) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("[FATAL] [{name}]: {e}");
            ExitCode::from(1)
        }
    }
}
