#!/usr/bin/env python3
"""Time Coal (the C++ library behind Pinocchio, PyPI `coal`) on benchmark cases.

Reads cases in the `link_distance query` JSON Lines format (vertices in each body's frame,
poses [x, y, z, qx, qy, qz, qw] body to world), builds Coal convex hulls once per case, and writes
one JSON line per case: {"id", "distance", "signed_distance", "normal", "point1", "point2",
"time_ns", "overhead_ns", "tolerance", "epa_tolerance"}.

`distance` is Coal's `min_distance` clamped at 0 (the distance benchmarks); `signed_distance` is
`min_distance` itself, which Coal makes negative (minus the penetration depth found by its EPA) for
overlapping convex shapes, with `normal` (from the first shape to the second) and the nearest points
(`point2 - point1 = signed_distance * normal`). GJK and EPA run with the same `--tolerance` (Coal's
default for both is 1e-6).

time_ns is the median over `--repeat` batches of `--batch` calls of coal.distance, per call, and
includes the Python call overhead; overhead_ns is the same measurement for a trivial bound call
(Transform3s.getTranslation), stated next to the figures so readers can subtract it.

    python scripts/bench_coal.py cases.jsonl out.jsonl --repeat 21 --batch 20 --tolerance 1e-6
"""
import argparse
import json
import statistics
import sys
import time

import numpy as np
import coal


def quat_to_matrix(qx, qy, qz, qw):
    n = (qx * qx + qy * qy + qz * qz + qw * qw) ** 0.5
    qx, qy, qz, qw = qx / n, qy / n, qz / n, qw / n
    return np.array([
        [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
        [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
        [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)],
    ])


def transform(pose):
    t = coal.Transform3s()
    if pose is None:
        return t
    t.setTranslation(np.array(pose[:3], dtype=float))
    t.setRotation(quat_to_matrix(*pose[3:7]))
    return t


def hull(vertices):
    pts = np.asarray(vertices, dtype=float)
    centred = pts - pts.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False) if len(pts) >= 3 else np.zeros(3)
    if len(pts) < 4 or sv[-1] <= 1e-6 * max(sv[0], 1e-300):
        # Coal's qhull-based builder crashes the process (SIGSEGV) on flat, collinear, single-point
        # and nearly flat clouds (seen here with 1e-9 relative thickness); report the case as a
        # crash instead of losing the whole run.
        raise ValueError("flat or nearly flat cloud: Coal's convexHull crashes (SIGSEGV) on these")
    v = coal.StdVec_Vec3s()
    for p in vertices:
        v.append(np.array(p, dtype=float))
    return coal.Convex.convexHull(v, False, "")


def finite(x):
    """A float for JSON, or None (JSON has no NaN; a non-finite result is reported as null)."""
    x = float(x)
    return x if x == x and abs(x) != float("inf") else None


def timed(fn, repeat, batch):
    per_call = []
    for _ in range(repeat):
        t0 = time.perf_counter_ns()
        for _ in range(batch):
            fn()
        per_call.append((time.perf_counter_ns() - t0) / batch)
    return statistics.median(per_call)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases")
    ap.add_argument("out")
    ap.add_argument("--repeat", type=int, default=21)
    ap.add_argument("--batch", type=int, default=20)
    ap.add_argument("--tolerance", type=float, default=1e-6)
    args = ap.parse_args()

    ident = coal.Transform3s()
    overhead = timed(lambda: ident.getTranslation(), args.repeat, args.batch * 10)
    failed = 0
    with open(args.cases) as f, open(args.out, "w") as out:
        for line_no, line in enumerate(f, 1):
            if not line.strip():
                continue
            case = json.loads(line)
            cid = case.get("id")
            try:
                a, b = hull(case["a"]["vertices"]), hull(case["b"]["vertices"])
                ta, tb = transform(case.get("pose_a")), transform(case.get("pose_b"))
                req = coal.DistanceRequest()
                req.gjk_tolerance = args.tolerance
                req.epa_tolerance = args.tolerance
                res = coal.DistanceResult()

                def query():
                    res.clear()
                    coal.distance(a, ta, b, tb, req, res)

                query()
                signed = finite(res.min_distance)
                distance = None if signed is None else max(signed, 0.0)
                normal = [finite(x) for x in res.normal]
                p1 = [finite(x) for x in res.getNearestPoint1()]
                p2 = [finite(x) for x in res.getNearestPoint2()]
                t = timed(query, args.repeat, args.batch)
                out.write(json.dumps({
                    "id": cid, "distance": distance, "signed_distance": signed, "normal": normal,
                    "point1": p1, "point2": p2, "time_ns": t, "overhead_ns": overhead,
                    "tolerance": args.tolerance, "epa_tolerance": args.tolerance,
                }) + "\n")
            except Exception as e:  # a case Coal cannot take is reported, the rest go on
                failed += 1
                out.write(json.dumps({"id": cid, "error": f"line {line_no}: {type(e).__name__}: {e}"}) + "\n")
    print(f"bench_coal: done, {failed} cases failed, call overhead {overhead:.0f} ns", file=sys.stderr)


if __name__ == "__main__":
    main()
