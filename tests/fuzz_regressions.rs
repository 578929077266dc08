//! Regression tests of failures the fuzz targets (tests/fuzz_inputs.rs) found in files no issue-10
//! item covers, each named after its bug. The counting allocator measures what a case allocates.

mod fuzz_support;

use link_distance_monitor::bag::Bag;

#[global_allocator]
static ALLOC: fuzz_support::alloc::CountingAlloc = fuzz_support::alloc::CountingAlloc;

/// An MCAP record: opcode, u64 length, body.
fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
    let mut v = vec![opcode];
    v.extend_from_slice(&(body.len() as u64).to_le_bytes());
    v.extend_from_slice(body);
    v
}

fn mcap_string(s: &str) -> Vec<u8> {
    let mut v = (s.len() as u32).to_le_bytes().to_vec();
    v.extend_from_slice(s.as_bytes());
    v
}

/// A 60-byte MCAP file whose one Channel record declares a topic of `topic_len` bytes (the
/// record holds 6). `fuzz_bag_files` found this shape in a mutated demo bag: the `mcap` crate
/// allocated the declared length before reading, 1.6 GB then 1.7 GB for one record of an 85 kB
/// file.
fn mcap_with_channel_topic_length(topic_len: u32) -> Vec<u8> {
    let mut f = b"\x89MCAP0\r\n".to_vec();
    let mut header = mcap_string("ros2");
    header.extend(mcap_string("fuzz"));
    f.extend(record(0x01, &header));
    let mut channel = Vec::new();
    channel.extend_from_slice(&1u16.to_le_bytes());
    channel.extend_from_slice(&0u16.to_le_bytes());
    channel.extend_from_slice(&topic_len.to_le_bytes());
    channel.extend_from_slice(b"/tf\0\0\0");
    f.extend(record(0x04, &channel));
    f
}

#[test]
fn bug_mcap_channel_string_length_allocated_gigabytes() {
    let dir = fuzz_support::work_dir("regressions");
    let path = dir.join("channel_topic_length.mcap");
    std::fs::write(&path, mcap_with_channel_topic_length(0xffff_ff00)).expect("write the test bag");
    let base = fuzz_support::alloc::arm(usize::MAX / 2);
    let opened = Bag::open(&path);
    let messages: Vec<_> = match &opened {
        Ok(bag) => bag.messages(&link_distance_monitor::bag::TopicFilter::all()).collect(),
        Err(_) => Vec::new(),
    };
    let peak = fuzz_support::alloc::disarm() - base;
    assert!(
        peak < 64 << 20,
        "opening a 60-byte MCAP file allocated {:.1} MiB at the peak",
        peak as f64 / (1 << 20) as f64
    );
    // And the damage is reported, naming the record, not passed over.
    let reported = match &opened {
        Err(e) => e.to_string(),
        Ok(bag) => {
            let mut s = bag.open_warning().unwrap_or("").to_string();
            for m in &messages {
                if let Err(e) = m {
                    s.push_str(&e.to_string());
                }
            }
            s
        }
    };
    assert!(
        reported.contains("topic") && reported.contains("opcode 0x04"),
        "the damage is not reported clearly: {reported:?}"
    );
}

/// The same Channel record in the summary section of an otherwise valid file (the demo bag):
/// the `mcap` crate's summary reader parsed it with the same up-front allocation (found by
/// `fuzz_bag_files`, case 411 of the default run: 15 kB file).
#[test]
fn bug_mcap_summary_channel_string_length_allocated_gigabytes() {
    let mut channel = Vec::new();
    channel.extend_from_slice(&1u16.to_le_bytes());
    channel.extend_from_slice(&0u16.to_le_bytes());
    channel.extend_from_slice(&0xffff_ff00u32.to_le_bytes());
    channel.extend_from_slice(b"/tf\0\0\0");
    check_summary_record_is_refused_cheaply("summary_channel_topic_length", 0x04, &channel);
}

/// The same declared length in the `compression` string of a ChunkIndex of the summary.
#[test]
fn bug_mcap_summary_chunk_index_string_length_allocated_gigabytes() {
    let mut index = vec![0u8; 32];
    index.extend_from_slice(&0u32.to_le_bytes()); // message index offsets: empty map
    index.extend_from_slice(&0u64.to_le_bytes()); // message index length
    index.extend_from_slice(&0xffff_ff00u32.to_le_bytes()); // compression: 4 GiB declared
    index.extend_from_slice(b"zstd");
    check_summary_record_is_refused_cheaply("summary_chunk_index_compression_length", 0x08, &index);
}

/// A file with an empty data section and `summary` (one record of `opcode`) as its summary;
/// opening it must stay far below the declared lengths.
fn check_summary_record_is_refused_cheaply(name: &str, opcode: u8, summary: &[u8]) {
    let mut f = b"\x89MCAP0\r\n".to_vec();
    let mut header = mcap_string("ros2");
    header.extend(mcap_string("fuzz"));
    f.extend(record(0x01, &header));
    f.extend(record(0x0f, &[0u8; 4])); // DataEnd
    let summary_start = f.len() as u64;
    f.extend(record(opcode, summary));
    let mut footer = summary_start.to_le_bytes().to_vec();
    footer.extend_from_slice(&0u64.to_le_bytes());
    footer.extend_from_slice(&0u32.to_le_bytes());
    f.extend(record(0x02, &footer));
    f.extend_from_slice(b"\x89MCAP0\r\n");
    let path = fuzz_support::work_dir("regressions").join(format!("{name}.mcap"));
    std::fs::write(&path, &f).expect("write the test bag");
    let base = fuzz_support::alloc::arm(usize::MAX / 2);
    let opened = Bag::open(&path);
    let peak = fuzz_support::alloc::disarm() - base;
    assert!(
        peak < 64 << 20,
        "opening a {}-byte MCAP file allocated {:.1} MiB at the peak",
        f.len(),
        peak as f64 / (1 << 20) as f64
    );
    let _ = opened;
}

/// An uncompressed chunk whose first record is longer than the chunk (the file goes on after
/// it). mcap 0.26's linear reader subtracted the record's length from what was left of the
/// chunk and panicked on the overflow in tests and debug builds (found by `fuzz_bag_files`,
/// `LDM_FUZZ_SECONDS=90`). It must be reported as damage.
#[test]
fn bug_mcap_record_longer_than_its_chunk_panicked() {
    let mut f = b"\x89MCAP0\r\n".to_vec();
    let mut header = mcap_string("ros2");
    header.extend(mcap_string("fuzz"));
    f.extend(record(0x01, &header));
    // The record inside the chunk: a DataEnd-like record claiming 64 bytes; the chunk holds its
    // 9-byte opcode and length only.
    let mut inner = vec![0x0fu8];
    inner.extend_from_slice(&64u64.to_le_bytes());
    let mut chunk = Vec::new();
    chunk.extend_from_slice(&0u64.to_le_bytes()); // message_start_time
    chunk.extend_from_slice(&0u64.to_le_bytes()); // message_end_time
    chunk.extend_from_slice(&(inner.len() as u64).to_le_bytes()); // uncompressed_size
    chunk.extend_from_slice(&0u32.to_le_bytes()); // uncompressed_crc (0: not checked)
    chunk.extend(mcap_string("")); // compression: none
    chunk.extend_from_slice(&(inner.len() as u64).to_le_bytes()); // records length
    chunk.extend_from_slice(&inner);
    f.extend(record(0x06, &chunk));
    f.extend_from_slice(&[0u8; 128]);
    let path = fuzz_support::work_dir("regressions").join("record_longer_than_chunk.mcap");
    std::fs::write(&path, &f).expect("write the test bag");
    let reported = match Bag::open(&path) {
        Err(e) => e.to_string(),
        Ok(bag) => {
            let mut s = bag.open_warning().unwrap_or("").to_string();
            for m in bag.messages(&link_distance_monitor::bag::TopicFilter::all()) {
                if let Err(e) = m {
                    s.push_str(&e.to_string());
                }
            }
            s
        }
    };
    assert!(reported.contains("damaged") || reported.contains("MCAP"), "no damage reported: {reported:?}");
}
