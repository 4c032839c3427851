#!/usr/bin/env python3
"""The subscribers of the soak (benches/soak.sh), Cyclone DDS on loopback.

    soak_listen.py --domain D --urdf URDF --rate HZ --out OUT.json --stamps PREFIX --ready FILE
    soak_listen.py --domain D --victim

The main subscriber (default) takes rt/joint_trajectory, rt/zmp and rt/diagnostics, reliable, from
before the node starts until SIGTERM or SIGINT, and works out as it goes, without keeping the
messages:

- the trajectory messages received, and the longest gap between consecutive stamps;
- the values outside the URDF limits (read here with the standard library): a position of any
  point outside [lower, upper], a velocity beyond the velocity limit, or a non-finite value;
- the largest per-tick change as a fraction of the velocity limit: for consecutive trajectory
  messages, max over joints of |dq_j| / (v_lim_j * dt) on point 0, where dt is the difference of
  the /zmp gait_time of the same stamps when both messages belong to one walk (gait_time > 0 on
  both, increasing), else max(dstamp, period);
- the last /diagnostics status (missed ticks and the other counters), and the largest wake-up
  lateness and tick time over all statuses (each status gives those of its own period).

Once the readers exist it writes --ready (the soak starts the node after that). At the end it
writes OUT.json and the stamps received, as little-endian int64 ns, to PREFIX.trajectory and
PREFIX.zmp (for the comparison with the bag).

The victim (--victim) is the reliable subscriber the soak stops (SIGSTOP), resumes and kills: it
takes /joint_trajectory and /zmp, reliable, and throws them away.

With SOAK_BEST_EFFORT=1 in the environment (the node offers the streams best-effort above 273 Hz),
both take the streams best-effort instead; /diagnostics stays reliable.
"""

import ctypes
import json
import os
import signal
import sys
import time
from array import array
from collections import deque

import numpy as np
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.util import duration

from ddslib import DiagnosticArray, JointTrajectory, ZmpState, argument_parser, reader, reliable, wait_set
from peerlib import stamp_ns, urdf_joints

# Reader history: 10 s of the stream at 1 kHz, so a slow take here never overwrites a sample.
DEPTH = 10_000
# A trajectory waits at most this long (s, by arrival) for the /zmp of its stamp.
JOIN_WAIT_S = 1.0
TOL = 1e-9

stopping = False


def stop(*_):
    global stopping
    stopping = True


class Stream:
    """The figures of the trajectory stream, fed message by message in arrival order."""

    def __init__(self, joints, rate):
        self.names = [j[0] for j in joints]
        self.lo = np.array([j[1] for j in joints])
        self.hi = np.array([j[2] for j in joints])
        self.vlim = np.array([j[3] for j in joints])
        self.period = 1.0 / rate
        self.count = 0
        self.outside = 0             # values outside the limits (or non-finite)
        self.outside_messages = 0
        self.problems = []
        self.name_mismatches = 0
        self.points = set()
        self.prev = None             # (stamp, q0, gait_time) of the last message joined
        self.prev_stamp = None       # of the last message received
        self.longest_gap_ns = 0
        self.longest_gap_at = None
        self.backwards = 0           # stamps not after the previous one
        self.gaps_over_2_periods = 0
        self.worst = 0.0             # largest per-tick change / (v_lim dt)
        self.worst_at = None
        self.pairs = 0
        self.pairs_by_gait_time = 0
        self.unjoined = 0            # trajectories whose /zmp never came

    def check_limits(self, stamp, m):
        if list(m.joint_names) != self.names:
            self.name_mismatches += 1
            return None
        self.points.add(len(m.points))
        q = np.array([p.positions for p in m.points], dtype=float)
        v = np.array([p.velocities for p in m.points], dtype=float)
        if q.shape != (len(m.points), len(self.names)) or v.shape != q.shape:
            self.name_mismatches += 1
            return None
        bad = (~np.isfinite(q)) | (~np.isfinite(v)) | (q < self.lo - TOL) | (q > self.hi + TOL) \
            | (np.abs(v) > self.vlim + TOL)
        n = int(bad.sum())
        if n:
            self.outside += n
            self.outside_messages += 1
            if len(self.problems) < 10:
                k, j = np.argwhere(bad)[0]
                self.problems.append(f"stamp {stamp}: point {k} {self.names[j]}: q {q[k, j]}, "
                                     f"v {v[k, j]}, limits [{self.lo[j]}, {self.hi[j]}], "
                                     f"|v| <= {self.vlim[j]}")
        return q[0]

    def arrived(self, stamp):
        self.count += 1
        if self.prev_stamp is not None:
            gap = stamp - self.prev_stamp
            if gap <= 0:
                self.backwards += 1
            if gap > self.longest_gap_ns:
                self.longest_gap_ns = gap
                self.longest_gap_at = stamp
            if gap > 2 * self.period * 1e9:
                self.gaps_over_2_periods += 1
        self.prev_stamp = stamp

    def joined(self, stamp, q0, gait_time):
        """Point 0 of a trajectory with the gait_time of its /zmp (None if it never came)."""
        if gait_time is None:
            self.unjoined += 1
        if self.prev is not None and q0 is not None:
            ps, pq, pg = self.prev
            by_gait_time = pg is not None and gait_time is not None and pg > 0 and gait_time > pg
            dt = gait_time - pg if by_gait_time else max((stamp - ps) * 1e-9, self.period)
            ratio = np.abs(q0 - pq) / (self.vlim * dt)
            j = int(np.argmax(ratio))
            self.pairs += 1
            self.pairs_by_gait_time += by_gait_time
            if ratio[j] > self.worst:
                self.worst = float(ratio[j])
                self.worst_at = {"stamp": stamp, "joint": self.names[j], "dq": float(q0[j] - pq[j]),
                                 "dt_s": dt, "by_gait_time": bool(by_gait_time),
                                 "gait_time": [pg, gait_time]}
        if q0 is not None:
            self.prev = (stamp, q0, gait_time)


def stream_qos(depth):
    """The streams' reader QoS: reliable, or best-effort with SOAK_BEST_EFFORT=1."""
    if os.environ.get("SOAK_BEST_EFFORT") == "1":
        return Qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile,
                   Policy.History.KeepLast(depth))
    return reliable(depth)


def main_subscriber(args):
    stream = Stream(urdf_joints(args.urdf), args.rate)
    dp = DomainParticipant(args.domain)
    qos = stream_qos(DEPTH)
    traj_r = reader(dp, "rt/joint_trajectory", JointTrajectory, qos)
    zmp_r = reader(dp, "rt/zmp", ZmpState, qos)
    diag_r = reader(dp, "rt/diagnostics", DiagnosticArray, reliable(100))
    ws = wait_set(dp, [traj_r, zmp_r, diag_r])
    with open(args.ready, "w") as f:
        f.write("ready\n")

    traj_stamps, zmp_stamps = array("q"), array("q")
    pending = deque()           # (arrival, stamp, q0) waiting for their /zmp
    gait_times = {}             # stamp -> gait_time of /zmp messages not yet joined
    first_arrival = None
    zmp_phases = {}
    walking = 0                 # /zmp messages with gait_time > 0: the node was walking
    diag = {"count": 0, "last": None, "max_level": 0, "first_missed": None, "levels": {}}
    t0 = time.monotonic()
    while True:
        ws.wait(duration(milliseconds=20))
        now = time.monotonic()
        for m in traj_r.take(N=2000):
            if not hasattr(m, "header"):
                continue  # an invalid sample: a writer left
            st = stamp_ns(m.header)
            if first_arrival is None:
                first_arrival = now - t0
            traj_stamps.append(st)
            stream.arrived(st)
            pending.append((now, st, stream.check_limits(st, m)))
        for m in zmp_r.take(N=2000):
            if not hasattr(m, "header"):
                continue
            st = stamp_ns(m.header)
            zmp_stamps.append(st)
            gait_times[st] = m.gait_time
            zmp_phases[int(m.phase)] = zmp_phases.get(int(m.phase), 0) + 1
            walking += m.gait_time > 0
        for m in diag_r.take(N=100):
            if not hasattr(m, "header") or not m.status:
                continue
            s = m.status[0]
            diag["count"] += 1
            diag["max_level"] = max(diag["max_level"], int(s.level))
            diag["levels"][str(int(s.level))] = diag["levels"].get(str(int(s.level)), 0) + 1
            values = {kv.key: kv.value for kv in s.values}
            if diag["first_missed"] is None:
                diag["first_missed"] = values.get("missed_ticks")
            for key in ("max_wake_late_ms", "max_tick_ms"):  # maxima of one status's period
                try:
                    diag[key] = max(diag.get(key, 0.0), float(values.get(key, "nan")))
                except ValueError:
                    pass
            diag["last"] = {"level": int(s.level), "message": s.message, "values": values}
        # Join each trajectory with the /zmp of its stamp, in arrival order.
        while pending and (pending[0][1] in gait_times or stopping
                           or now - pending[0][0] > JOIN_WAIT_S):
            _, st, q0 = pending.popleft()
            stream.joined(st, q0, gait_times.pop(st, None))
        if len(gait_times) > 2 * DEPTH:  # /zmp whose trajectory never came
            for st in sorted(gait_times)[:DEPTH]:
                del gait_times[st]
        if stopping and not pending:
            break

    out = {
        "trajectory": {
            "count": stream.count,
            "first_arrival_s": first_arrival,
            "first_stamp": traj_stamps[0] if traj_stamps else None,
            "last_stamp": traj_stamps[-1] if traj_stamps else None,
            "longest_gap_ms": stream.longest_gap_ns * 1e-6,
            "longest_gap_at": stream.longest_gap_at,
            "gaps_over_2_periods": stream.gaps_over_2_periods,
            "stamps_not_increasing": stream.backwards,
            "points_per_message": sorted(stream.points),
            "name_mismatches": stream.name_mismatches,
            "outside_limits": stream.outside,
            "outside_limit_messages": stream.outside_messages,
            "problems": stream.problems,
            "max_change_fraction": stream.worst,
            "max_change_at": stream.worst_at,
            "pairs": stream.pairs,
            "pairs_by_gait_time": stream.pairs_by_gait_time,
            "without_zmp": stream.unjoined,
        },
        "zmp": {"count": len(zmp_stamps), "phases": zmp_phases, "walking": walking},
        "diagnostics": diag,
    }
    with open(args.out, "w") as f:
        json.dump(out, f)
    traj_stamps.tofile(open(args.stamps + ".trajectory", "wb"))
    zmp_stamps.tofile(open(args.stamps + ".zmp", "wb"))
    return 0


def victim(args):
    # Die with the driver that started it, however the driver ends (prctl PR_SET_PDEATHSIG).
    ctypes.CDLL(None).prctl(1, signal.SIGKILL)
    if os.getppid() == 1:
        return 0
    dp = DomainParticipant(args.domain)
    qos = stream_qos(1000)
    readers = [reader(dp, "rt/joint_trajectory", JointTrajectory, qos),
               reader(dp, "rt/zmp", ZmpState, qos)]
    ws = wait_set(dp, readers)
    while not stopping:
        ws.wait(duration(milliseconds=50))
        for r in readers:
            r.take(N=2000)
    return 0


def main():
    ap = argument_parser(__doc__)
    ap.add_argument("--victim", action="store_true")
    ap.add_argument("--urdf")
    ap.add_argument("--rate", type=float)
    ap.add_argument("--out")
    ap.add_argument("--stamps")
    ap.add_argument("--ready")
    args = ap.parse_args()
    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    if args.victim:
        return victim(args)
    if not all((args.urdf, args.rate, args.out, args.stamps, args.ready)):
        ap.error("the main subscriber needs --urdf, --rate, --out, --stamps and --ready")
    return main_subscriber(args)


if __name__ == "__main__":
    sys.exit(main())
