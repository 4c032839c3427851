#!/usr/bin/env python3
"""The node's /optimize_gait action from ROS 2 itself: rclpy's ActionClient over Fast DDS, with
the re_gait_msgs types built from msgs/ by rosidl (tests/peers/setup_ros.sh). Run with the venv's
bin/ros-python, ROS_DOMAIN_ID set and RMW_IMPLEMENTATION=rmw_fastrtps_cpp.

    rclpy_action.py --script SCRIPT.json [--discovery S]

Waits (up to --discovery s) for the action server and the /optimize_gait and /walk services,
then runs SCRIPT, a JSON list of steps, in order:

    {"goal": {field: value}, "name": N}    send a goal (fields by name, missing: 0/false) and wait
                                           for the answer; with "wait": false do not wait for the
                                           result (a later "result" step does)
    {"feedback": N, "count": k}            spin until goal N has had k feedback messages
    {"cancel": N}                          cancel goal N and wait for the cancel's answer
    {"result": N}                          wait for goal N's result
    {"call": {field: value}}               one /optimize_gait service request
    {"walk": true|false}                   one /walk request
    {"record": s}                          spin for s seconds

Steps may carry "timeout" (s, default 60). Feedback is taken twice: through the ActionClient's
callback (what a user sees; rclpy drops a goal's callback when its result arrives) and from a
plain subscription to the action's feedback topic, so that every message the node published
is counted. /diagnostics is recorded throughout.

Prints one JSON object on stdout: for each goal its answer (accepted), the feedback (both ways,
with arrival times), the cancel's answer, the result's status and fields, the times the cancel
was sent and the result arrived; each step's answer; the /diagnostics statuses received, each
with the step it arrived in.
"""

import argparse
import json
import math
import sys
import time

import rclpy
from rclpy.action import ActionClient
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy, DurabilityPolicy

from diagnostic_msgs.msg import DiagnosticArray
from re_gait_msgs.action import OptimizeGait as OptimizeGaitAction
from re_gait_msgs.srv import OptimizeGait
from std_srvs.srv import SetBool


def plain(x):
    """A message field as JSON: messages as dicts, sequences as lists, NaN as a string."""
    if hasattr(x, "get_fields_and_field_types"):
        return {f: plain(getattr(x, f)) for f in x.get_fields_and_field_types()}
    if isinstance(x, (list, tuple)) or hasattr(x, "tolist"):
        return [plain(v) for v in (x.tolist() if hasattr(x, "tolist") else x)]
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    return x


def fill(msg, fields):
    """Set the message's fields by name; an unknown name is an error naming it."""
    known = msg.get_fields_and_field_types()
    for k, v in fields.items():
        if k not in known:
            raise SystemExit(f"rclpy_action.py: {type(msg).__name__} has no field {k!r}")
        if known[k] in ("double", "float") and not isinstance(v, bool):
            v = float(v)
        setattr(msg, k, v)
    return msg


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--script", required=True)
    ap.add_argument("--discovery", type=float, default=20.0)
    args = ap.parse_args()
    with open(args.script) as f:
        script = json.load(f)

    rclpy.init()
    node = rclpy.create_node("re_gait_action_test")
    start = time.monotonic()
    now = lambda: time.monotonic() - start
    step_at = [-1]

    def fail(msg):
        print(json.dumps({"error": msg}))
        sys.exit(1)

    action = ActionClient(node, OptimizeGaitAction, "/optimize_gait")
    opt = node.create_client(OptimizeGait, "/optimize_gait")
    walk = node.create_client(SetBool, "/walk")

    goals = {}   # name -> record
    by_uuid = {}  # bytes(goal id) -> name

    def on_raw_feedback(m):
        name = by_uuid.get(bytes(m.goal_id.uuid))
        if name is not None:
            goals[name]["raw_feedback"].append({"t": now(), **plain(m.feedback)})

    raw_qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)
    node.create_subscription(OptimizeGaitAction.Impl.FeedbackMessage,
                             "/optimize_gait/_action/feedback", on_raw_feedback, raw_qos)
    diagnostics = []

    def on_diag(m):
        for s in m.status:
            if s.name == "re_gait: servo":
                diagnostics.append({"step": step_at[0], "t": now(), "message": s.message,
                                    **{kv.key: kv.value for kv in s.values}})

    diag_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                          history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, diag_qos)

    def spin_until(done, timeout, what):
        end = time.monotonic() + timeout
        while not done():
            if time.monotonic() > end:
                fail(f"{what}: nothing within {timeout} s")
            rclpy.spin_once(node, timeout_sec=0.01)

    deadline = time.monotonic() + args.discovery
    while not (action.server_is_ready() and opt.service_is_ready() and walk.service_is_ready()):
        if time.monotonic() > deadline:
            fail(f"after {args.discovery} s: action server ready {action.server_is_ready()}, "
                 f"services ready {opt.service_is_ready()} {walk.service_is_ready()}")
        rclpy.spin_once(node, timeout_sec=0.1)
    # Let every endpoint of the node match ours (the feedback and status writers too).
    end = time.monotonic() + 0.5
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)

    steps = []
    for i, step in enumerate(script):
        step_at[0] = i
        timeout = step.get("timeout", 60.0)
        out = {"step": i, "start_s": now()}
        if "goal" in step:
            name = step["name"]
            rec = {"feedback": [], "raw_feedback": [], "sent_s": now()}
            goals[name] = rec
            goal = fill(OptimizeGaitAction.Goal(), step["goal"])
            cb = lambda m, rec=rec: rec["feedback"].append({"t": now(), **plain(m.feedback)})
            fut = action.send_goal_async(goal, feedback_callback=cb)
            spin_until(fut.done, timeout, f"goal {name}: the goal's answer")
            handle = fut.result()
            rec["accepted"] = bool(handle.accepted)
            rec["answered_s"] = now()
            rec["handle"] = handle
            if handle.accepted:
                by_uuid[bytes(handle.goal_id.uuid)] = name
                rec["result_future"] = handle.get_result_async()
                if step.get("wait", True):
                    wait_result(rec, name, timeout, spin_until, now)
            out["accepted"] = rec["accepted"]
        elif "feedback" in step:
            rec = goals[step["feedback"]]
            k = step["count"]
            spin_until(lambda: len(rec["raw_feedback"]) >= k, timeout,
                       f"goal {step['feedback']}: {k} feedback")
        elif "cancel" in step:
            rec = goals[step["cancel"]]
            rec["cancel_sent_s"] = now()
            rec["feedback_at_cancel"] = len(rec["raw_feedback"])
            fut = rec["handle"].cancel_goal_async()
            spin_until(fut.done, timeout, "the cancel's answer")
            c = fut.result()
            rec["cancel"] = {"return_code": c.return_code,
                             "goals_canceling": len(c.goals_canceling),
                             "answered_s": now()}
        elif "result" in step:
            name = step["result"]
            wait_result(goals[name], name, timeout, spin_until, now)
        elif "call" in step:
            fut = opt.call_async(fill(OptimizeGait.Request(), step["call"]))
            spin_until(fut.done, timeout, "/optimize_gait's answer")
            out["response"] = plain(fut.result())
        elif "walk" in step:
            fut = walk.call_async(SetBool.Request(data=bool(step["walk"])))
            spin_until(fut.done, timeout, "/walk's answer")
            out["response"] = plain(fut.result())
        elif "record" in step:
            end = time.monotonic() + step["record"]
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.01)
        else:
            fail(f"step {i}: unknown {step}")
        out["end_s"] = now()
        steps.append(out)
    # Late feedback on the plain subscription.
    end = time.monotonic() + 0.3
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.02)

    for rec in goals.values():
        rec.pop("handle", None)
        rec.pop("result_future", None)
    print(json.dumps({"goals": goals, "steps": steps, "diagnostics": diagnostics}))
    node.destroy_node()
    rclpy.shutdown()


def wait_result(rec, name, timeout, spin_until, now):
    fut = rec["result_future"]
    spin_until(fut.done, timeout, f"goal {name}: the result")
    r = fut.result()
    rec["result_s"] = now()
    rec["status"] = r.status
    rec["result"] = plain(r.result)


if __name__ == "__main__":
    main()
