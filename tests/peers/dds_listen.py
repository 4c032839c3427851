#!/usr/bin/env python3
"""An independent DDS subscriber (Eclipse Cyclone DDS from PyPI) for the node's streams.

Subscribes rt/joint_trajectory (trajectory_msgs/msg/JointTrajectory), rt/zmp
(re_gait_msgs/msg/ZmpState), rt/diagnostics (diagnostic_msgs/msg/DiagnosticArray) and rt/rosout
(rcl_interfaces/msg/Log) with the DDS type names rmw uses, waits for the first trajectory, lets the stream settle for --warmup s, then
records every message arriving in a window of --duration s. Checks every trajectory against the
URDF given with --urdf (read here with the standard library, independently of the node): joint
names in URDF order, positions and velocities inside the URDF limits, all values finite,
time_from_start of point k equal to (k + 1) / --rate. Prints one JSON object on stdout.

The stream readers are reliable (keep-last 4000), or best-effort with --best-effort (a
best-effort reader matches a best-effort or a reliable writer; a reliable one only a reliable
writer); /diagnostics and /rosout are read reliably either way.

Run with CYCLONEDDS_URI pointing at tests/peers/cyclone_lo.xml on loopback.
"""

import json
import math
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.util import duration

from ddslib import DiagnosticArray, JointTrajectory, Log, ZmpState, argument_parser, reader, reliable, wait_set
from peerlib import stamp_ns, urdf_joints


def stats_ms(values):
    """p50, p99, max of a list of seconds, in ms."""
    if not values:
        return None
    v = sorted(values)
    pick = lambda q: v[min(len(v) - 1, int(round(q * (len(v) - 1))))]
    return {"p50": pick(0.5) * 1e3, "p99": pick(0.99) * 1e3, "max": v[-1] * 1e3, "min": v[0] * 1e3}


class Checker:
    """Checks each trajectory; keeps counts and the first few problems."""

    TOL = 1e-9

    def __init__(self, joints, rate):
        self.names = [j[0] for j in joints]
        self.joints = joints
        self.rate = rate
        self.problems = []
        self.violations = 0
        self.name_mismatches = 0
        self.point_counts = set()

    def problem(self, text):
        self.violations += 1
        if len(self.problems) < 10:
            self.problems.append(text)

    def trajectory(self, m):
        if list(m.joint_names) != self.names:
            self.name_mismatches += 1
            if len(self.problems) < 10:
                self.problems.append(f"joint_names {list(m.joint_names)[:3]}... differ from the URDF")
        self.point_counts.add(len(m.points))
        n = len(self.names)
        prev_tfs = -1.0
        for k, p in enumerate(m.points):
            tfs = p.time_from_start.sec + p.time_from_start.nanosec * 1e-9
            if self.rate and abs(tfs - (k + 1) / self.rate) > 1e-6:
                self.problem(f"point {k}: time_from_start {tfs} != {(k + 1) / self.rate}")
            if tfs <= prev_tfs:
                self.problem(f"point {k}: time_from_start not increasing")
            prev_tfs = tfs
            if not (len(p.positions) == len(p.velocities) == len(p.accelerations) == n):
                self.problem(f"point {k}: {len(p.positions)}/{len(p.velocities)}/"
                             f"{len(p.accelerations)} values for {n} joints")
                continue
            for (name, lo, hi, vmax), q, v, a in zip(self.joints, p.positions, p.velocities,
                                                     p.accelerations):
                if not (math.isfinite(q) and math.isfinite(v) and math.isfinite(a)):
                    self.problem(f"{name}: non-finite value")
                elif q < lo - self.TOL or q > hi + self.TOL:
                    self.problem(f"{name}: position {q} outside [{lo}, {hi}]")
                elif abs(v) > vmax + self.TOL:
                    self.problem(f"{name}: velocity {v} beyond {vmax}")


def main():
    ap = argument_parser(__doc__)
    ap.add_argument("--urdf", required=True)
    ap.add_argument("--rate", type=float, required=True, help="expected servo rate, Hz")
    ap.add_argument("--duration", type=float, default=5.0, help="measurement window, s")
    ap.add_argument("--warmup", type=float, default=1.0, help="settling time after the first message, s")
    ap.add_argument("--timeout", type=float, default=20.0, help="wait for the first message, s")
    ap.add_argument("--best-effort", action="store_true", help="best-effort stream readers")
    args = ap.parse_args()

    checker = Checker(urdf_joints(args.urdf), args.rate)
    dp = DomainParticipant(args.domain)
    qos = reliable(4000)
    stream_qos = (Qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile,
                      Policy.History.KeepLast(4000))
                  if args.best_effort else qos)
    readers = {
        "trajectory": reader(dp, "rt/joint_trajectory", JointTrajectory, stream_qos),
        "zmp": reader(dp, "rt/zmp", ZmpState, stream_qos),
        "diagnostics": reader(dp, "rt/diagnostics", DiagnosticArray, qos),
        "rosout": reader(dp, "rt/rosout", Log, qos),
    }
    ws = wait_set(dp, readers.values())

    t_begin = time.monotonic()
    first = None          # arrival of the first trajectory
    window = None         # (start, end) of the measurement window
    arrivals = {"trajectory": [], "zmp": [], "diagnostics": []}   # (arrival, stamp) in the window
    last_diag = None
    diag_history = []     # the servo status values of every /diagnostics in the window
    rosout = []           # (level, name, msg) of every log line seen
    frame_ids = set()
    phases = set()
    while True:
        now = time.monotonic()
        if first is None and now - t_begin > args.timeout:
            print(json.dumps({"error": f"no rt/joint_trajectory within {args.timeout} s"}))
            return 2
        if window is not None and now > window[1] + 0.3:
            break
        ws.wait(duration(milliseconds=20))
        for kind, r in readers.items():
            samples = r.take(N=1000)
            t = time.monotonic()
            for s in samples:
                if kind == "rosout":
                    if hasattr(s, "msg"):
                        rosout.append([int(s.level), s.name, s.msg])
                    continue
                if not hasattr(s, "header"):
                    continue  # an invalid sample: a writer left
                if kind == "trajectory" and first is None:
                    first = t
                    window = (first + args.warmup, first + args.warmup + args.duration)
                in_window = window is not None and window[0] <= t <= window[1]
                if kind == "trajectory":
                    checker.trajectory(s)
                elif kind == "zmp":
                    frame_ids.add(s.header.frame_id)
                    phases.add(int(s.phase))
                    for v in (s.zmp_x, s.zmp_y, s.com_x, s.com_y, s.com_z, s.margin, s.gait_time):
                        if not math.isfinite(v):
                            checker.problem("zmp: non-finite value")
                else:
                    last_diag = s
                    if in_window and s.status:
                        diag_history.append({kv.key: kv.value for kv in s.status[0].values})
                if in_window:
                    arrivals[kind].append((t, stamp_ns(s.header)))

    out = {"window_s": args.duration, "expected_rate_hz": args.rate}
    for kind in ("trajectory", "zmp"):
        a = arrivals[kind]
        stamps = sorted(st for _, st in a)
        times = [t for t, _ in a]
        out[kind] = {
            "count": len(a),
            "arrival_rate_hz": len(a) / args.duration,
            "stamp_rate_hz": (len(stamps) - 1) / ((stamps[-1] - stamps[0]) * 1e-9)
            if len(stamps) > 1 and stamps[-1] > stamps[0] else 0.0,
            "stamp_gap_ms": stats_ms([(b - a_) * 1e-9 for a_, b in zip(stamps, stamps[1:])]),
            "arrival_gap_ms": stats_ms([b - a_ for a_, b in zip(times, times[1:])]),
            "duplicate_stamps": len(stamps) - len(set(stamps)),
            # Stamps are nominal (start + k x period): every gap a whole number of periods.
            "off_period_stamp_gaps": sum(1 for a_, b in zip(stamps, stamps[1:])
                                         if (b - a_) % round(1e9 / args.rate) != 0),
        }
    traj_stamps = [st for _, st in arrivals["trajectory"]]
    zmp_stamps = set(st for _, st in arrivals["zmp"])
    # Leave out the window's edges, where one of a pair may fall outside.
    inner = traj_stamps[5:-5]
    out["zmp_same_stamp_fraction"] = (
        sum(1 for st in inner if st in zmp_stamps) / len(inner) if inner else 0.0)
    out["joint_names"] = checker.names
    out["name_mismatches"] = checker.name_mismatches
    out["limit_violations"] = checker.violations
    out["problems"] = checker.problems
    out["points_per_message"] = sorted(checker.point_counts)
    out["zmp_frame_ids"] = sorted(frame_ids)
    out["zmp_phases"] = sorted(phases)
    out["diagnostics_count"] = len(arrivals["diagnostics"])
    if last_diag is not None and last_diag.status:
        st = last_diag.status[0]
        out["diagnostics"] = {
            "level": int(st.level),
            "name": st.name,
            "message": st.message,
            "values": {kv.key: kv.value for kv in st.values},
        }
    out["diagnostics_history"] = diag_history
    out["rosout"] = rosout
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
