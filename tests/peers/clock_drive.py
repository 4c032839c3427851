#!/usr/bin/env python3
"""A lock-stepped simulator's clock, without the simulation: drives a node that runs with
use_sim_time through /clock (rosgraph_msgs/Clock) from an independent DDS participant (Cyclone DDS
from PyPI), the way a simulator keeps lock-step with it: publish /clock t, wait for the
/joint_trajectory message stamped t, step on. Records every trajectory and /diagnostics message.

    clock_drive.py --domain D --period-ns P --script SCRIPT.json --stream OUT.jsonl

SCRIPT is a JSON list of steps, run in order:
    {"quiet": s}                       publish no clock for s seconds (record what comes)
    {"clock": n, "speed": f}           n readings, one period apart, continuing from the last one
                                       (or from "from_ns" when given: a jump, back or forward);
                                       after each, wait up to "timeout" s (default 5) for the
                                       trajectory stamped with it, then pace the readings at f
                                       times real time (0: as fast as the node answers)
    {"walk": true|false}               call /walk (rmw_cyclonedds mapping); "timeout" s
    {"optimize_gait": {field: value}}  call /optimize_gait; "timeout" s

Prints one JSON object on stdout: per step what was sent and answered (for "clock" steps: the
readings sent, how many of them were answered by a trajectory with that stamp, the first ones
that were not, the stamps received that equal no reading sent in the step, and the wall time);
every /diagnostics status (step, level, message, values); the number of trajectories. OUT.jsonl
gets one line per trajectory: the step, its stamp and point 0's positions.
"""

import json
import sys
import time

from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from ddslib import (Clock, DiagnosticArray, JointTrajectory, SetBoolRequest, Time, argument_parser,
                    gait_request, new_client_id, reader, reliable, response_body,
                    service_endpoints, wait_set)
from peerlib import stamp_ns


def main():
    ap = argument_parser(__doc__)
    ap.add_argument("--period-ns", type=int, required=True)
    ap.add_argument("--script", required=True)
    ap.add_argument("--stream", required=True)
    ap.add_argument("--timeout", type=float, default=20.0, help="discovery, s")
    args = ap.parse_args()
    with open(args.script) as f:
        steps = json.load(f)

    dp = DomainParticipant(args.domain)
    clock_w = DataWriter(dp, Topic(dp, "rt/clock", Clock), qos=reliable(100))
    traj_r = reader(dp, "rt/joint_trajectory", JointTrajectory, reliable(4000))
    diag_r = reader(dp, "rt/diagnostics", DiagnosticArray, reliable(100))
    srv = {s: service_endpoints(dp, s, reliable(10)) for s in ("walk", "optimize_gait")}
    ws = wait_set(dp, [traj_r, diag_r] + [r for _, r in srv.values()])
    client_id = new_client_id()
    seq = 0
    step = -1
    stamps = []       # (step, stamp_ns) of every trajectory, in arrival order
    lines = []
    diags = []
    answers = {}
    t_begin = time.monotonic()

    def pump(wait_ms=5):
        ws.wait(duration(milliseconds=wait_ms))
        for m in traj_r.take(N=1000):
            if hasattr(m, "header"):
                st = stamp_ns(m.header)
                stamps.append((step, st))
                lines.append({"step": step, "stamp": st, "q": list(m.points[0].positions)})
        for m in diag_r.take(N=100):
            if hasattr(m, "header"):
                for s in m.status:
                    diags.append({"step": step, "stamp": stamp_ns(m.header), "level": int(s.level),
                                  "message": s.message,
                                  "values": {kv.key: kv.value for kv in s.values}})
        for name, (_, r) in srv.items():
            for m in r.take(N=10):
                if getattr(m, "client_id", None) == client_id:
                    answers[(name, m.sequence)] = response_body(m)

    def fail(msg):
        print(json.dumps({"error": msg}))
        return 2

    # Discovery: the node's /clock reader, its stream and both services matched.
    deadline = t_begin + args.timeout
    while not (clock_w.get_matched_subscriptions()
               and traj_r.get_matched_publications()
               and all(w.get_matched_subscriptions() and r.get_matched_publications()
                       for w, r in srv.values())):
        if time.monotonic() > deadline:
            return fail("no node matched (/clock, /joint_trajectory and the services)")
        pump(50)
    end = time.monotonic() + 0.3
    while time.monotonic() < end:
        pump()

    log = []
    last_ns = None
    for step, s in enumerate(steps):
        entry = {"step": s}
        began = time.monotonic()
        if "quiet" in s:
            end = began + float(s["quiet"])
            while time.monotonic() < end:
                pump()
        elif "clock" in s:
            n, speed = int(s["clock"]), float(s.get("speed", 1.0))
            timeout = float(s.get("timeout", 5.0))
            first = int(s["from_ns"]) if "from_ns" in s else (
                0 if last_ns is None else last_ns + args.period_ns)
            sent, answered, unanswered = [], 0, []
            for i in range(n):
                t = first + i * args.period_ns
                clock_w.write(Clock(Time(t // 1_000_000_000, t % 1_000_000_000)))
                sent.append(t)
                last_ns = t
                end = time.monotonic() + timeout
                while not any(st == t for _, st in stamps[-50:]) and time.monotonic() < end:
                    pump(1)
                if any(st == t for _, st in stamps[-50:]):
                    answered += 1
                elif len(unanswered) < 10:
                    unanswered.append(t)
                if speed > 0:
                    due = began + (i + 1) * args.period_ns * 1e-9 / speed
                    while time.monotonic() < due:
                        pump(1)
            # Let a late duplicate or stray message show before the step ends.
            end = time.monotonic() + 0.1
            while time.monotonic() < end:
                pump()
            sent_set = set(sent)
            mine = [st for i, st in stamps if i == step]
            entry.update({
                "sent": len(sent), "answered": answered, "unanswered": unanswered,
                "received": len(mine),
                "stray": [st for st in mine if st not in sent_set][:10],
                "duplicates": len(mine) - len(set(mine)),
                "first_ns": sent[0] if sent else None, "last_ns": last_ns,
            })
        elif "walk" in s or "optimize_gait" in s:
            name = "walk" if "walk" in s else "optimize_gait"
            seq += 1
            msg = (SetBoolRequest(client_id, seq, bool(s["walk"])) if name == "walk"
                   else gait_request(client_id, seq, s["optimize_gait"]))
            srv[name][0].write(msg)
            end = began + float(s.get("timeout", 10.0))
            while (name, seq) not in answers and time.monotonic() < end:
                pump()
            entry["answered"] = (name, seq) in answers
            entry["response"] = answers.get((name, seq))
        else:
            return fail(f"unknown step {s}")
        entry["wall_s"] = time.monotonic() - began
        log.append(entry)

    with open(args.stream, "w") as f:
        for line in lines:
            f.write(json.dumps(line) + "\n")
    print(json.dumps({"steps": log, "diagnostics": diags, "count": len(stamps)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
