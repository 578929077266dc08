#!/usr/bin/env python3
"""Reference distance-gradient rows with Pinocchio's frame Jacobians, for tests/jacobians.rs.

Reads JSON from stdin:
    {"urdf": "/path/robot.urdf",
     "cases": [{"q": {"joint_name": position, ...},      # every moving joint, mimic joints too
                "a": {"link": "name", "point": [x, y, z]} or null,
                "b": {"link": "name", "point": [x, y, z]} or null,
                "normal": [nx, ny, nz]}, ...]}
(points and normal in the root link's frame) and writes JSON to stdout:
    {"pinocchio": "4.x", "rows": [{"joint_name": d/dq, ...}, ...]}
one entry per moving joint of the URDF, mimic joints as independent joints (the model is built
without mimic coupling, so the caller folds a mimic joint's entry into its source with the
multiplier: the chain rule, done on the caller's side).

The row is n . (J_b(p_b) - J_a(p_a)) with J(p) the translational Jacobian of the point p fixed to
a link: from the link frame's LOCAL_WORLD_ALIGNED Jacobian [v; w] at its origin o,
J(p) = J_v - [p - o]x J_w.

Run with the test venv: .venv/bin/python scripts/pinocchio_jacobian.py < request.json
"""
import json
import sys

import numpy as np
import pinocchio as pin


def skew(r):
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def main():
    req = json.load(sys.stdin)
    model = pin.buildModelFromUrdf(req["urdf"])  # mimic joints as independent joints
    data = model.createData()
    frames = {f.name: i for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY}
    rows = []
    for case in req["cases"]:
        q = pin.neutral(model)
        given = dict(case["q"])
        for jid in range(1, model.njoints):
            joint = model.joints[jid]
            name = model.names[jid]
            if name not in given:
                sys.exit(f"pinocchio_jacobian: no position for joint {name!r}")
            v = float(given[name])
            if joint.nq == 1:
                q[joint.idx_q] = v
            elif joint.nq == 2:  # continuous joint: (cos, sin)
                q[joint.idx_q] = np.cos(v)
                q[joint.idx_q + 1] = np.sin(v)
            else:
                sys.exit(f"pinocchio_jacobian: joint {name!r} has nq={joint.nq}")
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        n = np.array(case["normal"], dtype=float)
        row = np.zeros(model.nv)
        for side, sign in (("a", -1.0), ("b", 1.0)):
            body = case[side]
            if body is None:
                continue
            fid = frames.get(body["link"])
            if fid is None:
                sys.exit(f"pinocchio_jacobian: no body frame for link {body['link']!r}")
            jac = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            r = np.array(body["point"], dtype=float) - data.oMf[fid].translation
            jp = jac[:3, :] - skew(r) @ jac[3:, :]
            row += sign * (n @ jp)
        out = {}
        for jid in range(1, model.njoints):
            joint = model.joints[jid]
            if joint.nv == 1:
                out[model.names[jid]] = float(row[joint.idx_v])
        rows.append(out)
    json.dump({"pinocchio": pin.__version__, "rows": rows}, sys.stdout)


if __name__ == "__main__":
    main()
