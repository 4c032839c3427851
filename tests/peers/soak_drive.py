#!/usr/bin/env python3
"""The driver of the soak (benches/soak.sh), Cyclone DDS on loopback, Cyclone service mapping.

    soak_drive.py --domain D --duration S --out OUT.json [--gait-every S] [--bad N]

Once the node's services are matched it runs for --duration s, on one schedule:

- /optimize_gait with apply at 0 s and every --gait-every s after (--iterations, seeds 1, 2, ...),
  so the node walks the whole time and switches gait mid-walk;
- --bad bad requests spread evenly over the run: well-formed /optimize_gait requests with a value
  out of bounds or not finite (each must be refused, its message naming the field), and one in
  --malformed-every of them malformed: a request cut short after its first field, or the
  request header alone, written through a second participant whose type has the request's DDS
  name but fewer fields (the node cannot read it: it must drop it and log it);
- a reliable subscriber (`soak_listen.py --victim`, a process of its own), started every
  --victim-period s, stopped (SIGSTOP) --victim-stop-at s after it starts for --victim-stop-for s,
  continued (SIGCONT), and killed (SIGKILL) at the end of its period, when the next starts.

Then it waits up to --answer-timeout s for answers still due and prints one JSON object (and
writes it to --out): the answers counted (successes, refusals, unanswered), the refusals' messages
that do not name their field, and the victim's events with their wall-clock times (for matching
them against stamps).
"""

import heapq
import json
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass

from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int64, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from ddslib import argument_parser, gait_request, new_client_id, reliable, response_body, \
    service_endpoints, wait_set


@dataclass
class CutOptimizeGaitRequest(IdlStruct, typename="re_gait_msgs::srv::dds_::OptimizeGait_Request_"):
    """An /optimize_gait request cut off after step_length: 28 bytes where the node reads 88."""
    client_id: uint64
    sequence: int64
    step_length: float64


@dataclass
class HeaderOnlyRequest(IdlStruct, typename="re_gait_msgs::srv::dds_::OptimizeGait_Request_"):
    """The request header alone: no body at all."""
    client_id: uint64
    sequence: int64


# The well-formed bad requests: (request fields, the request field the refusal must name).
BAD = [
    ({"step_length": 0.5}, "step_length"),
    ({"step_length": "nan"}, "step_length"),
    ({"step_length": -0.01}, "step_length"),
    ({"step_height": "inf"}, "step_height"),
    ({"step_height": 0.5}, "step_height"),
    ({"step_period": "-inf"}, "step_period"),
    ({"step_period": 100.0}, "step_period"),
    ({"step_period": -0.5}, "step_period"),
    ({"zmp_weight": 1.5}, "zmp_weight"),
    ({"zmp_weight": "nan"}, "zmp_weight"),
    ({"learning_rate": 2.0}, "learning_rate"),
    ({"learning_rate": "nan"}, "learning_rate"),
    ({"population": 1}, "population"),
    ({"selected": 1}, "selected"),
    ({"population": 10, "selected": 10}, "selected"),
    ({"iterations": 1_000_000_000}, "iterations"),
    ({"population": 10000, "iterations": 100000}, "iterations"),
]


def main():
    ap = argument_parser(__doc__)
    ap.add_argument("--duration", type=float, required=True, help="s")
    ap.add_argument("--out", required=True)
    ap.add_argument("--gait-every", type=float, default=60.0, help="s between applies")
    ap.add_argument("--iterations", type=int, default=5, help="of each apply")
    ap.add_argument("--bad", type=int, default=1000, help="bad requests over the run")
    ap.add_argument("--malformed-every", type=int, default=10,
                    help="one bad request in this many is malformed (0: none)")
    ap.add_argument("--victim-period", type=float, default=30.0, help="s (0: no victim)")
    ap.add_argument("--victim-stop-at", type=float, default=5.0, help="s after it starts")
    ap.add_argument("--victim-stop-for", type=float, default=10.0, help="s")
    ap.add_argument("--answer-timeout", type=float, default=60.0, help="s")
    ap.add_argument("--timeout", type=float, default=20.0, help="discovery, s")
    args = ap.parse_args()
    if args.gait_every <= 0:
        ap.error("--gait-every must be positive")

    dp = DomainParticipant(args.domain)
    qos = reliable(100)
    opt_w, opt_r = service_endpoints(dp, "optimize_gait", qos)
    topic = "rq/optimize_gaitRequest"
    cut_w = DataWriter(dp, Topic(dp, topic, CutOptimizeGaitRequest), qos=qos)
    head_w = DataWriter(dp, Topic(dp, topic, HeaderOnlyRequest), qos=qos)
    ws = wait_set(dp, [opt_r])
    writers = (opt_w, cut_w, head_w)

    client_id = new_client_id()
    seq = 0
    sent = {}        # seq -> (kind, detail, sent at)
    answers = {}     # seq -> (latency, response)

    def pump(wait_s):
        ws.wait(duration(seconds=max(wait_s, 0.0)))
        now = time.monotonic()
        for m in opt_r.take(N=100):
            if getattr(m, "client_id", None) == client_id and m.sequence in sent:
                answers[m.sequence] = (now - sent[m.sequence][2], response_body(m))

    deadline = time.monotonic() + args.timeout
    while not (all(w.get_matched_subscriptions() for w in writers)
               and opt_r.get_matched_publications()):
        if time.monotonic() > deadline:
            print(json.dumps({"error": "the node's /optimize_gait did not match"}))
            return 2
        pump(0.05)
    # The server matches our reply reader in the same discovery round; give it a moment.
    end = time.monotonic() + 0.3
    while time.monotonic() < end:
        pump(0.01)

    events = []      # (time after start, order, kind, argument)
    order = 0

    def at(t, kind, arg=None):
        nonlocal order
        order += 1
        heapq.heappush(events, (t, order, kind, arg))

    k = 0
    while k * args.gait_every < args.duration:
        at(k * args.gait_every, "apply", k + 1)
        k += 1
    span = max(args.duration - 3.0, 1.0)
    for i in range(args.bad):
        at(1.0 + i * span / args.bad, "bad", i)
    c = 0
    while args.victim_period > 0 and c * args.victim_period < args.duration:
        t = c * args.victim_period
        at(t, "victim_start")
        at(t + args.victim_stop_at, "victim_stop")
        at(t + args.victim_stop_at + args.victim_stop_for, "victim_cont")
        c += 1
    at(args.duration, "end")

    victim = None
    victim_log = []  # (event, wall-clock ns, time after start)
    malformed = {"cut": 0, "header_only": 0}
    here = os.path.dirname(os.path.abspath(__file__))

    def victim_event(what):
        victim_log.append({"event": what, "wall_ns": time.time_ns(), "t": time.monotonic() - t0})

    def kill_victim():
        nonlocal victim
        if victim is not None:
            victim.send_signal(signal.SIGKILL)
            victim.wait()
            victim_event("kill")
            victim = None

    t0 = time.monotonic()
    while events:
        t, _, kind, arg = events[0]
        now = time.monotonic() - t0
        if now < t:
            pump(min(t - now, 0.01))
            continue
        heapq.heappop(events)
        if kind == "apply":
            seq += 1
            opt_w.write(gait_request(client_id, seq, {"iterations": args.iterations,
                                                      "seed": arg, "apply": True}))
            sent[seq] = ("apply", arg, time.monotonic())
        elif kind == "bad":
            if args.malformed_every and arg % args.malformed_every == args.malformed_every - 1:
                seq += 1  # never answered: it only moves the sequence on
                if (arg // args.malformed_every) % 2 == 0:
                    cut_w.write(CutOptimizeGaitRequest(client_id, seq, 0.01))
                    malformed["cut"] += 1
                else:
                    head_w.write(HeaderOnlyRequest(client_id, seq))
                    malformed["header_only"] += 1
            else:
                fields, name = BAD[arg % len(BAD)]
                seq += 1
                opt_w.write(gait_request(client_id, seq, fields))
                sent[seq] = ("bad", (fields, name), time.monotonic())
        elif kind == "victim_start":
            kill_victim()
            victim = subprocess.Popen(
                [sys.executable, os.path.join(here, "soak_listen.py"), "--victim",
                 "--domain", str(args.domain)], stdin=subprocess.DEVNULL)
            victim_event("start")
        elif kind == "victim_stop" and victim is not None:
            victim.send_signal(signal.SIGSTOP)
            victim_event("stop")
        elif kind == "victim_cont" and victim is not None:
            victim.send_signal(signal.SIGCONT)
            victim_event("cont")
        elif kind == "end":
            kill_victim()
    run_s = time.monotonic() - t0

    end = time.monotonic() + args.answer_timeout
    while time.monotonic() < end and any(s not in answers for s in sent):
        pump(0.02)

    applies, bad = [], {"sent": 0, "answered": 0, "refused": 0, "accepted": 0,
                        "not_naming_field": [], "examples": {}}
    for s, (kind, detail, _) in sorted(sent.items()):
        got = answers.get(s)
        if kind == "apply":
            e = {"seed": detail, "answered": got is not None}
            if got:
                r = got[1]
                e.update(latency_s=got[0], success=r["success"], message=r["message"],
                         feasible=r["feasible"], cost=r["cost"] if math.isfinite(r["cost"]) else None)
            applies.append(e)
            continue
        fields, name = detail
        bad["sent"] += 1
        if got is None:
            continue
        bad["answered"] += 1
        r = got[1]
        if r["success"]:
            bad["accepted"] += 1
            continue
        bad["refused"] += 1
        if name not in r["message"] and len(bad["not_naming_field"]) < 10:
            bad["not_naming_field"].append({"request": fields, "message": r["message"]})
        key = json.dumps(fields)
        if key not in bad["examples"]:
            bad["examples"][key] = r["message"]
    bad["unanswered"] = bad["sent"] - bad["answered"]
    ok = [a for a in applies if a.get("success")]
    out = {
        "run_s": run_s,
        "applies": {"sent": len(applies), "answered": sum(a["answered"] for a in applies),
                    "succeeded": len(ok), "refused": sum(a.get("success") is False for a in applies),
                    "each": applies},
        "bad": bad,
        "malformed": {"sent": sum(malformed.values()), **malformed},
        "victim": victim_log,
    }
    text = json.dumps(out)
    with open(args.out, "w") as f:
        f.write(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
