//! Every message struct against its definition, field for field (name, order, width, array,
//! nested type), because CDR is positional and a slip would decode as garbage without an error.
//!
//! - This package's interfaces: against the `.msg`/`.srv` files in `msg/` and `srv/` (the files
//!   colcon generates C++ and Python code from), constants included.
//! - Standard messages: against the Jazzy definitions shipped by the Python `rosbags` package
//!   (an independent source), read from the test venv.
//!
//! The struct layouts come from `serde-reflection`, i.e. from what serde will actually write.

use std::collections::BTreeMap;
use std::process::Command;

use link_distance_monitor::msgs::{self, definitions, RosMessage};
use serde_reflection::{ContainerFormat, Format, Samples, Tracer, TracerConfig};

/// The layout of every container reachable from `T`, by Rust type name.
fn layouts<T: serde::de::DeserializeOwned>() -> BTreeMap<String, ContainerFormat> {
    let mut tracer = Tracer::new(TracerConfig::default());
    let samples = Samples::new();
    tracer.trace_type::<T>(&samples).expect("trace");
    tracer.registry().expect("registry").into_iter().collect()
}

/// `.msg` field type → the serde format it must have (`None` for a nested message, compared by
/// name).
fn expected(ty: &str, array: bool) -> Result<Format, String> {
    let base = match ty {
        "bool" => Format::Bool,
        "byte" | "uint8" | "char" => Format::U8,
        "int8" => Format::I8,
        "int16" => Format::I16,
        "uint16" => Format::U16,
        "int32" => Format::I32,
        "uint32" => Format::U32,
        "int64" => Format::I64,
        "uint64" => Format::U64,
        "float32" => Format::F32,
        "float64" => Format::F64,
        "string" => Format::Str,
        nested => {
            let short = nested.rsplit('/').next().unwrap();
            Format::TypeName(rust_name(short).to_string())
        }
    };
    Ok(if array { Format::Seq(Box::new(base)) } else { base })
}

/// Rust struct name of a ROS type's short name (only `String` differs: `StringMsg`).
fn rust_name(short: &str) -> &str {
    if short == "String" {
        "StringMsg"
    } else {
        short
    }
}

fn struct_fields(layouts: &BTreeMap<String, ContainerFormat>, name: &str) -> Vec<(String, Format)> {
    match layouts.get(name) {
        Some(ContainerFormat::Struct(fields)) => fields.iter().map(|f| (f.name.clone(), f.value.clone())).collect(),
        other => panic!("{name}: not a traced struct: {other:?}"),
    }
}

/// Checks the struct `rust` (and every nested type named in `defs`) against `(type, array, name)`
/// field lists.
fn check(layouts: &BTreeMap<String, ContainerFormat>, rust: &str, fields: &[(String, bool, String)], what: &str) {
    let got = struct_fields(layouts, rust);
    let want: Vec<(String, Format)> = fields.iter().map(|(t, a, n)| (n.clone(), expected(t, *a).unwrap())).collect();
    assert_eq!(got, want, "{what}: struct {rust} does not match its definition");
}

#[test]
fn own_interfaces_match_the_msg_and_srv_files() {
    let l = layouts::<msgs::PairDistanceArray>();
    for (rust, file) in [("PairDistance", "msg/PairDistance.msg"), ("PairDistanceArray", "msg/PairDistanceArray.msg")] {
        let text = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(file)).unwrap();
        check(&l, rust, &definitions::fields(&text), file);
    }
    let srv = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("srv/QueryDistances.srv"))
        .unwrap();
    let (req, resp) = srv.split_once("\n---\n").expect("request --- response");
    check(&layouts::<msgs::QueryDistancesRequest>(), "QueryDistancesRequest", &definitions::fields(req), "srv request");
    check(
        &layouts::<msgs::QueryDistancesResponse>(),
        "QueryDistancesResponse",
        &definitions::fields(resp),
        "srv response",
    );
}

/// `NAME=value` constants of a definition.
fn constants(text: &str) -> Vec<(String, i64)> {
    text.lines()
        .filter_map(|l| {
            let l = l.split('#').next()?.trim();
            let (lhs, v) = l.split_once('=')?;
            let name = lhs.split_whitespace().nth(1)?;
            Some((name.to_string(), v.trim().parse().ok()?))
        })
        .collect()
}

#[test]
fn own_constants_match_the_files() {
    use msgs::{PairDistance as P, QueryDistancesRequest as Q};
    let pd = constants(include_str!("../msg/PairDistance.msg"));
    let want = [
        ("STATUS_SEPARATED", P::STATUS_SEPARATED),
        ("STATUS_TOUCHING", P::STATUS_TOUCHING),
        ("STATUS_OVERLAPPING", P::STATUS_OVERLAPPING),
        ("STATUS_CONTAINED", P::STATUS_CONTAINED),
        ("STATUS_POSE_MISSING", P::STATUS_POSE_MISSING),
        ("STATUS_POSE_STALE", P::STATUS_POSE_STALE),
        ("STATUS_NOT_COMPUTED", P::STATUS_NOT_COMPUTED),
        ("STATUS_FAR", P::STATUS_FAR),
        ("JACOBIAN_NONE", P::JACOBIAN_NONE),
        ("JACOBIAN_SMOOTH", P::JACOBIAN_SMOOTH),
        ("JACOBIAN_FEATURE_SWITCH", P::JACOBIAN_FEATURE_SWITCH),
        ("JACOBIAN_INEXACT", P::JACOBIAN_INEXACT),
        ("JACOBIAN_UNAVAILABLE", P::JACOBIAN_UNAVAILABLE),
    ];
    assert_eq!(pd, want.iter().map(|(n, v)| (n.to_string(), *v as i64)).collect::<Vec<_>>());
    let q = constants(include_str!("../srv/QueryDistances.srv"));
    let want = [
        ("SOURCE_CURRENT", Q::SOURCE_CURRENT),
        ("SOURCE_LINK_POSES", Q::SOURCE_LINK_POSES),
        ("SOURCE_JOINT_POSITIONS", Q::SOURCE_JOINT_POSITIONS),
    ];
    assert_eq!(q, want.iter().map(|(n, v)| (n.to_string(), *v as i64)).collect::<Vec<_>>());
}

fn python() -> std::path::PathBuf {
    if let Ok(p) = std::env::var("LDM_PYTHON") {
        return p.into();
    }
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    assert!(
        p.exists(),
        "no {} : run `bash scripts/setup-python.sh` (it installs rosbags), or set LDM_PYTHON",
        p.display()
    );
    p
}

/// Jazzy field lists from rosbags: type → [(field type, is array, name)].
fn rosbags_fields(types: &[&str]) -> BTreeMap<String, Vec<(String, bool, String)>> {
    let script = r#"
import json, sys
from rosbags.typesys import Stores, get_typestore
ts = get_typestore(Stores.ROS2_JAZZY)
out = {}
def name(node):
    kind, detail = node
    if kind == 1:   # BASE
        return detail[0]
    if kind == 2:   # NAME
        return detail
    raise SystemExit(f"unexpected node {node}")
for t in sys.argv[1:]:
    fields = []
    for fname, (kind, detail) in ts.fielddefs[t][1]:
        if kind == 4:      # SEQUENCE
            fields.append([name(detail[0]), True, fname])
        elif kind == 3:    # ARRAY (fixed size) - none of our types
            raise SystemExit(f"{t}.{fname}: fixed-size array")
        else:
            fields.append([name((kind, detail)), False, fname])
    out[t] = fields
print(json.dumps(out))
"#;
    let o = Command::new(python()).arg("-c").arg(script).args(types).output().expect("run python");
    assert!(o.status.success(), "rosbags dump failed: {}", String::from_utf8_lossy(&o.stderr));
    let v: BTreeMap<String, Vec<(String, bool, String)>> = serde_json::from_slice(&o.stdout).expect("json");
    v
}

#[test]
fn standard_messages_match_the_jazzy_definitions_of_rosbags() {
    let mut all = layouts::<msgs::MarkerArray>();
    all.extend(layouts::<msgs::TFMessage>());
    all.extend(layouts::<msgs::JointState>());
    all.extend(layouts::<msgs::DiagnosticArray>());
    all.extend(layouts::<msgs::Log>());
    all.extend(layouts::<msgs::StringMsg>());
    all.extend(layouts::<msgs::Pose>());
    all.extend(layouts::<msgs::Clock>());
    let types = [
        "builtin_interfaces/msg/Time",
        "builtin_interfaces/msg/Duration",
        "std_msgs/msg/Header",
        "std_msgs/msg/String",
        "rosgraph_msgs/msg/Clock",
        "std_msgs/msg/ColorRGBA",
        "geometry_msgs/msg/Vector3",
        "geometry_msgs/msg/Point",
        "geometry_msgs/msg/Quaternion",
        "geometry_msgs/msg/Pose",
        "geometry_msgs/msg/Transform",
        "geometry_msgs/msg/TransformStamped",
        "tf2_msgs/msg/TFMessage",
        "sensor_msgs/msg/JointState",
        "sensor_msgs/msg/CompressedImage",
        "visualization_msgs/msg/UVCoordinate",
        "visualization_msgs/msg/MeshFile",
        "visualization_msgs/msg/Marker",
        "visualization_msgs/msg/MarkerArray",
        "diagnostic_msgs/msg/KeyValue",
        "diagnostic_msgs/msg/DiagnosticStatus",
        "diagnostic_msgs/msg/DiagnosticArray",
        "rcl_interfaces/msg/Log",
    ];
    let reference = rosbags_fields(&types);
    for t in types {
        let short = t.rsplit('/').next().unwrap();
        check(&all, rust_name(short), &reference[t], &format!("{t} (rosbags Jazzy)"));
        // Our schema text for output bags lists the same fields.
        let ours = definitions::fields(definitions::definition(t).unwrap_or_else(|| panic!("no definition of {t}")));
        let ours: Vec<(String, bool, String)> = ours
            .into_iter()
            .map(|(ty, a, n)| (definitions::full_type_name(&ty, t.split('/').next().unwrap()), a, n))
            .collect();
        let theirs: Vec<(String, bool, String)> =
            reference[t].iter().map(|(ty, a, n)| (ty.clone(), *a, n.clone())).collect();
        let norm = |v: Vec<(String, bool, String)>| -> Vec<(String, bool, String)> {
            v.into_iter()
                .map(|(ty, a, n)| {
                    let base = ty.rsplit('/').next().unwrap().to_string();
                    (
                        if definitions::PRIMITIVES.contains(&base.as_str()) { base } else { ty.replace("/msg/", "/") },
                        a,
                        n,
                    )
                })
                .collect()
        };
        let ours_n: Vec<_> = norm(ours).into_iter().map(|(t, a, n)| (t.replace("byte", "uint8"), a, n)).collect();
        let theirs_n: Vec<_> = norm(theirs).into_iter().map(|(t, a, n)| (t.replace("byte", "uint8"), a, n)).collect();
        assert_eq!(ours_n, theirs_n, "{t}: the schema text in msgs::definitions differs from rosbags'");
    }
    // The type names used on the wire.
    assert_eq!(msgs::TFMessage::dds_type_name(), "tf2_msgs::msg::dds_::TFMessage_");
    assert_eq!(msgs::PairDistanceArray::dds_type_name(), "link_distance_monitor::msg::dds_::PairDistanceArray_");
}

/// RIHS01 type hashes of every type we know (this package's included, registered from the
/// `.msg` files) against `rosbags`' own implementation of REP 2011 hashing.
#[test]
fn type_hashes_match_rosbags() {
    let script = r#"
import json, sys, pathlib
from rosbags.typesys import Stores, get_typestore, get_types_from_msg
ts = get_typestore(Stores.ROS2_JAZZY)
root = pathlib.Path(sys.argv[1])
for name in ["PairDistance", "PairDistanceArray"]:
    ts.register(get_types_from_msg((root / "msg" / f"{name}.msg").read_text(), f"link_distance_monitor/msg/{name}"))
print(json.dumps({t: ts.hash_rihs01(t) for t in sys.argv[2:]}))
"#;
    let types: Vec<&str> = definitions::DEFINITIONS.iter().map(|(t, _)| *t).collect();
    let o = Command::new(python())
        .arg("-c")
        .arg(script)
        .arg(env!("CARGO_MANIFEST_DIR"))
        .args(&types)
        .output()
        .expect("run python");
    assert!(o.status.success(), "rosbags hashing failed: {}", String::from_utf8_lossy(&o.stderr));
    let theirs: BTreeMap<String, String> = serde_json::from_slice(&o.stdout).expect("json");
    for t in types {
        let ours = msgs::type_hash::rihs01(t).unwrap_or_else(|| panic!("no hash for {t}"));
        assert_eq!(Some(&ours), theirs.get(t), "{t}: RIHS01 differs from rosbags'");
    }
}
