//! Writing rosbag2 bags in MCAP storage.
//!
//! [`McapBagWriter::create`] makes the bag folder `NAME/` with `NAME_0.mcap` (what
//! `ros2 bag record -s mcap` names its first file) and, on [`McapBagWriter::finish`], a
//! `metadata.yaml` in the version-9 layout (`offered_qos_profiles` as a YAML list, `files`,
//! `custom_data`, `ros_distro`). The MCAP file uses profile `ros2`, one schema per message type
//! with encoding `ros2msg` (the concatenated `.msg` definition, see [`concat_definitions`]),
//! channels with message encoding `cdr` and the channel metadata key `offered_qos_profiles`
//! (YAML text), zstd-compressed chunks, and the summary section with statistics and indexes.
//! A `rosbag2` metadata record holds the same information as metadata.yaml, as rosbag2 writes.
//!
//! Each topic's `type_description_hash` is the type's RIHS01 hash (see
//! [`crate::msgs::type_hash`]), as Jazzy's rosbag2 writes it; a type the crate has no definition
//! of gets an empty hash, which rosbag2 and `rosbags` accept (Humble bags have none).

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use serde_norway::Value;

use super::error::BagError;
use super::metadata::{
    parse_qos, BagInformation, FileInfo, MetadataFile, Nanoseconds, NanosecondsSinceEpoch, TopicMeta, TopicWithCount,
};
use crate::msgs::type_hash::rihs01;

/// The separator line between the main definition and each dependency in a `ros2msg` schema.
pub const DEFINITION_SEPARATOR: &str =
    "================================================================================";

/// Joins a main `.msg` text and its dependencies `(pkg/Type, text)` the way ROS 2 stores
/// definitions in MCAP schemas: the main text, then for each dependency a line of 80 `=`, a
/// line `MSG: pkg/Type` and its text.
pub fn concat_definitions(main: &str, dependencies: &[(&str, &str)]) -> String {
    let mut out = main.trim_end().to_string();
    for (name, text) in dependencies {
        out.push('\n');
        out.push_str(DEFINITION_SEPARATOR);
        out.push_str("\nMSG: ");
        out.push_str(name);
        out.push('\n');
        out.push_str(text.trim_end());
    }
    out.push('\n');
    out
}

struct WTopic {
    name: String,
    type_name: String,
    qos: Option<String>,
    channel: u16,
    count: u64,
}

/// What a finished bag holds.
#[derive(Debug, Clone, PartialEq)]
pub struct WrittenBag {
    pub folder: PathBuf,
    pub file: PathBuf,
    pub message_count: u64,
}

/// Writes one MCAP file plus metadata.yaml. See the module docs.
pub struct McapBagWriter {
    folder: PathBuf,
    file: PathBuf,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    topics: Vec<WTopic>,
    schemas: HashMap<String, u16>,
    sequence: u32,
    start: Option<i64>,
    end: Option<i64>,
    finished: Option<WrittenBag>,
}

impl McapBagWriter {
    /// Creates the bag folder `folder` (which must not exist; its parent must) and
    /// `folder/<name>_0.mcap`, zstd chunk compression.
    pub fn create(folder: impl AsRef<Path>) -> Result<Self, BagError> {
        Self::create_with(folder, Some(mcap::Compression::Zstd))
    }

    /// As [`Self::create`] with a chosen chunk compression (`None`: uncompressed chunks).
    pub fn create_with(folder: impl AsRef<Path>, compression: Option<mcap::Compression>) -> Result<Self, BagError> {
        let folder = folder.as_ref().to_path_buf();
        if folder.exists() {
            return Err(BagError::AlreadyExists { path: folder });
        }
        let Some(name) = folder.file_name().and_then(|n| n.to_str()).map(str::to_owned) else {
            return Err(BagError::NotABag { path: folder, reason: "a bag folder needs a UTF-8 final name".into() });
        };
        std::fs::create_dir(&folder).map_err(|e| BagError::io(&folder, "cannot create bag folder", e))?;
        let file = folder.join(format!("{name}_0.mcap"));
        let out = File::create(&file).map_err(|e| BagError::io(&file, "cannot create MCAP file", e))?;
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("link_distance_monitor-", env!("CARGO_PKG_VERSION")))
            .compression(compression)
            .create(BufWriter::new(out))
            .map_err(|source| BagError::McapWrite { path: file.clone(), source })?;
        Ok(McapBagWriter {
            folder,
            file,
            writer: Some(writer),
            topics: Vec::new(),
            schemas: HashMap::new(),
            sequence: 0,
            start: None,
            end: None,
            finished: None,
        })
    }

    /// The MCAP file being written.
    pub fn file_path(&self) -> &Path {
        &self.file
    }

    fn writer(&mut self) -> Result<&mut mcap::Writer<BufWriter<File>>, BagError> {
        match self.writer.as_mut() {
            Some(w) => Ok(w),
            None => Err(BagError::Finished { path: self.file.clone() }),
        }
    }

    /// Declares a topic. `definition` is the concatenated `ros2msg` text of `type_name` (see
    /// [`concat_definitions`]); it is stored once per type. `offered_qos` is YAML text of a list
    /// of QoS profiles (e.g. [`super::metadata::offered_qos_yaml`]`(1, true)` for `/tf_static`).
    pub fn add_topic(
        &mut self,
        name: &str,
        type_name: &str,
        definition: &str,
        offered_qos: Option<&str>,
    ) -> Result<(), BagError> {
        let path = self.file.clone();
        let topic_err = |reason: String| BagError::Topic { path: path.clone(), topic: name.to_string(), reason };
        if self.topics.iter().any(|t| t.name == name) {
            return Err(topic_err("was already added".into()));
        }
        if !name.starts_with('/') {
            return Err(topic_err("is not an absolute topic name (must start with `/`)".into()));
        }
        if type_name.split('/').count() != 3 || type_name.split('/').any(str::is_empty) {
            return Err(topic_err(format!("has type `{type_name}`, expected `pkg/msg/Type`")));
        }
        if let Some(q) = offered_qos {
            if !matches!(parse_qos(q), Some(Value::Sequence(_))) {
                return Err(topic_err("offered QoS is not a YAML list of profiles".into()));
            }
        }
        let file = self.file.clone();
        let schema = match self.schemas.get(type_name) {
            Some(id) => *id,
            None => {
                let id = self
                    .writer()?
                    .add_schema(type_name, "ros2msg", definition.as_bytes())
                    .map_err(|source| BagError::McapWrite { path: file.clone(), source })?;
                self.schemas.insert(type_name.to_string(), id);
                id
            }
        };
        let mut meta = BTreeMap::new();
        meta.insert("offered_qos_profiles".to_string(), offered_qos.unwrap_or("").to_string());
        let channel = self
            .writer()?
            .add_channel(schema, name, "cdr", &meta)
            .map_err(|source| BagError::McapWrite { path: file, source })?;
        self.topics.push(WTopic {
            name: name.to_string(),
            type_name: type_name.to_string(),
            qos: offered_qos.map(str::to_owned),
            channel,
            count: 0,
        });
        Ok(())
    }

    /// Writes one serialised message (CDR with encapsulation header) at `log_time_ns`
    /// (also used as publish time). Times must be >= 0.
    pub fn write(&mut self, topic: &str, log_time_ns: i64, data: &[u8]) -> Result<(), BagError> {
        let path = self.file.clone();
        let Some(index) = self.topics.iter().position(|t| t.name == topic) else {
            return Err(BagError::Topic {
                path,
                topic: topic.into(),
                reason: "was not added (call add_topic first)".into(),
            });
        };
        let Ok(time) = u64::try_from(log_time_ns) else {
            return Err(BagError::Topic {
                path,
                topic: topic.into(),
                reason: format!("message time {log_time_ns} ns is negative"),
            });
        };
        let header = mcap::records::MessageHeader {
            channel_id: self.topics[index].channel,
            sequence: self.sequence,
            log_time: time,
            publish_time: time,
        };
        self.writer()?.write_to_known_channel(&header, data).map_err(|source| BagError::McapWrite { path, source })?;
        self.sequence = self.sequence.wrapping_add(1);
        self.topics[index].count += 1;
        self.start = Some(self.start.map_or(log_time_ns, |s| s.min(log_time_ns)));
        self.end = Some(self.end.map_or(log_time_ns, |e| e.max(log_time_ns)));
        Ok(())
    }

    fn information(&self) -> BagInformation {
        let start = self.start.unwrap_or(0);
        let duration = self.end.unwrap_or(0) - start;
        let count: u64 = self.topics.iter().map(|t| t.count).sum();
        let file_name = self.file.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string();
        BagInformation {
            version: 9,
            storage_identifier: "mcap".into(),
            duration: Some(Nanoseconds { nanoseconds: duration }),
            starting_time: Some(NanosecondsSinceEpoch { nanoseconds_since_epoch: start }),
            message_count: Some(count),
            topics_with_message_count: self
                .topics
                .iter()
                .map(|t| TopicWithCount {
                    topic_metadata: TopicMeta {
                        name: t.name.clone(),
                        type_name: t.type_name.clone(),
                        serialization_format: "cdr".into(),
                        offered_qos_profiles: t
                            .qos
                            .as_deref()
                            .and_then(parse_qos)
                            .unwrap_or(Value::Sequence(Vec::new())),
                        type_description_hash: Some(rihs01(&t.type_name).unwrap_or_default()),
                    },
                    message_count: t.count,
                })
                .collect(),
            compression_mode: Some(String::new()),
            compression_format: Some(String::new()),
            relative_file_paths: vec![file_name.clone()],
            files: vec![FileInfo {
                path: file_name,
                starting_time: NanosecondsSinceEpoch { nanoseconds_since_epoch: start },
                duration: Nanoseconds { nanoseconds: duration },
                message_count: count,
            }],
            custom_data: None,
            ros_distro: Some("jazzy".into()),
        }
    }

    /// Writes the MCAP summary, footer and metadata.yaml. Errors are reported here; dropping an
    /// unfinished writer finishes it too but can only ignore errors.
    pub fn finish(&mut self) -> Result<WrittenBag, BagError> {
        if let Some(done) = &self.finished {
            return Ok(done.clone());
        }
        let info = self.information();
        let file = self.file.clone();
        let mcap_err = |source| BagError::McapWrite { path: file.clone(), source };
        let yaml_err = |e: serde_norway::Error| BagError::Metadata { path: file.clone(), reason: e.to_string() };
        let info_yaml = serde_norway::to_string(&info).map_err(yaml_err)?;
        let meta_yaml =
            serde_norway::to_string(&MetadataFile { rosbag2_bagfile_information: info.clone() }).map_err(yaml_err)?;
        let mut writer = self.writer.take().ok_or_else(|| BagError::Finished { path: file.clone() })?;
        let mut record = BTreeMap::new();
        record.insert("serialized_metadata".to_string(), info_yaml);
        writer
            .write_metadata(&mcap::records::Metadata { name: "rosbag2".into(), metadata: record })
            .map_err(mcap_err)?;
        writer.finish().map_err(mcap_err)?;
        let out = writer.into_inner();
        out.into_inner()
            .map_err(|e| BagError::io(&file, "cannot flush MCAP file", e.into_error()))?
            .sync_all()
            .map_err(|e| BagError::io(&file, "cannot sync MCAP file", e))?;
        let meta_path = self.folder.join("metadata.yaml");
        std::fs::write(&meta_path, meta_yaml).map_err(|e| BagError::io(&meta_path, "cannot write", e))?;
        let done = WrittenBag { folder: self.folder.clone(), file, message_count: info.message_count.unwrap_or(0) };
        self.finished = Some(done.clone());
        Ok(done)
    }
}

impl Drop for McapBagWriter {
    fn drop(&mut self) {
        if self.finished.is_none() && self.writer.is_some() {
            let _ = self.finish();
        }
    }
}
