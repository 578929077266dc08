//! Errors of the bag layer. Every variant names the file or folder concerned.

use std::path::PathBuf;

/// What went wrong opening, reading or writing a bag.
///
/// While iterating messages, an `Err` item is a *report*, not necessarily the end: see
/// [`BagError::ends_file`]. Iteration ends only when the iterator returns `None`.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    #[error("{path}: no such file or folder")]
    NotFound { path: PathBuf },
    #[error("{path}: not a rosbag2 bag: {reason}")]
    NotABag { path: PathBuf, reason: String },
    #[error("{path}: invalid metadata.yaml: {reason}")]
    Metadata { path: PathBuf, reason: String },
    #[error("{path}: unknown storage identifier `{storage_id}` (supported: mcap, sqlite3)")]
    UnknownStorage { path: PathBuf, storage_id: String },
    #[error("{path}: unsupported compression mode `{mode}` with format `{format}` (supported: none, or file/message with zstd)")]
    UnsupportedCompression { path: PathBuf, mode: String, format: String },
    #[error("{metadata}: lists file `{file}`, which does not exist")]
    MissingFile { metadata: PathBuf, file: String },
    #[error("{path}: {action}: {source}")]
    Io {
        path: PathBuf,
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
    /// The MCAP file is damaged (truncated, bad CRC, unparsable record). Every message before
    /// the damage has been delivered; the rest of this file is skipped.
    #[error("{path}: damaged MCAP after byte {offset} of {file_len} ({messages_before} messages of this file read before it): {reason}")]
    McapDamaged { path: PathBuf, offset: u64, file_len: u64, messages_before: u64, reason: String },
    /// A message refers to a channel that was never defined. The message is skipped (reported
    /// here); reading goes on.
    #[error(
        "{path}: message {index} (log time {log_time_ns} ns) refers to undefined MCAP channel {channel_id}; skipped"
    )]
    UnknownChannel { path: PathBuf, index: u64, channel_id: u16, log_time_ns: u64 },
    #[error("{path}: not a readable rosbag2 sqlite3 database: {reason}")]
    Sqlite { path: PathBuf, reason: String },
    /// Reading rows failed part way (corrupt page, I/O error). Rows before it were delivered.
    #[error("{path}: reading messages failed after message id {last_id}: {reason}")]
    SqliteDamaged { path: PathBuf, last_id: i64, reason: String },
    /// A message-compressed (compression_mode: message) blob failed to decompress; skipped.
    #[error("{path}: message {index} on {topic}: zstd decompression failed: {reason}; skipped")]
    MessageDecompress { path: PathBuf, index: u64, topic: String, reason: String },
    #[error("{path}: message {index} on {topic}: log time {log_time_ns} ns does not fit in i64 nanoseconds; skipped")]
    BadTimestamp { path: PathBuf, index: u64, topic: String, log_time_ns: u64 },
    // ---- writer ----
    #[error("{path}: already exists; a new bag is never written over an existing one")]
    AlreadyExists { path: PathBuf },
    #[error("{path}: topic `{topic}` {reason}")]
    Topic { path: PathBuf, topic: String, reason: String },
    #[error("{path}: writing MCAP failed: {source}")]
    McapWrite {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    #[error("{path}: the writer was already finished")]
    Finished { path: PathBuf },
}

impl BagError {
    /// True if reading of the current file stopped at this error (damage or I/O failure): the
    /// iterator then goes on with the bag's next file, if any. False for a single skipped
    /// message (unknown channel, failed decompression, bad timestamp).
    pub fn ends_file(&self) -> bool {
        !matches!(
            self,
            BagError::UnknownChannel { .. } | BagError::MessageDecompress { .. } | BagError::BadTimestamp { .. }
        )
    }

    pub(crate) fn io(path: impl Into<PathBuf>, action: &'static str, source: std::io::Error) -> Self {
        BagError::Io { path: path.into(), action, source }
    }
}
