#!/usr/bin/env python3
"""Independent side of the cross-check of re-gait's rigid-body model against Pinocchio.

    python pin_check.py REQUEST.json RESPONSE.json
    python pin_check.py --selftest

Request:
    {"urdf": "/abs/path/robot.urdf",
     "frames": ["left_sole", ...],
     "states": [{"base_pos": [x, y, z], "base_quat": [w, x, y, z],
                 "base_twist": [vx, vy, vz, wx, wy, wz],
                 "base_acc": [ax, ay, az, alx, aly, alz],
                 "q": {joint: value}, "qd": {...}, "qdd": {...},
                 "fext": [{"link": name, "wrench_world": [fx, fy, fz, mx, my, mz]}]}]}

Response:
    {"pinocchio_version": "...", "total_mass": m, "joints": [names in Pinocchio order],
     "results": [{"com", "frames", "tau", "base_wrench_local",
                  "ground_wrench_world", "zmp"}, ...]}

Conventions (all Pinocchio's own, so that this side stays independent of ours):
- The URDF root link is a free-flying base (JointModelFreeFlyer, joint index 1).
- Pinocchio's free-flyer configuration is [x, y, z, qx, qy, qz, qw]; the request's
  quaternion is [w, x, y, z] and is reordered (and normalised) here.
- base_twist is v[:6]: the base's spatial velocity in its own frame, linear first.
- base_acc is a[:6], the time derivative of those local coordinates. Note this is the
  *spatial* acceleration: the classical acceleration of the base origin, expressed in the
  base frame, is a[:3] + omega x v[:3].
- Continuous (unbounded revolute) joints have nq = 2 in Pinocchio ([cos, sin]) and nv = 1;
  the request gives them one angle.
- Joints missing from q/qd/qdd are 0; a name the model does not know is an error.
- fext wrenches are in world axes with the moment about the world origin; each one is
  moved into the local frame of the joint that carries the named link (links on fixed
  joints become frames of their parent joint in Pinocchio). rnea treats them as forces
  the environment applies to the robot, so tau = M a + h - sum J^T f.
- Gravity is Pinocchio's default (0, 0, -9.81).
- rnea does not update data.oMi / data.oMf: forward kinematics is called explicitly.
"""

import json
import math
import os
import sys
import tempfile

import numpy as np
import pinocchio as pin

FREE_FLYER = 1  # joint index of the free-flyer (0 is the universe)


# ----------------------------------------------------------------------------- model

class Robot:
    """A free-flyer Pinocchio model plus the name-based joint table of its actuated joints."""

    def __init__(self, urdf_path, free_flyer=True):
        if free_flyer:
            self.model = pin.buildModelFromUrdf(urdf_path, pin.JointModelFreeFlyer())
        else:
            self.model = pin.buildModelFromUrdf(urdf_path)
        self.data = self.model.createData()
        self.free_flyer = free_flyer
        first = FREE_FLYER + 1 if free_flyer else 1
        # name -> (idx_q, idx_v, nq, nv), in Pinocchio's order.
        self.joints = {}
        for jid in range(first, self.model.njoints):
            jm = self.model.joints[jid]
            if jm.nv != 1 or jm.nq not in (1, 2):
                raise ValueError(
                    f"joint {self.model.names[jid]!r} has nq={jm.nq}, nv={jm.nv}: "
                    "only 1-dof joints are supported below the base")
            self.joints[self.model.names[jid]] = (jm.idx_q, jm.idx_v, jm.nq, jm.nv)
        self.total_mass = float(pin.computeTotalMass(self.model))

    def body_frame(self, name):
        """Frame id of a URDF link (a BODY frame), else of any frame with that name."""
        if self.model.existFrame(name, pin.FrameType.BODY):
            return self.model.getFrameId(name, pin.FrameType.BODY)
        if self.model.existFrame(name):
            return self.model.getFrameId(name)
        raise KeyError(f"no link or frame named {name!r} in the model")

    def vectors(self, state):
        """(q, v, a) in Pinocchio's layout from a request state."""
        m = self.model
        q = pin.neutral(m)
        v = np.zeros(m.nv)
        a = np.zeros(m.nv)
        if self.free_flyer:
            pos = _vec(state.get("base_pos", [0, 0, 0]), 3, "base_pos")
            w, x, y, z = _vec(state.get("base_quat", [1, 0, 0, 0]), 4, "base_quat")
            norm = math.sqrt(w * w + x * x + y * y + z * z)
            if norm < 1e-9:
                raise ValueError("base_quat has zero norm")
            q[0:3] = pos
            q[3:7] = [x / norm, y / norm, z / norm, w / norm]  # Pinocchio: xyzw
            v[0:6] = _vec(state.get("base_twist", [0] * 6), 6, "base_twist")
            a[0:6] = _vec(state.get("base_acc", [0] * 6), 6, "base_acc")
        for key, target in (("q", None), ("qd", v), ("qdd", a)):
            values = state.get(key, {}) or {}
            for name, value in values.items():
                if name not in self.joints:
                    raise KeyError(f"{key}: unknown joint {name!r}")
                iq, iv, nq, _ = self.joints[name]
                value = float(value)
                if target is not None:
                    target[iv] = value
                elif nq == 2:  # continuous joint: [cos, sin]
                    q[iq], q[iq + 1] = math.cos(value), math.sin(value)
                else:
                    q[iq] = value
        return q, v, a

    def external_forces(self, fext_list):
        """Request fext (world axes, about the world origin) -> per-joint local forces.

        Needs data.oMi from forward kinematics at the same q.
        """
        fext = pin.StdVec_Force()
        for _ in range(self.model.njoints):
            fext.append(pin.Force.Zero())
        for item in fext_list or []:
            fid = self.body_frame(item["link"])
            jid = self.model.frames[fid].parentJoint
            wrench = _vec(item["wrench_world"], 6, "wrench_world")
            f_world = pin.Force(wrench[0:3], wrench[3:6])
            # oMi maps joint-local to world; actInv takes a world force into joint-local
            # coordinates (axes of the joint frame, moment about the joint origin).
            fext[jid] = fext[jid] + self.data.oMi[jid].actInv(f_world)
        return fext

    def evaluate(self, state, frames):
        m, d = self.model, self.data
        q, v, a = self.vectors(state)

        pin.forwardKinematics(m, d, q, v, a)
        pin.updateFramePlacements(m, d)
        frame_out = {}
        for name in frames:
            placement = d.oMf[self.body_frame(name)]
            frame_out[name] = {"pos": placement.translation.tolist(),
                               "rot": placement.rotation.tolist()}
        com = pin.centerOfMass(m, d, q).tolist()

        fext = self.external_forces(state.get("fext", []))
        tau_f = pin.rnea(m, d, q, v, a, fext).copy()
        tau_0 = pin.rnea(m, d, q, v, a).copy()

        tau = {name: float(tau_f[iv]) for name, (_, iv, _, _) in self.joints.items()}
        result = {"com": com, "frames": frame_out, "tau": tau}
        if self.free_flyer:
            # tau_0[:6]: the wrench the environment supplies to the base, local frame,
            # about the base origin. Move it to world axes about the world origin.
            g_local = pin.Force(tau_0[0:3], tau_0[3:6])
            g_world = d.oMi[FREE_FLYER].act(g_local)
            ground = np.concatenate([g_world.linear, g_world.angular])
            fx, fy, fz, mx, my, mz = ground
            zmp = [float(-my / fz), float(mx / fz)] if abs(fz) > 1e-12 else None
            result["base_wrench_local"] = tau_f[0:6].tolist()
            result["ground_wrench_world"] = ground.tolist()
            result["zmp"] = zmp
        return result


def _vec(values, n, what):
    arr = np.asarray(values, dtype=float).reshape(-1)
    if arr.shape != (n,):
        raise ValueError(f"{what} must have {n} numbers, got {len(arr)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} has a non-finite value")
    return arr


def run(request_path, response_path):
    with open(request_path) as fh:
        request = json.load(fh)
    robot = Robot(request["urdf"])
    frames = request.get("frames", [])
    results = [robot.evaluate(state, frames) for state in request.get("states", [])]
    response = {"pinocchio_version": pin.__version__,
                "total_mass": robot.total_mass,
                "joints": list(robot.joints),
                "results": results}
    tmp = response_path + ".tmp"
    with open(tmp, "w") as fh:
        json.dump(response, fh, indent=1, allow_nan=False)
        fh.write("\n")
    os.replace(tmp, response_path)


# -------------------------------------------------------------------------- selftest

SELFTEST_URDF = """<?xml version="1.0"?>
<robot name="pin_check_selftest">
  <link name="base">
    <inertial><origin xyz="0.01 -0.02 0.03"/><mass value="{base_mass}"/>
      <inertia ixx="0.2" ixy="0" ixz="0" iyy="0.3" iyz="0" izz="0.25"/></inertial>
  </link>
  <joint name="hinge" type="revolute">
    <parent link="base"/><child link="pendulum"/>
    <origin xyz="0.1 0.2 -0.05"/><axis xyz="0 1 0"/>
    <limit lower="-3.2" upper="3.2" effort="10" velocity="10"/>
  </joint>
  <link name="pendulum">
    <inertial><origin xyz="0 0 {neg_l}"/><mass value="{m}"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="pendulum"/><child link="tip"/>
    <origin xyz="0.02 0 {neg_2l}" rpy="0.3 -0.2 0.5"/>
  </joint>
  <link name="tip"/>
</robot>
"""


def _quat_wxyz_to_matrix(w, x, y, z):
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _momentum_world(robot, q, v):
    """Total momentum (linear; angular about the world origin), world axes."""
    m, d = robot.model, robot.data
    pin.forwardKinematics(m, d, q, v)
    h = pin.Force.Zero()
    for jid in range(1, m.njoints):
        h = h + d.oMi[jid].act(m.inertias[jid] * d.v[jid])
    return np.concatenate([h.linear, h.angular])


def selftest():
    g = 9.81
    mass, length, base_mass = 0.7, 0.35, 10.0
    text = SELFTEST_URDF.format(m=mass, neg_l=-length, neg_2l=-2 * length,
                                base_mass=base_mass)
    failures = []

    def check(ok, what):
        if not ok:
            failures.append(what)

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "selftest.urdf")
        with open(path, "w") as fh:
            fh.write(text)

        # 1. Fixed base: holding torque of a pendulum, m g l sin(theta).
        fixed = Robot(path, free_flyer=False)
        check(abs(fixed.model.gravity.linear[2] + g) < 1e-12, "default gravity is not -9.81 z")
        for theta in np.linspace(-3.0, 3.0, 13):
            tau = fixed.evaluate({"q": {"hinge": float(theta)}}, [])["tau"]["hinge"]
            want = mass * g * length * math.sin(theta)
            check(abs(tau - want) < 1e-9,
                  f"fixed-base torque at theta={theta:.3f}: {tau!r} != {want!r}")

        # 2. Free flyer, static, tilted base: ground force m g, ZMP = CoM projection,
        #    quaternion [w,x,y,z] read correctly, fext = ground wrench cancels the base.
        ff = Robot(path, free_flyer=True)
        total = base_mass + mass
        check(abs(ff.total_mass - total) < 1e-12,
              f"free-flyer total mass {ff.total_mass} != {total}")
        quat = [0.9, 0.1, -0.3, 0.2]
        state = {"base_pos": [0.3, -0.2, 0.8], "base_quat": quat, "q": {"hinge": 0.6}}
        res = ff.evaluate(state, ["base", "tip"])
        rot = np.array(res["frames"]["base"]["rot"])
        check(np.allclose(rot, _quat_wxyz_to_matrix(*quat), atol=1e-12),
              "base rotation does not match the [w,x,y,z] quaternion")
        ground = np.array(res["ground_wrench_world"])
        check(np.allclose(ground[0:3], [0, 0, total * g], atol=1e-9),
              f"static ground force {ground[0:3]} != (0, 0, m g)")
        com = res["com"]
        check(res["zmp"] is not None and
              np.allclose(res["zmp"], com[0:2], atol=1e-9),
              f"static ZMP {res['zmp']} != CoM projection {com[0:2]}")
        base_local = np.array(res["base_wrench_local"])
        check(np.allclose(base_local[0:3], rot.T @ [0, 0, total * g], atol=1e-9),
              "with no fext the base wrench is not the ground force in base axes")
        state_f = dict(state, fext=[{"link": "tip", "wrench_world": ground.tolist()}])
        res_f = ff.evaluate(state_f, [])
        check(np.allclose(res_f["base_wrench_local"], 0, atol=1e-9),
              f"fext = ground wrench on 'tip' leaves base wrench {res_f['base_wrench_local']}")

        # 3. Free flyer, moving: the ground wrench is the rate of change of momentum
        #    minus gravity's wrench (central finite difference of the momentum).
        state_d = {"base_pos": [0.1, 0.2, 0.5], "base_quat": [0.8, -0.2, 0.4, 0.1],
                   "base_twist": [0.3, -0.5, 0.2, 0.7, -0.4, 1.1],
                   "base_acc": [1.2, 0.4, -0.9, -2.0, 1.5, 0.6],
                   "q": {"hinge": -0.4}, "qd": {"hinge": 1.3}, "qdd": {"hinge": -3.0}}
        res_d = ff.evaluate(state_d, [])
        # Build (q, v, a) by hand here, not with Robot.vectors, so that the request
        # layout (quaternion order, twist and acceleration slots) is checked as well.
        w, x, y, z = np.array(state_d["base_quat"]) / np.linalg.norm(state_d["base_quat"])
        q = np.array(state_d["base_pos"] + [x, y, z, w] + [state_d["q"]["hinge"]])
        v = np.array(state_d["base_twist"] + [state_d["qd"]["hinge"]])
        a = np.array(state_d["base_acc"] + [state_d["qdd"]["hinge"]])
        dt = 1e-5
        h_plus = _momentum_world(ff, pin.integrate(ff.model, q, v * dt + 0.5 * a * dt * dt),
                                 v + a * dt)
        h_minus = _momentum_world(ff, pin.integrate(ff.model, q, -v * dt + 0.5 * a * dt * dt),
                                  v - a * dt)
        hdot = (h_plus - h_minus) / (2 * dt)
        c = np.array(res_d["com"])
        f_grav = np.array([0, 0, -total * g])
        want = hdot - np.concatenate([f_grav, np.cross(c, f_grav)])
        got = np.array(res_d["ground_wrench_world"])
        check(np.allclose(got, want, atol=1e-6),
              f"dynamic ground wrench {got} != dh/dt - gravity wrench {want}")

    if failures:
        for f in failures:
            print("pin_check selftest FAILED:", f, file=sys.stderr)
        return 1
    print("pin_check selftest ok")
    return 0


def main(argv):
    if len(argv) == 2 and argv[1] == "--selftest":
        return selftest()
    if len(argv) != 3:
        print("usage: pin_check.py REQUEST.json RESPONSE.json | --selftest", file=sys.stderr)
        return 2
    run(argv[1], argv[2])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
