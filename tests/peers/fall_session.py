#!/usr/bin/env python3
"""After a fall of the simulated robot: what a user does, from ROS 2 itself (rclpy over Fast DDS,
the venv of tests/peers/setup_ros.sh). Run with ROS_DOMAIN_ID set, beside the node and
sim/robot_sim.py (lock-stepped or in real time).

    fall_session.py [--settle-s S] [--walk-s S] [--timeout S]

Waits (up to --timeout s of wall time) for the node to report a fall on /diagnostics (key
`fallen` true), lets --settle-s s of ROS time pass (the stamps of /joint_states: simulated time
when lock-stepped), then in order:

1. /walk true: the node must refuse it while the robot is down;
2. /reset: it must refuse it too, the robot lying on the floor;
3. /robot_sim/stand_up: the simulator's handler puts the robot back on its feet;
4. /reset again, every 0.25 s until accepted (the node trusts the IMU again a while after the
   jump of being stood up);
5. /walk true, every 0.25 s until accepted (the stream goes back to the stand first);
6. listens for --walk-s s of ROS time.

Prints one JSON object: the first status that reported the fall, each call's request time (ROS
time, s), answer and attempts, and the ROS time the walk was accepted. Exit 2 when something
did not answer in time (the object says what).
"""

import argparse
import json
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--settle-s", type=float, default=1.5,
                    help="ROS time between the fall's report and the first call, s (default 1.5)")
    ap.add_argument("--walk-s", type=float, default=8.0,
                    help="ROS time to listen after the walk is accepted again, s (default 8)")
    ap.add_argument("--timeout", type=float, default=120.0, help="wall time for each wait, s (default 120)")
    args = ap.parse_args()

    rclpy.init()
    node = rclpy.create_node("re_gait_fall_session")
    state = {"now": None, "fall": None}
    report = {"calls": []}

    def on_states(m):
        state["now"] = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9

    def on_diagnostics(m):
        for s in m.status:
            kv = {v.key: v.value for v in s.values}
            if kv.get("fallen") == "true" and state["fall"] is None:
                state["fall"] = {
                    "received_ros_s": state["now"], "message": s.message,
                    "level": int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else int(s.level),
                    "fall_stamp": kv.get("fall_stamp"), "torso_tilt_rad": kv.get("torso_tilt_rad"),
                }

    node.create_subscription(JointState, "/joint_states", on_states, 10)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 100)
    clients = {
        "walk": node.create_client(SetBool, "/walk"),
        "reset": node.create_client(Trigger, "/reset"),
        "stand_up": node.create_client(Trigger, "/robot_sim/stand_up"),
    }

    def done(why=None):
        if why:
            report["error"] = why
        print(json.dumps(report))
        node.destroy_node()
        rclpy.try_shutdown()
        sys.exit(2 if why else 0)

    def wait_for(pred, what):
        end = time.monotonic() + args.timeout
        while not pred():
            if time.monotonic() > end:
                done(f"no {what} within {args.timeout} s")
            rclpy.spin_once(node, timeout_sec=0.02)

    def wait_ros(seconds):
        wait_for(lambda: state["now"] is not None, "/joint_states")
        until = state["now"] + seconds
        wait_for(lambda: state["now"] >= until, f"ROS time {until:.3f} s")

    def call(name, request, until_success=False):
        c = clients[name]
        wait_for(c.service_is_ready, f"{name} service")
        entry = {"service": name, "attempts": 0}
        report["calls"].append(entry)
        end = time.monotonic() + args.timeout
        while True:
            entry["attempts"] += 1
            entry["sent_ros_s"] = state["now"]
            future = c.call_async(request)
            wait_for(future.done, f"answer of {name}")
            r = future.result()
            entry["success"], entry["message"] = bool(r.success), r.message
            entry["answered_ros_s"] = state["now"]
            if r.success or not until_success:
                return entry
            if time.monotonic() > end:
                done(f"{name} not accepted within {args.timeout} s: {r.message}")
            t = time.monotonic()
            while time.monotonic() - t < 0.25:
                rclpy.spin_once(node, timeout_sec=0.02)

    wait_for(lambda: state["fall"] is not None, "fall reported on /diagnostics")
    report["fall"] = state["fall"]
    wait_ros(args.settle_s)
    call("walk", SetBool.Request(data=True))
    call("reset", Trigger.Request())
    call("stand_up", Trigger.Request())
    wait_ros(0.1)
    call("reset", Trigger.Request(), until_success=True)
    walk = call("walk", SetBool.Request(data=True), until_success=True)
    report["walk_accepted_ros_s"] = walk["answered_ros_s"]
    wait_ros(args.walk_s)
    done()


if __name__ == "__main__":
    main()
