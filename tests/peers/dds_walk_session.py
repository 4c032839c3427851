#!/usr/bin/env python3
"""A scripted session against the node from an independent DDS participant (Cyclone DDS from PyPI):
records rt/joint_trajectory and rt/zmp the whole time while it calls /optimize_gait and /walk the
way rmw_cyclonedds does (16-byte {uint64 client id, int64 sequence} header before each body).

    dds_walk_session.py --domain D --urdf URDF --script SCRIPT.json --stream OUT.jsonl

SCRIPT is a JSON list of steps, run in order:
    {"record": s}                                   record for s seconds
    {"optimize_gait": {field: value, ...}}          one request (missing fields: 0 / false)
    {"walk": true|false}
    {"busy": [{...}, {...}]}                        two requests written back to back; waits for
                                                    the answer to the second only
    {"signal": N}                                   send signal N to --node-pid, go on at once
    {"truncated": "optimize_gait"|"walk"}           write a request whose body stops after its
                                                    first field (from a second participant, whose
                                                    type of the same name is that short), go on
    {"await": i}                                    wait for the answer of step i (sent with
                                                    "wait": false), filling in step i's entry
Each request step may carry "timeout" (s, default 60) for its answer, and "wait": false to go on
without waiting for it (a later "await" step collects it).

Every trajectory message (point 0: the setpoint; positions, velocities, accelerations) is written
to OUT.jsonl joined with the /zmp message of the same stamp (phase, gait_time), tagged with the
index of the step running when it arrived. Positions and velocities are checked against the URDF
(read here with the standard library). Prints one JSON object on stdout: the answers, counts and
limit problems. Non-float numbers in requests: "nan", "inf", "-inf" as strings.
"""

import json
import math
import os
import sys
import time

from cyclonedds.domain import DomainParticipant
from cyclonedds.util import duration

from dataclasses import dataclass

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int64, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic

from ddslib import (SERVICES, JointTrajectory, SetBoolRequest, ZmpState, argument_parser, gait_request,
                    new_client_id, reader, reliable, response_body, service_endpoints, wait_set)


@dataclass
class ShortGaitRequest(IdlStruct, typename="re_gait_msgs::srv::dds_::OptimizeGait_Request_"):
    """The /optimize_gait request cut after step_length: 8 bytes of its 65-byte body."""
    client_id: uint64
    sequence: int64
    step_length: float64


@dataclass
class ShortWalkRequest(IdlStruct, typename="std_srvs::srv::dds_::SetBool_Request_"):
    """The /walk request without its body."""
    client_id: uint64
    sequence: int64


SHORT = {"optimize_gait": ShortGaitRequest, "walk": ShortWalkRequest}
from peerlib import stamp_ns, urdf_joints


def jsonable(x):
    """NaN and infinities as strings, so the output is strict JSON."""
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items()}
    if isinstance(x, list):
        return [jsonable(v) for v in x]
    return x


def main():
    ap = argument_parser(__doc__)
    ap.add_argument("--urdf", required=True)
    ap.add_argument("--script", required=True, help="JSON file with the steps")
    ap.add_argument("--stream", required=True, help="JSON-lines output of every setpoint")
    ap.add_argument("--timeout", type=float, default=20.0, help="discovery, s")
    ap.add_argument("--node-pid", type=int, default=0, help="whom a signal step signals")
    args = ap.parse_args()
    with open(args.script) as f:
        steps = json.load(f)
    joints = urdf_joints(args.urdf)
    names = [j[0] for j in joints]

    dp = DomainParticipant(args.domain)
    stream_qos = reliable(4000)
    srv_qos = reliable(10)
    traj_r = reader(dp, "rt/joint_trajectory", JointTrajectory, stream_qos)
    zmp_r = reader(dp, "rt/zmp", ZmpState, stream_qos)
    writers, readers = {}, {}
    for s in SERVICES:
        writers[s], readers[s] = service_endpoints(dp, s, srv_qos)
    ws = wait_set(dp, [traj_r, zmp_r] + list(readers.values()))

    client_id = new_client_id()
    seq = 0
    traj = []        # (step, arrival, stamp_ns, q, v, a, joint_names ok)
    zmp = {}         # stamp_ns -> (phase, gait_time)
    answers = {}     # (service, seq) -> (arrival, response dict)
    problems, violations = [], 0
    step = -1        # -1: discovery and the first message
    t_begin = time.monotonic()

    def pump(wait_ms=10):
        nonlocal violations
        ws.wait(duration(milliseconds=wait_ms))
        now = time.monotonic()
        for m in traj_r.take(N=1000):
            if not hasattr(m, "header"):
                continue  # an invalid sample: a writer left
            st = stamp_ns(m.header)
            p = m.points[0]
            ok = list(m.joint_names) == names
            for (n, lo, hi, vmax), q, v in zip(joints, p.positions, p.velocities):
                bad = None
                if not (math.isfinite(q) and math.isfinite(v)):
                    bad = f"{n}: non-finite"
                elif q < lo - 1e-9 or q > hi + 1e-9:
                    bad = f"{n}: position {q} outside [{lo}, {hi}]"
                elif abs(v) > vmax + 1e-9:
                    bad = f"{n}: velocity {v} beyond {vmax}"
                if bad:
                    violations += 1
                    if len(problems) < 10:
                        problems.append(f"stamp {st}: {bad}")
            traj.append((step, now - t_begin, st, list(p.positions), list(p.velocities),
                         list(p.accelerations), ok))
        for m in zmp_r.take(N=1000):
            if hasattr(m, "header"):
                zmp[stamp_ns(m.header)] = (int(m.phase), m.gait_time)
        for s, r in readers.items():
            for m in r.take(N=10):
                if getattr(m, "client_id", None) == client_id:
                    answers[(s, m.sequence)] = (now, response_body(m))

    def fail(msg):
        print(json.dumps({"error": msg}))
        return 2

    deadline = t_begin + args.timeout
    while not (traj and all(w.get_matched_subscriptions() for w in writers.values())
               and all(r.get_matched_publications() for r in readers.values())):
        if time.monotonic() > deadline:
            return fail("no node matched (stream and both services)")
        pump(50)
    # The server matches our reply readers in the same discovery round; give it a moment.
    end = time.monotonic() + 0.3
    while time.monotonic() < end:
        pump()

    log = []
    pending = {}     # step index -> (service, seqs, sent, timeout)
    short_writers = {}

    def collect(entry, service, seqs, sent, timeout):
        end = sent + timeout
        while (service, seqs[-1]) not in answers and time.monotonic() < end:
            pump()
        got = answers.get((service, seqs[-1]))
        if got is None:
            entry["answered"] = False
        else:
            entry["answered"] = True
            entry["latency_s"] = got[0] - sent
            entry["response"] = got[1]
        first = answers.get((service, seqs[0])) if len(seqs) > 1 else None
        if first is not None:
            entry["first_response"] = first[1]

    for step, s in enumerate(steps):
        entry = {"step": s}
        if "record" in s:
            end = time.monotonic() + float(s["record"])
            while time.monotonic() < end:
                pump()
        elif "truncated" in s:
            service = s["truncated"]
            if service not in short_writers:
                dp2 = DomainParticipant(args.domain)
                short_writers[service] = DataWriter(
                    dp2, Topic(dp2, f"rq/{service}Request", SHORT[service]), qos=srv_qos)
                # Let the node's reader match the new writer.
                end = time.monotonic() + 1.0
                while time.monotonic() < end:
                    pump()
            seq += 1
            if service == "walk":
                short_writers[service].write(ShortWalkRequest(client_id, seq))
            else:
                short_writers[service].write(ShortGaitRequest(client_id, seq, 0.05))
            entry["sent_s"] = time.monotonic() - t_begin
        elif "signal" in s:
            os.kill(args.node_pid, int(s["signal"]))
            entry["sent_s"] = time.monotonic() - t_begin
        elif "await" in s:
            i = int(s["await"])
            service, seqs, sent, timeout = pending.pop(i)
            collect(log[i], service, seqs, sent, timeout)
            log[i]["end_s"] = time.monotonic() - t_begin
        else:
            if "walk" in s:
                service, bodies = "walk", [("walk", bool(s["walk"]))]
            elif "optimize_gait" in s:
                service, bodies = "optimize_gait", [("opt", s["optimize_gait"])]
            elif "busy" in s:
                service, bodies = "optimize_gait", [("opt", b) for b in s["busy"]]
            else:
                return fail(f"unknown step {s}")
            seqs = []
            sent = time.monotonic()
            for kind, body in bodies:
                seq += 1
                seqs.append(seq)
                msg = (SetBoolRequest(client_id, seq, body) if kind == "walk"
                       else gait_request(client_id, seq, body))
                writers[service].write(msg)
            timeout = float(s.get("timeout", 60))
            if s.get("wait", True):
                collect(entry, service, seqs, sent, timeout)
            else:
                pending[step] = (service, seqs, sent, timeout)
        entry["end_s"] = time.monotonic() - t_begin
        log.append(entry)
    # Let the last messages of the window arrive.
    end = time.monotonic() + 0.2
    while time.monotonic() < end:
        pump()

    joined = 0
    with open(args.stream, "w") as f:
        for (st_i, arr, st, q, v, a, ok) in traj:
            z = zmp.get(st)
            joined += z is not None
            f.write(json.dumps({"step": st_i, "arrival": arr, "stamp": st, "q": q, "v": v, "a": a,
                                "names_ok": ok, "phase": z[0] if z else None,
                                "gait_time": z[1] if z else None}) + "\n")
    print(json.dumps(jsonable({"steps": log, "count": len(traj), "zmp_joined": joined,
                               "limit_violations": violations, "problems": problems,
                               "joint_names": names})))
    return 0


if __name__ == "__main__":
    sys.exit(main())
