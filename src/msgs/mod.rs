//! ROS 2 messages as plain serde structs: the standard ones the node reads and writes and this
//! package's own interfaces. No DDS here: the bag reader, the offline replay and the node all
//! share these types, and CDR (de)serialisation is positional, so each struct lists its fields
//! in `.msg` order.

pub mod definitions;
pub mod interfaces;
pub mod standard;
pub mod type_hash;

pub use interfaces::{PairDistance, PairDistanceArray, QueryDistancesRequest, QueryDistancesResponse};
pub use standard::*;

/// A message type with its ROS name.
pub trait RosMessage: serde::Serialize + serde::de::DeserializeOwned {
    /// `pkg/msg/Type`.
    const TYPE_NAME: &'static str;

    /// The DDS type name ROS 2 uses on the wire: `pkg::msg::dds_::Type_`.
    fn dds_type_name() -> String {
        dds_type_name(Self::TYPE_NAME)
    }

    /// Concatenated `.msg` definition (the MCAP `ros2msg` schema).
    fn definition() -> String {
        definitions::concatenated_definition(Self::TYPE_NAME)
            .unwrap_or_else(|| panic!("no definition for {} (add it to msgs::definitions)", Self::TYPE_NAME))
    }
}

/// `pkg/msg/Type` → `pkg::msg::dds_::Type_`.
pub fn dds_type_name(type_name: &str) -> String {
    let mut parts: Vec<&str> = type_name.split('/').collect();
    let last = parts.pop().unwrap_or("");
    format!("{}::dds_::{last}_", parts.join("::"))
}

macro_rules! ros_message {
    ($($ty:ty => $name:literal),* $(,)?) => {
        $(impl RosMessage for $ty { const TYPE_NAME: &'static str = $name; })*
    };
}

ros_message! {
    Time => "builtin_interfaces/msg/Time",
    Header => "std_msgs/msg/Header",
    Clock => "rosgraph_msgs/msg/Clock",
    StringMsg => "std_msgs/msg/String",
    Point => "geometry_msgs/msg/Point",
    Pose => "geometry_msgs/msg/Pose",
    TransformStamped => "geometry_msgs/msg/TransformStamped",
    TFMessage => "tf2_msgs/msg/TFMessage",
    JointState => "sensor_msgs/msg/JointState",
    Marker => "visualization_msgs/msg/Marker",
    MarkerArray => "visualization_msgs/msg/MarkerArray",
    DiagnosticArray => "diagnostic_msgs/msg/DiagnosticArray",
    Log => "rcl_interfaces/msg/Log",
    PairDistance => "link_distance_monitor/msg/PairDistance",
    PairDistanceArray => "link_distance_monitor/msg/PairDistanceArray",
}
