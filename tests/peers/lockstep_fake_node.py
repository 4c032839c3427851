#!/usr/bin/env python3
"""A stand-in for the node in lock-step, to test sim/robot_sim.py's /clock protocol: it answers
every /clock time t with a /joint_trajectory stamped t whose points are a walk.csv's servo
commands (`cmd_<joint>` columns, from `re-gait optimize`) at t + k / rate (k = 1..points), with
velocities by finite differences, and a /zmp stamped t with the csv's phase. The csv's first row
(t = -0.5 s: standing) plays at the first /clock time; after its end the last row is held.
Optionally it is late (--delay-s per answer) or stops answering (--stop-after N answers).

    lockstep_fake_node.py WALK.csv [--rate 100] [--points 4] [--delay-s 0] [--stop-after N]
                          [--duration S]

Runs under ROS 2's python (ros-python of tests/peers/setup_ros.sh). Prints one JSON line at the
end: answers sent, clock messages seen, the first and last clock time.
"""

import argparse
import json
import sys
import time

import numpy as np
import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from peerlib import read_walk_csv

try:
    from re_gait_msgs.msg import ZmpState
except ImportError:
    ZmpState = None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("walk_csv")
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--points", type=int, default=4)
    ap.add_argument("--delay-s", type=float, default=0.0)
    ap.add_argument("--stop-after", type=int, default=None)
    ap.add_argument("--duration", type=float, default=120.0, help="wall time to run, s")
    ap.add_argument("--swap", default=None, help="JOINT_A,JOINT_B: send A's commands under B's name and back")
    a = ap.parse_args()

    header, rows = read_walk_csv(a.walk_csv)
    col = {n: i for i, n in enumerate(header)}
    joints = header[col["base_qz"] + 1 : col["zmp_x"]]
    cmd = rows[:, [col.get("cmd_" + j, col[j]) for j in joints]]
    t_csv = rows[:, col["t"]]
    dt = float(t_csv[1] - t_csv[0])
    vel = np.gradient(cmd, dt, axis=0)
    phase = rows[:, col["phase"]].astype(int)
    names = list(joints)
    if a.swap:
        x, y = a.swap.split(",")
        i, j = names.index(x), names.index(y)
        names[i], names[j] = names[j], names[i]

    rclpy.init()
    node = rclpy.create_node("lockstep_fake_node")
    qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                     history=HistoryPolicy.KEEP_LAST, depth=10)
    pub = node.create_publisher(JointTrajectory, "/joint_trajectory", qos)
    zpub = node.create_publisher(ZmpState, "/zmp", qos) if ZmpState else None
    state = {"answers": 0, "clocks": 0, "first": None, "last": None}

    def row_at(t):
        k = int(round((t - state["first"]) / dt))
        return min(max(k, 0), len(rows) - 1)

    def on_clock(msg):
        t = msg.clock.sec + msg.clock.nanosec * 1e-9
        state["clocks"] += 1
        if state["first"] is None:
            state["first"] = t
        state["last"] = t
        if a.stop_after is not None and state["answers"] >= a.stop_after:
            return
        if a.delay_s:
            time.sleep(a.delay_s)
        m = JointTrajectory()
        m.header.stamp = msg.clock
        m.joint_names = names
        for k in range(1, a.points + 1):
            r = row_at(t + k / a.rate)
            p = JointTrajectoryPoint()
            p.positions = cmd[r].tolist()
            p.velocities = vel[r].tolist()
            ns = int(round(k / a.rate * 1e9))
            p.time_from_start.sec, p.time_from_start.nanosec = divmod(ns, 1_000_000_000)
            m.points.append(p)
        if zpub is not None:
            z = ZmpState()
            z.header.stamp = msg.clock
            z.header.frame_id = "world"
            z.phase = int(phase[row_at(t)])
            zpub.publish(z)
        pub.publish(m)
        state["answers"] += 1

    node.create_subscription(Clock, "/clock", on_clock, qos)
    end = time.monotonic() + a.duration
    idle_since = time.monotonic()
    seen = 0
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
        if state["clocks"] != seen:
            seen, idle_since = state["clocks"], time.monotonic()
        elif seen and time.monotonic() - idle_since > 3.0:
            break  # the sim has stopped
    print(json.dumps(state))
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
