//! The JSON of the Cyclone peer: messages to and from JSON, and comparisons of what came back.

use super::*;

/// A float for the peer: a JSON number when finite (serde_json writes the shortest exact
/// decimal), else `"nan"`, `"inf"`, `"-inf"`.
pub fn f64_to_json(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else if x.is_nan() {
        json!("nan")
    } else if x > 0.0 {
        json!("inf")
    } else {
        json!("-inf")
    }
}

/// The field `key` of `v`; panics naming it when missing (every field must be there).
pub fn field<'a>(v: &'a Value, key: &str) -> &'a Value {
    v.get(key).unwrap_or_else(|| panic!("field {key:?} missing in {v}"))
}

/// A float field as the peer writes it: a string (its exact repr, or nan / inf / -inf).
/// serde_json's own number parsing is not exact to the last bit, so numbers are refused.
pub fn json_f64(v: &Value, key: &str) -> f64 {
    let x = field(v, key);
    match x.as_str() {
        Some(s) => s.parse().unwrap_or_else(|e| panic!("field {key:?} = {s:?} is not a float: {e}")),
        None => panic!("field {key:?} is not a float string: {x}"),
    }
}

/// A `float64[]` field: a list of float strings.
pub(crate) fn json_f64_list(v: &Value, key: &str) -> Vec<f64> {
    let x = field(v, key);
    x.as_array()
        .unwrap_or_else(|| panic!("field {key:?} is not a list: {x}"))
        .iter()
        .map(|e| match e.as_str() {
            Some(s) => s.parse().unwrap_or_else(|err| panic!("field {key:?}: {s:?} is not a float: {err}")),
            None => panic!("field {key:?}: {e} is not a float string"),
        })
        .collect()
}

/// A `string[]` field.
pub(crate) fn json_str_list(v: &Value, key: &str) -> Vec<String> {
    let x = field(v, key);
    x.as_array()
        .unwrap_or_else(|| panic!("field {key:?} is not a list: {x}"))
        .iter()
        .map(|e| e.as_str().unwrap_or_else(|| panic!("field {key:?}: {e} is not a string")).to_string())
        .collect()
}

pub(crate) fn json_u64(v: &Value, key: &str) -> u64 {
    field(v, key).as_u64().unwrap_or_else(|| panic!("field {key:?} is not an unsigned integer: {v}"))
}

pub(crate) fn json_i64(v: &Value, key: &str) -> i64 {
    field(v, key).as_i64().unwrap_or_else(|| panic!("field {key:?} is not an integer: {v}"))
}

pub(crate) fn json_bool(v: &Value, key: &str) -> bool {
    field(v, key).as_bool().unwrap_or_else(|| panic!("field {key:?} is not a bool: {v}"))
}

pub(crate) fn json_str(v: &Value, key: &str) -> String {
    field(v, key).as_str().unwrap_or_else(|| panic!("field {key:?} is not a string: {v}")).to_string()
}

pub(crate) fn point_from_json(v: &Value) -> Point {
    Point { x: json_f64(v, "x"), y: json_f64(v, "y"), z: json_f64(v, "z") }
}

pub(crate) fn vector_from_json(v: &Value) -> Vector3 {
    Vector3 { x: json_f64(v, "x"), y: json_f64(v, "y"), z: json_f64(v, "z") }
}

pub fn header_from_json(v: &Value) -> Header {
    let s = field(v, "stamp");
    Header {
        stamp: Time { sec: json_i64(s, "sec") as i32, nanosec: json_u64(s, "nanosec") as u32 },
        frame_id: json_str(v, "frame_id"),
    }
}

pub(crate) fn quaternion_from_json(v: &Value) -> Quaternion {
    Quaternion { x: json_f64(v, "x"), y: json_f64(v, "y"), z: json_f64(v, "z"), w: json_f64(v, "w") }
}

/// A `TFMessage` from the peer's JSON (every field required).
pub fn tf_message_from_json(v: &Value) -> TFMessage {
    TFMessage {
        transforms: field(v, "transforms")
            .as_array()
            .expect("transforms is an array")
            .iter()
            .map(|t| {
                let tr = field(t, "transform");
                TransformStamped {
                    header: header_from_json(field(t, "header")),
                    child_frame_id: json_str(t, "child_frame_id"),
                    transform: Transform {
                        translation: vector_from_json(field(tr, "translation")),
                        rotation: quaternion_from_json(field(tr, "rotation")),
                    },
                }
            })
            .collect(),
    }
}

/// A `PairDistance` from the peer's JSON (every field required).
pub fn pair_distance_from_json(v: &Value) -> PairDistance {
    PairDistance {
        body_a: json_str(v, "body_a"),
        body_b: json_str(v, "body_b"),
        body_a_is_obstacle: json_bool(v, "body_a_is_obstacle"),
        body_b_is_obstacle: json_bool(v, "body_b_is_obstacle"),
        status: json_u64(v, "status") as u8,
        a_inside_b: json_bool(v, "a_inside_b"),
        exact: json_bool(v, "exact"),
        exit: json_str(v, "exit"),
        distance: json_f64(v, "distance"),
        signed_distance: json_f64(v, "signed_distance"),
        point_a: point_from_json(field(v, "point_a")),
        point_b: point_from_json(field(v, "point_b")),
        normal: vector_from_json(field(v, "normal")),
        approximation_error: json_f64(v, "approximation_error"),
        pose_age: json_f64(v, "pose_age"),
        polygon_distances: json_u64(v, "polygon_distances") as u32,
        projections: json_u64(v, "projections") as u32,
        swap_iterations: json_u64(v, "swap_iterations") as u32,
        descent_steps: json_u64(v, "descent_steps") as u32,
        warm_started: json_bool(v, "warm_started"),
        distance_lower_bound: json_f64(v, "distance_lower_bound"),
        jacobian_status: json_u64(v, "jacobian_status") as u8,
        jacobian: json_f64_list(v, "jacobian"),
        distance_rate: json_f64(v, "distance_rate"),
    }
}

/// A `PairDistanceArray` from the peer's JSON (every field required).
pub fn pair_distance_array_from_json(v: &Value) -> PairDistanceArray {
    PairDistanceArray {
        header: header_from_json(field(v, "header")),
        pairs: field(v, "pairs").as_array().expect("pairs is an array").iter().map(pair_distance_from_json).collect(),
        closest_index: json_i64(v, "closest_index") as i32,
        compute_time: json_f64(v, "compute_time"),
        joint_names: json_str_list(v, "joint_names"),
        joint_positions: json_f64_list(v, "joint_positions"),
        joint_velocities: json_f64_list(v, "joint_velocities"),
    }
}

pub(crate) fn point_to_json(p: &Point) -> Value {
    json!({"x": f64_to_json(p.x), "y": f64_to_json(p.y), "z": f64_to_json(p.z)})
}

pub(crate) fn vector_to_json(p: &Vector3) -> Value {
    json!({"x": f64_to_json(p.x), "y": f64_to_json(p.y), "z": f64_to_json(p.z)})
}

/// The peer's JSON of a `PairDistanceArray` (for it to publish).
pub fn pair_distance_array_to_json(m: &PairDistanceArray) -> Value {
    json!({
        "header": {"stamp": {"sec": m.header.stamp.sec, "nanosec": m.header.stamp.nanosec}, "frame_id": m.header.frame_id},
        "pairs": m.pairs.iter().map(|p| json!({
            "body_a": p.body_a, "body_b": p.body_b,
            "body_a_is_obstacle": p.body_a_is_obstacle, "body_b_is_obstacle": p.body_b_is_obstacle,
            "status": p.status, "a_inside_b": p.a_inside_b, "exact": p.exact, "exit": p.exit,
            "distance": f64_to_json(p.distance), "signed_distance": f64_to_json(p.signed_distance),
            "point_a": point_to_json(&p.point_a), "point_b": point_to_json(&p.point_b), "normal": vector_to_json(&p.normal),
            "approximation_error": f64_to_json(p.approximation_error), "pose_age": f64_to_json(p.pose_age),
            "polygon_distances": p.polygon_distances, "projections": p.projections,
            "swap_iterations": p.swap_iterations, "descent_steps": p.descent_steps,
            "warm_started": p.warm_started,
            "distance_lower_bound": f64_to_json(p.distance_lower_bound),
            "jacobian_status": p.jacobian_status,
            "jacobian": p.jacobian.iter().map(|x| f64_to_json(*x)).collect::<Vec<_>>(),
            "distance_rate": f64_to_json(p.distance_rate),
        })).collect::<Vec<_>>(),
        "closest_index": m.closest_index,
        "compute_time": f64_to_json(m.compute_time),
        "joint_names": m.joint_names,
        "joint_positions": m.joint_positions.iter().map(|x| f64_to_json(*x)).collect::<Vec<_>>(),
        "joint_velocities": m.joint_velocities.iter().map(|x| f64_to_json(*x)).collect::<Vec<_>>(),
    })
}

/// Bitwise float equality (NaN equals NaN): what a lossless decode must give.
pub fn same_f64(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// Asserts two `PairDistanceArray`s equal field by field (floats bitwise, NaN = NaN).
pub fn assert_pair_distance_arrays_equal(got: &PairDistanceArray, want: &PairDistanceArray) {
    assert_eq!(got.header, want.header, "header");
    assert_eq!(got.closest_index, want.closest_index, "closest_index");
    assert!(
        same_f64(got.compute_time, want.compute_time),
        "compute_time {} vs {}",
        got.compute_time,
        want.compute_time
    );
    assert_eq!(got.joint_names, want.joint_names, "joint_names");
    for (what, g, w) in [
        ("joint_positions", &got.joint_positions, &want.joint_positions),
        ("joint_velocities", &got.joint_velocities, &want.joint_velocities),
    ] {
        assert!(g.len() == w.len() && g.iter().zip(w).all(|(x, y)| same_f64(*x, *y)), "{what}: {g:?} vs {w:?}");
    }
    assert_eq!(got.pairs.len(), want.pairs.len(), "number of pairs");
    for (i, (g, w)) in got.pairs.iter().zip(&want.pairs).enumerate() {
        let floats = |p: &PairDistance| {
            [
                p.distance,
                p.signed_distance,
                p.point_a.x,
                p.point_a.y,
                p.point_a.z,
                p.point_b.x,
                p.point_b.y,
                p.point_b.z,
                p.normal.x,
                p.normal.y,
                p.normal.z,
                p.approximation_error,
                p.pose_age,
                p.distance_lower_bound,
            ]
        };
        for (k, (x, y)) in floats(g).iter().zip(floats(w)).enumerate() {
            assert!(same_f64(*x, y), "pair {i}: float field #{k} {x:e} vs {y:e}\ngot  {g:?}\nwant {w:?}");
        }
        assert!(
            same_f64(g.distance_rate, w.distance_rate)
                && g.jacobian.len() == w.jacobian.len()
                && g.jacobian.iter().zip(&w.jacobian).all(|(x, y)| same_f64(*x, *y)),
            "pair {i}: jacobian / distance_rate\ngot  {g:?}\nwant {w:?}"
        );
        let mut g2 = g.clone();
        let mut w2 = w.clone();
        for p in [&mut g2, &mut w2] {
            p.distance = 0.0;
            p.signed_distance = 0.0;
            p.point_a = Point::default();
            p.point_b = Point::default();
            p.normal = Vector3::default();
            p.approximation_error = 0.0;
            p.pose_age = 0.0;
            p.distance_lower_bound = 0.0;
            p.distance_rate = 0.0;
            p.jacobian.clear();
        }
        assert_eq!(g2, w2, "pair {i}: non-float fields");
    }
}

/// As [`ros_context`], with the participant's requested `SO_RCVBUF` set to `bytes` (RustDDS
/// asks for 8 MiB by default; the kernel clamps it to `net.core.rmem_max`, doubled): for the
/// experiments on samples larger than the receive buffer (tests/issue_10_dds_fragments.rs).
pub fn ros_context_with_receive_buffer(bytes: usize) -> Context {
    assert_isolated("a RustDDS participant");
    let domain: u16 = std::env::var("ROS_DOMAIN_ID").expect("ROS_DOMAIN_ID").parse().expect("ROS_DOMAIN_ID");
    let dp = DomainParticipantBuilder::new(domain)
        .with_only_networks([IpAddr::from([127, 0, 0, 1])])
        .socket_receive_buffer_size(bytes)
        .build()
        .expect("create the loopback-only DomainParticipant");
    Context::from_domain_participant(dp).expect("ros2-client context")
}
