//! `metadata.yaml` of a rosbag2 folder, and the QoS profiles found in it.
//!
//! Read leniently across format versions 1..=9: every field this reader does not need is
//! optional and unknown fields are ignored, because each ROS distribution added some
//! (`files`, `custom_data`, `ros_distro`, `type_description_hash`, ...). Two things changed
//! shape and are handled explicitly:
//! - `offered_qos_profiles` is a YAML *string* holding a list up to version 8 and a YAML *list*
//!   from version 9 on. Both become the same text (a YAML list) in [`TopicMeta::offered_qos`].
//! - a QoS `durability` is an integer (rmw enum: 1 = transient_local) up to version 8 and a name
//!   (`transient_local`) from version 9 on.

use serde::{Deserialize, Serialize};
use serde_norway::Value;

/// The whole file: one top-level key.
#[derive(Debug, Clone, Deserialize, Serialize)]
pub struct MetadataFile {
    pub rosbag2_bagfile_information: BagInformation,
}

#[derive(Debug, Clone, Default, Deserialize, Serialize)]
pub struct Nanoseconds {
    #[serde(default)]
    pub nanoseconds: i64,
}

#[derive(Debug, Clone, Default, Deserialize, Serialize)]
pub struct NanosecondsSinceEpoch {
    #[serde(default)]
    pub nanoseconds_since_epoch: i64,
}

/// `rosbag2_bagfile_information`.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
pub struct BagInformation {
    #[serde(default)]
    pub version: u32,
    #[serde(default)]
    pub storage_identifier: String,
    #[serde(default)]
    pub duration: Option<Nanoseconds>,
    #[serde(default)]
    pub starting_time: Option<NanosecondsSinceEpoch>,
    #[serde(default)]
    pub message_count: Option<u64>,
    #[serde(default)]
    pub topics_with_message_count: Vec<TopicWithCount>,
    /// `""`, `none`, `file` or `message` (case-insensitive).
    #[serde(default)]
    pub compression_mode: Option<String>,
    #[serde(default)]
    pub compression_format: Option<String>,
    #[serde(default)]
    pub relative_file_paths: Vec<String>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub files: Vec<FileInfo>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub custom_data: Option<Value>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ros_distro: Option<String>,
}

#[derive(Debug, Clone, Default, Deserialize, Serialize)]
pub struct FileInfo {
    pub path: String,
    #[serde(default)]
    pub starting_time: NanosecondsSinceEpoch,
    #[serde(default)]
    pub duration: Nanoseconds,
    #[serde(default)]
    pub message_count: u64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
pub struct TopicWithCount {
    pub topic_metadata: TopicMeta,
    #[serde(default)]
    pub message_count: u64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
pub struct TopicMeta {
    pub name: String,
    #[serde(rename = "type")]
    pub type_name: String,
    #[serde(default)]
    pub serialization_format: String,
    /// A string (versions <= 8) or a list (version 9); see [`qos_text`].
    #[serde(default)]
    pub offered_qos_profiles: Value,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub type_description_hash: Option<String>,
}

impl TopicMeta {
    /// The offered QoS profiles as YAML text of a list, whatever the version; `None` if empty.
    pub fn offered_qos(&self) -> Option<String> {
        qos_text(&self.offered_qos_profiles)
    }
}

/// Normalises an `offered_qos_profiles` value (string or list) to YAML text; `None` when absent
/// or empty.
pub fn qos_text(value: &Value) -> Option<String> {
    match value {
        Value::Null => None,
        Value::String(s) if s.trim().is_empty() || s.trim() == "[]" => None,
        Value::String(s) => Some(s.clone()),
        Value::Sequence(seq) if seq.is_empty() => None,
        other => serde_norway::to_string(other).ok().map(|s| s.trim_end().to_string()),
    }
}

/// Parses QoS profile text (a YAML list of profiles, as stored in rosbag2 metadata, MCAP channel
/// metadata and the sqlite `topics` table) into a YAML value; unparsable text gives `None`.
pub fn parse_qos(text: &str) -> Option<Value> {
    serde_norway::from_str::<Value>(text).ok()
}

/// True if any offered profile has durability transient_local (`1` in the rmw enum before
/// version 9, `transient_local` from version 9 on). Such a topic is "latched": a player must
/// republish it with transient_local durability so late subscribers get it (`/tf_static`).
pub fn qos_is_transient_local(text: &str) -> bool {
    let Some(value) = parse_qos(text) else { return false };
    let profiles: Vec<&Value> = match &value {
        Value::Sequence(seq) => seq.iter().collect(),
        Value::Mapping(_) => vec![&value],
        _ => Vec::new(),
    };
    profiles.iter().any(|p| match p.get("durability") {
        Some(Value::Number(n)) => n.as_u64() == Some(1),
        Some(Value::String(s)) => s.eq_ignore_ascii_case("transient_local"),
        _ => false,
    })
}

/// Offered-QoS text of one reliable keep-last profile in the version-9 spelling (names instead
/// of enum numbers), with rmw's "infinite" durations: `offered_qos_yaml(1, true)` is `/tf_static`
/// as robot_state_publisher offers it, `offered_qos_yaml(100, false)` an ordinary `/tf`.
pub fn offered_qos_yaml(depth: u32, transient_local: bool) -> String {
    let durability = if transient_local { "transient_local" } else { "volatile" };
    let infinite = "\n    sec: 9223372036\n    nsec: 854775807";
    format!(
        "- history: keep_last\n  depth: {depth}\n  reliability: reliable\n  durability: {durability}\n  deadline:{infinite}\n  lifespan:{infinite}\n  liveliness: automatic\n  liveliness_lease_duration:{infinite}\n  avoid_ros_namespace_conventions: false"
    )
}
