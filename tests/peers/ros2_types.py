"""ROS 2 (Jazzy) message types as Cyclone DDS IdlStructs, for the interop peer (cyclone_peer.py).

CDR is positional: every struct lists its fields in exactly the order and width of its `.msg`
file (see msg/PairDistance.msg, msg/PairDistanceArray.msg here and the standard Jazzy
definitions). The DDS type name of every type, nested ones included, is the one rmw gives it:
`pkg::msg::dds_::Type_`. Samples are written in the default XCDR1 representation, which is what
ROS 2 DDS implementations (and RustDDS) exchange.

Also here: JSON conversion (sample -> dict with every field; dict -> sample) and the
"garbage" type used to put bytes of our choice on a topic under a real type name.
"""

import dataclasses
import math
from dataclasses import dataclass

import cyclonedds.idl.types as types
from cyclonedds.idl import IdlStruct


# ---- builtin_interfaces / std_msgs / geometry_msgs / tf2_msgs ----

@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: types.int32
    nanosec: types.uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: types.float64
    y: types.float64
    z: types.float64


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: types.float64
    y: types.float64
    z: types.float64


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: types.float64
    y: types.float64
    z: types.float64
    w: types.float64


@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3
    rotation: Quaternion


@dataclass
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header
    child_frame_id: str
    transform: Transform


@dataclass
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: types.sequence[TransformStamped]


# ---- link_distance_monitor (msg/PairDistance.msg, msg/PairDistanceArray.msg) ----

@dataclass
class PairDistance(IdlStruct, typename="link_distance_monitor::msg::dds_::PairDistance_"):
    body_a: str
    body_b: str
    body_a_is_obstacle: bool
    body_b_is_obstacle: bool
    status: types.uint8
    a_inside_b: bool
    exact: bool
    exit: str
    distance: types.float64
    signed_distance: types.float64
    point_a: Point
    point_b: Point
    normal: Vector3
    approximation_error: types.float64
    pose_age: types.float64
    polygon_distances: types.uint32
    projections: types.uint32
    swap_iterations: types.uint32
    descent_steps: types.uint32
    warm_started: bool
    distance_lower_bound: types.float64
    jacobian_status: types.uint8
    jacobian: types.sequence[types.float64]
    distance_rate: types.float64


@dataclass
class PairDistanceArray(IdlStruct, typename="link_distance_monitor::msg::dds_::PairDistanceArray_"):
    header: Header
    pairs: types.sequence[PairDistance]
    closest_index: types.int32
    compute_time: types.float64
    joint_names: types.sequence[str]
    joint_positions: types.sequence[types.float64]
    joint_velocities: types.sequence[types.float64]


# ---- garbage under a real type name ----

GARBAGE_LEN = 64


@dataclass
class GarbageTFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    """Not a TFMessage: 64 raw bytes (a fixed array has no length prefix, so the CDR payload after
    the 4-byte encapsulation header is exactly these bytes). Published under TFMessage's type name
    to test how a subscriber copes with a payload that does not decode."""
    raw: types.array[types.uint8, GARBAGE_LEN]


# ---- JSON ----

def float_to_json(x):
    """A float as a string: its repr (the shortest decimal that reads back as the same double;
    "nan", "inf", "-inf" for the others). Strings, not JSON numbers, because JSON has no NaN and
    because not every JSON reader rounds decimal numbers exactly (serde_json by default is off by
    an ulp on some), while every language's string-to-double conversion is exact."""
    return repr(float(x))


def float_from_json(v):
    """A float given as a JSON number or as a string ("0.1", "nan", "inf", "-inf")."""
    return float(v)


def to_json(obj):
    """Every field of a sample, recursively, in declaration order."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_json(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_json(v) for v in obj]
    if isinstance(obj, bool) or isinstance(obj, int) or isinstance(obj, str):
        return obj
    if isinstance(obj, float):
        return float_to_json(obj)
    raise TypeError(f"cannot convert {type(obj).__name__} to JSON")


def time_from_json(d):
    return Time(sec=int(d["sec"]), nanosec=int(d["nanosec"]))


def header_from_json(d):
    return Header(stamp=time_from_json(d["stamp"]), frame_id=d["frame_id"])


def point_from_json(d):
    return Point(x=float_from_json(d["x"]), y=float_from_json(d["y"]), z=float_from_json(d["z"]))


def vector3_from_json(d):
    return Vector3(x=float_from_json(d["x"]), y=float_from_json(d["y"]), z=float_from_json(d["z"]))


def transform_stamped_from_json(d):
    """The message layout ({"header": ..., "child_frame_id": ..., "transform": ...})."""
    t = d["transform"]
    return TransformStamped(
        header=header_from_json(d["header"]),
        child_frame_id=d["child_frame_id"],
        transform=Transform(
            translation=vector3_from_json(t["translation"]),
            rotation=Quaternion(**{k: float_from_json(t["rotation"][k]) for k in ("x", "y", "z", "w")}),
        ),
    )


def tf_message_from_json(d):
    return TFMessage(transforms=[transform_stamped_from_json(t) for t in d["transforms"]])


def pair_distance_from_json(d):
    return PairDistance(
        body_a=d["body_a"],
        body_b=d["body_b"],
        body_a_is_obstacle=bool(d["body_a_is_obstacle"]),
        body_b_is_obstacle=bool(d["body_b_is_obstacle"]),
        status=int(d["status"]),
        a_inside_b=bool(d["a_inside_b"]),
        exact=bool(d["exact"]),
        exit=d["exit"],
        distance=float_from_json(d["distance"]),
        signed_distance=float_from_json(d["signed_distance"]),
        point_a=point_from_json(d["point_a"]),
        point_b=point_from_json(d["point_b"]),
        normal=vector3_from_json(d["normal"]),
        approximation_error=float_from_json(d["approximation_error"]),
        pose_age=float_from_json(d["pose_age"]),
        polygon_distances=int(d["polygon_distances"]),
        projections=int(d["projections"]),
        swap_iterations=int(d["swap_iterations"]),
        descent_steps=int(d["descent_steps"]),
        warm_started=bool(d["warm_started"]),
        distance_lower_bound=float_from_json(d["distance_lower_bound"]),
        jacobian_status=int(d["jacobian_status"]),
        jacobian=[float_from_json(x) for x in d["jacobian"]],
        distance_rate=float_from_json(d["distance_rate"]),
    )


def pair_distance_array_from_json(d):
    return PairDistanceArray(
        header=header_from_json(d["header"]),
        pairs=[pair_distance_from_json(p) for p in d["pairs"]],
        closest_index=int(d["closest_index"]),
        compute_time=float_from_json(d["compute_time"]),
        joint_names=list(d["joint_names"]),
        joint_positions=[float_from_json(x) for x in d["joint_positions"]],
        joint_velocities=[float_from_json(x) for x in d["joint_velocities"]],
    )


def garbage_from_hex(hex_bytes):
    raw = bytes.fromhex(hex_bytes)
    if len(raw) > GARBAGE_LEN:
        raise ValueError(f"garbage payload of {len(raw)} bytes; at most {GARBAGE_LEN}")
    raw = raw + bytes(GARBAGE_LEN - len(raw))
    return GarbageTFMessage(raw=list(raw))
