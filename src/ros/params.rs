//! The node's parameters: typed values (rcl_interfaces `ParameterValue` types), their defaults,
//! descriptions and read-only flags (what `ros2 param describe` shows), and validation.
//!
//! Typing follows rclcpp's static typing with one deliberate leniency: an integer given for a
//! double parameter (`-p publish_rate:=10`, `publish_rate: 10` in YAML) is accepted as that
//! double when it converts exactly (|i| <= 2^53). rclcpp refuses it ("expected [double] got
//! [integer]", ros2/rclcpp#979 asks for this conversion); accepting it here removes the most
//! common start-up failure of ROS 2 nodes without accepting anything ambiguous. Every other type
//! mismatch is an error naming the parameter, the expected and the given type.

use std::fmt;
use std::path::Path;

use thiserror::Error;

use crate::geometry::QueryParams;

/// A parameter value, one variant per rcl_interfaces/ParameterType (NOT_SET excluded: a set
/// parameter always has a value).
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    Bool(bool),
    Integer(i64),
    Double(f64),
    String(String),
    ByteArray(Vec<u8>),
    BoolArray(Vec<bool>),
    IntegerArray(Vec<i64>),
    DoubleArray(Vec<f64>),
    StringArray(Vec<String>),
}

/// rcl_interfaces/ParameterType, with rclcpp's names for messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamType {
    Bool,
    Integer,
    Double,
    String,
    ByteArray,
    BoolArray,
    IntegerArray,
    DoubleArray,
    StringArray,
}

impl fmt::Display for ParamType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ParamType::Bool => "bool",
            ParamType::Integer => "integer",
            ParamType::Double => "double",
            ParamType::String => "string",
            ParamType::ByteArray => "byte_array",
            ParamType::BoolArray => "bool_array",
            ParamType::IntegerArray => "integer_array",
            ParamType::DoubleArray => "double_array",
            ParamType::StringArray => "string_array",
        })
    }
}

impl ParamValue {
    pub fn param_type(&self) -> ParamType {
        match self {
            ParamValue::Bool(_) => ParamType::Bool,
            ParamValue::Integer(_) => ParamType::Integer,
            ParamValue::Double(_) => ParamType::Double,
            ParamValue::String(_) => ParamType::String,
            ParamValue::ByteArray(_) => ParamType::ByteArray,
            ParamValue::BoolArray(_) => ParamType::BoolArray,
            ParamValue::IntegerArray(_) => ParamType::IntegerArray,
            ParamValue::DoubleArray(_) => ParamType::DoubleArray,
            ParamValue::StringArray(_) => ParamType::StringArray,
        }
    }
}

impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Bool(b) => write!(f, "{b}"),
            ParamValue::Integer(i) => write!(f, "{i}"),
            ParamValue::Double(d) => write!(f, "{d:?}"),
            ParamValue::String(s) => write!(f, "'{s}'"),
            ParamValue::ByteArray(v) => write!(f, "{v:?}"),
            ParamValue::BoolArray(v) => write!(f, "{v:?}"),
            ParamValue::IntegerArray(v) => write!(f, "{v:?}"),
            ParamValue::DoubleArray(v) => write!(f, "{v:?}"),
            ParamValue::StringArray(v) => write!(f, "{v:?}"),
        }
    }
}

impl From<&ParamValue> for ros2_client::ParameterValue {
    fn from(v: &ParamValue) -> Self {
        use ros2_client::ParameterValue as R;
        match v {
            ParamValue::Bool(b) => R::Boolean(*b),
            ParamValue::Integer(i) => R::Integer(*i),
            ParamValue::Double(d) => R::Double(*d),
            ParamValue::String(s) => R::String(s.clone()),
            ParamValue::ByteArray(a) => R::ByteArray(a.clone()),
            ParamValue::BoolArray(a) => R::BooleanArray(a.clone()),
            ParamValue::IntegerArray(a) => R::IntegerArray(a.clone()),
            ParamValue::DoubleArray(a) => R::DoubleArray(a.clone()),
            ParamValue::StringArray(a) => R::StringArray(a.clone()),
        }
    }
}

impl TryFrom<&ros2_client::ParameterValue> for ParamValue {
    type Error = ParamError;
    /// `NotSet` (a `ros2 param set` can send it) has no [`ParamValue`].
    fn try_from(v: &ros2_client::ParameterValue) -> Result<Self, ParamError> {
        use ros2_client::ParameterValue as R;
        Ok(match v {
            R::NotSet => return Err(ParamError::NotSet),
            R::Boolean(b) => ParamValue::Bool(*b),
            R::Integer(i) => ParamValue::Integer(*i),
            R::Double(d) => ParamValue::Double(*d),
            R::String(s) => ParamValue::String(s.clone()),
            R::ByteArray(a) => ParamValue::ByteArray(a.clone()),
            R::BooleanArray(a) => ParamValue::BoolArray(a.clone()),
            R::IntegerArray(a) => ParamValue::IntegerArray(a.clone()),
            R::DoubleArray(a) => ParamValue::DoubleArray(a.clone()),
            R::StringArray(a) => ParamValue::StringArray(a.clone()),
        })
    }
}

/// What `ros2 param describe` shows for a parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamDescriptor {
    pub name: &'static str,
    pub param_type: ParamType,
    pub description: &'static str,
    /// Plain-language constraints (rcl_interfaces `additional_constraints`).
    pub constraints: &'static str,
    /// Read-only parameters are fixed at start-up (they shape subscriptions or the scene).
    pub read_only: bool,
    pub default: ParamValue,
}

impl From<&ParamDescriptor> for ros2_client::parameters::ParameterDescriptor {
    fn from(d: &ParamDescriptor) -> Self {
        use ros2_client::parameters::{NumericRange, ParameterDescriptor, ParameterType as T};
        let param_type = match d.param_type {
            ParamType::Bool => T::Bool,
            ParamType::Integer => T::Integer,
            ParamType::Double => T::Double,
            ParamType::String => T::String,
            ParamType::ByteArray => T::ByteArray,
            ParamType::BoolArray => T::BoolArray,
            ParamType::IntegerArray => T::IntegerArray,
            ParamType::DoubleArray => T::DoubleArray,
            ParamType::StringArray => T::StringArray,
        };
        ParameterDescriptor {
            name: d.name.to_owned(),
            param_type,
            description: d.description.to_owned(),
            additional_constraints: d.constraints.to_owned(),
            read_only: d.read_only,
            dynamic_typing: false,
            range: NumericRange::NotSpecified,
        }
    }
}

#[derive(Debug, Error, PartialEq)]
pub enum ParamError {
    #[error("unknown parameter '{name}'; this node's parameters are: {valid}")]
    Unknown { name: String, valid: String },
    #[error("parameter '{name}' is of type {expected}, got {got} {value}")]
    WrongType { name: String, expected: ParamType, got: ParamType, value: String },
    #[error("parameter '{name}' = {value} is invalid: {reason}")]
    Invalid { name: String, value: String, reason: String },
    #[error("parameter '{name}' is read-only: it is fixed at start-up (set it with -p or a params file and restart)")]
    ReadOnly { name: String },
    #[error("parameter '{name}' must be set: {hint}")]
    Missing { name: String, hint: &'static str },
    #[error("a parameter value must be set (got NOT_SET)")]
    NotSet,
}

/// Parameters that ROS tooling passes to every node; accepted and kept aside, never an error.
/// `use_sim_time` is one of ours; `start_type_description_service` is declared by Jazzy rclcpp;
/// `qos_overrides.` is rclcpp's QoS override namespace.
fn is_standard_foreign(name: &str) -> bool {
    name == "start_type_description_service" || name.starts_with("qos_overrides.")
}

/// The node's parameters, typed.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeParams {
    pub urdf_file: String,
    pub config_file: String,
    pub fixed_frame: String,
    pub publish_rate: f64,
    pub max_pose_age: f64,
    pub max_future_stamp: f64,
    pub use_joint_states: bool,
    pub tf_topic: String,
    pub tf_static_topic: String,
    pub joint_states_topic: String,
    pub robot_description_topic: String,
    pub publish_markers: bool,
    pub marker_hulls: bool,
    pub marker_max_distance: f64,
    pub warn_distance: f64,
    /// Pairs whose signed distance is at or above it, and FAR pairs, are left out of the
    /// distances topic; `+inf` (the default) publishes every pair.
    pub publish_threshold: f64,
    pub diagnostics_rate: f64,
    pub warm_start: bool,
    pub publish_jacobians: bool,
    pub eps: f64,
    pub max_descent_steps: i64,
    pub max_swap_iterations: i64,
    pub use_sim_time: bool,
    /// Standard parameters from ROS tooling this node does not use (see module docs), to log.
    pub ignored: Vec<(String, ParamValue)>,
}

impl Default for NodeParams {
    fn default() -> Self {
        let q = QueryParams::default();
        NodeParams {
            urdf_file: String::new(),
            config_file: String::new(),
            fixed_frame: String::new(),
            publish_rate: 0.0,
            max_pose_age: 0.5,
            max_future_stamp: 2.0,
            use_joint_states: false,
            tf_topic: "/tf".into(),
            tf_static_topic: "/tf_static".into(),
            joint_states_topic: "/joint_states".into(),
            robot_description_topic: "/robot_description".into(),
            publish_markers: true,
            marker_hulls: false,
            marker_max_distance: 0.5,
            warn_distance: 0.0,
            publish_threshold: f64::INFINITY,
            diagnostics_rate: 1.0,
            warm_start: true,
            publish_jacobians: false,
            eps: q.eps,
            max_descent_steps: i64::from(q.max_descent_steps),
            max_swap_iterations: i64::from(q.max_swap_iterations),
            use_sim_time: false,
            ignored: Vec::new(),
        }
    }
}

/// Static facts per parameter: (name, type, read_only, description, constraints).
const SPECS: &[(&str, ParamType, bool, &str, &str)] = &[
    ("urdf_file", ParamType::String, true, "Path of the robot's URDF; it comes first. Empty: the pairs config's urdf: key (relative to the config file); if the config has none either, the URDF is taken from the robot_description topic (latched, as robot_state_publisher publishes it).", ""),
    ("config_file", ParamType::String, true, "Path of the pairs YAML: which link pairs (and obstacles) to monitor, hull options; its urdf: is used when urdf_file is empty.", "required"),
    ("fixed_frame", ParamType::String, true, "Frame all distances, points and normals are expressed in. Empty: the URDF's root link.", ""),
    ("publish_rate", ParamType::Double, false, "Rate (Hz) of the distances topic. 0: publish on every complete pose update.", ">= 0"),
    ("max_pose_age", ParamType::Double, false, "A pair whose poses are older than this (s) is reported POSE_STALE instead of computed. 0: no age limit (see max_future_stamp).", ">= 0"),
    ("max_future_stamp", ParamType::Double, false, "A pair whose poses are stamped more than this (s) ahead of the node's clock is reported POSE_STALE: the clocks disagree, so the poses' age cannot be told. Keep it above any post-dating of transforms (Nav2 AMCL stamps map->odom transform_tolerance ahead, 1 s by default). 0: never.", ">= 0"),
    ("use_joint_states", ParamType::Bool, true, "Take link poses from joint_states through the URDF kinematics instead of from /tf.", ""),
    ("tf_topic", ParamType::String, true, "TF topic (remaps apply on top of this name).", "a valid topic name"),
    ("tf_static_topic", ParamType::String, true, "Static TF topic (remaps apply on top of this name).", "a valid topic name"),
    ("joint_states_topic", ParamType::String, true, "sensor_msgs/JointState topic, read when use_joint_states is true.", "a valid topic name"),
    ("robot_description_topic", ParamType::String, true, "Topic of the URDF string, read only when urdf_file is empty and the pairs config has no urdf:.", "a valid topic name"),
    ("publish_markers", ParamType::Bool, false, "Publish visualization_msgs/MarkerArray lines between the closest points.", ""),
    ("marker_hulls", ParamType::Bool, false, "Also publish the convex hulls as triangle-list markers.", ""),
    ("marker_max_distance", ParamType::Double, false, "Distance (m) at which marker lines turn fully green (red at 0).", "> 0"),
    ("warn_distance", ParamType::Double, false, "A pair closer than this (m) is WARN in /diagnostics, unless its pairs config entry sets its own warn_distance. 0: no distance warnings.", ">= 0"),
    ("publish_threshold", ParamType::Double, false, "Publish on the distances topic only the pairs whose signed distance is below this (m), plus those without a distance for a reason other than max_distance (pose missing, stale, not computed); FAR pairs are left out. .inf: publish every pair.", "finite or .inf"),
    ("diagnostics_rate", ParamType::Double, false, "Rate (Hz) of the /diagnostics status.", "> 0"),
    ("warm_start", ParamType::Bool, false, "Start each pair's QLDPA query from the previous update's face pair.", ""),
    ("publish_jacobians", ParamType::Bool, true, "Give every computed pair its gradient row d(signed_distance)/dq over the robot's independent joints (msg/PairDistance.msg: jacobian, jacobian_status, distance_rate) and the array the joint names, positions and velocities. Under /tf input, /joint_states is then also read, for joint velocities only.", ""),
    ("eps", ParamType::Double, false, "Convergence threshold (m) of QLDPA's swap steps.", "> 0"),
    ("max_descent_steps", ParamType::Integer, false, "Safety bound on QLDPA descent moves per query.", "1 .. 4294967295"),
    ("max_swap_iterations", ParamType::Integer, false, "Safety bound on QLDPA swap iterations per query.", "1 .. 4294967295"),
    ("use_sim_time", ParamType::Bool, true, "Use /clock for time stamps (launch files pass it to every node).", ""),
];

/// Largest integer an f64 holds exactly.
const EXACT_INT_IN_F64: i64 = 1 << 53;

impl NodeParams {
    /// The names of this node's parameters, in declaration order.
    pub fn list() -> Vec<&'static str> {
        SPECS.iter().map(|s| s.0).collect()
    }

    /// Every parameter with its type, description, read-only flag and default.
    pub fn descriptors() -> Vec<ParamDescriptor> {
        let defaults = NodeParams::default();
        SPECS
            .iter()
            .map(|&(name, param_type, read_only, description, constraints)| ParamDescriptor {
                name,
                param_type,
                description,
                constraints,
                read_only,
                default: defaults.get(name).unwrap_or(ParamValue::Bool(false)),
            })
            .collect()
    }

    /// Defaults overridden by `overrides` (in order; a later value for a name wins), validated.
    pub fn from_overrides(overrides: &[(String, ParamValue)]) -> Result<NodeParams, ParamError> {
        let mut p = NodeParams::default();
        for (name, value) in overrides {
            if is_standard_foreign(name) {
                p.ignored.retain(|(n, _)| n != name);
                p.ignored.push((name.clone(), value.clone()));
                continue;
            }
            p.assign(name, value)?;
        }
        p.validate()?;
        Ok(p)
    }

    /// The current value of `name`.
    pub fn get(&self, name: &str) -> Option<ParamValue> {
        use ParamValue::*;
        Some(match name {
            "urdf_file" => String(self.urdf_file.clone()),
            "config_file" => String(self.config_file.clone()),
            "fixed_frame" => String(self.fixed_frame.clone()),
            "publish_rate" => Double(self.publish_rate),
            "max_pose_age" => Double(self.max_pose_age),
            "max_future_stamp" => Double(self.max_future_stamp),
            "use_joint_states" => Bool(self.use_joint_states),
            "tf_topic" => String(self.tf_topic.clone()),
            "tf_static_topic" => String(self.tf_static_topic.clone()),
            "joint_states_topic" => String(self.joint_states_topic.clone()),
            "robot_description_topic" => String(self.robot_description_topic.clone()),
            "publish_markers" => Bool(self.publish_markers),
            "marker_hulls" => Bool(self.marker_hulls),
            "marker_max_distance" => Double(self.marker_max_distance),
            "warn_distance" => Double(self.warn_distance),
            "publish_threshold" => Double(self.publish_threshold),
            "diagnostics_rate" => Double(self.diagnostics_rate),
            "warm_start" => Bool(self.warm_start),
            "publish_jacobians" => Bool(self.publish_jacobians),
            "eps" => Double(self.eps),
            "max_descent_steps" => Integer(self.max_descent_steps),
            "max_swap_iterations" => Integer(self.max_swap_iterations),
            "use_sim_time" => Bool(self.use_sim_time),
            _ => return None,
        })
    }

    /// A run-time change (`ros2 param set`): type-checked, refused for read-only parameters,
    /// validated; on any error nothing changes.
    pub fn set(&mut self, name: &str, value: ParamValue) -> Result<(), ParamError> {
        let spec = spec(name)?;
        if spec.2 {
            return Err(ParamError::ReadOnly { name: name.to_owned() });
        }
        let mut next = self.clone();
        next.assign(name, &value)?;
        next.validate()?;
        *self = next;
        Ok(())
    }

    /// `config_file` must name the pairs file before the node can start.
    pub fn require_config_file(&self) -> Result<&Path, ParamError> {
        if self.config_file.trim().is_empty() {
            return Err(ParamError::Missing {
                name: "config_file".into(),
                hint: "the pairs YAML listing the link pairs to monitor, e.g. -p config_file:=/path/to/pairs.yaml (the package's launch file defaults to its demo_pairs.yaml)",
            });
        }
        Ok(Path::new(&self.config_file))
    }

    /// The `QueryParams` for QLDPA: the defaults with this node's eps and bounds.
    pub fn query_params(&self) -> QueryParams {
        QueryParams {
            eps: self.eps,
            // validate() keeps both within u32.
            max_descent_steps: u32::try_from(self.max_descent_steps).unwrap_or(u32::MAX),
            max_swap_iterations: u32::try_from(self.max_swap_iterations).unwrap_or(u32::MAX),
            ..QueryParams::default()
        }
    }

    fn assign(&mut self, name: &str, value: &ParamValue) -> Result<(), ParamError> {
        let (_, expected, ..) = spec(name)?;
        let wrong = || ParamError::WrongType {
            name: name.to_owned(),
            expected: *expected,
            got: value.param_type(),
            value: value.to_string(),
        };
        match expected {
            ParamType::String => {
                let ParamValue::String(s) = value else { return Err(wrong()) };
                *self.string_field(name) = s.clone();
            }
            ParamType::Bool => {
                let ParamValue::Bool(b) = value else { return Err(wrong()) };
                *self.bool_field(name) = *b;
            }
            ParamType::Double => {
                let d = match value {
                    ParamValue::Double(d) => *d,
                    ParamValue::Integer(i) if i.abs() <= EXACT_INT_IN_F64 => *i as f64,
                    _ => return Err(wrong()),
                };
                *self.double_field(name) = d;
            }
            ParamType::Integer => {
                let ParamValue::Integer(i) = value else { return Err(wrong()) };
                *self.integer_field(name) = *i;
            }
            _ => return Err(wrong()),
        }
        Ok(())
    }

    fn string_field(&mut self, name: &str) -> &mut String {
        match name {
            "urdf_file" => &mut self.urdf_file,
            "config_file" => &mut self.config_file,
            "fixed_frame" => &mut self.fixed_frame,
            "tf_topic" => &mut self.tf_topic,
            "tf_static_topic" => &mut self.tf_static_topic,
            "joint_states_topic" => &mut self.joint_states_topic,
            _ => &mut self.robot_description_topic,
        }
    }
    fn bool_field(&mut self, name: &str) -> &mut bool {
        match name {
            "use_joint_states" => &mut self.use_joint_states,
            "publish_markers" => &mut self.publish_markers,
            "marker_hulls" => &mut self.marker_hulls,
            "warm_start" => &mut self.warm_start,
            "publish_jacobians" => &mut self.publish_jacobians,
            _ => &mut self.use_sim_time,
        }
    }
    fn double_field(&mut self, name: &str) -> &mut f64 {
        match name {
            "publish_rate" => &mut self.publish_rate,
            "max_pose_age" => &mut self.max_pose_age,
            "max_future_stamp" => &mut self.max_future_stamp,
            "marker_max_distance" => &mut self.marker_max_distance,
            "warn_distance" => &mut self.warn_distance,
            "publish_threshold" => &mut self.publish_threshold,
            "diagnostics_rate" => &mut self.diagnostics_rate,
            _ => &mut self.eps,
        }
    }
    fn integer_field(&mut self, name: &str) -> &mut i64 {
        match name {
            "max_descent_steps" => &mut self.max_descent_steps,
            _ => &mut self.max_swap_iterations,
        }
    }

    /// Checks every value against its constraint; the first violation is the error.
    pub fn validate(&self) -> Result<(), ParamError> {
        let invalid = |name: &str, value: String, reason: &str| {
            Err(ParamError::Invalid { name: name.to_owned(), value, reason: reason.to_owned() })
        };
        for (name, v, strictly_positive) in [
            ("publish_rate", self.publish_rate, false),
            ("max_pose_age", self.max_pose_age, false),
            ("max_future_stamp", self.max_future_stamp, false),
            ("marker_max_distance", self.marker_max_distance, true),
            ("warn_distance", self.warn_distance, false),
            ("diagnostics_rate", self.diagnostics_rate, true),
            ("eps", self.eps, true),
        ] {
            if !v.is_finite() {
                return invalid(name, format!("{v:?}"), "must be a finite number");
            }
            if strictly_positive && v <= 0.0 {
                return invalid(name, format!("{v:?}"), "must be > 0");
            }
            if v < 0.0 {
                return invalid(name, format!("{v:?}"), "must be >= 0");
            }
        }
        // Any finite signed distance (negative: only overlaps deeper than its magnitude), or +inf.
        if self.publish_threshold.is_nan() || self.publish_threshold == f64::NEG_INFINITY {
            return invalid(
                "publish_threshold",
                format!("{:?}", self.publish_threshold),
                "must be a finite number of metres, or .inf to publish every pair",
            );
        }
        for (name, v) in
            [("max_descent_steps", self.max_descent_steps), ("max_swap_iterations", self.max_swap_iterations)]
        {
            if v < 1 || v > i64::from(u32::MAX) {
                return invalid(name, v.to_string(), "must be in 1 .. 4294967295");
            }
        }
        for (name, topic) in [
            ("tf_topic", &self.tf_topic),
            ("tf_static_topic", &self.tf_static_topic),
            ("joint_states_topic", &self.joint_states_topic),
            ("robot_description_topic", &self.robot_description_topic),
        ] {
            // Syntax only: relative and `~` names are valid and expanded for the node later.
            if let Err(reason) = crate::ros::args::expand_topic_name(topic, "node", "/") {
                return invalid(name, format!("'{topic}'"), &reason);
            }
        }
        Ok(())
    }
}

fn spec(name: &str) -> Result<&'static (&'static str, ParamType, bool, &'static str, &'static str), ParamError> {
    SPECS
        .iter()
        .find(|s| s.0 == name)
        .ok_or_else(|| ParamError::Unknown { name: name.to_owned(), valid: NodeParams::list().join(", ") })
}
