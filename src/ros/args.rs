//! The ROS 2 command line (`--ros-args ... [--]`), parsed with rcl's semantics because
//! ros2-client does not parse it: the node gets exactly what `ros2 run` and launch_ros pass.
//!
//! Grammar (rcl `arguments.c`, `rcl_parse_arguments`):
//! - `--ros-args` opens a ROS section, `--` closes it; several sections are allowed and a
//!   `--ros-args` inside a section is ignored. Everything outside is the program's own.
//! - In a section: `-r/--remap RULE`, `-p/--param [node:]name:=value`, `--params-file FILE`,
//!   `--log-level [logger:=]LEVEL`, `--log-config-file FILE`, `-e/--enclave NAME`,
//!   `--enable-/--disable-` `stdout-logs`, `rosout-logs`, `external-lib-logs`. A flag without its
//!   value, an invalid value, or any other argument is an error (rclcpp and rclpy refuse unknown
//!   ROS arguments).
//! - Outside a section, an argument that is a valid remap rule (`from:=to`, `__ns:=/x`) is still
//!   taken as one, with a deprecation warning, as rcl (Jazzy) does; it is not passed on.
//!
//! Parameters from files and `-p` are kept in one store in command-line order; see
//! [`param_store`] for how rclcpp resolves them for a node (a later *node-name entry* wins).

mod env;
mod names;
mod param_store;
mod remap;

use std::path::PathBuf;

use thiserror::Error;

pub use env::{DiscoveryRange, EnvError, RmwImplementation, RosEnv, ServiceMappingKind, MAX_DOMAIN_ID};
pub use names::{expand_topic_name, node_fqn, validate_namespace, validate_node_name};
pub use remap::{RemapKind, RemapRule};

use crate::ros::params::ParamValue;
use param_store::ParamStore;

/// A logging severity (rcutils names, matched case-insensitively).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum LogLevel {
    Unset,
    Debug,
    Info,
    Warn,
    Error,
    Fatal,
}

impl LogLevel {
    pub fn parse(s: &str) -> Option<LogLevel> {
        Some(match s.to_ascii_uppercase().as_str() {
            "UNSET" => LogLevel::Unset,
            "DEBUG" => LogLevel::Debug,
            "INFO" => LogLevel::Info,
            "WARN" => LogLevel::Warn,
            "ERROR" => LogLevel::Error,
            "FATAL" => LogLevel::Fatal,
            _ => return None,
        })
    }
}

/// The node's name, namespace and fully qualified name after `__node`/`__ns` remaps.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NodeIdentity {
    pub name: String,
    pub namespace: String,
    pub fqn: String,
}

/// Largest `--params-file`, in bytes (4 MiB; the parameters of a whole launch are a few kB).
/// Beyond it the file is refused unread; a directory, FIFO or device is refused by name.
pub const MAX_PARAMS_FILE_BYTES: u64 = 4 * 1024 * 1024;

/// What went wrong on the command line. `position` is the 0-based index in the argument list
/// given to [`RosArgs::parse`].
#[derive(Debug, Error)]
pub enum RosArgsError {
    #[error("argument {position}: '{flag}' needs a value ({expected}) but the command line ends there")]
    MissingValue { flag: String, position: usize, expected: &'static str },
    #[error("argument {position}: '{flag} {value}' is not a valid remap rule: expected {reason}")]
    InvalidRemap { flag: String, value: String, position: usize, reason: String },
    #[error("argument {position}: '{flag} {value}' is not a valid parameter rule: {reason}")]
    InvalidParam { flag: String, value: String, position: usize, reason: String },
    #[error("argument {position}: '{flag} {value}' is not a valid log level: expected LEVEL or logger:=LEVEL with LEVEL one of debug, info, warn, error, fatal, unset")]
    InvalidLogLevel { flag: String, value: String, position: usize },
    #[error("argument {position}: unknown ROS argument '{arg}' inside --ros-args (known: -r/--remap, -p/--param, --params-file, --log-level, --log-config-file, -e/--enclave, --enable-/--disable-{{stdout,rosout,external-lib}}-logs; end the ROS section with '--' to pass arguments to the program)")]
    UnknownRosArg { arg: String, position: usize },
    #[error("argument {position}: cannot be read: {source}")]
    ParamsFileUnreadable { path: PathBuf, position: usize, source: crate::input_file::InputFileError },
    #[error("argument {position}: parameters file '{}', line {line}: {message}", path.display())]
    ParamsFileInvalid { path: PathBuf, position: usize, line: usize, message: String },
    #[error("argument {position} is not valid UTF-8: {lossy}")]
    NotUtf8 { position: usize, lossy: String },
    #[error("node '{fqn}': {message}")]
    NodeParameter { fqn: String, message: String },
    #[error("invalid name: {0}")]
    InvalidName(String),
}

/// The `--enable-X`/`--disable-X` logging switches; `None` when not given (rcl's default then:
/// all enabled).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LogOutputs {
    pub stdout: Option<bool>,
    pub rosout: Option<bool>,
    pub external_lib: Option<bool>,
}

/// The parsed command line.
#[derive(Clone, Debug, Default)]
pub struct RosArgs {
    /// Arguments that are not ROS arguments, in order: the program's own (for clap).
    pub program_args: Vec<String>,
    /// `-r` rules in command-line order.
    pub remaps: Vec<RemapRule>,
    /// `--params-file` paths in order (their content is already in the overrides).
    pub param_files: Vec<PathBuf>,
    /// `--log-level LEVEL` (the last one wins).
    pub default_log_level: Option<LogLevel>,
    /// `--log-level logger:=LEVEL`, in order (a logger given twice keeps the last level).
    pub logger_levels: Vec<(String, LogLevel)>,
    pub log_config_file: Option<PathBuf>,
    pub log_outputs: LogOutputs,
    /// `-e/--enclave` (the last one wins).
    pub enclave: Option<String>,
    /// Notes for the node to log at start-up (deprecated syntax).
    pub warnings: Vec<String>,
    params: ParamStore,
}

/// rcl's flags (`rcl/arguments.h`).
const ROS_ARGS: &str = "--ros-args";
const END_ROS_ARGS: &str = "--";

impl RosArgs {
    /// Parses an argument list that does NOT include the program name (`std::env::args().skip(1)`).
    pub fn parse<I, S>(args: I) -> Result<RosArgs, RosArgsError>
    where
        I: IntoIterator<Item = S>,
        S: AsRef<str>,
    {
        let args: Vec<String> = args.into_iter().map(|s| s.as_ref().to_owned()).collect();
        let mut out = RosArgs::default();
        let mut in_ros = false;
        let mut i = 0;
        while i < args.len() {
            let arg = args[i].as_str();
            if !in_ros {
                if arg == ROS_ARGS {
                    in_ros = true;
                } else if let Ok(rule) = RemapRule::parse(arg) {
                    out.warnings.push(format!("found remap rule '{arg}' outside --ros-args: this syntax is deprecated, use '--ros-args --remap {arg}'"));
                    out.remaps.push(rule);
                } else {
                    out.program_args.push(arg.to_owned());
                }
                i += 1;
                continue;
            }
            match arg {
                ROS_ARGS => {}
                END_ROS_ARGS => in_ros = false,
                "-r" | "--remap" => {
                    let value = value_of(&args, i, "a remap rule from:=to")?;
                    let rule = RemapRule::parse(value).map_err(|reason| RosArgsError::InvalidRemap {
                        flag: arg.into(),
                        value: value.into(),
                        position: i + 1,
                        reason,
                    })?;
                    out.remaps.push(rule);
                    i += 1;
                }
                "-p" | "--param" => {
                    let value = value_of(&args, i, "a parameter rule [node:]name:=value")?;
                    out.params.add_rule(value).map_err(|reason| RosArgsError::InvalidParam {
                        flag: arg.into(),
                        value: value.into(),
                        position: i + 1,
                        reason,
                    })?;
                    i += 1;
                }
                "--params-file" => {
                    let value = value_of(&args, i, "the path of a YAML parameters file")?;
                    out.add_params_file(PathBuf::from(value), i + 1)?;
                    i += 1;
                }
                "--log-level" => {
                    let value = value_of(&args, i, "a log level, or logger:=LEVEL")?;
                    out.add_log_level(value).ok_or_else(|| RosArgsError::InvalidLogLevel {
                        flag: arg.into(),
                        value: value.into(),
                        position: i + 1,
                    })?;
                    i += 1;
                }
                "--log-config-file" => {
                    out.log_config_file =
                        Some(PathBuf::from(value_of(&args, i, "the path of a logging configuration file")?));
                    i += 1;
                }
                "-e" | "--enclave" => {
                    out.enclave = Some(value_of(&args, i, "a security enclave name")?.to_owned());
                    i += 1;
                }
                "--enable-stdout-logs" => out.log_outputs.stdout = Some(true),
                "--disable-stdout-logs" => out.log_outputs.stdout = Some(false),
                "--enable-rosout-logs" => out.log_outputs.rosout = Some(true),
                "--disable-rosout-logs" => out.log_outputs.rosout = Some(false),
                "--enable-external-lib-logs" => out.log_outputs.external_lib = Some(true),
                "--disable-external-lib-logs" => out.log_outputs.external_lib = Some(false),
                _ => return Err(RosArgsError::UnknownRosArg { arg: arg.into(), position: i }),
            }
            i += 1;
        }
        Ok(out)
    }

    /// [`RosArgs::parse`] for `std::env::args_os().skip(1)`; a non-UTF-8 argument is an error.
    pub fn parse_os<I>(args: I) -> Result<RosArgs, RosArgsError>
    where
        I: IntoIterator<Item = std::ffi::OsString>,
    {
        let mut utf8 = Vec::new();
        for (position, a) in args.into_iter().enumerate() {
            match a.into_string() {
                Ok(s) => utf8.push(s),
                Err(bad) => return Err(RosArgsError::NotUtf8 { position, lossy: bad.to_string_lossy().into_owned() }),
            }
        }
        RosArgs::parse(utf8)
    }

    fn add_params_file(&mut self, path: PathBuf, position: usize) -> Result<(), RosArgsError> {
        let text = crate::input_file::read_bounded_text(&path, MAX_PARAMS_FILE_BYTES, "parameters file")
            .map_err(|source| RosArgsError::ParamsFileUnreadable { path: path.clone(), position, source })?;
        let origin = path.display().to_string();
        self.params.add_file_text(&text, &origin).map_err(|e| RosArgsError::ParamsFileInvalid {
            path: path.clone(),
            position,
            line: e.line,
            message: e.message,
        })?;
        self.param_files.push(path);
        Ok(())
    }

    /// `LEVEL` or `logger:=LEVEL` (rcl `_rcl_parse_log_level`); `None` if neither.
    fn add_log_level(&mut self, value: &str) -> Option<()> {
        if let Some((logger, level)) = value.split_once(":=") {
            let level = LogLevel::parse(level)?;
            if logger.is_empty() {
                return None;
            }
            match self.logger_levels.iter_mut().find(|(l, _)| l == logger) {
                Some(slot) => slot.1 = level,
                None => self.logger_levels.push((logger.to_owned(), level)),
            }
        } else {
            self.default_log_level = Some(LogLevel::parse(value)?);
        }
        Some(())
    }

    /// The node's identity: `default_name`/`default_namespace` as the code gives them, after the
    /// `__node` and `__ns` rules (rcl: the name rule is looked up with the original name, the
    /// namespace rule with the remapped one).
    pub fn node_identity(&self, default_name: &str, default_namespace: &str) -> Result<NodeIdentity, RosArgsError> {
        let name = remap::remapped_node_name(&self.remaps, default_name).unwrap_or(default_name).to_owned();
        let namespace = remap::remapped_namespace(&self.remaps, &name).unwrap_or(default_namespace).to_owned();
        validate_node_name(&name).map_err(RosArgsError::InvalidName)?;
        validate_namespace(&namespace).map_err(RosArgsError::InvalidName)?;
        let fqn = node_fqn(&name, &namespace);
        Ok(NodeIdentity { name, namespace, fqn })
    }

    /// Applies the topic remap rules to an already fully qualified topic name, as rcl does: the
    /// first rule (in command-line order) whose node filter admits the node and whose `from`,
    /// expanded against the node (relative names under its namespace, `~` its FQN), equals
    /// `absolute_topic`. Unmatched names come back unchanged.
    pub fn remap_topic(&self, node: &NodeIdentity, absolute_topic: &str) -> String {
        remap::remap_name(&self.remaps, absolute_topic, &node.name, &node.namespace, false)
            .unwrap_or_else(|| absolute_topic.to_owned())
    }

    /// [`RosArgs::remap_topic`] for service names (`rosservice://` and untyped rules).
    pub fn remap_service(&self, node: &NodeIdentity, absolute_service: &str) -> String {
        remap::remap_name(&self.remaps, absolute_service, &node.name, &node.namespace, true)
            .unwrap_or_else(|| absolute_service.to_owned())
    }

    /// Expands `name` (relative, `~/…`, or absolute) for `node`, validates it, then remaps it.
    pub fn resolve_topic(&self, node: &NodeIdentity, name: &str) -> Result<String, RosArgsError> {
        let expanded = expand_topic_name(name, &node.name, &node.namespace).map_err(RosArgsError::InvalidName)?;
        Ok(self.remap_topic(node, &expanded))
    }

    /// [`RosArgs::resolve_topic`] for services.
    pub fn resolve_service(&self, node: &NodeIdentity, name: &str) -> Result<String, RosArgsError> {
        let expanded = expand_topic_name(name, &node.name, &node.namespace).map_err(RosArgsError::InvalidName)?;
        Ok(self.remap_service(node, &expanded))
    }

    /// The parameter overrides (files and `-p`) that apply to the node `fqn`, in the order
    /// rclcpp applies them, each name once with its final value.
    pub fn parameter_overrides(&self, fqn: &str) -> Result<Vec<(String, ParamValue)>, RosArgsError> {
        self.params.resolve(fqn).map_err(|message| RosArgsError::NodeParameter { fqn: fqn.to_owned(), message })
    }

    /// Every stored node-name entry (`/**`, `/ns/node`, ...) with its parameter names, in order;
    /// for diagnostics such as "this file has no entry for your node".
    pub fn parameter_entries(&self) -> Vec<(String, Vec<String>)> {
        self.params.entries().map(|(n, p)| (n.to_owned(), p.iter().map(|(k, _)| k.clone()).collect())).collect()
    }
}

fn value_of<'a>(args: &'a [String], flag_at: usize, expected: &'static str) -> Result<&'a str, RosArgsError> {
    args.get(flag_at + 1).map(String::as_str).ok_or_else(|| RosArgsError::MissingValue {
        flag: args[flag_at].clone(),
        position: flag_at,
        expected,
    })
}
