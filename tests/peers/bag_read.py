#!/usr/bin/env python3
"""Reads a rosbag2 bag with PyPI rosbags (an independent reader) and prints one JSON object.

Types are decoded only from the definitions stored in the bag (the typestore starts empty), so a
custom type such as re_gait_msgs/msg/ZmpState decodes from the bag's own schema. Reports per
topic: type, count, whether every message decoded, whether header stamps strictly increase and
log times never decrease, the stamps themselves (ns) and the offered QoS; also the rosbags
metadata. With --raw, also the hex of every message's bytes (for byte-for-byte comparisons).
"""

import argparse
import json
import sys
from pathlib import Path

from rosbags.highlevel import AnyReader

from peerlib import stamp_ns


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bag")
    ap.add_argument("--raw", action="store_true")
    args = ap.parse_args()
    out = {"topics": {}, "order": []}
    try:
        with AnyReader([Path(args.bag)]) as reader:
            for c in reader.connections:
                qos = [q.reliability.name.lower() + "/" + q.durability.name.lower()
                       + "/" + q.history.name.lower() + str(q.depth)
                       for q in c.ext.offered_qos_profiles]
                out["topics"][c.topic] = {
                    "type": c.msgtype, "count": 0, "decoded": 0, "stamps": [],
                    "stamps_increase": True, "log_times_nondecreasing": True, "qos": qos,
                    "listed_count": c.msgcount, "raw": [],
                }
            last_log = {}
            for conn, log_time, raw in reader.messages():
                t = out["topics"][conn.topic]
                t["count"] += 1
                msg = reader.deserialize(raw, conn.msgtype)
                t["decoded"] += 1
                st = stamp_ns(msg.header)
                if t["stamps"] and st <= t["stamps"][-1]:
                    t["stamps_increase"] = False
                if conn.topic in last_log and log_time < last_log[conn.topic]:
                    t["log_times_nondecreasing"] = False
                last_log[conn.topic] = log_time
                t["stamps"].append(st)
                if args.raw:
                    t["raw"].append(bytes(raw).hex())
                out["order"].append(conn.topic)
                if conn.msgtype == "re_gait_msgs/msg/ZmpState":
                    t["last_zmp"] = {"phase": msg.phase, "com_z": msg.com_z,
                                     "frame_id": msg.header.frame_id}
                if conn.msgtype == "trajectory_msgs/msg/JointTrajectory":
                    t["joints"] = len(msg.joint_names)
                    t["points"] = len(msg.points)
            out["message_count"] = reader.message_count
            out["duration_ns"] = reader.duration
    except Exception as e:  # the Rust test prints this
        print(json.dumps({"error": f"{type(e).__name__}: {e}"}))
        return 2
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
