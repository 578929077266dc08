//! The ROS 2 command line, parameters files and the node's parameter model.
//!
//! Command lines are the ones launch_ros (Jazzy) builds, from `launch_ros/actions/node.py`:
//! - `Node.__init__`: `cmd = [executable] + arguments`, then `['--ros-args'] + ros_arguments`
//!   when given, then `'--ros-args'` and `['-r', '__node:=<name>']` when `name` is given;
//! - `Node._perform_substitutions`: `['-r', '__ns:=<ns>']` (namespace made absolute), then per
//!   `parameters` element `['--params-file', path]` (a dict is first written by
//!   `_create_params_file_from_dict` as `yaml.dump({'/**': {'ros__parameters': params}},
//!   default_flow_style=False)`) or `['-p', 'name:=value']`, then `['-r', 'src:=dst']` per
//!   remapping.
//!
//! Our installed `link_distance_monitor_node` wrapper runs `link_distance node "$@"`, so the
//! binary's arguments (after the program name) start with `node`.

mod errors;
mod launch;
mod node_params;
mod params_files;
mod remapping;

use link_distance_monitor::ros::args::{
    DiscoveryRange, EnvError, LogLevel, NodeIdentity, RemapKind, RmwImplementation, RosArgs, RosArgsError, RosEnv,
    ServiceMappingKind,
};
use link_distance_monitor::ros::params::{NodeParams, ParamError, ParamType, ParamValue};
use proptest::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

fn write_temp(name: &str, text: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let dir = std::env::temp_dir().join(format!("ros_args_test_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{}_{name}", N.fetch_add(1, Ordering::SeqCst)));
    std::fs::write(&path, text).unwrap();
    path
}

fn repo_file(rel: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel).display().to_string()
}

fn args(v: &[&str]) -> RosArgs {
    RosArgs::parse(v).unwrap_or_else(|e| panic!("{v:?} should parse: {e}"))
}

fn parse_err(v: &[&str]) -> RosArgsError {
    match RosArgs::parse(v) {
        Ok(a) => panic!("{v:?} should fail, parsed {a:?}"),
        Err(e) => e,
    }
}

fn overrides(a: &RosArgs, fqn: &str) -> HashMap<String, ParamValue> {
    a.parameter_overrides(fqn).unwrap().into_iter().collect()
}

fn one_param(value: &str) -> ParamValue {
    let a = args(&["--ros-args", "-p", &format!("x:={value}")]);
    let o = overrides(&a, "/n");
    o["x"].clone()
}

fn root_node(a: &RosArgs) -> NodeIdentity {
    a.node_identity("link_distance_monitor", "/").unwrap()
}
