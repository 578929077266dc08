//! rosbag2 storage: read bags (MCAP and sqlite3, with or without metadata.yaml, compressed or
//! not) and write MCAP bags, without knowing any message type.
//!
//! - [`Bag::open`] takes a bag folder (with `metadata.yaml`), a folder holding one bag file, or
//!   a single `.mcap` / `.db3` file.
//! - [`Bag::messages`] yields [`RawMessage`]s (CDR bytes with their encapsulation header) in
//!   **file order**: the files in the order metadata lists them, and inside a file the order the
//!   recorder wrote the messages (MCAP record order; sqlite `id` order). Messages are *not*
//!   re-sorted by time. A rosbag2 player replays by timestamp; replaying in file order instead
//!   keeps what the recorder saw, and a time going backwards is reported by
//!   [`Messages::order`] (count and first case) and flagged on the message
//!   ([`RawMessage::time_went_back`]), never silently reordered or dropped.
//! - Damage (a truncated or corrupt MCAP, a corrupt database) ends the damaged file with one
//!   `Err` item after every good message before it; see [`BagError::ends_file`].
//! - [`cdr`] encodes/decodes message structs; [`writer::McapBagWriter`] writes bags.
//!
//! See docs/bags.md for the formats and the fixture bags.

pub mod cdr;
pub mod error;
mod mcap_file;
pub mod metadata;
mod sqlite_file;
pub mod writer;

use std::path::{Path, PathBuf};

pub use error::BagError;
pub use writer::McapBagWriter;

use mcap_file::{McapItem, McapStream};
use metadata::{BagInformation, MetadataFile};
use sqlite_file::SqliteDb;

/// Storage plugin of a bag.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Storage {
    Mcap,
    Sqlite3,
}

impl Storage {
    /// The rosbag2 `storage_identifier`.
    pub fn identifier(self) -> &'static str {
        match self {
            Storage::Mcap => "mcap",
            Storage::Sqlite3 => "sqlite3",
        }
    }
}

/// rosbag2 compression (metadata `compression_mode`; the format is always zstd here). MCAP
/// chunk compression is internal to the MCAP file and not shown here.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    None,
    /// Each bag file is one zstd stream (`x.db3.zstd`, `x.mcap.zstd`).
    File,
    /// Each message's data is a zstd frame.
    Message,
}

/// One topic of the bag.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicInfo {
    pub name: String,
    /// e.g. `tf2_msgs/msg/TFMessage`.
    pub type_name: String,
    /// `cdr` for ROS 2 bags.
    pub serialization_format: String,
    /// From metadata.yaml, the MCAP summary or the database; `None` if unknown.
    pub message_count: Option<u64>,
    /// Offered QoS profiles as YAML text of a list (normalised across metadata versions).
    pub offered_qos: Option<String>,
    /// Durability transient_local was offered: the topic is latched (e.g. `/tf_static`).
    pub transient_local: bool,
    /// Message definition stored in the bag (MCAP schema, sqlite message_definitions), if any.
    pub definition: Option<String>,
}

/// Which topics [`Bag::messages`] yields.
#[derive(Debug, Clone, Default)]
pub struct TopicFilter {
    only: Option<Vec<String>>,
}

impl TopicFilter {
    /// Every topic.
    pub fn all() -> Self {
        TopicFilter { only: None }
    }
    /// Only the named topics.
    pub fn topics<I, S>(names: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        TopicFilter { only: Some(names.into_iter().map(Into::into).collect()) }
    }
    pub fn matches(&self, topic: &str) -> bool {
        self.only.as_ref().is_none_or(|names| names.iter().any(|n| n == topic))
    }
}

/// One serialised message.
#[derive(Debug, Clone, PartialEq)]
pub struct RawMessage {
    pub topic: String,
    pub type_name: String,
    /// Receive time of the recorder (MCAP log time, sqlite timestamp), ns since the epoch.
    pub log_time_ns: i64,
    /// Serialised message: for `cdr`, the 4-byte encapsulation header then the CDR payload.
    /// Already decompressed for message-compressed bags.
    pub data: Vec<u8>,
    /// Position in the bag's file order (0-based, counting yielded messages only).
    pub index: u64,
    /// This message's log time is earlier than an earlier message's (see [`OrderReport`]).
    pub time_went_back: bool,
}

/// Timestamps going backwards, as met while iterating (over the filtered messages).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OrderReport {
    /// Messages whose log time is earlier than the latest log time before them.
    pub out_of_order: u64,
    /// The first such message.
    pub first: Option<OutOfOrder>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct OutOfOrder {
    pub index: u64,
    pub topic: String,
    pub log_time_ns: i64,
    /// The latest log time seen before it.
    pub previous_max_ns: i64,
}

/// Reading progress, for a progress display.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Messages yielded so far (after the topic filter) and read from storage (before it).
    pub messages_yielded: u64,
    pub messages_read: u64,
    /// Total messages of the bag, if known (metadata, summary, database).
    pub messages_total: Option<u64>,
    /// MCAP bytes consumed (of the files done plus the current one) and the bag's total bytes
    /// on disk. For file-compressed MCAP the consumed bytes are of the decompressed stream, so
    /// only `messages_*` are reliable there; for sqlite the bytes count whole files.
    pub bytes_read: u64,
    pub bytes_total: u64,
}

impl Progress {
    /// Fraction done in [0, 1]: by messages when the total is known, else by bytes.
    pub fn fraction(&self) -> Option<f64> {
        match self.messages_total {
            Some(0) => Some(1.0),
            Some(total) => Some((self.messages_read as f64 / total as f64).min(1.0)),
            None if self.bytes_total > 0 => Some((self.bytes_read as f64 / self.bytes_total as f64).min(1.0)),
            None => None,
        }
    }
}

/// An opened bag: its files, topics and time span. Cheap to hold; [`Bag::messages`] opens the
/// files as it reaches them.
#[derive(Debug, Clone)]
pub struct Bag {
    path: PathBuf,
    storage: Storage,
    compression: Compression,
    files: Vec<PathBuf>,
    topics: Vec<TopicInfo>,
    message_count: Option<u64>,
    start_ns: Option<i64>,
    duration_ns: Option<i64>,
    metadata: Option<BagInformation>,
    /// Damage met while scanning a summary-less MCAP at open time.
    open_warning: Option<String>,
}

fn storage_from_extension(path: &Path) -> Option<(Storage, Compression)> {
    let name = path.file_name()?.to_str()?.to_ascii_lowercase();
    if name.ends_with(".mcap") {
        Some((Storage::Mcap, Compression::None))
    } else if name.ends_with(".db3") {
        Some((Storage::Sqlite3, Compression::None))
    } else if name.ends_with(".mcap.zstd") {
        Some((Storage::Mcap, Compression::File))
    } else if name.ends_with(".db3.zstd") {
        Some((Storage::Sqlite3, Compression::File))
    } else {
        None
    }
}

impl Bag {
    /// Opens a bag folder (with `metadata.yaml`, or without it if it holds exactly one bag
    /// file), or a single `.mcap` / `.db3` (/ `.zstd`) file.
    pub fn open(path: impl AsRef<Path>) -> Result<Bag, BagError> {
        let path = path.as_ref();
        if !path.exists() {
            return Err(BagError::NotFound { path: path.to_path_buf() });
        }
        if path.is_dir() {
            let meta = path.join("metadata.yaml");
            if meta.is_file() {
                return Self::open_with_metadata(path, &meta);
            }
            let mut found: Vec<PathBuf> = std::fs::read_dir(path)
                .map_err(|e| BagError::io(path, "cannot list folder", e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_file() && storage_from_extension(p).is_some())
                .collect();
            found.sort();
            return match found.len() {
                0 => Err(BagError::NotABag {
                    path: path.to_path_buf(),
                    reason: "no metadata.yaml and no .mcap or .db3 file in the folder".into(),
                }),
                1 => {
                    let mut bag = Self::open_file(&found[0])?;
                    bag.path = path.to_path_buf();
                    Ok(bag)
                }
                _ => Err(BagError::NotABag {
                    path: path.to_path_buf(),
                    reason: format!(
                        "no metadata.yaml and {} bag files ({}); without metadata their order is unknown, open one file",
                        found.len(),
                        found.iter().filter_map(|p| p.file_name()?.to_str()).collect::<Vec<_>>().join(", ")
                    ),
                }),
            };
        }
        Self::open_file(path)
    }

    fn open_file(path: &Path) -> Result<Bag, BagError> {
        let Some((storage, compression)) = storage_from_extension(path) else {
            return Err(BagError::NotABag {
                path: path.to_path_buf(),
                reason: "not a folder and not a .mcap or .db3 file".into(),
            });
        };
        if compression == Compression::File {
            return Err(BagError::NotABag {
                path: path.to_path_buf(),
                reason: "a file-compressed bag file needs its metadata.yaml: open the bag folder".into(),
            });
        }
        match storage {
            Storage::Mcap => {
                check_mcap_magic(path)?;
                let ov = mcap_file::overview(path)?;
                Ok(Bag {
                    path: path.to_path_buf(),
                    storage,
                    compression,
                    files: vec![path.to_path_buf()],
                    topics: ov.topics,
                    message_count: ov.message_count,
                    start_ns: ov.start_ns,
                    duration_ns: ov.start_ns.zip(ov.end_ns).map(|(s, e)| e - s),
                    metadata: None,
                    open_warning: ov.damage,
                })
            }
            Storage::Sqlite3 => {
                let db = SqliteDb::open(path, false)?;
                let span = db.time_span()?;
                let topics: Vec<TopicInfo> = db.topics.iter().map(|t| t.info.clone()).collect();
                Ok(Bag {
                    path: path.to_path_buf(),
                    storage,
                    compression,
                    files: vec![path.to_path_buf()],
                    message_count: Some(topics.iter().filter_map(|t| t.message_count).sum()),
                    topics,
                    start_ns: span.map(|s| s.0),
                    duration_ns: span.map(|(a, b)| b - a),
                    metadata: None,
                    open_warning: None,
                })
            }
        }
    }

    fn open_with_metadata(folder: &Path, meta_path: &Path) -> Result<Bag, BagError> {
        let text = std::fs::read_to_string(meta_path).map_err(|e| BagError::io(meta_path, "cannot read", e))?;
        let meta: MetadataFile = serde_norway::from_str(&text)
            .map_err(|e| BagError::Metadata { path: meta_path.to_path_buf(), reason: e.to_string() })?;
        let info = meta.rosbag2_bagfile_information;
        let storage = match info.storage_identifier.as_str() {
            "mcap" => Storage::Mcap,
            "sqlite3" => Storage::Sqlite3,
            other => {
                return Err(BagError::UnknownStorage { path: meta_path.to_path_buf(), storage_id: other.to_string() })
            }
        };
        let mode = info.compression_mode.clone().unwrap_or_default();
        let format = info.compression_format.clone().unwrap_or_default();
        let compression = match mode.to_ascii_lowercase().as_str() {
            "" | "none" => Compression::None,
            "file" if format == "zstd" => Compression::File,
            "message" if format == "zstd" => Compression::Message,
            _ => return Err(BagError::UnsupportedCompression { path: meta_path.to_path_buf(), mode, format }),
        };
        if info.relative_file_paths.is_empty() {
            return Err(BagError::Metadata {
                path: meta_path.to_path_buf(),
                reason: "relative_file_paths is empty: the bag has no files".into(),
            });
        }
        let mut files = Vec::new();
        for rel in &info.relative_file_paths {
            // Older rosbag2 versions wrote paths including the bag folder's name.
            let direct = folder.join(rel);
            let by_name = Path::new(rel).file_name().map(|n| folder.join(n));
            let file = if direct.is_file() {
                direct
            } else if let Some(f) = by_name.filter(|f| f.is_file()) {
                f
            } else {
                return Err(BagError::MissingFile { metadata: meta_path.to_path_buf(), file: rel.clone() });
            };
            files.push(file);
        }
        let stored: Vec<TopicInfo> = info
            .topics_with_message_count
            .iter()
            .map(|t| {
                let offered_qos = t.topic_metadata.offered_qos();
                TopicInfo {
                    name: t.topic_metadata.name.clone(),
                    type_name: t.topic_metadata.type_name.clone(),
                    serialization_format: t.topic_metadata.serialization_format.clone(),
                    message_count: Some(t.message_count),
                    transient_local: offered_qos.as_deref().is_some_and(metadata::qos_is_transient_local),
                    offered_qos,
                    definition: None,
                }
            })
            .collect();
        let mut bag = Bag {
            path: folder.to_path_buf(),
            storage,
            compression,
            topics: stored,
            message_count: info.message_count,
            start_ns: info.starting_time.as_ref().map(|t| t.nanoseconds_since_epoch),
            duration_ns: info.duration.as_ref().map(|d| d.nanoseconds),
            files,
            metadata: Some(info),
            open_warning: None,
        };
        bag.attach_definitions();
        Ok(bag)
    }

    /// Adds the message definitions stored in the first (uncompressed MCAP) file to the topics
    /// from metadata. Best effort: metadata stays authoritative for names and counts.
    fn attach_definitions(&mut self) {
        if self.storage != Storage::Mcap || self.compression == Compression::File {
            return;
        }
        let Ok(ov) = mcap_file::overview(&self.files[0]) else { return };
        for t in &mut self.topics {
            if let Some(found) = ov.topics.iter().find(|o| o.name == t.name && o.type_name == t.type_name) {
                t.definition = found.definition.clone();
            }
        }
    }

    /// The folder or file that was opened.
    pub fn path(&self) -> &Path {
        &self.path
    }
    pub fn storage(&self) -> Storage {
        self.storage
    }
    pub fn compression(&self) -> Compression {
        self.compression
    }
    /// The bag files, in reading order.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }
    pub fn topics(&self) -> &[TopicInfo] {
        &self.topics
    }
    pub fn topic(&self, name: &str) -> Option<&TopicInfo> {
        self.topics.iter().find(|t| t.name == name)
    }
    /// Total message count, if known.
    pub fn message_count(&self) -> Option<u64> {
        self.message_count
    }
    /// Earliest log time (ns since the epoch), if known.
    pub fn start_time(&self) -> Option<i64> {
        self.start_ns
    }
    /// Last minus first log time (ns), if known.
    pub fn duration(&self) -> Option<i64> {
        self.duration_ns
    }
    /// The parsed metadata.yaml, when the bag has one.
    pub fn metadata(&self) -> Option<&BagInformation> {
        self.metadata.as_ref()
    }
    /// Damage found while opening a single MCAP file that has no summary (its topics and
    /// times then cover only the part before the damage, and counts are unknown).
    pub fn open_warning(&self) -> Option<&str> {
        self.open_warning.as_deref()
    }

    /// Iterates the messages of the selected topics in file order (see the module docs).
    pub fn messages(&self, filter: &TopicFilter) -> Messages<'_> {
        let bytes_total = self.files.iter().filter_map(|f| std::fs::metadata(f).ok()).map(|m| m.len()).sum();
        Messages {
            bag: self,
            filter: filter.clone(),
            next_file: 0,
            current: None,
            yielded: 0,
            read: 0,
            bytes_done: 0,
            bytes_total,
            max_time: None,
            order: OrderReport::default(),
        }
    }
}

fn check_mcap_magic(path: &Path) -> Result<(), BagError> {
    use std::io::Read;
    let mut file = std::fs::File::open(path).map_err(|e| BagError::io(path, "cannot open", e))?;
    let mut magic = [0u8; 8];
    let mut got = 0;
    while got < 8 {
        match file.read(&mut magic[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(BagError::io(path, "cannot read", e)),
        }
    }
    if got < 8 || magic[..5] != *b"\x89MCAP" {
        return Err(BagError::NotABag {
            path: path.to_path_buf(),
            reason: format!("does not start with the MCAP magic (first {got} bytes: {:02x?})", &magic[..got]),
        });
    }
    Ok(())
}

/// (topic, type name, log time, data) of a message before the topic filter.
type Unfiltered = (String, String, i64, Vec<u8>);

enum Source {
    Mcap(Box<McapStream>),
    Sqlite { db: Box<SqliteDb>, after: i64, page: std::vec::IntoIter<sqlite_file::Row>, done: bool },
}

/// Iterator over a bag's messages; see [`Bag::messages`].
pub struct Messages<'a> {
    bag: &'a Bag,
    filter: TopicFilter,
    next_file: usize,
    current: Option<Source>,
    yielded: u64,
    read: u64,
    bytes_done: u64,
    bytes_total: u64,
    max_time: Option<i64>,
    order: OrderReport,
}

impl Messages<'_> {
    /// Timestamps going backwards so far.
    pub fn order(&self) -> &OrderReport {
        &self.order
    }

    pub fn progress(&self) -> Progress {
        let current = match &self.current {
            Some(Source::Mcap(s)) => s.fed.min(s.file_len),
            _ => 0,
        };
        Progress {
            messages_yielded: self.yielded,
            messages_read: self.read,
            messages_total: self.bag.message_count,
            bytes_read: self.bytes_done + current,
            bytes_total: self.bytes_total,
        }
    }

    /// Opens the next file; `Some(Err)` if it cannot be opened (the iterator goes on after it).
    fn open_next(&mut self) -> Option<Result<(), BagError>> {
        let file = self.bag.files.get(self.next_file)?;
        self.next_file += 1;
        let compressed = self.bag.compression == Compression::File;
        Some(match self.bag.storage {
            Storage::Mcap => McapStream::open(file, compressed).map(|s| self.current = Some(Source::Mcap(Box::new(s)))),
            Storage::Sqlite3 => SqliteDb::open(file, compressed).map(|db| {
                self.current = Some(Source::Sqlite {
                    db: Box::new(db),
                    after: i64::MIN,
                    page: Vec::new().into_iter(),
                    done: false,
                })
            }),
        })
    }

    fn finish_file(&mut self) {
        if let Some(Source::Mcap(s)) = &self.current {
            self.bytes_done += s.file_len;
        } else if let Some(Source::Sqlite { db, .. }) = &self.current {
            self.bytes_done += std::fs::metadata(&db.path).map(|m| m.len()).unwrap_or(0);
        }
        self.current = None;
    }

    /// The next message of the current file before filtering.
    fn next_raw(&mut self) -> Option<Result<Unfiltered, BagError>> {
        loop {
            if self.current.is_none() {
                match self.open_next()? {
                    Ok(()) => {}
                    Err(e) => return Some(Err(e)),
                }
            }
            let item = match self.current.as_mut().expect("opened above") {
                Source::Mcap(stream) => match stream.next_item() {
                    None => None,
                    Some(Err(e)) => Some(Err(e)),
                    Some(Ok(McapItem::Channel(_))) => continue,
                    Some(Ok(McapItem::Message { channel_id, log_time, data })) => {
                        let index = stream.messages - 1;
                        match stream.channel(channel_id) {
                            None => Some(Err(BagError::UnknownChannel {
                                path: stream.path().to_path_buf(),
                                index,
                                channel_id,
                                log_time_ns: log_time,
                            })),
                            Some(ch) => match i64::try_from(log_time) {
                                Ok(t) => Some(Ok((ch.topic.clone(), ch.type_name.clone(), t, data))),
                                Err(_) => Some(Err(BagError::BadTimestamp {
                                    path: stream.path().to_path_buf(),
                                    index,
                                    topic: ch.topic.clone(),
                                    log_time_ns: log_time,
                                })),
                            },
                        }
                    }
                },
                Source::Sqlite { db, after, page, done } => {
                    if let Some((id, topic_id, ts, data)) = page.next() {
                        *after = id;
                        match db.topics.iter().find(|t| t.id == topic_id) {
                            Some(t) => Some(Ok((t.info.name.clone(), t.info.type_name.clone(), ts, data))),
                            None => Some(Err(BagError::SqliteDamaged {
                                path: db.path.clone(),
                                last_id: id,
                                reason: format!(
                                    "message id {id} refers to topic id {topic_id}, which is not in `topics`"
                                ),
                            })),
                        }
                    } else if *done {
                        None
                    } else {
                        match db.page(*after) {
                            Ok(rows) => {
                                *done = (rows.len() as i64) < sqlite_file::PAGE;
                                *page = rows.into_iter();
                                continue;
                            }
                            Err(e) => Some(Err(BagError::SqliteDamaged {
                                path: db.path.clone(),
                                last_id: *after,
                                reason: e.to_string(),
                            })),
                        }
                    }
                }
            };
            match item {
                None => {
                    self.finish_file();
                    continue;
                }
                Some(Err(e)) => {
                    if e.ends_file() {
                        self.finish_file();
                    }
                    return Some(Err(e));
                }
                Some(Ok(m)) => return Some(Ok(m)),
            }
        }
    }
}

impl Iterator for Messages<'_> {
    type Item = Result<RawMessage, BagError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            let (topic, type_name, log_time_ns, mut data) = match self.next_raw()? {
                Ok(m) => m,
                Err(e) => return Some(Err(e)),
            };
            self.read += 1;
            if !self.filter.matches(&topic) {
                continue;
            }
            if self.bag.compression == Compression::Message {
                match zstd::stream::decode_all(data.as_slice()) {
                    Ok(d) => data = d,
                    Err(e) => {
                        return Some(Err(BagError::MessageDecompress {
                            path: self.bag.path.clone(),
                            index: self.yielded,
                            topic,
                            reason: e.to_string(),
                        }))
                    }
                }
            }
            let index = self.yielded;
            self.yielded += 1;
            let time_went_back = self.max_time.is_some_and(|m| log_time_ns < m);
            if time_went_back {
                self.order.out_of_order += 1;
                if self.order.first.is_none() {
                    self.order.first = Some(OutOfOrder {
                        index,
                        topic: topic.clone(),
                        log_time_ns,
                        previous_max_ns: self.max_time.unwrap_or(log_time_ns),
                    });
                }
            }
            self.max_time = Some(self.max_time.map_or(log_time_ns, |m| m.max(log_time_ns)));
            return Some(Ok(RawMessage { topic, type_name, log_time_ns, data, index, time_went_back }));
        }
    }
}
