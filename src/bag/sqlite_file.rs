//! sqlite3 storage (`.db3`), the rosbag2 default up to Humble.
//!
//! Layouts handled:
//! - Foxy..Humble: `topics(id, name, type, serialization_format, offered_qos_profiles)` and
//!   `messages(id, topic_id, timestamp, data)`;
//! - Iron and later add tables `schema`, `metadata` and `message_definitions` and a
//!   `type_description_hash` column in `topics`. Only the columns named above are read, so both
//!   work; message definitions are read when the table exists.
//!
//! Messages are read in insertion order (`ORDER BY id`), the order the recorder wrote them, in
//! pages of [`PAGE`] rows so the iterator holds no statement across calls. A failure part way
//! (corrupt page) is one [`BagError::SqliteDamaged`] after the rows already delivered.
//!
//! A file-compressed bag (`*.db3.zstd`) is decompressed to a temporary file first (sqlite
//! needs random access); the temporary file is removed when the reader is dropped.

use std::path::{Path, PathBuf};

use rusqlite::{Connection, OpenFlags, OptionalExtension};

use super::error::BagError;
use super::metadata::qos_is_transient_local;
use super::TopicInfo;

/// Rows fetched per query.
pub const PAGE: i64 = 2048;

/// One `messages` row: (id, topic_id, timestamp, data).
pub(crate) type Row = (i64, i64, i64, Vec<u8>);

pub(crate) struct SqliteTopic {
    pub id: i64,
    pub info: TopicInfo,
}

/// An open database (read-only) plus the temporary file it may live in.
pub(crate) struct SqliteDb {
    pub path: PathBuf,
    pub conn: Connection,
    pub topics: Vec<SqliteTopic>,
    _temp: Option<TempFile>,
}

/// A file removed on drop.
struct TempFile(PathBuf);

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

fn sql_err(path: &Path, e: impl std::fmt::Display) -> BagError {
    BagError::Sqlite { path: path.to_path_buf(), reason: e.to_string() }
}

fn decompress_to_temp(path: &Path) -> Result<TempFile, BagError> {
    use std::io::Read;
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let temp = std::env::temp_dir().join(format!("ldm-bag-{}-{n}.db3", std::process::id()));
    let input = std::fs::File::open(path).map_err(|e| BagError::io(path, "cannot open compressed database", e))?;
    let mut out = std::fs::File::create(&temp).map_err(|e| BagError::io(&temp, "cannot create temporary file", e))?;
    let guard = TempFile(temp);
    let compressed = input.metadata().map_err(|e| BagError::io(path, "cannot read the size of", e))?.len();
    let limit = decompressed_limit(compressed);
    let decoder = zstd::stream::read::Decoder::new(input)
        .map_err(|e| BagError::io(path, "cannot start zstd decompression", e))?;
    // One byte past the limit tells a database at the limit from one beyond it.
    let written = std::io::copy(&mut decoder.take(limit + 1), &mut out)
        .map_err(|e| BagError::io(path, "zstd decompression failed", e))?;
    if written > limit {
        return Err(sql_err(
            path,
            format!(
                "the compressed database expands beyond {limit} bytes ({MAX_EXPANSION_RATIO} times its {compressed} bytes, \
                 at most {MAX_DECOMPRESSED_DB_BYTES}): refused as a possible decompression bomb; decompress it yourself \
                 (`zstd -d`) if it is genuine"
            ),
        ));
    }
    Ok(guard)
}

/// A `.db3.zstd` file is decompressed into the temporary folder before SQLite can open it. Real
/// rosbag2 databases shrink 3 to 30 times; a crafted file can expand a millionfold and fill the
/// disk. So the expansion is bounded by a ratio and by an absolute size.
const MAX_EXPANSION_RATIO: u64 = 256;
/// Absolute bound on a decompressed database (16 GiB).
const MAX_DECOMPRESSED_DB_BYTES: u64 = 16 << 30;

fn decompressed_limit(compressed: u64) -> u64 {
    compressed.saturating_mul(MAX_EXPANSION_RATIO).clamp(1 << 20, MAX_DECOMPRESSED_DB_BYTES)
}

impl SqliteDb {
    pub fn open(path: &Path, file_compressed: bool) -> Result<Self, BagError> {
        if !path.is_file() {
            return Err(BagError::NotFound { path: path.to_path_buf() });
        }
        let temp = if file_compressed { Some(decompress_to_temp(path)?) } else { None };
        let db_path = temp.as_ref().map_or(path, |t| t.0.as_path());
        let conn =
            Connection::open_with_flags(db_path, OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX)
                .map_err(|e| sql_err(path, e))?;
        let has_table = |name: &str| -> Result<bool, BagError> {
            conn.query_row("SELECT 1 FROM sqlite_master WHERE type='table' AND name=?1", [name], |_| Ok(()))
                .optional()
                .map(|o| o.is_some())
                .map_err(|e| sql_err(path, e))
        };
        for table in ["topics", "messages"] {
            if !has_table(table)? {
                return Err(sql_err(path, format!("no `{table}` table")));
            }
        }
        let definitions = if has_table("message_definitions")? {
            let mut stmt = conn
                .prepare("SELECT topic_type, encoded_message_definition FROM message_definitions")
                .map_err(|e| sql_err(path, e))?;
            let rows = stmt
                .query_map([], |r| Ok((r.get::<_, String>(0)?, r.get::<_, String>(1)?)))
                .map_err(|e| sql_err(path, e))?;
            rows.collect::<Result<std::collections::HashMap<_, _>, _>>().map_err(|e| sql_err(path, e))?
        } else {
            Default::default()
        };
        let mut counts = std::collections::HashMap::<i64, u64>::new();
        {
            let mut stmt = conn
                .prepare("SELECT topic_id, COUNT(*) FROM messages GROUP BY topic_id")
                .map_err(|e| sql_err(path, e))?;
            let rows =
                stmt.query_map([], |r| Ok((r.get::<_, i64>(0)?, r.get::<_, i64>(1)?))).map_err(|e| sql_err(path, e))?;
            for row in rows {
                let (id, n) = row.map_err(|e| sql_err(path, e))?;
                counts.insert(id, n.max(0) as u64);
            }
        }
        let mut stmt = conn
            .prepare("SELECT id, name, type, serialization_format, offered_qos_profiles FROM topics ORDER BY id")
            .map_err(|e| sql_err(path, e))?;
        let rows = stmt
            .query_map([], |r| {
                Ok((
                    r.get::<_, i64>(0)?,
                    r.get::<_, String>(1)?,
                    r.get::<_, String>(2)?,
                    r.get::<_, Option<String>>(3)?,
                    r.get::<_, Option<String>>(4)?,
                ))
            })
            .map_err(|e| sql_err(path, e))?;
        let mut topics = Vec::new();
        for row in rows {
            let (id, name, type_name, format, qos) = row.map_err(|e| sql_err(path, e))?;
            let offered_qos = qos.filter(|q| !q.trim().is_empty());
            let transient_local = offered_qos.as_deref().is_some_and(qos_is_transient_local);
            let definition = definitions.get(&type_name).cloned().filter(|d| !d.is_empty());
            topics.push(SqliteTopic {
                id,
                info: TopicInfo {
                    name,
                    type_name,
                    serialization_format: format.unwrap_or_default(),
                    message_count: Some(counts.get(&id).copied().unwrap_or(0)),
                    offered_qos,
                    transient_local,
                    definition,
                },
            });
        }
        drop(stmt);
        Ok(SqliteDb { path: path.to_path_buf(), conn, topics, _temp: temp })
    }

    /// (min, max) message timestamp, `None` for an empty table.
    pub fn time_span(&self) -> Result<Option<(i64, i64)>, BagError> {
        self.conn
            .query_row("SELECT MIN(timestamp), MAX(timestamp) FROM messages", [], |r| {
                Ok((r.get::<_, Option<i64>>(0)?, r.get::<_, Option<i64>>(1)?))
            })
            .map(|(a, b)| a.zip(b))
            .map_err(|e| sql_err(&self.path, e))
    }

    /// Up to [`PAGE`] rows with id > `after`, in id order: (id, topic_id, timestamp, data).
    pub fn page(&self, after: i64) -> Result<Vec<Row>, rusqlite::Error> {
        let mut stmt = self
            .conn
            .prepare_cached("SELECT id, topic_id, timestamp, data FROM messages WHERE id > ?1 ORDER BY id LIMIT ?2")?;
        let rows = stmt.query_map([after, PAGE], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)))?;
        rows.collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 64 MiB of zeros compress to a few kB: before the bound, opening such a file wrote all of it
    /// into the temporary folder (and a crafted one can be made to write terabytes).
    #[test]
    fn bug_db3_zstd_decompression_bomb_filled_the_disk() {
        let dir = std::env::temp_dir().join(format!("ldm_zstd_bomb_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bomb.db3.zstd");
        let zeros = vec![0u8; 64 << 20];
        std::fs::write(&path, zstd::encode_all(&zeros[..], 19).unwrap()).unwrap();
        let compressed = std::fs::metadata(&path).unwrap().len();
        assert!(compressed < 64 << 10, "the bomb is small: {compressed} bytes");
        let err = SqliteDb::open(&path, true).err().expect("a decompression bomb is refused");
        let text = err.to_string();
        assert!(
            text.contains("decompression bomb") && text.contains(&decompressed_limit(compressed).to_string()),
            "{text}"
        );
        // Nothing is left behind in the temporary folder.
        let leftover = std::fs::read_dir(std::env::temp_dir())
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().starts_with(&format!("ldm-bag-{}-", std::process::id())))
            .count();
        assert_eq!(leftover, 0);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn decompressed_limit_is_a_ratio_between_bounds() {
        assert_eq!(decompressed_limit(0), 1 << 20);
        assert_eq!(decompressed_limit(1 << 20), 256 << 20);
        assert_eq!(decompressed_limit(u64::MAX), MAX_DECOMPRESSED_DB_BYTES);
    }
}
