//! The rosbag2 storage layer (src/bag) against fixture bags written by an independent tool
//! (scripts/make_fixture_bags.py: rosbags + Pinocchio) and against the `rosbags` reader run from
//! here (LDM_PYTHON or .venv/bin/python; missing -> these tests FAIL with the set-up command).

mod bag_support;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use bag_support as sup;
use link_distance_monitor::bag::cdr::{self, CdrError};
use link_distance_monitor::bag::writer::concat_definitions;
use link_distance_monitor::bag::{
    metadata, Bag, BagError, Compression, McapBagWriter, RawMessage, Storage, TopicFilter,
};
use proptest::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use sup::TFMessage;

/// Every well-formed fixture folder with its storage and rosbag2 compression.
const FORMATS: &[(&str, Storage, Compression)] = &[
    ("demo_mcap", Storage::Mcap, Compression::None),
    ("demo_mcap_zstd", Storage::Mcap, Compression::None),
    ("demo_sqlite3", Storage::Sqlite3, Compression::None),
    ("demo_sqlite3_zstd_file", Storage::Sqlite3, Compression::File),
    ("demo_sqlite3_humble", Storage::Sqlite3, Compression::None),
    ("panda_mcap", Storage::Mcap, Compression::None),
    ("panda_mcap_zstd", Storage::Mcap, Compression::None),
    ("panda_sqlite3", Storage::Sqlite3, Compression::None),
    ("panda_sqlite3_zstd_message", Storage::Sqlite3, Compression::Message),
    ("out_of_order_stamps", Storage::Mcap, Compression::None),
    ("missing_tf_topic", Storage::Mcap, Compression::None),
    ("unknown_type", Storage::Mcap, Compression::None),
    ("frame_never_appears", Storage::Mcap, Compression::None),
];

/// Reads every message, failing on any error item.
fn read_all(bag: &Bag) -> Vec<RawMessage> {
    bag.messages(&TopicFilter::all()).map(|m| m.unwrap_or_else(|e| panic!("{}: {e}", bag.path().display()))).collect()
}

fn crc32(data: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &b in data {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

/// The rosbags reader's view of a bag: topics (type, count, durability) and every message
/// (topic, time, crc32 of the raw bytes, and for TFMessage the decoded transforms).
const ROSBAGS_DUMP: &str = r#"
import json, struct, sys, zlib
from rosbags.rosbag2 import Reader
def bits(v):  # exact: the IEEE-754 bit pattern (JSON numbers would be re-rounded)
    return struct.unpack("<Q", struct.pack("<d", v))[0]
from rosbags.typesys import Stores, get_typestore
from rosbags.interfaces import QosDurability
ts = get_typestore(Stores.ROS2_JAZZY)
out = {"topics": {}, "messages": []}
with Reader(sys.argv[1]) as r:
    for c in r.connections:
        out["topics"][c.topic] = {"type": c.msgtype, "count": c.msgcount,
            "transient_local": any(q.durability == QosDurability.TRANSIENT_LOCAL for q in c.ext.offered_qos_profiles)}
    for c, t, raw in r.messages():
        m = {"topic": c.topic, "t": t, "crc": zlib.crc32(raw)}
        if c.msgtype == "tf2_msgs/msg/TFMessage":
            msg = ts.deserialize_cdr(raw, c.msgtype)
            m["tf"] = [[x.header.stamp.sec, x.header.stamp.nanosec, x.header.frame_id, x.child_frame_id,
                        *[bits(v) for v in (x.transform.translation.x, x.transform.translation.y,
                          x.transform.translation.z, x.transform.rotation.x, x.transform.rotation.y,
                          x.transform.rotation.z, x.transform.rotation.w)]] for x in msg.transforms]
        out["messages"].append(m)
print(json.dumps(out))
"#;

fn tf_rows(msg: &TFMessage) -> Vec<Value> {
    msg.transforms
        .iter()
        .map(|x| {
            serde_json::json!([
                x.header.stamp.sec,
                x.header.stamp.nanosec,
                x.header.frame_id,
                x.child_frame_id,
                x.transform.translation.x.to_bits(),
                x.transform.translation.y.to_bits(),
                x.transform.translation.z.to_bits(),
                x.transform.rotation.x.to_bits(),
                x.transform.rotation.y.to_bits(),
                x.transform.rotation.z.to_bits(),
                x.transform.rotation.w.to_bits()
            ])
        })
        .collect()
}

/// The rows of a TF message's transforms (`None` for other messages).
type TfRows = Option<Vec<Value>>;

/// Per topic, the sequence of (time, crc, tf rows) — compared per topic because readers may
/// break ties between topics at equal times differently.
fn by_topic(items: impl Iterator<Item = (String, i64, u32, TfRows)>) -> BTreeMap<String, Vec<(i64, u32, TfRows)>> {
    let mut map: BTreeMap<String, Vec<_>> = BTreeMap::new();
    for (topic, t, crc, tf) in items {
        map.entry(topic).or_default().push((t, crc, tf));
    }
    map
}

#[test]
fn every_fixture_opens_and_counts_equal_metadata() {
    for (name, storage, compression) in FORMATS {
        let bag = Bag::open(sup::fixture(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(bag.storage(), *storage, "{name}");
        assert_eq!(bag.compression(), *compression, "{name}");
        let msgs = read_all(&bag);
        assert_eq!(Some(msgs.len() as u64), bag.message_count(), "{name}: total count");
        for t in bag.topics() {
            let n = msgs.iter().filter(|m| m.topic == t.name).count() as u64;
            assert_eq!(t.message_count, Some(n), "{name} {}", t.name);
            assert_eq!(t.serialization_format, "cdr", "{name} {}", t.name);
            assert_eq!(t.transient_local, t.name == "/tf_static", "{name} {}: latched iff /tf_static", t.name);
        }
        let first = msgs.iter().map(|m| m.log_time_ns).min().unwrap();
        let last = msgs.iter().map(|m| m.log_time_ns).max().unwrap();
        assert_eq!(bag.start_time(), Some(first), "{name}");
        assert_eq!(bag.duration(), Some(last - first), "{name}");
        let facts: Value =
            serde_json::from_str(&std::fs::read_to_string(sup::fixture(name).join("fixture.json")).unwrap()).unwrap();
        assert_eq!(first, facts["start_ns"].as_i64().unwrap(), "{name}");
    }
}

#[test]
fn decoded_transforms_equal_what_rosbags_reads() {
    for (name, _, _) in FORMATS {
        let path = sup::fixture(name);
        let theirs = sup::python_json(ROSBAGS_DUMP, &[&path]);
        let bag = Bag::open(&path).unwrap();
        // Topics and types as rosbags sees them (unknown_type: /tf has the wrong type in both).
        let topics = theirs["topics"].as_object().unwrap();
        assert_eq!(topics.len(), bag.topics().len(), "{name}");
        for t in bag.topics() {
            let th = &topics[&t.name];
            assert_eq!(th["type"], t.type_name.as_str(), "{name} {}", t.name);
            assert_eq!(th["count"].as_u64(), t.message_count, "{name} {}", t.name);
            assert_eq!(th["transient_local"], t.transient_local, "{name} {}", t.name);
        }
        let ours = by_topic(read_all(&bag).into_iter().map(|m| {
            let tf = (m.type_name == "tf2_msgs/msg/TFMessage")
                .then(|| tf_rows(&cdr::decode::<TFMessage>(&m.data).unwrap_or_else(|e| panic!("{name}: {e}"))));
            (m.topic, m.log_time_ns, crc32(&m.data), tf)
        }));
        let theirs = by_topic(theirs["messages"].as_array().unwrap().iter().map(|m| {
            let tf = m.get("tf").map(|v| v.as_array().unwrap().clone());
            (m["topic"].as_str().unwrap().to_string(), m["t"].as_i64().unwrap(), m["crc"].as_u64().unwrap() as u32, tf)
        }));
        assert_eq!(ours.keys().collect::<Vec<_>>(), theirs.keys().collect::<Vec<_>>(), "{name}");
        for (topic, seq) in &ours {
            let mut th = theirs[topic].clone();
            let mut seq = seq.clone();
            if *name == "out_of_order_stamps" {
                // rosbags yields by timestamp, we in file order: same messages, other order.
                if topic != "/tf_static" {
                    assert_ne!(seq, th, "{name} {topic}: file order differs from time order");
                }
                seq.sort_by_key(|m| (m.0, m.1));
                th.sort_by_key(|m| (m.0, m.1));
            }
            let th = &th;
            assert_eq!(seq.len(), th.len(), "{name} {topic}");
            for (i, (a, b)) in seq.iter().zip(th).enumerate() {
                assert_eq!(a, b, "{name} {topic} message {i}");
            }
        }
    }
}

#[test]
fn header_stamps_are_log_times_and_frames_follow_the_urdf() {
    for name in ["demo_mcap_zstd", "panda_sqlite3"] {
        let bag = Bag::open(sup::fixture(name)).unwrap();
        let facts: Value =
            serde_json::from_str(&std::fs::read_to_string(sup::fixture(name).join("fixture.json")).unwrap()).unwrap();
        let movable = facts["movable_joints"].as_array().unwrap().len();
        let fixed = facts["fixed_joints"].as_array().unwrap().len();
        for m in bag.messages(&TopicFilter::topics(["/tf", "/tf_static"])) {
            let m = m.unwrap();
            let tf: TFMessage = cdr::decode(&m.data).unwrap();
            assert_eq!(tf.transforms.len(), if m.topic == "/tf" { movable } else { fixed }, "{name}");
            for x in &tf.transforms {
                let stamp = x.header.stamp.sec as i64 * 1_000_000_000 + x.header.stamp.nanosec as i64;
                assert_eq!(stamp, m.log_time_ns, "{name}");
                let q = &x.transform.rotation;
                assert!(((q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt() - 1.0).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn single_files_open_without_metadata() {
    for (folder, file, storage) in [
        ("demo_mcap", "demo_mcap.mcap", Storage::Mcap),
        ("panda_mcap_zstd", "panda_mcap_zstd.mcap", Storage::Mcap),
        ("panda_sqlite3", "panda_sqlite3.db3", Storage::Sqlite3),
    ] {
        let with_meta = Bag::open(sup::fixture(folder)).unwrap();
        let single = Bag::open(sup::fixture(folder).join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(single.storage(), storage);
        assert!(single.metadata().is_none());
        assert_eq!(single.message_count(), with_meta.message_count(), "{file}");
        assert_eq!(single.start_time(), with_meta.start_time(), "{file}");
        assert_eq!(single.duration(), with_meta.duration(), "{file}");
        for t in with_meta.topics() {
            let s = single.topic(&t.name).unwrap_or_else(|| panic!("{file}: no {}", t.name));
            assert_eq!(
                (&s.type_name, s.message_count, s.transient_local),
                (&t.type_name, t.message_count, t.transient_local)
            );
        }
        assert_eq!(read_all(&single), read_all(&with_meta), "{file}");
    }
}

#[test]
fn the_demo_bag_is_sixteen_seconds_at_100_hz_with_definitions() {
    let bag = Bag::open(sup::repo().join("bags/demo_arm.mcap")).unwrap();
    assert_eq!(bag.duration(), Some(16_000_000_000));
    assert_eq!(bag.topic("/tf").unwrap().message_count, Some(1601));
    assert_eq!(bag.topic("/joint_states").unwrap().message_count, Some(1601));
    assert_eq!(bag.topic("/tf_static").unwrap().message_count, Some(1));
    assert!(bag.topic("/tf_static").unwrap().transient_local);
    let def = bag.topic("/tf").unwrap().definition.clone().unwrap();
    assert!(def.starts_with("geometry_msgs/TransformStamped[] transforms"), "{def}");
    assert!(def.contains("\nMSG: geometry_msgs/TransformStamped\n"), "{def}");
    let t = std::time::Instant::now();
    let mut msgs = bag.messages(&TopicFilter::all());
    let mut n = 0;
    for m in msgs.by_ref() {
        m.unwrap();
        n += 1;
    }
    assert_eq!(n, 3203);
    let p = msgs.progress();
    assert_eq!((p.messages_read, p.messages_total, p.fraction()), (3203, Some(3203), Some(1.0)));
    assert_eq!(p.bytes_read, p.bytes_total);
    eprintln!("demo_arm.mcap: {n} messages, {} bytes in {:.1} ms", p.bytes_total, t.elapsed().as_secs_f64() * 1e3);
}

#[test]
fn topic_filter_selects_topics_in_file_order() {
    let bag = Bag::open(sup::fixture("panda_mcap")).unwrap();
    let all = read_all(&bag);
    let only: Vec<RawMessage> = bag.messages(&TopicFilter::topics(["/joint_states"])).map(Result::unwrap).collect();
    let expected: Vec<_> =
        all.iter().filter(|m| m.topic == "/joint_states").map(|m| (&m.data, m.log_time_ns)).collect();
    assert_eq!(only.iter().map(|m| (&m.data, m.log_time_ns)).collect::<Vec<_>>(), expected);
    assert!(only.windows(2).all(|w| w[0].index + 1 == w[1].index));
}

#[test]
fn truncated_tail_yields_the_messages_before_the_cut_then_one_error() {
    let path = sup::fixture("truncated_tail.mcap");
    let facts: Value =
        serde_json::from_str(&std::fs::read_to_string(sup::fixture("truncated_tail.json")).unwrap()).unwrap();
    let cut = facts["cut_at"].as_u64().unwrap();
    assert_eq!(std::fs::metadata(&path).unwrap().len(), cut);
    let bag = Bag::open(&path).unwrap();
    assert!(bag.open_warning().is_some(), "no summary: the open-time scan hits the cut");
    let items: Vec<_> = bag.messages(&TopicFilter::all()).collect();
    let expected = facts["messages"].as_array().unwrap();
    let (good, errs): (Vec<_>, Vec<_>) = items.into_iter().partition(Result::is_ok);
    assert_eq!(good.len(), expected.len(), "every message complete before the cut");
    let topics = ["", "/tf_static", "/tf", "/joint_states"];
    for (m, e) in good.iter().map(|m| m.as_ref().unwrap()).zip(expected) {
        assert_eq!(m.log_time_ns, e["log_time_ns"].as_i64().unwrap());
        assert_eq!(m.topic, topics[e["channel_id"].as_u64().unwrap() as usize]);
        assert_eq!(crc32(&m.data[..]) as u64, e["crc32"].as_u64().unwrap());
    }
    assert_eq!(errs.len(), 1, "{errs:?}");
    let err = errs.into_iter().next().unwrap().unwrap_err();
    match &err {
        BagError::McapDamaged { path: p, offset, messages_before, .. } => {
            assert_eq!(p, &path);
            assert_eq!(*offset, cut);
            assert_eq!(*messages_before, expected.len() as u64);
        }
        other => panic!("expected McapDamaged, got {other}"),
    }
    let text = err.to_string();
    assert!(text.contains("truncated_tail.mcap") && text.contains(&cut.to_string()), "{text}");
    assert!(err.ends_file());
}

/// Cuts real files at many offsets: never a panic; what is read is a prefix of the full file,
/// followed by at most one damage error; the prefix grows with the cut.
#[test]
fn mcap_cut_at_many_offsets_reads_a_prefix() {
    for src in [sup::fixture("panda_mcap/panda_mcap.mcap"), sup::fixture("demo_mcap_zstd/demo_mcap_zstd.mcap")] {
        let data = std::fs::read(&src).unwrap();
        let full = read_all(&Bag::open(&src).unwrap());
        let dir = sup::scratch(src.file_stem().unwrap().to_str().unwrap());
        let mut last = 0;
        let steps = 97;
        for k in 0..=steps {
            let cut = data.len() * k / steps;
            let file = dir.join(format!("cut_{cut}.mcap"));
            std::fs::write(&file, &data[..cut]).unwrap();
            let bag = match Bag::open(&file) {
                Ok(b) => b,
                Err(e) => {
                    assert!(cut < 8 || matches!(e, BagError::McapDamaged { .. }), "cut {cut}: {e}");
                    continue;
                }
            };
            let mut good = Vec::new();
            let mut errors = 0;
            for item in bag.messages(&TopicFilter::all()) {
                match item {
                    Ok(m) => {
                        assert_eq!(errors, 0, "cut {cut}: a message after the damage");
                        good.push(m)
                    }
                    Err(e) => {
                        assert!(matches!(e, BagError::McapDamaged { .. }), "cut {cut}: {e}");
                        errors += 1;
                    }
                }
            }
            assert!(errors <= 1);
            assert_eq!(good[..], full[..good.len()], "cut {cut}: a prefix of the full file");
            assert!(good.len() >= last, "cut {cut}");
            if cut == data.len() {
                assert_eq!((good.len(), errors), (full.len(), 0));
            } else if good.len() < full.len() {
                assert_eq!(errors, 1, "cut {cut}: messages missing without a report");
            }
            last = good.len();
        }
        std::fs::remove_dir_all(dir).unwrap();
    }
}

#[test]
fn out_of_order_stamps_are_reported_not_reordered() {
    let path = sup::fixture("out_of_order_stamps");
    let facts: Value = serde_json::from_str(&std::fs::read_to_string(path.join("fixture.json")).unwrap()).unwrap();
    let bag = Bag::open(&path).unwrap();
    let mut it = bag.messages(&TopicFilter::all());
    let msgs: Vec<RawMessage> = it.by_ref().map(Result::unwrap).collect();
    let report = it.order().clone();
    assert_eq!(report.out_of_order, facts["out_of_order_messages"].as_u64().unwrap());
    let first = report.first.unwrap();
    assert_eq!(first.index, facts["first_out_of_order_index"].as_u64().unwrap());
    assert!(first.log_time_ns < first.previous_max_ns);
    assert_eq!(msgs.iter().filter(|m| m.time_went_back).count() as u64, report.out_of_order);
    assert_eq!(Some(msgs.len() as u64), bag.message_count(), "nothing dropped");
    // Well-ordered bags report nothing.
    let good = Bag::open(sup::fixture("demo_mcap")).unwrap();
    let mut it = good.messages(&TopicFilter::all());
    it.by_ref().for_each(|m| drop(m.unwrap()));
    assert_eq!(it.order().out_of_order, 0);
}

#[test]
fn bad_content_fixtures_show_what_they_reproduce() {
    let bag = Bag::open(sup::fixture("missing_tf_topic")).unwrap();
    assert_eq!(bag.topics().iter().map(|t| t.name.as_str()).collect::<Vec<_>>(), ["/joint_states"]);
    let bag = Bag::open(sup::fixture("unknown_type")).unwrap();
    assert_eq!(bag.topic("/tf").unwrap().type_name, "my_robot_msgs/msg/LinkPoses");
    assert!(read_all(&bag).iter().filter(|m| m.topic == "/tf").all(|m| m.type_name == "my_robot_msgs/msg/LinkPoses"));
    let bag = Bag::open(sup::fixture("frame_never_appears")).unwrap();
    let mut children = std::collections::BTreeSet::new();
    for m in bag.messages(&TopicFilter::topics(["/tf", "/tf_static"])) {
        for x in cdr::decode::<TFMessage>(&m.unwrap().data).unwrap().transforms {
            children.insert(x.child_frame_id);
        }
    }
    assert!(!children.contains("wrist"), "{children:?}");
    assert!(children.contains("forearm") && children.contains("finger_left"));
}

// ------------------------------------------------------------------ writer

/// A made-up message type with a nested dependency.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Point3 {
    x: f64,
    y: f64,
    z: f64,
}
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Sample {
    id: i32,
    label: String,
    flag: bool,
    where_: Point3,
    values: Vec<f64>,
}
const SAMPLE_MSG: &str = "int32 id\nstring label\nbool flag\ntest_msgs/Point3 where_\nfloat64[] values\n";
const POINT_MSG: &str = "float64 x\nfloat64 y\nfloat64 z\n";

fn sample(i: i32) -> Sample {
    Sample {
        id: i,
        label: format!("sample {i} ü"),
        flag: i % 3 == 0,
        where_: Point3 { x: i as f64 * 0.5, y: -1.25 * i as f64, z: 1.0 / (1.0 + i as f64) },
        values: (0..(i % 5)).map(|k| k as f64 * 0.1 + i as f64).collect(),
    }
}

const ROSBAGS_READ_SAMPLE: &str = r#"
import json, struct, sys
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore, get_types_from_msg
def bits(v):
    return struct.unpack("<Q", struct.pack("<d", v))[0]
from rosbags.interfaces import QosDurability
out = {"topics": {}, "messages": []}
with Reader(sys.argv[1]) as r:
    ts = get_typestore(Stores.EMPTY)
    for c in r.connections:
        ts.register(get_types_from_msg(c.msgdef.data, c.msgtype))
        out["topics"][c.topic] = {"type": c.msgtype, "count": c.msgcount, "format": c.msgdef.format.name,
            "transient_local": any(q.durability == QosDurability.TRANSIENT_LOCAL for q in c.ext.offered_qos_profiles)}
    out["duration"] = r.duration
    out["start"] = r.start_time
    for c, t, raw in r.messages():
        m = ts.deserialize_cdr(raw, c.msgtype)
        out["messages"].append({"topic": c.topic, "t": t, "id": m.id, "label": m.label, "flag": bool(m.flag),
            "where": [bits(m.where_.x), bits(m.where_.y), bits(m.where_.z)], "values": [bits(float(v)) for v in m.values]})
print(json.dumps(out))
"#;

#[test]
fn writer_round_trip_through_our_reader_and_rosbags() {
    let dir = sup::scratch("writer");
    let folder = dir.join("sample_bag");
    let def = concat_definitions(SAMPLE_MSG, &[("test_msgs/Point3", POINT_MSG)]);
    assert!(def.contains(&format!("\n{}\nMSG: test_msgs/Point3\n", "=".repeat(80))));
    let mut w = McapBagWriter::create(&folder).unwrap();
    w.add_topic("/latched", "test_msgs/msg/Sample", &def, Some(&metadata::offered_qos_yaml(1, true))).unwrap();
    w.add_topic("/samples", "test_msgs/msg/Sample", &def, Some(&metadata::offered_qos_yaml(100, false))).unwrap();
    let t0 = 1_700_000_000_000_000_000i64;
    w.write("/latched", t0, &cdr::encode(&sample(-1))).unwrap();
    for i in 0..50 {
        w.write("/samples", t0 + i as i64 * 10_000_000, &cdr::encode(&sample(i))).unwrap();
    }
    let done = w.finish().unwrap();
    assert_eq!(done.message_count, 51);
    assert_eq!(done.file, folder.join("sample_bag_0.mcap"));
    assert!(folder.join("metadata.yaml").is_file());

    // Our reader.
    let bag = Bag::open(&folder).unwrap();
    assert_eq!(bag.metadata().unwrap().version, 9);
    assert!(bag.topic("/latched").unwrap().transient_local && !bag.topic("/samples").unwrap().transient_local);
    assert_eq!(bag.topic("/samples").unwrap().definition.as_deref(), Some(def.as_str()));
    let ours: Vec<(String, i64, Sample)> =
        read_all(&bag).into_iter().map(|m| (m.topic, m.log_time_ns, cdr::decode(&m.data).unwrap())).collect();
    assert_eq!(ours.len(), 51);
    assert_eq!(ours[0], ("/latched".to_string(), t0, sample(-1)));
    for (i, m) in ours[1..].iter().enumerate() {
        assert_eq!(m, &("/samples".to_string(), t0 + i as i64 * 10_000_000, sample(i as i32)));
    }

    // rosbags, with a typestore built from the ros2msg schema text stored in the file.
    let theirs = sup::python_json(ROSBAGS_READ_SAMPLE, &[&folder]);
    assert_eq!(theirs["topics"]["/latched"]["transient_local"], true);
    assert_eq!(theirs["topics"]["/samples"]["transient_local"], false);
    assert_eq!(theirs["topics"]["/samples"]["count"], 50);
    assert_eq!(theirs["topics"]["/samples"]["format"], "MSG");
    assert_eq!(theirs["start"].as_i64(), Some(t0));
    let msgs = theirs["messages"].as_array().unwrap();
    assert_eq!(msgs.len(), 51);
    for m in msgs {
        let (topic, t) = (m["topic"].as_str().unwrap(), m["t"].as_i64().unwrap());
        let expected = ours.iter().find(|o| o.0 == topic && o.1 == t).unwrap_or_else(|| panic!("{m}"));
        let s = &expected.2;
        assert_eq!(m["id"], s.id);
        assert_eq!(m["label"], s.label.as_str());
        assert_eq!(m["flag"], s.flag);
        assert_eq!(m["where"], serde_json::json!([s.where_.x.to_bits(), s.where_.y.to_bits(), s.where_.z.to_bits()]));
        assert_eq!(m["values"], serde_json::json!(s.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>()));
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn writer_refuses_misuse_with_clear_errors() {
    let dir = sup::scratch("writer_errors");
    let folder = dir.join("b");
    let mut w = McapBagWriter::create(&folder).unwrap();
    assert!(matches!(McapBagWriter::create(&folder), Err(BagError::AlreadyExists { .. })));
    let def = concat_definitions(POINT_MSG, &[]);
    assert!(matches!(w.add_topic("relative", "a/msg/B", &def, None), Err(BagError::Topic { .. })));
    assert!(matches!(w.add_topic("/x", "not_a_type", &def, None), Err(BagError::Topic { .. })));
    assert!(matches!(w.add_topic("/x", "a/msg/B", &def, Some("durability: 1")), Err(BagError::Topic { .. })));
    w.add_topic("/x", "a/msg/B", &def, None).unwrap();
    assert!(matches!(w.add_topic("/x", "a/msg/B", &def, None), Err(BagError::Topic { .. })));
    let e = w.write("/y", 0, &[]).unwrap_err();
    assert!(e.to_string().contains("/y"), "{e}");
    assert!(matches!(w.write("/x", -1, &[]), Err(BagError::Topic { .. })));
    w.write("/x", 5, &cdr::encode(&Point3 { x: 1.0, y: 2.0, z: 3.0 })).unwrap();
    drop(w); // finished on drop
    let bag = Bag::open(&folder).unwrap();
    let m = read_all(&bag);
    assert_eq!(cdr::decode::<Point3>(&m[0].data).unwrap(), Point3 { x: 1.0, y: 2.0, z: 3.0 });
    std::fs::remove_dir_all(dir).unwrap();
}

// ------------------------------------------------------------------ open errors

fn open_err(path: &Path) -> BagError {
    match Bag::open(path) {
        Ok(b) => panic!("{} opened: {:?}", path.display(), b.topics()),
        Err(e) => e,
    }
}

fn write_meta(dir: &Path, name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let src = sup::fixture("demo_mcap_zstd");
    let d = dir.join(name);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::copy(src.join("demo_mcap_zstd.mcap"), d.join("demo_mcap_zstd.mcap")).unwrap();
    let meta = std::fs::read_to_string(src.join("metadata.yaml")).unwrap();
    std::fs::write(d.join("metadata.yaml"), edit(meta)).unwrap();
    d
}

#[test]
fn bad_paths_and_files_are_clear_errors() {
    let dir = sup::scratch("open_errors");
    let missing = dir.join("nope");
    assert!(matches!(open_err(&missing), BagError::NotFound { .. }));
    let empty = dir.join("empty");
    std::fs::create_dir(&empty).unwrap();
    let e = open_err(&empty);
    assert!(matches!(e, BagError::NotABag { .. }) && e.to_string().contains("no metadata.yaml"), "{e}");
    let garbage = dir.join("garbage.mcap");
    std::fs::write(&garbage, b"this is not an mcap file at all").unwrap();
    let e = open_err(&garbage);
    assert!(e.to_string().contains("garbage.mcap") && e.to_string().contains("magic"), "{e}");
    let garbage_db = dir.join("garbage.db3");
    std::fs::write(&garbage_db, vec![0x42u8; 4096]).unwrap();
    let e = open_err(&garbage_db);
    assert!(matches!(e, BagError::Sqlite { .. }) && e.to_string().contains("garbage.db3"), "{e}");
    let other = dir.join("notes.txt");
    std::fs::write(&other, b"x").unwrap();
    assert!(matches!(open_err(&other), BagError::NotABag { .. }));

    let d = write_meta(&dir, "bad_yaml", |_| "rosbag2_bagfile_information: [unclosed".into());
    let e = open_err(&d);
    assert!(matches!(e, BagError::Metadata { .. }) && e.to_string().contains("metadata.yaml"), "{e}");
    let d =
        write_meta(&dir, "unknown_storage", |m| m.replace("storage_identifier: mcap", "storage_identifier: rosbag_v1"));
    let e = open_err(&d);
    assert!(matches!(&e, BagError::UnknownStorage { storage_id, .. } if storage_id == "rosbag_v1"), "{e}");
    let d = write_meta(&dir, "lz4_file", |m| {
        m.replace("compression_format: ''", "compression_format: lz4")
            .replace("compression_mode: ''", "compression_mode: file")
    });
    assert!(matches!(open_err(&d), BagError::UnsupportedCompression { .. }));
    let d = write_meta(&dir, "missing_file", |m| m.replace("- demo_mcap_zstd.mcap", "- demo_mcap_zstd_1.mcap"));
    let e = open_err(&d);
    assert!(matches!(&e, BagError::MissingFile { file, .. } if file == "demo_mcap_zstd_1.mcap"), "{e}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_corrupt_database_is_reported_with_its_path() {
    let dir = sup::scratch("corrupt_db");
    let src = std::fs::read(sup::fixture("panda_sqlite3/panda_sqlite3.db3")).unwrap();
    // Keep the header and schema page, scribble over the data pages.
    let mut bad = src.clone();
    for b in bad[8192..].iter_mut().step_by(3) {
        *b ^= 0x5A;
    }
    let file = dir.join("scribbled.db3");
    std::fs::write(&file, &bad).unwrap();
    match Bag::open(&file) {
        Err(e) => assert!(e.to_string().contains("scribbled.db3"), "{e}"),
        Ok(bag) => {
            let errs: Vec<BagError> = bag.messages(&TopicFilter::all()).filter_map(Result::err).collect();
            assert!(!errs.is_empty(), "scribbled pages read without an error");
            assert!(errs.iter().all(|e| e.to_string().contains("scribbled.db3")));
        }
    }
    std::fs::remove_dir_all(dir).unwrap();
}

// ------------------------------------------------------------------ CDR

#[test]
fn cdr_reads_big_endian_and_rejects_bad_headers() {
    let tf = TFMessage { transforms: vec![] };
    let le = cdr::encode(&sample(7));
    assert_eq!(le[..4], [0, 1, 0, 0]);
    let mut be = vec![0u8, 0, 0, 0];
    be.extend(cdr_encoding::to_vec::<Sample, byteorder::BigEndian>(&sample(7)).unwrap());
    assert_eq!(cdr::decode::<Sample>(&be).unwrap(), sample(7));
    assert_eq!(cdr::decode::<Sample>(&le).unwrap(), sample(7));
    assert!(matches!(cdr::decode::<TFMessage>(&[0, 1]), Err(CdrError::TooShort { len: 2, .. })));
    let e = cdr::decode::<TFMessage>(&[0, 7, 0, 0, 0, 0, 0, 0]).unwrap_err();
    assert!(matches!(e, CdrError::UnknownHeader { .. }) && e.to_string().contains("8 bytes"), "{e}");
    let e = cdr::decode::<Sample>(&le[..le.len() - 9]).unwrap_err();
    assert!(e.to_string().contains("Sample") && e.to_string().contains(&(le.len() - 13).to_string()), "{e}");
    assert_eq!(cdr::decode::<TFMessage>(&cdr::encode(&tf)).unwrap(), tf);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn cdr_decode_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..256), le in any::<bool>()) {
        let mut b = bytes;
        if b.len() >= 2 { b[0] = 0; b[1] = if le { 1 } else { 0 }; }
        let _ = cdr::decode::<TFMessage>(&b);
        let _ = cdr::decode::<sup::JointState>(&b);
        let _ = cdr::decode::<Sample>(&b);
    }

    #[test]
    fn cdr_round_trip(id in any::<i32>(), label in "\\PC{0,20}", flag in any::<bool>(),
                      xyz in proptest::array::uniform3(any::<f64>().prop_filter("not NaN", |v| !v.is_nan())),
                      values in proptest::collection::vec(-1e9f64..1e9, 0..20)) {
        let s = Sample { id, label, flag, where_: Point3 { x: xyz[0], y: xyz[1], z: xyz[2] }, values };
        prop_assert_eq!(cdr::decode::<Sample>(&cdr::encode(&s)).unwrap(), s);
    }
}

#[test]
fn panda_pairs_config_loads_with_the_venv_robot() {
    use link_distance_monitor::scene::Scene;
    let out = std::process::Command::new(sup::python())
        .args(["-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"])
        .output()
        .unwrap();
    let share = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim()).join("cmeel.prefix/share");
    let urdf = share.join("example-robot-data/robots/panda_description/urdf/panda.urdf");
    let scene =
        Scene::load_with(Some(&urdf), &sup::fixture("panda_pairs.yaml"), &[share]).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(scene.pairs().len(), 7 + 6);
    assert!(scene.obstacle("table").is_some());
}
