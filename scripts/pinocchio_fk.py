#!/usr/bin/env python3
"""Reference forward kinematics with Pinocchio, for tests/scene_kinematics.rs.

Reads JSON from stdin:
    {"urdf": "/path/robot.urdf", "configs": [{"joint_name": position, ...}, ...]}
(positions of the independent joints: revolute, continuous, prismatic; mimic joints are computed by
Pinocchio itself, built with mimic=True) and writes JSON to stdout:
    {"pinocchio": "4.x", "mimic": true,
     "poses": [{"link_name": [x, y, z, qx, qy, qz, qw], ...}, ...]}
with one pose (link frame in the root frame) per URDF link per config.

Run with the test venv: .venv/bin/python scripts/pinocchio_fk.py < request.json
"""
import json
import sys

import numpy as np
import pinocchio as pin


def main():
    req = json.load(sys.stdin)
    try:
        model = pin.buildModelFromUrdf(req["urdf"], mimic=True)
        mimic = True
    except Exception:  # older or stricter mimic handling: treat mimic joints as independent
        model = pin.buildModelFromUrdf(req["urdf"])
        mimic = False
    data = model.createData()
    body_frames = [(f.name, i) for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY]
    out = []
    for cfg in req["configs"]:
        q = pin.neutral(model)
        given = dict(cfg)
        for jid in range(1, model.njoints):
            joint = model.joints[jid]
            name = model.names[jid]
            if joint.nq == 0:
                continue  # a mimic joint: follows its source
            if name not in given:
                sys.exit(f"pinocchio_fk: no position for joint {name!r}")
            v = float(given.pop(name))
            if joint.nq == 1:
                q[joint.idx_q] = v
            elif joint.nq == 2:  # continuous joint: (cos, sin)
                q[joint.idx_q] = np.cos(v)
                q[joint.idx_q + 1] = np.sin(v)
            else:
                sys.exit(f"pinocchio_fk: joint {name!r} has nq={joint.nq}")
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        poses = {}
        for name, fid in body_frames:
            m = data.oMf[fid]
            quat = pin.Quaternion(m.rotation)
            t = m.translation
            poses[name] = [float(t[0]), float(t[1]), float(t[2]),
                           float(quat.x), float(quat.y), float(quat.z), float(quat.w)]
        out.append(poses)
    json.dump({"pinocchio": pin.__version__, "mimic": mimic, "poses": out}, sys.stdout)


if __name__ == "__main__":
    main()
