//! `.msg` definitions of every type the node writes, for MCAP `ros2msg` schemas and for the
//! interface check. This package's own definitions are the files in `msg/` and `srv/` (read at
//! compile time); the standard ones are their Jazzy field lists (comments dropped).
//!
//! [`concatenated_definition`] builds the text rosbag2 stores as a channel's schema: the type's
//! own definition, then each type it uses (depth first, each once) after a line of 80 `=` and
//! `MSG: pkg/Type`, which is what Foxglove and `ros2 bag` parse.

/// `(type name, definition)` of every known message type. Type names are `pkg/msg/Type`.
pub const DEFINITIONS: &[(&str, &str)] = &[
    ("builtin_interfaces/msg/Time", "int32 sec\nuint32 nanosec\n"),
    ("builtin_interfaces/msg/Duration", "int32 sec\nuint32 nanosec\n"),
    ("std_msgs/msg/Header", "builtin_interfaces/Time stamp\nstring frame_id\n"),
    ("rosgraph_msgs/msg/Clock", "builtin_interfaces/Time clock\n"),
    ("std_msgs/msg/String", "string data\n"),
    ("std_msgs/msg/ColorRGBA", "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n"),
    ("geometry_msgs/msg/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"),
    ("geometry_msgs/msg/Point", "float64 x\nfloat64 y\nfloat64 z\n"),
    ("geometry_msgs/msg/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"),
    ("geometry_msgs/msg/Pose", "Point position\nQuaternion orientation\n"),
    ("geometry_msgs/msg/Transform", "Vector3 translation\nQuaternion rotation\n"),
    (
        "geometry_msgs/msg/TransformStamped",
        "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
    ),
    ("tf2_msgs/msg/TFMessage", "geometry_msgs/TransformStamped[] transforms\n"),
    (
        "sensor_msgs/msg/JointState",
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
    ),
    ("sensor_msgs/msg/CompressedImage", "std_msgs/Header header\nstring format\nuint8[] data\n"),
    ("visualization_msgs/msg/UVCoordinate", "float32 u\nfloat32 v\n"),
    ("visualization_msgs/msg/MeshFile", "string filename\nuint8[] data\n"),
    (
        "visualization_msgs/msg/Marker",
        "int32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\nint32 LINE_STRIP=4\n\
         int32 LINE_LIST=5\nint32 CUBE_LIST=6\nint32 SPHERE_LIST=7\nint32 POINTS=8\n\
         int32 TEXT_VIEW_FACING=9\nint32 MESH_RESOURCE=10\nint32 TRIANGLE_LIST=11\nint32 ARROW_STRIP=12\n\
         int32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\nint32 DELETEALL=3\n\
         std_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\n\
         geometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\n\
         builtin_interfaces/Duration lifetime\nbool frame_locked\ngeometry_msgs/Point[] points\n\
         std_msgs/ColorRGBA[] colors\nstring texture_resource\nsensor_msgs/CompressedImage texture\n\
         UVCoordinate[] uv_coordinates\nstring text\nstring mesh_resource\nMeshFile mesh_file\n\
         bool mesh_use_embedded_materials\n",
    ),
    ("visualization_msgs/msg/MarkerArray", "Marker[] markers\n"),
    ("diagnostic_msgs/msg/KeyValue", "string key\nstring value\n"),
    (
        "diagnostic_msgs/msg/DiagnosticStatus",
        "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\nstring message\n\
         string hardware_id\nKeyValue[] values\n",
    ),
    ("diagnostic_msgs/msg/DiagnosticArray", "std_msgs/Header header\nDiagnosticStatus[] status\n"),
    (
        "rcl_interfaces/msg/Log",
        "byte DEBUG=10\nbyte INFO=20\nbyte WARN=30\nbyte ERROR=40\nbyte FATAL=50\n\
         builtin_interfaces/Time stamp\nuint8 level\nstring name\nstring msg\nstring file\nstring function\nuint32 line\n",
    ),
    ("link_distance_monitor/msg/PairDistance", include_str!("../../msg/PairDistance.msg")),
    ("link_distance_monitor/msg/PairDistanceArray", include_str!("../../msg/PairDistanceArray.msg")),
];

/// Text of `srv/QueryDistances.srv` (request, `---`, response).
pub const QUERY_DISTANCES_SRV: &str = include_str!("../../srv/QueryDistances.srv");

/// Primitive field types of the `.msg` language.
pub const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
    "uint64", "string", "wstring",
];

/// Definition of `type_name` (`pkg/msg/Type` or `pkg/Type`).
pub fn definition(type_name: &str) -> Option<&'static str> {
    let full = full_type_name(type_name, "");
    DEFINITIONS.iter().find(|(n, _)| *n == full).map(|(_, d)| *d)
}

/// `pkg/msg/Type` of a field type as written in a definition of package `context_pkg`
/// (`Type`, `pkg/Type` or `pkg/msg/Type`).
pub fn full_type_name(field_type: &str, context_pkg: &str) -> String {
    let parts: Vec<&str> = field_type.split('/').collect();
    match parts.as_slice() {
        [t] => format!("{context_pkg}/msg/{t}"),
        [p, t] => format!("{p}/msg/{t}"),
        _ => field_type.to_string(),
    }
}

/// One field of a definition: `(type as written, array suffix stripped; is array; name)`.
/// Constants (`TYPE NAME=value`) and comments are skipped.
pub fn fields(definition: &str) -> Vec<(String, bool, String)> {
    let mut out = Vec::new();
    for line in definition.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() || line == "---" {
            continue;
        }
        let mut it = line.split_whitespace();
        let (Some(ty), Some(name)) = (it.next(), it.next()) else { continue };
        if name.contains('=') || it.clone().next().is_some_and(|t| t.starts_with('=')) {
            continue; // a constant
        }
        let (base, array) = match ty.find('[') {
            Some(i) => (&ty[..i], true),
            None => (ty, false),
        };
        out.push((base.to_string(), array, name.to_string()));
    }
    out
}

/// The concatenated definition of `type_name` that rosbag2 stores as an MCAP `ros2msg` schema,
/// or `None` if the type or one of its dependencies is unknown.
pub fn concatenated_definition(type_name: &str) -> Option<String> {
    let main = full_type_name(type_name, "");
    let mut text = definition(&main)?.to_string();
    let mut seen = vec![main.clone()];
    let mut stack = vec![main];
    let mut order = Vec::new();
    // Depth first, in field order: each dependency once.
    fn visit(ty: &str, seen: &mut Vec<String>, order: &mut Vec<String>) -> Option<()> {
        let pkg = ty.split('/').next().unwrap_or("");
        for (field_ty, _, _) in fields(definition(ty)?) {
            if PRIMITIVES.contains(&field_ty.as_str()) {
                continue;
            }
            let dep = full_type_name(&field_ty, pkg);
            if !seen.contains(&dep) {
                seen.push(dep.clone());
                order.push(dep.clone());
                visit(&dep, seen, order)?;
            }
        }
        Some(())
    }
    visit(&stack.pop()?, &mut seen, &mut order)?;
    for dep in order {
        let short = dep.replacen("/msg/", "/", 1);
        text.push_str(&format!("{}\nMSG: {short}\n", "=".repeat(80)));
        text.push_str(definition(&dep)?);
        if !text.ends_with('\n') {
            text.push('\n');
        }
    }
    Some(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tf_message_definition_lists_each_dependency_once() {
        let d = concatenated_definition("tf2_msgs/msg/TFMessage").unwrap();
        for dep in [
            "geometry_msgs/TransformStamped",
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "geometry_msgs/Transform",
            "geometry_msgs/Vector3",
            "geometry_msgs/Quaternion",
        ] {
            assert_eq!(d.matches(&format!("MSG: {dep}\n")).count(), 1, "{dep} in\n{d}");
        }
    }

    #[test]
    fn every_known_type_resolves() {
        for (name, _) in DEFINITIONS {
            assert!(concatenated_definition(name).is_some(), "{name}");
        }
        assert!(concatenated_definition("nope/msg/Nope").is_none());
    }
}
