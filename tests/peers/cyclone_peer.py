#!/usr/bin/env python3
"""A ROS 2 peer on Eclipse Cyclone DDS (the DDS behind rmw_cyclonedds), for interop tests.

    cyclone_peer.py [--domain N] [--max-seconds S] [--exit-after-samples N]
                    [--pub KIND=TOPIC]... [--sub KIND=TOPIC]...

KIND is one of
    tf          tf2_msgs/TFMessage, reliable, volatile, keep-last 100          (e.g. rt/tf)
    tf_static   tf2_msgs/TFMessage, reliable, transient-local, keep-last 100   (rt/tf_static)
    distances   link_distance_monitor/PairDistanceArray, reliable, volatile, keep-last 10
    garbage_tf  64 raw bytes under TFMessage's type name (own participant), reliable, volatile
and names the entity in the commands below (one writer and one reader per KIND at most).

Output: one JSON object a line on stdout.
    {"event": "ready", "domain": N}
    {"event": "sample", "entity": KIND, "topic": TOPIC, "data": {every field}}   (each sample read)
    {"event": "matched", "entity": KIND, "count": N}
    {"event": "published", "entity": KIND, "index": I, "data": {the sample as sent}}
    {"event": "acked", "entity": KIND}
    {"event": "error", "what": "..."}      (then exit status 2; timeouts name what was awaited)
Floats are written as strings (repr: exact; "nan", "inf", "-inf"); input floats may be numbers
or such strings.

Commands: one JSON object a line on stdin.
    {"cmd": "wait_matched", "entity": KIND, "direction": "pub"|"sub", "count": 1, "timeout": 10}
    {"cmd": "publish", "entity": KIND, "samples": [...], "period": 0.05}
        tf / tf_static samples: {"transforms": [{"stamp": {"sec": S, "nanosec": N} | "now",
            "parent": P, "child": C, "xyz": [x, y, z], "quaternion": [x, y, z, w]}]}
            ("now": the time of publication, the same for all transforms of the sample)
        distances samples: the message layout (as printed for "sample" events)
        garbage_tf samples: {"hex": "ffffffff..."} (at most 64 bytes, zero-padded)
    {"cmd": "wait_acked", "entity": KIND, "timeout": 5}
    {"cmd": "quit"}
End of stdin also quits. The peer always stops after --max-seconds (default 120).

Safety: it refuses to start unless CYCLONEDDS_URI is set (the loopback-only configuration,
tests/peers/cyclonedds-loopback.xml) and it runs in a network namespace whose only interface is
loopback.
"""

import argparse
import json
import os
import sys
import threading
import time

import ros2_types as rt


def emit(obj, _lock=threading.Lock()):
    line = json.dumps(obj, allow_nan=False)
    with _lock:
        sys.stdout.write(line + "\n")
        sys.stdout.flush()


def fail(what):
    emit({"event": "error", "what": what})
    sys.stdout.flush()
    os._exit(2)


def interfaces():
    """Network interfaces of this process's network namespace."""
    with open("/proc/self/net/dev") as f:
        lines = f.read().splitlines()[2:]
    return sorted(line.split(":")[0].strip() for line in lines if ":" in line)


def check_isolation():
    if not os.environ.get("CYCLONEDDS_URI"):
        fail("CYCLONEDDS_URI is not set: refusing to start Cyclone DDS without the loopback-only "
             "configuration (tests/peers/cyclonedds-loopback.xml)")
    ifs = interfaces()
    if ifs != ["lo"]:
        fail(f"not in an isolated network namespace (interfaces: {ifs}); run inside "
             "`unshare -n` with only lo up (the Rust tests' dds_support does this)")


KINDS = ("tf", "tf_static", "distances", "garbage_tf")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--domain", type=int, default=None, help="DDS domain (default: ROS_DOMAIN_ID, else 0)")
    ap.add_argument("--max-seconds", type=float, default=120.0)
    ap.add_argument("--exit-after-samples", type=int, default=0, help="quit after reading N samples (0: never)")
    ap.add_argument("--pub", action="append", default=[], metavar="KIND=TOPIC")
    ap.add_argument("--sub", action="append", default=[], metavar="KIND=TOPIC")
    args = ap.parse_args()

    check_isolation()

    # Imported only now: nothing of Cyclone starts before the checks above.
    from cyclonedds.core import Policy, Qos
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.internal import InvalidSample
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic
    from cyclonedds.util import duration

    domain = args.domain if args.domain is not None else int(os.environ.get("ROS_DOMAIN_ID", "0"))

    def watchdog():
        time.sleep(args.max_seconds)
        fail(f"--max-seconds {args.max_seconds} elapsed")

    threading.Thread(target=watchdog, daemon=True).start()

    reliable = Policy.Reliability.Reliable(duration(seconds=1))
    qos_of = {
        "tf": Qos(reliable, Policy.Durability.Volatile, Policy.History.KeepLast(100)),
        "tf_static": Qos(reliable, Policy.Durability.TransientLocal, Policy.History.KeepLast(100)),
        "distances": Qos(reliable, Policy.Durability.Volatile, Policy.History.KeepLast(10)),
        "garbage_tf": Qos(reliable, Policy.Durability.Volatile, Policy.History.KeepLast(100)),
    }
    type_of = {
        "tf": rt.TFMessage,
        "tf_static": rt.TFMessage,
        "distances": rt.PairDistanceArray,
        "garbage_tf": rt.GarbageTFMessage,
    }

    dp = DomainParticipant(domain)
    garbage_dp = None
    topics = {}

    def topic(kind, name):
        participant = dp
        if kind == "garbage_tf":
            # A different type under the same type name: its own participant, so it cannot clash
            # with the real TFMessage topic of this process.
            nonlocal garbage_dp
            if garbage_dp is None:
                garbage_dp = DomainParticipant(domain)
            participant = garbage_dp
        key = (id(participant), name, type_of[kind].__name__)
        if key not in topics:
            topics[key] = Topic(participant, name, type_of[kind], qos=qos_of[kind])
        return participant, topics[key]

    def parse(spec):
        kind, sep, name = spec.partition("=")
        if not sep or kind not in KINDS or not name:
            fail(f"bad entity {spec!r}: expected KIND=TOPIC with KIND in {KINDS}")
        return kind, name

    writers, readers, topic_names = {}, {}, {}
    for spec in args.pub:
        kind, name = parse(spec)
        participant, t = topic(kind, name)
        writers[kind] = DataWriter(participant, t, qos=qos_of[kind])
        topic_names[("pub", kind)] = name
    for spec in args.sub:
        kind, name = parse(spec)
        participant, t = topic(kind, name)
        readers[kind] = DataReader(participant, t, qos=qos_of[kind])
        topic_names[("sub", kind)] = name

    received = [0]
    received_lock = threading.Lock()

    def read_loop(kind, reader):
        name = topic_names[("sub", kind)]
        while True:
            got = False
            for s in reader.take(N=100):
                if isinstance(s, InvalidSample):
                    continue  # instance-state changes (e.g. a writer left), not data
                got = True
                emit({"event": "sample", "entity": kind, "topic": name, "data": rt.to_json(s)})
                with received_lock:
                    received[0] += 1
                    if args.exit_after_samples and received[0] >= args.exit_after_samples:
                        sys.stdout.flush()
                        os._exit(0)
            if not got:
                time.sleep(0.002)

    for kind, reader in readers.items():
        threading.Thread(target=read_loop, args=(kind, reader), daemon=True).start()

    emit({"event": "ready", "domain": domain})

    def tf_sample(d):
        now_ns = time.time_ns()
        now = {"sec": now_ns // 1_000_000_000, "nanosec": now_ns % 1_000_000_000}
        out = []
        for t in d["transforms"]:
            stamp = now if t.get("stamp", "now") == "now" else t["stamp"]
            x, y, z = t["xyz"]
            qx, qy, qz, qw = t["quaternion"]
            out.append(rt.TransformStamped(
                header=rt.Header(stamp=rt.time_from_json(stamp), frame_id=t["parent"]),
                child_frame_id=t["child"],
                transform=rt.Transform(
                    translation=rt.Vector3(x=rt.float_from_json(x), y=rt.float_from_json(y), z=rt.float_from_json(z)),
                    rotation=rt.Quaternion(x=rt.float_from_json(qx), y=rt.float_from_json(qy),
                                           z=rt.float_from_json(qz), w=rt.float_from_json(qw)),
                ),
            ))
        return rt.TFMessage(transforms=out)

    def make_sample(kind, d):
        if kind in ("tf", "tf_static"):
            return tf_sample(d)
        if kind == "distances":
            return rt.pair_distance_array_from_json(d)
        return rt.garbage_from_hex(d["hex"])

    def entity(cmd, table, direction):
        kind = cmd.get("entity")
        if kind not in table:
            fail(f"command {cmd.get('cmd')!r}: no {direction} entity {kind!r} (have {sorted(table)})")
        return kind, table[kind]

    for line in sys.stdin:
        line = line.strip()
        if not line:
            continue
        try:
            cmd = json.loads(line)
        except json.JSONDecodeError as e:
            fail(f"bad command line {line!r}: {e}")
        c = cmd.get("cmd")
        if c == "quit":
            break
        elif c == "wait_matched":
            direction = cmd.get("direction", "pub")
            kind, ent = entity(cmd, writers if direction == "pub" else readers, direction)
            want = int(cmd.get("count", 1))
            timeout = float(cmd.get("timeout", 10))
            deadline = time.monotonic() + timeout
            while True:
                status = (ent.get_publication_matched_status() if direction == "pub"
                          else ent.get_subscription_matched_status())
                if status.current_count >= want:
                    emit({"event": "matched", "entity": kind, "direction": direction, "count": status.current_count})
                    break
                if time.monotonic() > deadline:
                    fail(f"timeout ({timeout} s) waiting for {want} match(es) of the {direction} entity {kind} "
                         f"on {topic_names[(direction, kind)]} (have {status.current_count})")
                time.sleep(0.01)
        elif c == "publish":
            kind, w = entity(cmd, writers, "pub")
            period = float(cmd.get("period", 0.0))
            for i, d in enumerate(cmd["samples"]):
                if i and period > 0:
                    time.sleep(period)
                sample = make_sample(kind, d)
                w.write(sample)
                emit({"event": "published", "entity": kind, "index": i,
                      "data": rt.to_json(sample) if kind != "garbage_tf" else {"hex": bytes(sample.raw).hex()}})
        elif c == "wait_acked":
            kind, w = entity(cmd, writers, "pub")
            timeout = float(cmd.get("timeout", 5))
            try:
                acked = w.wait_for_acks(duration(seconds=timeout))
            except AttributeError:
                # cyclonedds 11's wait_for_acks raises this instead of returning False on timeout
                acked = False
            if not acked:
                fail(f"timeout ({timeout} s) waiting for the readers of {kind} to acknowledge its samples")
            emit({"event": "acked", "entity": kind})
        else:
            fail(f"unknown command {cmd!r}")
    sys.stdout.flush()
    os._exit(0)


if __name__ == "__main__":
    main()
