#!/usr/bin/env python3
"""A scripted session against the node from ROS 2 itself: rclpy over Fast DDS, with the
re_gait_msgs types built from msgs/ by rosidl (tests/peers/setup_ros.sh). Run with the venv's
bin/ros-python, ROS_DOMAIN_ID set and RMW_IMPLEMENTATION=rmw_fastrtps_cpp.

    rclpy_session.py --script SCRIPT.json --stream OUT.jsonl [--node re_gait] [--namespace /]
                     [--topic-prefix /] [--at BASE=NAME] [--no-node] [--best-effort] [--ready FILE]
                     [--stop-unanswered]

Subscribes to <prefix>joint_trajectory, <prefix>zmp, <prefix>diagnostics and /rosout, typed, and
makes clients of <prefix>walk and <prefix>optimize_gait (each at the name --at gives, if it does). Unless --no-node it first waits (up to
--discovery s) until the node is in the graph, both services answer and both streams are matched,
and takes a snapshot of the graph: every node, and the node's publishers, subscribers and
services with their types. Then it runs SCRIPT, a JSON list of steps, in order:

    {"record": s}                          listen for s seconds
    {"optimize_gait": {field: value}}      one request; fields are set by name (missing: 0/false;
                                           "nan", "inf", "-inf" as strings for those floats)
    {"walk": true|false}
    {"await": i}                           wait for the answer of step i, sent with "wait": false

A request step may carry "timeout" (s, default 60) and "wait": false (go on at once). With
--ready, the file is written once the subscriptions exist (and discovery is done).

Every message received goes to OUT.jsonl, one JSON object a line, tagged with the index of the
step running when it arrived (-1 before the first, len(SCRIPT) after the last) and the time since the script began, s. Prints
one JSON object on stdout: the graph, the joint names, and each step's answer.
"""

import argparse
import json
import math
import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy, DurabilityPolicy

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Log
from re_gait_msgs.msg import ZmpState
from re_gait_msgs.srv import OptimizeGait
from std_srvs.srv import SetBool
from trajectory_msgs.msg import JointTrajectory


def ns_of(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def plain(x):
    """A message field as JSON: messages as dicts, sequences as lists, NaN as a string."""
    if hasattr(x, "get_fields_and_field_types"):
        return {f: plain(getattr(x, f)) for f in x.get_fields_and_field_types()}
    if isinstance(x, (list, tuple)) or type(x).__name__ == "ndarray" or hasattr(x, "tolist"):
        return [plain(v) for v in (x.tolist() if hasattr(x, "tolist") else x)]
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    return x


def fill(request, fields):
    """Set the request's fields by name; an unknown name is an error naming it."""
    known = request.get_fields_and_field_types()
    for k, v in fields.items():
        if k not in known:
            raise SystemExit(f"rclpy_session.py: {type(request).__name__} has no field {k!r} "
                             f"(it has {sorted(known)})")
        if isinstance(v, str):
            v = float(v)
        elif known[k] in ("double", "float") and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        setattr(request, k, v)
    return request


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--script", required=True)
    ap.add_argument("--stream", required=True)
    ap.add_argument("--node", default="re_gait")
    ap.add_argument("--namespace", default="/")
    ap.add_argument("--topic-prefix", default="/")
    ap.add_argument("--at", action="append", default=[], metavar="BASE=NAME",
                    help="the full name of one topic or service (a remapped one), e.g. "
                         "joint_trajectory=/arm/joint_trajectory")
    ap.add_argument("--no-node", action="store_true", help="no node to wait for (a replay)")
    ap.add_argument("--best-effort", action="store_true", help="best-effort stream readers")
    ap.add_argument("--discovery", type=float, default=20.0)
    ap.add_argument("--ready")
    ap.add_argument("--stop-unanswered", action="store_true",
                    help="end the script at the first request not answered in time")
    args = ap.parse_args()
    with open(args.script) as f:
        script = json.load(f)

    rclpy.init()
    node = rclpy.create_node("re_gait_rclpy_peer")
    pre = args.topic_prefix
    at = dict(a.split("=", 1) for a in args.at)
    name = lambda base: at.get(base, pre + base)
    stream_qos = QoSProfile(
        depth=1000, history=HistoryPolicy.KEEP_LAST,
        reliability=ReliabilityPolicy.BEST_EFFORT if args.best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE)
    # Best effort matches a /rosout writer of either reliability.
    rosout_qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)

    t0 = time.monotonic()
    state = {"step": -1}
    out = open(args.stream, "w")
    names = {}

    def emit(topic, d):
        d.update(topic=topic, step=state["step"], t=time.monotonic() - t0)
        out.write(json.dumps(d) + "\n")

    def on_trajectory(m):
        key = tuple(m.joint_names)
        names.setdefault("first", list(key))
        p0 = m.points[0] if m.points else None
        emit("joint_trajectory", {
            "stamp": ns_of(m.header.stamp), "frame_id": m.header.frame_id,
            "names_ok": list(key) == names["first"], "points": len(m.points),
            "time_from_start": [ns_of(p.time_from_start) for p in m.points],
            "q": list(p0.positions) if p0 else [], "v": list(p0.velocities) if p0 else [],
        })

    def on_zmp(m):
        emit("zmp", {"stamp": ns_of(m.header.stamp), "frame_id": m.header.frame_id,
                     "phase": m.phase, "gait_time": m.gait_time, "margin": m.margin,
                     "zmp_x": m.zmp_x, "com_z": m.com_z})

    def on_diagnostics(m):
        for s in m.status:
            emit("diagnostics", {"stamp": ns_of(m.header.stamp), "name": s.name,
                                 "level": int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else int(s.level),
                                 "message": s.message, "hardware_id": s.hardware_id,
                                 "values": {kv.key: kv.value for kv in s.values}})

    def on_rosout(m):
        emit("rosout", {"name": m.name, "level": int(m.level), "msg": m.msg})

    subs = [
        node.create_subscription(JointTrajectory, name("joint_trajectory"), on_trajectory, stream_qos),
        node.create_subscription(ZmpState, name("zmp"), on_zmp, stream_qos),
        node.create_subscription(DiagnosticArray, name("diagnostics"), on_diagnostics, 100),
        node.create_subscription(Log, "/rosout", on_rosout, rosout_qos),
    ]
    clients = {
        "walk": node.create_client(SetBool, name("walk")),
        "optimize_gait": node.create_client(OptimizeGait, name("optimize_gait")),
    }

    def spin_for(seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    report = {"rmw": rclpy.get_rmw_implementation_identifier(), "steps": []}

    def fail(why):
        report["error"] = why
        print(json.dumps(report))
        sys.exit(2)

    if not args.no_node:
        deadline = time.monotonic() + args.discovery
        full = (args.namespace.rstrip("/") + "/" + args.node) if args.namespace != "/" else "/" + args.node
        while True:
            present = full in node.get_fully_qualified_node_names()
            ready = all(c.service_is_ready() for c in clients.values())
            matched = all(node.count_publishers(s.topic_name) > 0 for s in subs[:2])
            if present and ready and matched:
                break
            if time.monotonic() > deadline:
                fail(f"after {args.discovery} s: node {full} in the graph {present}, services "
                     f"ready {ready}, streams matched {matched}; nodes "
                     f"{node.get_fully_qualified_node_names()}")
            spin_for(0.1)
        # Let the graph settle: every endpoint of the node discovered.
        spin_for(0.5)
        by = lambda f: sorted([n, sorted(t)] for n, t in f(args.node, args.namespace))
        report["graph"] = {
            "nodes": sorted(node.get_fully_qualified_node_names()),
            "publishers": by(node.get_publisher_names_and_types_by_node),
            "subscribers": by(node.get_subscriber_names_and_types_by_node),
            "services": by(node.get_service_names_and_types_by_node),
            "topics": sorted([n, sorted(t)] for n, t in node.get_topic_names_and_types()),
        }
    if args.ready:
        with open(args.ready, "w") as f:
            f.write("ready\n")

    pending = {}

    def collect(i, future, sent, timeout):
        end = sent + timeout
        while not future.done() and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.02)
        entry = report["steps"][i]
        entry["answered"] = future.done()
        if future.done():
            entry["latency_s"] = time.monotonic() - sent
            entry["response"] = plain(future.result())

    for i, s in enumerate(script):
        state["step"] = i
        entry = {"step": s, "start_s": time.monotonic() - t0}
        report["steps"].append(entry)
        if "record" in s:
            spin_for(float(s["record"]))
        elif "await" in s:
            j = int(s["await"])
            if j not in pending:
                fail(f"step {i}: no request of step {j} is pending")
            future, sent, timeout = pending.pop(j)
            collect(j, future, sent, float(s.get("timeout", timeout)))
            entry["answered"] = report["steps"][j]["answered"]
        elif "walk" in s or "optimize_gait" in s:
            service = "walk" if "walk" in s else "optimize_gait"
            if service == "walk":
                request = fill(SetBool.Request(), {"data": bool(s["walk"])})
            else:
                request = fill(OptimizeGait.Request(), s["optimize_gait"])
            sent = time.monotonic()
            future = clients[service].call_async(request)
            timeout = float(s.get("timeout", 60))
            if s.get("wait", True):
                collect(i, future, sent, timeout)
            else:
                pending[i] = (future, sent, timeout)
        else:
            fail(f"unknown step {s}")
        entry["end_s"] = time.monotonic() - t0
        if args.stop_unanswered and entry.get("answered") is False:
            report["stopped"] = f"step {i} was not answered"
            break
    # The last messages in flight, tagged as after the last step.
    state["step"] = len(script)
    spin_for(0.2)
    out.close()
    report["joint_names"] = names.get("first", [])
    print(json.dumps(report))
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
