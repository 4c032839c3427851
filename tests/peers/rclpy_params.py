#!/usr/bin/env python3
"""The node's ROS 2 parameters from rclpy, as `ros2 param` reaches them: rclpy's
AsyncParameterClient on the node's rcl_interfaces services, over Fast DDS. Run with the ROS venv's
bin/ros-python, ROS_DOMAIN_ID set and RMW_IMPLEMENTATION=rmw_fastrtps_cpp.

    rclpy_params.py --script SCRIPT.json [--node /re_gait] [--discovery 30]

Subscribes to /parameter_events and /rosout, waits (up to --discovery s) until the node's
parameter services and /optimize_gait answer, then runs SCRIPT, a JSON list of steps, in order:

    {"list": {"prefixes": [...], "depth": d}}   list_parameters
    {"get": [name, ...]}                         get_parameters; "get": "all" gets every listed name
    {"types": [name, ...]}                       get_parameter_types
    {"describe": [name, ...]}                    describe_parameters; "all" as for get
    {"set": {name: value, ...}}                  set_parameters, each on its own
    {"set_atomically": {name: value, ...}}       set_parameters_atomically
    {"optimize_gait": {field: value}}            one /optimize_gait request (missing: 0/false)
    {"walk": true|false}                         one /walk request
    {"sleep": s}                                 listen for s seconds

A value's JSON type gives the parameter's type (an integer, a float, a string, a bool, a list).
Prints one JSON object: each step's answer, the parameter events of the node, and the /rosout
lines of the node, each tagged with the step running when it arrived.
"""

import argparse
import json
import sys
import time

import rclpy
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

from rcl_interfaces.msg import Log, ParameterEvent
from re_gait_msgs.srv import OptimizeGait
from std_srvs.srv import SetBool

LEVELS = {10: "DEBUG", 20: "INFO", 30: "WARN", 40: "ERROR", 50: "FATAL"}


def value(v):
    """A ParameterValue message as JSON."""
    x = parameter_value_to_python(v)
    if hasattr(x, "tolist"):
        x = x.tolist()
    return {"type": v.type, "value": list(x) if isinstance(x, (list, tuple)) else x}


def descriptor(d):
    return {
        "name": d.name,
        "type": d.type,
        "description": d.description,
        "additional_constraints": d.additional_constraints,
        "read_only": d.read_only,
        "floating_point_range": [[r.from_value, r.to_value] for r in d.floating_point_range],
        "integer_range": [[r.from_value, r.to_value] for r in d.integer_range],
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--script", required=True)
    ap.add_argument("--node", default="/re_gait")
    ap.add_argument("--discovery", type=float, default=30.0)
    args = ap.parse_args()
    with open(args.script) as f:
        script = json.load(f)

    rclpy.init()
    node = rclpy.create_node("re_gait_params_peer")
    step = [-1]
    t0 = time.monotonic()
    events, rosout = [], []

    def on_event(msg):
        if msg.node != args.node:
            return
        events.append({
            "step": step[0],
            "changed": {p.name: value(p.value) for p in msg.changed_parameters},
            "new": [p.name for p in msg.new_parameters],
            "deleted": [p.name for p in msg.deleted_parameters],
        })

    def on_log(msg):
        if msg.name != args.node.rsplit("/", 1)[-1]:
            return
        rosout.append({"step": step[0], "level": LEVELS.get(msg.level, str(msg.level)),
                       "msg": msg.msg})

    events_qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                            history=HistoryPolicy.KEEP_LAST)
    node.create_subscription(ParameterEvent, "/parameter_events", on_event, events_qos)
    rosout_qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL,
                            history=HistoryPolicy.KEEP_LAST)
    node.create_subscription(Log, "/rosout", on_log, rosout_qos)
    params = AsyncParameterClient(node, args.node)
    optimize = node.create_client(OptimizeGait, "/optimize_gait")
    walk = node.create_client(SetBool, "/walk")

    deadline = time.monotonic() + args.discovery
    ready = False
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
        if (params.services_are_ready() and optimize.service_is_ready()
                and walk.service_is_ready()):
            ready = True
            break
    if not ready:
        print(json.dumps({"error": f"the node's services did not appear in {args.discovery} s"}))
        return 1

    def wait(future, timeout=60.0):
        end = time.monotonic() + timeout
        while not future.done() and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        if not future.done():
            raise SystemExit(f"rclpy_params.py: step {step[0]} not answered in {timeout} s")
        return future.result()

    listed = []

    def names_of(spec):
        return listed if spec == "all" else spec

    out = []
    for i, s in enumerate(script):
        step[0] = i
        (kind, arg), = s.items()
        if kind == "list":
            r = wait(params.list_parameters(arg.get("prefixes") or None, arg.get("depth")))
            listed = list(r.result.names)
            out.append({"names": listed, "prefixes": list(r.result.prefixes)})
        elif kind == "get":
            names = names_of(arg)
            r = wait(params.get_parameters(names))
            out.append({n: value(v) for n, v in zip(names, r.values)})
        elif kind == "types":
            r = wait(params.get_parameter_types(arg))
            out.append(list(r.types))
        elif kind == "describe":
            r = wait(params.describe_parameters(names_of(arg)))
            out.append([descriptor(d) for d in r.descriptors])
        elif kind == "set":
            ps = [Parameter(n, value=v) for n, v in arg.items()]
            r = wait(params.set_parameters(ps))
            out.append([{"name": p.name, "successful": x.successful, "reason": x.reason}
                        for p, x in zip(ps, r.results)])
        elif kind == "set_atomically":
            ps = [Parameter(n, value=v) for n, v in arg.items()]
            r = wait(params.set_parameters_atomically(ps))
            out.append({"successful": r.result.successful, "reason": r.result.reason})
        elif kind == "optimize_gait":
            req = OptimizeGait.Request()
            for k, v in arg.items():
                setattr(req, k, v)
            r = wait(optimize.call_async(req), timeout=120.0)
            out.append({f: getattr(r, f) for f in
                        ("success", "message", "feasible", "cost", "iterations", "evaluations",
                         "seed")})
        elif kind == "walk":
            r = wait(walk.call_async(SetBool.Request(data=bool(arg))))
            out.append({"success": r.success, "message": r.message})
        elif kind == "sleep":
            end = time.monotonic() + float(arg)
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.05)
            out.append(None)
        else:
            raise SystemExit(f"rclpy_params.py: unknown step {kind!r}")
    # The last events and log lines.
    step[0] = len(script)
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({"steps": out, "events": events, "rosout": rosout,
                      "elapsed": time.monotonic() - t0}))
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
