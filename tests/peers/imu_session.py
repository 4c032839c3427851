#!/usr/bin/env python3
"""A torso IMU, without the robot: publishes sensor_msgs/Imu on rt/imu at 100 Hz from an
independent DDS participant (Cyclone DDS from PyPI) with the tilt a script sets, while it calls
the node's services (rmw_cyclonedds mapping) and records /joint_trajectory and /diagnostics.

    imu_session.py --domain D --urdf URDF --script SCRIPT.json

SCRIPT is a JSON list of steps, run in order:
    {"record": s}                      record for s seconds
    {"imu": {"tilt_rad": a}}           from now on the IMU reads a pitch of a rad (and no rate): a
                                       step, which the node should take for a sensor fault
    {"imu": {"tilt_rad": a, "over_s": d}}  tilt from where it is to a rad at a steady pitch rate
                                       over d s (a fall, or standing up); with "mark_above": b
                                       the step's entry says when the first reading past b went
    {"imu": {"nan": true}}             the readings' orientation and rate are NaN
    {"imu": {"stop": true}}            publish nothing (a later "imu" step resumes)
    {"feet": {"left_n": f, "right_n": g}}  from now on publish each foot's contact wrench
                                       (geometry_msgs/WrenchStamped on rt/left_foot/wrench and
                                       rt/right_foot/wrench, with the IMU) with that normal force
                                       at the sole's origin, whatever the walk does
    {"walk": true|false}               call /walk
    {"reset": true}                    call /reset (std_srvs/Trigger)
    {"optimize_gait": {field: value}}  call /optimize_gait
Each call may carry "timeout" (s, default 10).

Prints one JSON object on stdout: per step its start (s since the first step), and for calls the
answer; every trajectory's arrival, step, stamp and point 0's positions and velocities; every
/diagnostics status with its arrival; the largest joint move between consecutive trajectories
as a share of what the URDF velocity limit allows in the time between their stamps.
"""

import json
import math
import sys
import time

from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from ddslib import (SERVICES, DiagnosticArray, Header, Imu, JointTrajectory, Quaternion,
                    SetBoolRequest, Time, TriggerRequest, Vector3, Wrench, WrenchStamped,
                    argument_parser,
                    gait_request, new_client_id, reader, reliable, response_body,
                    service_endpoints, wait_set)
from peerlib import stamp_ns, urdf_joints

IMU_PERIOD = 0.01


def main():
    ap = argument_parser(__doc__)
    ap.add_argument("--urdf", required=True)
    ap.add_argument("--script", required=True)
    ap.add_argument("--timeout", type=float, default=20.0, help="discovery, s")
    args = ap.parse_args()
    with open(args.script) as f:
        steps = json.load(f)
    vmax = [j[3] for j in urdf_joints(args.urdf)]

    dp = DomainParticipant(args.domain)
    imu_w = DataWriter(dp, Topic(dp, "rt/imu", Imu), qos=reliable(10))
    foot_w = [DataWriter(dp, Topic(dp, f"rt/{side}_foot/wrench", WrenchStamped), qos=reliable(10))
              for side in ("left", "right")]
    feet = None      # (left N, right N) while the feet are published
    traj_r = reader(dp, "rt/joint_trajectory", JointTrajectory, reliable(4000))
    diag_r = reader(dp, "rt/diagnostics", DiagnosticArray, reliable(100))
    srv = {s: service_endpoints(dp, s, reliable(10)) for s in SERVICES}
    ws = wait_set(dp, [traj_r, diag_r] + [r for _, r in srv.values()])
    client_id = new_client_id()
    seq = 0
    step = -1
    tilt = 0.0
    ramp = None      # (from, to, start, duration)
    nan = stopped = False
    mark = None      # (threshold, step entry) waiting for the first reading past it
    next_imu = 0.0
    trajs, diags, answers = [], [], {}
    t0 = time.monotonic()

    def publish_imu():
        nonlocal tilt, ramp, mark
        if stopped:
            return
        rate = 0.0
        if ramp is not None:
            a, b, start, d = ramp
            u = min(1.0, (time.monotonic() - start) / d)
            tilt = a + (b - a) * u
            rate = (b - a) / d if u < 1.0 else 0.0
            if u >= 1.0:
                ramp = None
        now = time.time_ns()
        s, c = math.sin(tilt / 2.0), math.cos(tilt / 2.0)
        q = Quaternion(0.0, s, 0.0, c)
        w = Vector3(0.0, rate, 0.0)
        if nan:
            q, w = Quaternion(math.nan, math.nan, math.nan, math.nan), Vector3(math.nan, 0.0, 0.0)
        imu_w.write(Imu(Header(Time(now // 1_000_000_000, now % 1_000_000_000), "imu"), q,
                        [0.0] * 9, w, [0.0] * 9, Vector3(0.0, 0.0, 9.81), [0.0] * 9))
        if feet is not None:
            for writer, fz, frame in zip(foot_w, feet, ("left_sole", "right_sole")):
                writer.write(WrenchStamped(
                    Header(Time(now // 1_000_000_000, now % 1_000_000_000), frame),
                    Wrench(Vector3(0.0, 0.0, fz), Vector3(0.0, 0.0, 0.0))))
        if mark is not None and not nan and tilt > mark[0]:
            mark[1]["crossed"] = time.monotonic() - t0
            mark = None

    def pump(wait_ms=2):
        nonlocal next_imu
        now = time.monotonic()
        if now >= next_imu:
            publish_imu()
            next_imu = max(next_imu + IMU_PERIOD, now)
        ws.wait(duration(milliseconds=wait_ms))
        now = time.monotonic() - t0
        for m in traj_r.take(N=1000):
            if hasattr(m, "header"):
                p = m.points[0]
                trajs.append({"arrival": now, "step": step, "stamp": stamp_ns(m.header),
                              "q": list(p.positions), "v": list(p.velocities)})
        for m in diag_r.take(N=100):
            if hasattr(m, "header"):
                for s in m.status:
                    diags.append({"arrival": now, "step": step, "level": int(s.level),
                                  "message": s.message,
                                  "values": {kv.key: kv.value for kv in s.values}})
        for name, (_, r) in srv.items():
            for m in r.take(N=10):
                if getattr(m, "client_id", None) == client_id:
                    answers[(name, m.sequence)] = response_body(m)

    def fail(msg):
        print(json.dumps({"error": msg}))
        return 2

    deadline = t0 + args.timeout
    while not (imu_w.get_matched_subscriptions() and trajs
               and all(w.get_matched_subscriptions() and r.get_matched_publications()
                       for w, r in srv.values())):
        if time.monotonic() > deadline:
            return fail("no node matched (/imu, /joint_trajectory and the services)")
        pump(20)
    end = time.monotonic() + 0.3
    while time.monotonic() < end:
        pump()

    log = []
    t0 = time.monotonic()
    trajs.clear()
    diags.clear()
    for step, s in enumerate(steps):
        entry = {"step": s, "start": time.monotonic() - t0}
        if "record" in s:
            end = time.monotonic() + float(s["record"])
            while time.monotonic() < end:
                pump()
        elif "imu" in s:
            i = s["imu"]
            nan, stopped = bool(i.get("nan", False)), bool(i.get("stop", False))
            if "tilt_rad" in i:
                if "over_s" in i:
                    ramp = (tilt, float(i["tilt_rad"]), time.monotonic(), float(i["over_s"]))
                else:
                    tilt, ramp = float(i["tilt_rad"]), None
            if "mark_above" in i:
                mark = (float(i["mark_above"]), entry)
            next_imu = 0.0  # publish the new reading now
            entry["start"] = time.monotonic() - t0
            pump()
        elif "feet" in s:
            feet = (float(s["feet"]["left_n"]), float(s["feet"]["right_n"]))
            next_imu = 0.0
            pump()
        elif any(k in s for k in ("walk", "reset", "optimize_gait")):
            name = next(k for k in ("walk", "reset", "optimize_gait") if k in s)
            seq += 1
            if name == "walk":
                msg = SetBoolRequest(client_id, seq, bool(s["walk"]))
            elif name == "reset":
                msg = TriggerRequest(client_id, seq, 0)
            else:
                msg = gait_request(client_id, seq, s["optimize_gait"])
            srv[name][0].write(msg)
            end = time.monotonic() + float(s.get("timeout", 10.0))
            while (name, seq) not in answers and time.monotonic() < end:
                pump()
            entry["answered"] = (name, seq) in answers
            entry["response"] = answers.get((name, seq))
        else:
            return fail(f"unknown step {s}")
        log.append(entry)

    worst = 0.0
    for a, b in zip(trajs, trajs[1:]):
        dt = (b["stamp"] - a["stamp"]) * 1e-9
        if dt <= 0:
            continue
        for qa, qb, v in zip(a["q"], b["q"], vmax):
            worst = max(worst, abs(qb - qa) / (v * dt))
    print(json.dumps({"steps": log, "trajectories": trajs, "diagnostics": diags,
                      "max_rate_share": worst}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
