#!/usr/bin/env python3
"""Fixture pose bags for link_distance_monitor, written by tools independent of the project.

WHAT IT MAKES
    bags/demo_arm.mcap                 the bundled demo bag (single MCAP file, zstd chunks):
                                       demo arm, 16 s at 100 Hz
    tests/fixtures/bags/<robot>_<format>/
                                       the same kind of bag in every storage format:
        demo_mcap/                     MCAP, uncompressed chunks     (demo arm, 25 Hz)
        demo_mcap_zstd/                MCAP, zstd chunks             (demo arm, 25 Hz)
        demo_sqlite3/                  sqlite3                       (demo arm, 10 Hz)
        demo_sqlite3_zstd_file/        sqlite3, file compression     (demo arm, 25 Hz)
        demo_sqlite3_humble/           sqlite3 in the Humble layout (no schema/metadata
                                       tables, metadata.yaml version 5, QoS as a string)
        panda_mcap/, panda_mcap_zstd/, panda_sqlite3/, panda_sqlite3_zstd_message/
                                       Franka Panda (example-robot-data), 5 s at 50 Hz
    tests/fixtures/bags/panda_pairs.yaml   pairs config of the Panda (no urdf: the caller
                                       passes the URDF and the example-robot-data share/ folder)
    bad-input fixtures (demo arm, MCAP zstd, 2 s at 20 Hz), named after what they reproduce:
        truncated_tail.mcap (+ .json)  an uncompressed-chunk MCAP cut in the middle of its
                                       chunk; the .json lists the messages complete before the
                                       cut, found by walking the MCAP records here
        out_of_order_stamps/           the clock jumps back 0.3 s at tick 20
        missing_tf_topic/              only /joint_states
        unknown_type/                  /tf recorded with type my_robot_msgs/msg/LinkPoses
        frame_never_appears/           the transform forearm -> wrist is never published
        future_stamped_link/           (issue 10, item 1) at tick 10 the transform forearm -> wrist
                                       is stamped 0.49 s ahead of the bag's clock; every
                                       transform after it is correct
        zero_stamps/                   (issue 10, item 3) every 10th tick's /tf and /joint_states
                                       header stamped 0, and tick 15's stamped -1 s
    Each bag folder holds fixture.json: what it is, the robot, the rate, expected facts.
    Each pose bag folder (demo_*, panda_*) also holds expected_poses.json: for a subsample of
    ticks (every 5th tick, plus every tick of a dwell at a close approach) the bag time and the
    pose of EVERY link in the root link frame straight from Pinocchio's data.oMf (xyz +
    quaternion xyzw), and the close approaches the trajectory was designed for, so a test can
    check distances without the project's TF buffer or kinematics.

WITH WHAT
    rosbags (writer, CDR serialisation, typestore ROS2_JAZZY) and Pinocchio (PyPI `pin`, forward
    kinematics). Nothing of the project's Rust code is used, so the bags test the project
    instead of echoing it.

    Published as robot_state_publisher does: /tf_static once at the start, latched (offered QoS
    reliable, transient_local, keep last 1), one TransformStamped per FIXED joint (parent link ->
    child link = joint origin); /tf at a fixed rate, one TFMessage per tick with one
    TransformStamped per MOVABLE joint (mimic joints included), parent link -> child link =
    origin * motion(q); /joint_states (sensor_msgs/msg/JointState, the independent joints) at the
    same ticks. Header stamps = bag (log) time; header.frame_id = parent link; child_frame_id =
    child link. Every transform is the relative placement of the child link frame in the parent
    link frame from Pinocchio's data.oMf, and is asserted (< 1e-12) to equal origin * motion(q)
    computed here from the URDF XML, and the transforms composed from the root to equal oMf.

HOW TO REGENERATE
    bash scripts/setup-python.sh                         # once: .venv with rosbags, pin, ...
    .venv/bin/python scripts/make_fixture_bags.py        # rewrites every file listed above
    .venv/bin/python scripts/make_fixture_bags.py --only future_stamped_link zero_stamps
                                                         # rewrites only the named bad-input bags
Output is deterministic except for the writer's library string; the fixtures are committed.
"""
from __future__ import annotations

import json
import math
import shutil
import sqlite3
import struct
import sys
import sysconfig
import tempfile
import xml.etree.ElementTree as ET
import zlib
from pathlib import Path

import numpy as np
import pinocchio as pin
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.rosbag2.metadata import dump_qos_v8
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

REPO = Path(__file__).resolve().parent.parent
OUT = REPO / "tests" / "fixtures" / "bags"
DEMO_URDF = REPO / "robots" / "demo" / "demo_arm.urdf"
ERD = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data"
PANDA_URDF = ERD / "robots" / "panda_description" / "urdf" / "panda.urdf"

T0_NS = 1_700_000_000 * 10**9  # bag start: 2023-11-14T22:13:20Z
TS = get_typestore(Stores.ROS2_JAZZY)
INF = QosTime(9223372036, 854775807)
LATCHED = Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL, INF, INF,
              QosLiveliness.AUTOMATIC, INF, False)
VOLATILE = Qos(QosHistory.KEEP_LAST, 100, QosReliability.RELIABLE, QosDurability.VOLATILE, INF, INF,
               QosLiveliness.AUTOMATIC, INF, False)

Header = TS.types["std_msgs/msg/Header"]
Time = TS.types["builtin_interfaces/msg/Time"]
TransformStamped = TS.types["geometry_msgs/msg/TransformStamped"]
Transform = TS.types["geometry_msgs/msg/Transform"]
Vector3 = TS.types["geometry_msgs/msg/Vector3"]
Quaternion = TS.types["geometry_msgs/msg/Quaternion"]
TFMessage = TS.types["tf2_msgs/msg/TFMessage"]
JointState = TS.types["sensor_msgs/msg/JointState"]

# A made-up type for the unknown_type fixture (registered in a private typestore).
LINK_POSES_MSG = "string[] links\nfloat64[] xyz\n"
LINK_POSES = "my_robot_msgs/msg/LinkPoses"


# ---------------------------------------------------------------- robot and kinematics
class Joint:
    def __init__(self, el: ET.Element):
        self.name = el.get("name")
        self.type = el.get("type")
        self.parent = el.find("parent").get("link")
        self.child = el.find("child").get("link")
        o = el.find("origin")
        xyz = [float(v) for v in (o.get("xyz", "0 0 0").split() if o is not None else "0 0 0".split())]
        rpy = [float(v) for v in (o.get("rpy", "0 0 0").split() if o is not None else "0 0 0".split())]
        self.origin = pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz))
        a = el.find("axis")
        axis = np.array([float(v) for v in a.get("xyz").split()]) if a is not None else np.array([1.0, 0, 0])
        self.axis = axis / np.linalg.norm(axis)
        lim = el.find("limit")
        self.limits = (float(lim.get("lower", 0)), float(lim.get("upper", 0))) if lim is not None else None
        m = el.find("mimic")
        self.mimic = (m.get("joint"), float(m.get("multiplier", 1)), float(m.get("offset", 0))) if m is not None else None

    def motion(self, value: float) -> pin.SE3:
        if self.type in ("revolute", "continuous"):
            return pin.SE3(pin.exp3(self.axis * value), np.zeros(3))
        if self.type == "prismatic":
            return pin.SE3(np.eye(3), self.axis * value)
        return pin.SE3.Identity()


class Robot:
    def __init__(self, urdf: Path):
        root = ET.parse(urdf).getroot()
        self.name = root.get("name")
        self.joints = [Joint(e) for e in root.findall("joint")]
        children = {j.child for j in self.joints}
        roots = [l.get("name") for l in root.findall("link") if l.get("name") not in children]
        assert len(roots) == 1, roots
        self.root = roots[0]
        self.fixed = [j for j in self.joints if j.type == "fixed"]
        self.movable = [j for j in self.joints if j.type != "fixed"]
        self.independent = [j for j in self.movable if j.mimic is None]
        self.model = pin.buildModelFromUrdf(str(urdf), mimic=True)
        self.data = self.model.createData()
        self.frame = {l.get("name"): self.model.getFrameId(l.get("name"), pin.FrameType.BODY)
                      for l in root.findall("link")}

    def check_limits(self, q: dict[str, float]):
        for j in self.independent:
            if j.limits and j.type != "continuous":
                lo, hi = j.limits
                assert lo - 1e-12 <= q[j.name] <= hi + 1e-12, f"{j.name}={q[j.name]} outside [{lo}, {hi}]"

    def all_values(self, q: dict[str, float]) -> dict[str, float]:
        values = dict(q)
        for j in self.movable:
            if j.mimic:
                src, mult, off = j.mimic
                values[j.name] = mult * q[src] + off
        return values

    def transforms(self, q: dict[str, float]) -> dict[str, pin.SE3]:
        """Parent -> child placement of every joint's child link, checked three ways."""
        self.check_limits(q)
        vec = pin.neutral(self.model)
        for jid in range(1, self.model.njoints):
            jm = self.model.joints[jid]
            if jm.nq == 0:
                continue  # mimic: Pinocchio computes it
            v = q[self.model.names[jid]]
            if jm.nq == 1:
                vec[jm.idx_q] = v
            else:  # continuous: (cos, sin)
                vec[jm.idx_q], vec[jm.idx_q + 1] = math.cos(v), math.sin(v)
        pin.forwardKinematics(self.model, self.data, vec)
        pin.updateFramePlacements(self.model, self.data)
        oMf = {name: self.data.oMf[fid] for name, fid in self.frame.items()}
        values = self.all_values(q)
        out = {}
        for j in self.joints:
            rel = oMf[j.parent].actInv(oMf[j.child])
            ours = j.origin * j.motion(values.get(j.name, 0.0))
            err = np.abs(rel.homogeneous - ours.homogeneous).max()
            assert err < 1e-12, f"{j.name}: Pinocchio relative placement differs from URDF origin*motion by {err}"
            out[j.name] = rel
        # Compose from the root (the root link frame is Pinocchio's universe) and compare.
        world = {self.root: pin.SE3.Identity()}
        pending = list(self.joints)
        while pending:
            j = next(j for j in pending if j.parent in world)
            pending.remove(j)
            world[j.child] = world[j.parent] * out[j.name]
        for link, pose in world.items():
            err = np.abs(pose.homogeneous - oMf[link].homogeneous).max()
            assert err < 1e-12, f"{link}: composed transforms differ from oMf by {err}"
        return out


def transform_msg(se3: pin.SE3, parent: str, child: str, t_ns: int):
    quat = pin.Quaternion(se3.rotation)
    quat.normalize()
    c = [quat.x, quat.y, quat.z, quat.w]
    if c[3] < 0:
        c = [-v for v in c]
    t = se3.translation
    return TransformStamped(
        header=Header(stamp=Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9), frame_id=parent),
        child_frame_id=child,
        transform=Transform(translation=Vector3(x=float(t[0]), y=float(t[1]), z=float(t[2])),
                            rotation=Quaternion(x=float(c[0]), y=float(c[1]), z=float(c[2]), w=float(c[3]))),
    )


def dwell_windows(keyframes) -> list[tuple[float, float]]:
    """(t_from, t_to) of every pair of consecutive keyframes with the same configuration: the
    robot holds still there, at the close approaches the trajectory was designed for."""
    return [(ta, tb) for (ta, qa), (tb, qb) in zip(keyframes, keyframes[1:])
            if tb > ta and all(qa[k] == qb[k] for k in qa)]


def expected_poses(robot: Robot, keyframes, duration: float, rate: float, close_approaches, every: int = 5):
    """Link poses at a subsample of the ticks of bag_messages (same tick times, same q): every
    `every`-th tick plus every tick inside a dwell window. Pose = Pinocchio's oMf of the link's
    BODY frame, i.e. the link in the root link frame (Pinocchio's universe is the root link)."""
    windows = [w for w in dwell_windows(keyframes) if w[0] <= duration]
    links = sorted(robot.frame)
    samples = []
    for i, t_ns in ticks(duration, rate):
        t = i / rate
        in_dwell = any(a - 1e-9 <= t <= b + 1e-9 for a, b in windows)
        if i % every and not in_dwell:
            continue
        robot.transforms(smooth(keyframes, t))  # fills robot.data.oMf (and checks it)
        poses = []
        for name in links:
            m = robot.data.oMf[robot.frame[name]]
            quat = pin.Quaternion(m.rotation)
            quat.normalize()
            poses.append([float(v) for v in m.translation] + [float(quat.x), float(quat.y), float(quat.z), float(quat.w)])
        samples.append(dict(tick=i, log_time_ns=t_ns, dwell=in_dwell, poses=poses))
    return dict(
        robot=robot.name, root_link=robot.root, rate_hz=rate, every_nth_tick=every,
        frame="root link (" + robot.root + ") = Pinocchio universe; pose = data.oMf[link BODY frame]",
        pose_layout=["x", "y", "z", "qx", "qy", "qz", "qw"], links=links,
        dwell_windows_s=[list(w) for w in windows],
        close_approaches=[dict(bodies=list(b), about_m=d, within_m=tol, when_s=list(w))
                          for b, d, tol, w in close_approaches],
        note="the bag's tick i has log time start_ns + round(i * 1e9 / rate_hz); the poses are computed "
             "from the same joint values as the bag's /tf and /joint_states at that tick",
        samples=samples,
    )


def write_expected_poses(folder: Path, data) -> None:
    text = json.dumps(data, separators=(",", ":")) + "\n"
    assert len(text) < 300_000, f"{folder.name}/expected_poses.json would be {len(text)} bytes"
    (folder / "expected_poses.json").write_text(text)


# ---------------------------------------------------------------- trajectories
def smooth(keyframes: list[tuple[float, dict[str, float]]], t: float) -> dict[str, float]:
    """Piecewise quintic smoothstep between keyframes: C2, zero velocity and acceleration at
    every keyframe, monotone on each segment (so it stays inside the keyframes' range)."""
    if t <= keyframes[0][0]:
        return dict(keyframes[0][1])
    for (ta, qa), (tb, qb) in zip(keyframes, keyframes[1:]):
        if t <= tb:
            s = (t - ta) / (tb - ta) if tb > ta else 1.0
            w = s * s * s * (10 - 15 * s + 6 * s * s)
            return {k: qa[k] + (qb[k] - qa[k]) * w for k in qa}
    return dict(keyframes[-1][1])


def demo_keyframes() -> list[tuple[float, dict[str, float]]]:
    """16 s: sweep, finger tips down to the table top (~1 mm), a finger to the ball (~1 mm),
    fold so the left finger comes within a few mm of the base, sweep back past the post.
    Configurations found with the design aid described in docs/bags.md."""
    def k(t, j1, j2, j3, j4, j5):
        return (t, {"j1": j1, "j2": j2, "j3": j3, "j4": j4, "j5": j5})
    hover = (0.3, TABLE_HOVER_J2, math.pi - TABLE_HOVER_J2, 0.0, 0.01)
    table = (0.3, TABLE_J2, math.pi - TABLE_J2, 0.0, 0.01)
    ball = (BALL_J1, BALL_J2, BALL_J3, 0.0, 0.03)
    base = (0.0, BASE_J2, BASE_J3, BASE_J4, 0.03)
    return [
        k(0.0, 0.0, 0.0, 0.0, 0.0, 0.02),            # home
        k(2.0, -0.8, 0.6, 0.9, 0.5, 0.03),           # sweep out
        k(3.4, *hover),                              # fingers pointing down over the table
        k(4.2, *table),                              # straight down: finger tips ~1 mm above the top
        k(4.7, *table),                              # dwell
        k(5.5, *hover),                              # and up again
        k(6.3, 0.1, 0.2, 1.0, 0.0, 0.02),            # up and away from the ball
        k(7.2, BALL_J1, BALL_J2, 1.2, 0.0, 0.03),    # facing the ball
        k(8.2, *ball),                               # the fingers ~1 mm from the ball
        k(8.7, *ball),
        k(9.6, BALL_J1, BALL_J2, 1.5, 0.0, 0.03),    # back off
        k(11.0, 0.0, BASE_J2, 2.2, BASE_J4, 0.03),   # start folding, fingers turned toward the base
        k(12.2, *base),                              # left finger ~3 mm from base_link
        k(12.7, *base),
        k(14.0, -1.2, 0.4, 0.8, 1.0, 0.015),         # sweep back on the post's side
        k(16.0, 0.0, 0.0, 0.0, 0.0, 0.02),           # home
    ]


# Touch configurations, found with the design aid (docs/bags.md): bisection on one joint of
# the project's hull distances until the pair is at the target clearance.
TABLE_HOVER_J2 = 0.75          # j3 = pi - j2 keeps the fingers pointing straight down
TABLE_J2 = 0.9241686           # table | finger_left/right: 1.0 mm
BALL_J1, BALL_J2, BALL_J3 = 0.62, 0.1, 2.0616758      # ball | finger_left: 1.0 mm
BASE_J2, BASE_J3, BASE_J4 = 0.75, 2.563738325, -math.pi / 2  # finger_left | base_link: 3.0 mm
# The close approaches above as (bodies, clearance designed for, how close the project's hull
# distance must come to it, dwell window in s) -- written to expected_poses.json for the tests.
DEMO_CLOSE = [
    (("finger_left", "table"), 0.0010, 0.0002, (4.2, 4.7)),
    (("finger_right", "table"), 0.0010, 0.0002, (4.2, 4.7)),
    (("finger_left", "ball"), 0.0010, 0.0002, (8.2, 8.7)),
    (("finger_right", "ball"), 0.0011, 0.0002, (8.2, 8.7)),
    (("finger_left", "base_link"), 0.0030, 0.0002, (12.2, 12.7)),
]


def panda_keyframes() -> list[tuple[float, dict[str, float]]]:
    """5 s: from the ready pose the hand dips to the table top (~1 mm), then folds back so the
    hand comes within a few cm of link0/link1 (self-contact range), and returns."""
    names = [f"panda_joint{i}" for i in range(1, 8)] + ["panda_finger_joint1"]

    def k(t, *q):
        return (t, dict(zip(names, q)))
    ready = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.02)
    return [
        k(0.0, *ready),
        k(1.5, *PANDA_TABLE),
        k(1.9, *PANDA_TABLE),
        k(3.4, *PANDA_FOLD),
        k(3.8, *PANDA_FOLD),
        k(5.0, *ready),
    ]


# Tuned with the design aid: table | right finger 1.0 mm (joint2 bisected); the fold brings the
# hand within ~1.5 mm of link1 and link2.
PANDA_TABLE = (0.0, 0.324316, 0.0, -2.0, 0.0, 2.5, 0.785, 0.03)
PANDA_FOLD = (0.0, -1.2, 0.0, -3.0, 0.0, 1.0, 0.785, 0.01)
PANDA_CLOSE = [
    (("panda_rightfinger", "table"), 0.0010, 0.0002, (1.5, 1.9)),
    (("panda_hand", "panda_link1"), 0.0015, 0.0005, (3.4, 3.8)),
    (("panda_hand", "panda_link2"), 0.0015, 0.0005, (3.4, 3.8)),
]


# ---------------------------------------------------------------- writing
def ticks(duration: float, rate: float):
    n = int(round(duration * rate))
    return [(i, T0_NS + int(round(i * 1e9 / rate))) for i in range(n + 1)]


def bag_messages(robot: Robot, keyframes, duration: float, rate: float, *, omit_joint=None,
                 time_jump=None, topics=("/tf_static", "/tf", "/joint_states"), tf_type=None,
                 future_stamp=None, header_stamps=None):
    """(topic, t_ns, msgtype, message) in write order.

    future_stamp=(tick, joint, lead_ns): that tick's transform of that joint is stamped lead_ns
    ahead of the log time (its value stays the tick's true one). header_stamps={tick: ns}: the
    header stamp of that tick's /tf transforms and /joint_states message (log time unchanged)."""
    out = []
    q0 = smooth(keyframes, 0.0)
    static = robot.transforms(q0)
    if "/tf_static" in topics:
        msg = TFMessage(transforms=[transform_msg(static[j.name], j.parent, j.child, T0_NS) for j in robot.fixed])
        out.append(("/tf_static", T0_NS, "tf2_msgs/msg/TFMessage", msg))
    for i, t_ns in ticks(duration, rate):
        if time_jump and i >= time_jump[0]:
            t_ns -= time_jump[1]
        q = smooth(keyframes, (i / rate))
        tf = robot.transforms(q)
        stamp_ns = (header_stamps or {}).get(i, t_ns)
        stamp = Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
        if "/tf" in topics:
            if tf_type == LINK_POSES:
                links, xyz = [], []
                for j in robot.movable:
                    links.append(j.child)
                    xyz.extend(float(v) for v in tf[j.name].translation)
                msg = LINK_POSES_CLASS(links=links, xyz=np.array(xyz, dtype=np.float64))
                out.append(("/tf", t_ns, LINK_POSES, msg))
            else:
                def stamp_of(j):
                    if future_stamp and (i, j.name) == future_stamp[:2]:
                        return t_ns + future_stamp[2]
                    return stamp_ns
                msg = TFMessage(transforms=[transform_msg(tf[j.name], j.parent, j.child, stamp_of(j))
                                            for j in robot.movable if j.name != omit_joint])
                out.append(("/tf", t_ns, "tf2_msgs/msg/TFMessage", msg))
        if "/joint_states" in topics:
            js = JointState(header=Header(stamp=stamp, frame_id=""), name=[j.name for j in robot.independent],
                            position=np.array([q[j.name] for j in robot.independent], dtype=np.float64),
                            velocity=np.array([], dtype=np.float64), effort=np.array([], dtype=np.float64))
            out.append(("/joint_states", t_ns, "sensor_msgs/msg/JointState", js))
    return out


QOS = {"/tf_static": [LATCHED], "/tf": [VOLATILE], "/joint_states": [VOLATILE]}
LINK_POSES_STORE = get_typestore(Stores.ROS2_JAZZY)
LINK_POSES_STORE.register(get_types_from_msg(LINK_POSES_MSG, LINK_POSES))
LINK_POSES_CLASS = LINK_POSES_STORE.types[LINK_POSES]


def write_rosbags(folder: Path, messages, storage: StoragePlugin, compression: CompressionMode | None):
    if folder.exists():
        shutil.rmtree(folder)
    writer = Writer(folder, version=9, storage_plugin=storage)
    if compression is not None:
        writer.set_compression(compression, CompressionFormat.ZSTD)
    conns = {}
    with writer:
        for topic, t_ns, msgtype, msg in messages:
            store = LINK_POSES_STORE if msgtype == LINK_POSES else TS
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=store,
                                                     offered_qos_profiles=QOS[topic])
            writer.write(conns[topic], t_ns, store.serialize_cdr(msg, msgtype))


def write_humble_sqlite(folder: Path, messages):
    """The Humble layout, written with the standard library (not rosbags): tables topics and
    messages only, metadata.yaml version 5 with offered_qos_profiles as a YAML string."""
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    db = folder / f"{folder.name}_0.db3"
    con = sqlite3.connect(db)
    con.executescript("""
        CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                            serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);
        CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,
                              timestamp INTEGER NOT NULL, data BLOB NOT NULL);
        CREATE INDEX timestamp_idx ON messages (timestamp ASC);
    """)
    ids, counts, qos_text = {}, {}, {}
    for topic, t_ns, msgtype, msg in messages:
        if topic not in ids:
            ids[topic] = len(ids) + 1
            counts[(topic, msgtype)] = 0
            qos_text[topic] = dump_qos_v8(QOS[topic])
            con.execute("INSERT INTO topics VALUES(?, ?, ?, 'cdr', ?)", (ids[topic], topic, msgtype, qos_text[topic]))
        con.execute("INSERT INTO messages(topic_id, timestamp, data) VALUES(?, ?, ?)",
                    (ids[topic], t_ns, bytes(TS.serialize_cdr(msg, msgtype))))
        counts[(topic, msgtype)] += 1
    con.commit()
    con.close()
    times = [m[1] for m in messages]
    start, duration = min(times), max(times) - min(times)
    from ruamel.yaml import YAML
    info = {"rosbag2_bagfile_information": {
        "version": 5, "storage_identifier": "sqlite3", "relative_file_paths": [db.name],
        "duration": {"nanoseconds": duration}, "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": len(messages),
        "topics_with_message_count": [
            {"topic_metadata": {"name": t, "type": ty, "serialization_format": "cdr",
                                "offered_qos_profiles": qos_text[t]}, "message_count": n}
            for (t, ty), n in counts.items()],
        "compression_format": "", "compression_mode": "",
        "files": [{"path": db.name, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration}, "message_count": len(messages)}],
    }}
    yaml = YAML(typ="safe")
    yaml.default_flow_style = False
    with open(folder / "metadata.yaml", "w") as f:
        yaml.dump(info, f)


def write_fixture_json(folder: Path, **facts):
    (folder / "fixture.json").write_text(json.dumps(facts, indent=2, sort_keys=True) + "\n")


def mcap_message_spans(data: bytes):
    """Walks an MCAP with UNCOMPRESSED chunks record by record (independently of any MCAP
    library): returns [(start, end, log_time, channel_id, crc32_of_data)] of every message record,
    offsets in the file, and the (start, end) of every chunk record."""
    assert data[:8] == b"\x89MCAP0\r\n"
    pos, msgs, chunks = 8, [], []
    while pos + 9 <= len(data):
        op, length = data[pos], struct.unpack_from("<Q", data, pos + 1)[0]
        body = pos + 9
        if op == 0x06:  # chunk
            chunks.append((pos, body + length))
            _start, _end, usize, _crc = struct.unpack_from("<QQQI", data, body)
            clen = struct.unpack_from("<I", data, body + 28)[0]
            comp = data[body + 32: body + 32 + clen].decode()
            assert comp == "", "truncated_tail source must have uncompressed chunks"
            rec_len = struct.unpack_from("<Q", data, body + 32 + clen)[0]
            inner = body + 32 + clen + 8
            p = inner
            while p < inner + rec_len:
                iop, ilen = data[p], struct.unpack_from("<Q", data, p + 1)[0]
                if iop == 0x05:  # message
                    ch, _seq, log_time, _pub = struct.unpack_from("<HIQQ", data, p + 9)
                    payload = data[p + 9 + 22: p + 9 + ilen]
                    msgs.append((p, p + 9 + ilen, log_time, ch, zlib.crc32(payload)))
                p += 9 + ilen
        if op == 0x02:  # footer
            break
        pos = body + length
    return msgs, chunks


# ---------------------------------------------------------------- panda config
PANDA_PAIRS = """\
# Monitored pairs of the Franka Panda (example-robot-data panda_description/urdf/panda.urdf),
# for the fixture bags tests/fixtures/bags/panda_*/ made by scripts/make_fixture_bags.py.
# No `urdf` and no package path here: the caller passes the URDF and, as an extra package path,
# the `share` folder that holds example-robot-data (the URDF says package://example-robot-data/..).
# Written by scripts/make_fixture_bags.py; edit it there.
use_ros_env: false
tolerance: 0.001
pairs:
  - [panda_hand, panda_link0]
  - [panda_hand, panda_link1]
  - [panda_hand, panda_link2]
  - [panda_leftfinger, panda_link0]
  - [panda_rightfinger, panda_link0]
  - [panda_link7, panda_link1]
  - [panda_link6, panda_link1]
obstacles:
  - name: table
    frame: world
    origin: {xyz: [0.5, 0.0, TABLE_Z], rpy: [0, 0, 0]}
    geometry: {box: {size: [0.6, 0.8, 0.04]}}
    against: [panda_link5, panda_link6, panda_link7, panda_hand, panda_leftfinger, panda_rightfinger]
"""
PANDA_TABLE_TOP = 0.20  # z of the table top (the box is 0.04 thick, centred 0.02 below)


# ---------------------------------------------------------------- main
def write_issue10_bags(demo: Robot, dk, rate: float, duration: float, facts, only) -> list[Path]:
    """The bad-input bags of issue 10 (pose input the replay must not take silently)."""
    zstd = (StoragePlugin.MCAP, CompressionMode.STORAGE)
    made = []
    future = (10, "j4", 490_000_000)
    undated = {i: 0 for i in range(0, int(duration * rate) + 1, 10)}
    undated[15] = -10**9
    plan = [
        ("future_stamped_link", dict(future_stamp=future),
         dict(future_tick=future[0], future_joint=future[1], future_child_frame="wrist", lead_ns=future[2],
              reproduces="one transform (forearm -> wrist, tick 10) stamped 0.49 s ahead of the bag's clock: "
                         "the later, correct ones of that link must not be dropped as out of order")),
        ("zero_stamps", dict(header_stamps=undated),
         dict(undated_ticks=sorted(undated), undated_stamps_ns=[undated[k] for k in sorted(undated)],
              reproduces="/tf and /joint_states messages stamped 0 or negative: refused, counted and warned about")),
    ]
    for name, kwargs, more in plan:
        if only and name not in only:
            continue
        folder = OUT / name
        write_rosbags(folder, bag_messages(demo, dk, duration, rate, **kwargs), *zstd)
        write_fixture_json(folder, **facts(demo, rate, duration, **more))
        made.append(folder)
    return made


def main() -> int:
    only = sys.argv[sys.argv.index("--only") + 1:] if "--only" in sys.argv else None
    if only:
        demo = Robot(DEMO_URDF)
        def facts(robot, rate, duration, **more):
            return dict(robot=robot.name, rate_hz=rate, duration_s=duration, start_ns=T0_NS,
                        fixed_joints=[j.name for j in robot.fixed], movable_joints=[j.name for j in robot.movable],
                        generator="scripts/make_fixture_bags.py (rosbags + Pinocchio " + pin.__version__ + ")", **more)
        for p in write_issue10_bags(demo, demo_keyframes(), 20.0, 2.0, facts, only):
            size = sum(f.stat().st_size for f in p.rglob("*") if f.is_file())
            print(f"{size / 1024:8.1f} KiB  {p.relative_to(REPO)}")
        return 0
    if not PANDA_URDF.is_file():
        sys.exit(f"{PANDA_URDF} not found: run `bash scripts/setup-python.sh`")
    OUT.mkdir(parents=True, exist_ok=True)
    demo, panda = Robot(DEMO_URDF), Robot(PANDA_URDF)
    dk, pk = demo_keyframes(), panda_keyframes()
    made = []

    def facts(robot, rate, duration, **more):
        return dict(robot=robot.name, rate_hz=rate, duration_s=duration, start_ns=T0_NS,
                    fixed_joints=[j.name for j in robot.fixed], movable_joints=[j.name for j in robot.movable],
                    generator="scripts/make_fixture_bags.py (rosbags + Pinocchio " + pin.__version__ + ")", **more)

    # The bundled demo bag: one MCAP file with zstd chunks.
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "demo_arm"
        write_rosbags(folder, bag_messages(demo, dk, 16.0, 100.0), StoragePlugin.MCAP, CompressionMode.STORAGE)
        dst = REPO / "bags" / "demo_arm.mcap"
        dst.parent.mkdir(exist_ok=True)
        shutil.copyfile(folder / "demo_arm.mcap", dst)
        made.append(dst)

    formats = {
        "mcap": (StoragePlugin.MCAP, None),
        "mcap_zstd": (StoragePlugin.MCAP, CompressionMode.STORAGE),
        "sqlite3": (StoragePlugin.SQLITE3, None),
        "sqlite3_zstd_file": (StoragePlugin.SQLITE3, CompressionMode.FILE),
        "sqlite3_zstd_message": (StoragePlugin.SQLITE3, CompressionMode.MESSAGE),
    }
    plan = [
        (demo, dk, "demo", 16.0, {"mcap": 25.0, "mcap_zstd": 25.0, "sqlite3": 10.0, "sqlite3_zstd_file": 25.0}, DEMO_CLOSE),
        (panda, pk, "panda", 5.0, {"mcap": 50.0, "mcap_zstd": 50.0, "sqlite3": 50.0, "sqlite3_zstd_message": 50.0}, PANDA_CLOSE),
    ]
    for robot, keys, prefix, duration, rates, close in plan:
        for fmt, rate in rates.items():
            storage, comp = formats[fmt]
            folder = OUT / f"{prefix}_{fmt}"
            write_rosbags(folder, bag_messages(robot, keys, duration, rate), storage, comp)
            write_fixture_json(folder, **facts(robot, rate, duration, storage=fmt,
                                               reproduces=f"a {robot.name} pose bag in {fmt}"))
            write_expected_poses(folder, expected_poses(robot, keys, duration, rate, close))
            made.append(folder)
    folder = OUT / "demo_sqlite3_humble"
    write_humble_sqlite(folder, bag_messages(demo, dk, 4.0, 10.0))
    write_fixture_json(folder, **facts(demo, 10.0, 4.0, storage="sqlite3 (Humble layout, metadata v5)",
                                       reproduces="a bag recorded by ROS 2 Humble"))
    write_expected_poses(folder, expected_poses(demo, dk, 4.0, 10.0, []))
    made.append(folder)

    # Bad inputs (demo arm, short, MCAP zstd).
    bad_rate, bad_dur = 20.0, 2.0
    zstd = (StoragePlugin.MCAP, CompressionMode.STORAGE)
    msgs = bag_messages(demo, dk, bad_dur, bad_rate, time_jump=(20, 300_000_000))
    back, running, first = 0, None, None
    for i, (_, t, _, _) in enumerate(msgs):
        if running is not None and t < running:
            back += 1
            first = i if first is None else first
        running = t if running is None else max(running, t)
    # The same count over each topic alone (what a reader of just that topic meets), with the
    # log time of the first message that goes back.
    back_by_topic = {}
    for topic in sorted({m[0] for m in msgs}):
        n, top, first_t = 0, None, None
        for _, t, _, _ in (m for m in msgs if m[0] == topic):
            if top is not None and t < top:
                n += 1
                first_t = t if first_t is None else first_t
            top = t if top is None else max(top, t)
        back_by_topic[topic] = dict(out_of_order_messages=n, first_log_time_ns=first_t)
    folder = OUT / "out_of_order_stamps"
    write_rosbags(folder, msgs, *zstd)
    write_fixture_json(folder, **facts(demo, bad_rate, bad_dur, out_of_order_messages=back,
                                       first_out_of_order_index=first, by_topic=back_by_topic,
                                       reproduces="log times going backwards: the clock jumps back 0.3 s at tick 20"))
    made.append(folder)
    for name, kwargs, what in [
        ("missing_tf_topic", dict(topics=("/joint_states",)), "a bag with only /joint_states (no /tf, no /tf_static)"),
        ("unknown_type", dict(tf_type=LINK_POSES), f"/tf recorded with the wrong type {LINK_POSES}"),
        ("frame_never_appears", dict(omit_joint="j4"),
         "the transform forearm -> wrist (joint j4) is never published: wrist, fingers never resolvable"),
    ]:
        folder = OUT / name
        write_rosbags(folder, bag_messages(demo, dk, bad_dur, bad_rate, **kwargs), *zstd)
        write_fixture_json(folder, **facts(demo, bad_rate, bad_dur, reproduces=what,
                                           **({"missing_child_frames": ["wrist"]} if name == "frame_never_appears" else {})))
        made.append(folder)

    made += write_issue10_bags(demo, dk, bad_rate, bad_dur, facts, None)

    # truncated_tail.mcap: an uncompressed-chunk MCAP cut in the middle of its chunk.
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "src"
        write_rosbags(folder, bag_messages(demo, dk, bad_dur, bad_rate), StoragePlugin.MCAP, None)
        data = (folder / "src.mcap").read_bytes()
    spans, chunks = mcap_message_spans(data)
    assert len(chunks) == 1, chunks
    c0, c1 = chunks[0]
    cut = c0 + int((c1 - c0) * 0.6)
    cut += 5 if any(s <= cut < e and cut - s < 9 for s, e, *_ in spans) else 0  # mid-message, not mid-header
    complete = [m for m in spans if m[1] <= cut]
    (OUT / "truncated_tail.mcap").write_bytes(data[:cut])
    channels = {1: "/tf_static", 2: "/tf", 3: "/joint_states"}
    (OUT / "truncated_tail.json").write_text(json.dumps(dict(
        reproduces="an MCAP file cut in the middle of its (uncompressed) chunk",
        source_bytes=len(data), cut_at=cut, chunk=[c0, c1], total_messages=len(spans),
        complete_messages_before_cut=len(complete),
        messages=[dict(log_time_ns=m[2], channel_id=m[3], crc32=m[4]) for m in complete],
        note="message list found by walking the MCAP records in make_fixture_bags.py; "
             "channel ids follow the rosbags writer's connection order: " + json.dumps(channels),
    ), indent=1) + "\n")
    made.append(OUT / "truncated_tail.mcap")

    (OUT / "panda_pairs.yaml").write_text(PANDA_PAIRS.replace("TABLE_Z", repr(PANDA_TABLE_TOP - 0.02)))
    total = 0
    for p in made:
        size = sum(f.stat().st_size for f in ([p] if p.is_file() else p.rglob("*")) if f.is_file())
        total += size if p.parent != REPO / "bags" else 0
        print(f"{size / 1024:8.1f} KiB  {p.relative_to(REPO)}")
    print(f"{total / 1024:8.1f} KiB  total under tests/fixtures/bags")
    return 0


if __name__ == "__main__":
    sys.exit(main())
