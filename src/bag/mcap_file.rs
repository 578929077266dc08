//! MCAP storage: streaming message reader and topic discovery.
//!
//! Messages are read with the `mcap` crate's sans-io [`LinearReader`], front to back, feeding
//! it at most [`READ_BLOCK`] bytes at a time. Compressed chunks (zstd, lz4) are decompressed as
//! a stream, so the records of a chunk are delivered as they are decoded: a file cut in the
//! middle of a chunk still yields every message whose bytes are complete, then one
//! [`BagError::McapDamaged`] naming the file, the byte offset reached and what failed (for a
//! cut file: "MCAP file ended in the middle of a record"). Nothing read before is lost, and no
//! index or summary is needed, which is what makes damaged files readable at all.
//!
//! Chunk CRCs are checked at the end of each chunk (not before: that would drop the good
//! messages of a cut chunk). A CRC failure is reported as damage after the chunk's messages
//! were delivered.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{Read, Seek};
use std::path::{Path, PathBuf};

use mcap::records::Record;
use mcap::sans_io::summary_reader::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::error::BagError;
use super::metadata::qos_is_transient_local;
use super::TopicInfo;

/// Bytes handed to the linear reader per read (bounds memory for a garbage length field).
pub const READ_BLOCK: usize = 1 << 20;
/// Largest non-chunk record accepted (a larger length field is treated as damage).
pub const RECORD_LIMIT: usize = 1 << 30;

/// Records the reader parses: Schema, Channel, Message (every other record is skipped unparsed).
const PARSED_OPCODES: [u8; 3] = [0x03, 0x04, 0x05];

/// Checks that every length-prefixed field of a Schema or Channel record fits in the record.
///
/// Why: the `mcap` crate (0.26) allocates a string's declared length (a u32 read from the file)
/// before it reads the string, so a damaged or hostile 85 kB file made it ask for 1.6 GB and
/// then 1.7 GB for one Channel record (found by tests/fuzz_inputs.rs `fuzz_bag_files`); on a
/// machine with less memory that allocation fails and aborts the process. Checked here against
/// the record's own length, the same record is reported as damage instead.
fn check_field_lengths(opcode: u8, data: &[u8]) -> Result<(), String> {
    let mut r = FieldReader { data, at: 0 };
    match opcode {
        0x03 => {
            r.skip(2, "schema id")?;
            r.string("schema name")?;
            r.string("schema encoding")?;
            r.bytes_u32("schema data")?;
        }
        0x04 => {
            r.skip(4, "channel and schema ids")?;
            r.string("topic")?;
            r.string("message encoding")?;
            let map_len = r.u32("metadata map length")? as usize;
            let end = r.at.checked_add(map_len).filter(|&e| e <= data.len()).ok_or_else(|| {
                format!(
                    "the metadata map's length {map_len} exceeds the {} bytes left in the record",
                    data.len() - r.at
                )
            })?;
            while r.at < end {
                r.string("metadata key")?;
                r.string("metadata value")?;
            }
            if r.at != end {
                return Err("the metadata map's entries overrun its length".into());
            }
        }
        // Summary records the summary reader parses (the linear scan skips them).
        0x08 => {
            r.skip(32, "chunk index times and offsets")?;
            r.bytes_u32("message index offsets")?;
            r.skip(8, "message index length")?;
            r.string("compression")?;
        }
        0x0a => {
            r.skip(40, "attachment index offsets, times and size")?;
            r.string("attachment name")?;
            r.string("attachment media type")?;
        }
        0x0d => {
            r.skip(16, "metadata index offset and length")?;
            r.string("metadata name")?;
        }
        _ => {}
    }
    Ok(())
}

/// Opcodes of the summary section whose string fields [`check_field_lengths`] checks before
/// the `mcap` crate's summary reader parses them: Schema, Channel, ChunkIndex, AttachmentIndex,
/// MetadataIndex. (Statistics has a map of integers only.)
const SUMMARY_CHECKED_OPCODES: [u8; 5] = [0x03, 0x04, 0x08, 0x0a, 0x0d];

/// A cursor over a record's bytes for [`check_field_lengths`].
struct FieldReader<'a> {
    data: &'a [u8],
    at: usize,
}

impl FieldReader<'_> {
    fn skip(&mut self, n: usize, what: &str) -> Result<(), String> {
        if self.data.len() - self.at < n {
            return Err(format!("the record ends inside its {what}"));
        }
        self.at += n;
        Ok(())
    }
    fn u32(&mut self, what: &str) -> Result<u32, String> {
        let b = self.data.get(self.at..self.at + 4).ok_or_else(|| format!("the record ends inside its {what}"))?;
        self.at += 4;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    /// A u32 length then that many bytes.
    fn bytes_u32(&mut self, what: &str) -> Result<(), String> {
        let n = self.u32(what)? as usize;
        let left = self.data.len() - self.at;
        if n > left {
            return Err(format!("its {what} is {n} bytes long but only {left} bytes are left in the record"));
        }
        self.at += n;
        Ok(())
    }
    fn string(&mut self, what: &str) -> Result<(), String> {
        self.bytes_u32(what)
    }
}

/// One MCAP channel as needed to label messages.
#[derive(Debug, Clone)]
pub(crate) struct ChannelMeta {
    pub topic: String,
    pub type_name: String,
    pub encoding: String,
    pub metadata: BTreeMap<String, String>,
    pub definition: Option<String>,
}

/// A record of interest, copied out of the reader's buffer.
pub(crate) enum McapItem {
    Message {
        channel_id: u16,
        log_time: u64,
        data: Vec<u8>,
    },
    /// A channel was defined (its id); the caller may look it up in [`McapStream::channel`].
    Channel(u16),
}

/// Streams records of one MCAP file (plain, or through a decompressing reader for rosbag2's
/// file compression mode).
pub(crate) struct McapStream {
    path: PathBuf,
    input: Box<dyn Read + Send>,
    reader: LinearReader,
    schemas: HashMap<u16, (String, Option<String>)>,
    channels: HashMap<u16, ChannelMeta>,
    /// Bytes of the (possibly decompressed) file fed to the reader so far.
    pub fed: u64,
    /// Bytes of the file on disk (progress is reported against this when the input is
    /// decompressed, see `Messages::progress`).
    pub file_len: u64,
    pub messages: u64,
    done: bool,
}

impl McapStream {
    pub fn open(path: &Path, file_compressed: bool) -> Result<Self, BagError> {
        let file = File::open(path).map_err(|e| BagError::io(path, "cannot open MCAP file", e))?;
        let file_len = file.metadata().map(|m| m.len()).unwrap_or(0);
        let input: Box<dyn Read + Send> = if file_compressed {
            Box::new(
                zstd::stream::read::Decoder::new(file)
                    .map_err(|e| BagError::io(path, "cannot start zstd decompression", e))?,
            )
        } else {
            Box::new(file)
        };
        let options =
            LinearReaderOptions::default().with_validate_chunk_crcs(true).with_record_length_limit(RECORD_LIMIT);
        Ok(McapStream {
            path: path.to_path_buf(),
            input,
            reader: LinearReader::new_with_options(options),
            schemas: HashMap::new(),
            channels: HashMap::new(),
            fed: 0,
            file_len,
            messages: 0,
            done: false,
        })
    }

    pub fn channel(&self, id: u16) -> Option<&ChannelMeta> {
        self.channels.get(&id)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    fn damaged(&mut self, reason: String) -> BagError {
        self.done = true;
        BagError::McapDamaged {
            path: self.path.clone(),
            offset: self.fed,
            file_len: self.file_len.max(self.fed),
            messages_before: self.messages,
            reason,
        }
    }

    /// The next message or channel definition; `None` at the clean end of the file. After an
    /// `Err` the stream is finished.
    pub fn next_item(&mut self) -> Option<Result<McapItem, BagError>> {
        if self.done {
            return None;
        }
        loop {
            // mcap 0.26's linear reader subtracts a record's length from what is left of its
            // (uncompressed) chunk without checking that it fits: with overflow checks (tests,
            // debug builds) that panics (found by tests/fuzz_inputs.rs `fuzz_bag_files`). A bag
            // is untrusted input: a panic there is damage of this file, not the end of the run.
            let reader = &mut self.reader;
            let next = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || {
                let reader = reader; // moved in: the closure is FnOnce, so the event may borrow it
                reader.next_event()
            }));
            let Ok(next) = next else {
                return Some(Err(
                    self.damaged("the MCAP reader failed on this file's record layout (it panicked)".into())
                ));
            };
            let event = match next {
                None => {
                    self.done = true;
                    return None;
                }
                Some(Err(e)) => {
                    let reason = e.to_string();
                    return Some(Err(self.damaged(reason)));
                }
                Some(Ok(event)) => event,
            };
            match event {
                LinearReadEvent::ReadRequest(need) => {
                    let want = need.clamp(1, READ_BLOCK);
                    let buf = self.reader.insert(want);
                    let got = loop {
                        match self.input.read(buf) {
                            Ok(n) => break Ok(n),
                            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                            Err(e) => break Err(e),
                        }
                    };
                    match got {
                        Ok(n) => {
                            self.reader.notify_read(n);
                            self.fed += n as u64;
                        }
                        Err(e) => {
                            // A failing zstd stream (file compression) is damage too.
                            self.reader.notify_read(0);
                            return Some(Err(self.damaged(format!("read failed: {e}"))));
                        }
                    }
                }
                LinearReadEvent::Record { opcode, data } => {
                    if !PARSED_OPCODES.contains(&opcode) {
                        // Indexes, statistics, attachments, metadata: not needed, not parsed.
                        continue;
                    }
                    if let Err(reason) = check_field_lengths(opcode, data) {
                        return Some(Err(self.damaged(format!("unparsable record (opcode {opcode:#04x}): {reason}"))));
                    }
                    let record = match mcap::parse_record(opcode, data) {
                        Ok(r) => r,
                        Err(e) => {
                            let reason = format!("unparsable record (opcode {opcode:#04x}): {e}");
                            return Some(Err(self.damaged(reason)));
                        }
                    };
                    match record {
                        Record::Schema { header, data } => {
                            let text = std::str::from_utf8(&data).ok().map(str::to_owned);
                            self.schemas.insert(header.id, (header.name, text));
                        }
                        Record::Channel(ch) => {
                            let (type_name, definition) = match self.schemas.get(&ch.schema_id) {
                                Some((name, text)) => (name.clone(), text.clone()),
                                None => (String::new(), None),
                            };
                            let id = ch.id;
                            self.channels.insert(
                                id,
                                ChannelMeta {
                                    topic: ch.topic,
                                    type_name,
                                    encoding: ch.message_encoding,
                                    metadata: ch.metadata,
                                    definition,
                                },
                            );
                            return Some(Ok(McapItem::Channel(id)));
                        }
                        Record::Message { header, data } => {
                            self.messages += 1;
                            return Some(Ok(McapItem::Message {
                                channel_id: header.channel_id,
                                log_time: header.log_time,
                                data: data.into_owned(),
                            }));
                        }
                        _ => {}
                    }
                }
            }
        }
    }
}

/// Topics, counts and time span of a single MCAP file opened without metadata.yaml.
pub(crate) struct McapOverview {
    pub topics: Vec<TopicInfo>,
    pub message_count: Option<u64>,
    pub start_ns: Option<i64>,
    pub end_ns: Option<i64>,
    /// Set when the summary was missing and the scan of the file hit damage.
    pub damage: Option<String>,
}

fn topic_from_channel(ch: &ChannelMeta, count: Option<u64>) -> TopicInfo {
    let offered_qos = ch.metadata.get("offered_qos_profiles").filter(|s| !s.trim().is_empty()).cloned();
    let transient_local = offered_qos.as_deref().is_some_and(qos_is_transient_local);
    TopicInfo {
        name: ch.topic.clone(),
        type_name: ch.type_name.clone(),
        serialization_format: ch.encoding.clone(),
        message_count: count,
        transient_local,
        offered_qos,
        definition: ch.definition.clone(),
    }
}

/// Reads the summary section (seeking to the footer); falls back to a full linear scan when
/// the file has no usable summary (e.g. it is truncated).
pub(crate) fn overview(path: &Path) -> Result<McapOverview, BagError> {
    if let Some(summary) = read_summary(path)? {
        let mut ids: Vec<_> = summary.channels.keys().copied().collect();
        ids.sort_unstable();
        let counts = summary.stats.as_ref().map(|s| &s.channel_message_counts);
        let topics = ids
            .iter()
            .map(|id| {
                let ch = &summary.channels[id];
                let meta = ChannelMeta {
                    topic: ch.topic.clone(),
                    type_name: ch.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default(),
                    encoding: ch.message_encoding.clone(),
                    metadata: ch.metadata.clone(),
                    definition: ch.schema.as_ref().and_then(|s| String::from_utf8(s.data.to_vec()).ok()),
                };
                topic_from_channel(&meta, counts.map(|c| c.get(id).copied().unwrap_or(0)))
            })
            .collect();
        let (count, start, end) = match &summary.stats {
            Some(s) if s.message_count > 0 => (
                Some(s.message_count),
                i64::try_from(s.message_start_time).ok(),
                i64::try_from(s.message_end_time).ok(),
            ),
            Some(s) => (Some(s.message_count), None, None),
            None => (None, None, None),
        };
        return Ok(McapOverview { topics, message_count: count, start_ns: start, end_ns: end, damage: None });
    }
    // No summary: scan every record.
    let mut stream = McapStream::open(path, false)?;
    let mut order: Vec<u16> = Vec::new();
    let mut counts: HashMap<u16, u64> = HashMap::new();
    let (mut start, mut end) = (None::<u64>, None::<u64>);
    let mut damage = None;
    while let Some(item) = stream.next_item() {
        match item {
            Ok(McapItem::Channel(id)) => {
                if !order.contains(&id) {
                    order.push(id);
                }
            }
            Ok(McapItem::Message { channel_id, log_time, .. }) => {
                *counts.entry(channel_id).or_default() += 1;
                start = Some(start.map_or(log_time, |s| s.min(log_time)));
                end = Some(end.map_or(log_time, |e| e.max(log_time)));
            }
            Err(e) => damage = Some(e.to_string()),
        }
    }
    let complete = damage.is_none();
    let topics = order
        .iter()
        .filter_map(|id| {
            let count = counts.get(id).copied().unwrap_or(0);
            stream.channel(*id).map(|ch| topic_from_channel(ch, complete.then_some(count)))
        })
        .collect();
    Ok(McapOverview {
        topics,
        message_count: complete.then(|| counts.values().sum()),
        start_ns: start.and_then(|s| i64::try_from(s).ok()),
        end_ns: end.and_then(|e| i64::try_from(e).ok()),
        damage,
    })
}

/// Walks the summary section's records (from the footer's `summary_start` to the footer) and
/// checks those with strings ([`SUMMARY_CHECKED_OPCODES`]) with [`check_field_lengths`]: the
/// `mcap` crate's summary reader parses them with the same up-front allocation of declared
/// string lengths.
/// False if a record does not fit or a field is too long; true also when there is no summary
/// (nothing to check: the reader finds that out itself).
fn summary_fields_fit(file: &mut File, len: u64) -> bool {
    use std::io::SeekFrom;
    // Footer record (opcode, u64 length 20, summary_start, summary_offset_start, crc) + magic.
    const FOOTER: u64 = 1 + 8 + 20 + 8;
    if len < FOOTER + 8 {
        return true;
    }
    let mut footer = [0u8; FOOTER as usize];
    if file.seek(SeekFrom::Start(len - FOOTER)).is_err() || file.read_exact(&mut footer).is_err() || footer[0] != 0x02 {
        return true;
    }
    let summary_start = u64::from_le_bytes(footer[9..17].try_into().expect("8 bytes"));
    let footer_at = len - FOOTER;
    if summary_start == 0 {
        return true;
    }
    let mut at = summary_start;
    while at < footer_at {
        let mut head = [0u8; 9];
        if file.seek(SeekFrom::Start(at)).is_err() || file.read_exact(&mut head).is_err() {
            return false;
        }
        let opcode = head[0];
        let body_len = u64::from_le_bytes(head[1..9].try_into().expect("8 bytes"));
        let Some(end) = (at + 9).checked_add(body_len).filter(|&e| e <= footer_at) else { return false };
        if SUMMARY_CHECKED_OPCODES.contains(&opcode) {
            if body_len > RECORD_LIMIT as u64 {
                return false;
            }
            let mut body = vec![0u8; body_len as usize];
            if file.read_exact(&mut body).is_err() || check_field_lengths(opcode, &body).is_err() {
                return false;
            }
        }
        at = end;
    }
    let _ = file.seek(SeekFrom::Start(0));
    true
}

/// The summary section, or `None` if the file has none or it cannot be read (missing footer,
/// bad magic, truncated file). Only an I/O error opening the file is an error.
fn read_summary(path: &Path) -> Result<Option<mcap::Summary>, BagError> {
    let mut file = File::open(path).map_err(|e| BagError::io(path, "cannot open MCAP file", e))?;
    let len = file.metadata().map_err(|e| BagError::io(path, "cannot stat MCAP file", e))?.len();
    if !summary_fields_fit(&mut file, len) {
        // Unusable summary: the linear scan reads the file and reports its damage.
        return Ok(None);
    }
    let options = SummaryReaderOptions::default().with_file_size(len).with_record_length_limit(RECORD_LIMIT);
    let mut reader = SummaryReader::new_with_options(options);
    while let Some(event) = reader.next_event() {
        let Ok(event) = event else { return Ok(None) };
        match event {
            SummaryReadEvent::ReadRequest(n) => match file.read(reader.insert(n.min(RECORD_LIMIT))) {
                Ok(read) => reader.notify_read(read),
                Err(_) => return Ok(None),
            },
            SummaryReadEvent::SeekRequest(to) => match file.seek(to) {
                Ok(pos) => reader.notify_seeked(pos),
                Err(_) => return Ok(None),
            },
        }
    }
    Ok(reader.finish())
}
