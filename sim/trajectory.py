"""Following trajectory_msgs/JointTrajectory points the way ros2_control's
joint_trajectory_controller does, without ROS (numpy only), so it can be tested on its own.

* A message's points are timed by `time_from_start` from its `header.stamp` (a zero stamp means
  "now", the time it was received).
* A new message replaces the one being followed from its start time on; until then the old one
  goes on. Messages are queued by start time, so a follower that runs behind the sender (a loaded
  machine) still takes each in turn.
* Between the state at the start time (the old trajectory's setpoint there, or the measured
  position with zero velocity for the first message) and the first point, and between points:
  cubic Hermite interpolation when the points carry positions and velocities, linear otherwise.
* After the last point, its position is held with zero velocity.
"""

import bisect
import math

import numpy as np

MAX_QUEUED = 4000  # messages waiting for their start time: 40 s of a 100 Hz stream


class Segment:
    """One accepted message: its start time (ns) and knots (times from the start, s)."""

    def __init__(self, start_ns, times, positions, velocities):
        self.start_ns = start_ns
        self.times = times  # (P,), strictly increasing, > 0
        self.positions = positions  # (P, n)
        self.velocities = velocities  # (P, n) or None
        self.before = None  # (q, qd) at time 0, set when it becomes active

    def sample(self, t_ns):
        """Setpoint (q, qd) at t_ns >= start_ns."""
        tau = (t_ns - self.start_ns) * 1e-9
        T = self.times
        if tau >= T[-1]:
            return self.positions[-1].copy(), np.zeros(self.positions.shape[1])
        i = bisect.bisect_right(T, tau)  # T[i-1] <= tau < T[i]
        if i == 0:
            t0, q0, v0 = 0.0, self.before[0], self.before[1]
        else:
            t0, q0 = T[i - 1], self.positions[i - 1]
            v0 = self.velocities[i - 1] if self.velocities is not None else None
        t1, q1 = T[i], self.positions[i]
        h = t1 - t0
        s = (tau - t0) / h if h > 0 else 1.0
        if self.velocities is None:
            return q0 + s * (q1 - q0), (q1 - q0) / h
        v1 = self.velocities[i]
        s2, s3 = s * s, s * s * s
        h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
        q = h00 * q0 + h10 * h * v0 + h01 * q1 + h11 * h * v1
        d00, d10, d01, d11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s
        qd = (d00 * q0 + d01 * q1) / h + d10 * v0 + d11 * v1
        return q, qd


class Follower:
    """The trajectories received, and the setpoint at a given time."""

    def __init__(self, joint_names):
        self.names = list(joint_names)
        self.index = {n: i for i, n in enumerate(self.names)}
        self.queue = []  # segments not yet active, by start time
        self.active = None
        self.accepted = 0
        self.rejected = 0
        self.last_error = None
        self.latest_stamp_ns = None

    def accept(self, stamp_ns, joint_names, points, now_ns):
        """Queue a message. `points`: [(time_from_start s, positions, velocities)]. Returns None,
        or the reason it was refused (counted)."""
        err = self._check(joint_names, points)
        if err:
            self.rejected += 1
            self.last_error = err
            return err
        order = [self.index[n] for n in joint_names]
        n = len(self.names)
        times, pos, vel = [], [], []
        has_vel = all(len(p[2]) == len(joint_names) for p in points)
        for tfs, q, qd in points:
            if times and tfs <= times[-1]:
                continue  # not after the previous point: JTC refuses such a message; skip the knot
            row = np.empty(n)
            row[order] = q
            pos.append(row)
            if has_vel:
                vrow = np.empty(n)
                vrow[order] = qd
                vel.append(vrow)
            times.append(tfs)
        start = stamp_ns if stamp_ns != 0 else now_ns
        seg = Segment(start, np.array(times), np.array(pos), np.array(vel) if has_vel else None)
        if times[0] <= 0:
            # A first point at the start time itself: no interpolation from the state before.
            seg.before = (seg.positions[0], seg.velocities[0] if has_vel else np.zeros(n))
            seg.times = seg.times.copy()
        keys = [s.start_ns for s in self.queue]
        self.queue.insert(bisect.bisect_right(keys, start), seg)
        if len(self.queue) > MAX_QUEUED:
            self.queue.pop(0)
        self.accepted += 1
        if self.latest_stamp_ns is None or stamp_ns > self.latest_stamp_ns:
            self.latest_stamp_ns = stamp_ns
        return None

    def _check(self, joint_names, points):
        if not points:
            return "no points"
        if len(set(joint_names)) != len(joint_names):
            return "a joint named twice in joint_names"
        unknown = [n for n in joint_names if n not in self.index]
        if unknown:
            return f"joints not in the robot: {unknown}"
        missing = [n for n in self.names if n not in set(joint_names)]
        if missing:
            return f"joints missing from joint_names: {missing}"
        for k, (tfs, q, qd) in enumerate(points):
            if len(q) != len(joint_names):
                return f"points[{k}].positions has {len(q)} values for {len(joint_names)} joints"
            if len(qd) not in (0, len(joint_names)):
                return f"points[{k}].velocities has {len(qd)} values for {len(joint_names)} joints"
            if not all(math.isfinite(x) for x in q) or not all(math.isfinite(x) for x in qd):
                return f"points[{k}]: a value that is not finite"
            if not math.isfinite(tfs) or tfs < 0:
                return f"points[{k}].time_from_start = {tfs} s is negative or not finite"
        return None

    def has_started(self):
        return self.active is not None or bool(self.queue)

    def sample(self, t_ns, measured_q):
        """The setpoint (q, qd) at t_ns, or None before any message has started."""
        while self.queue and self.queue[0].start_ns <= t_ns:
            seg = self.queue.pop(0)
            if seg.before is None:
                if self.active is not None:
                    seg.before = self.active.sample(max(seg.start_ns, self.active.start_ns))
                else:
                    seg.before = (np.asarray(measured_q, dtype=float).copy(), np.zeros(len(self.names)))
            self.active = seg
        if self.active is None:
            return None
        return self.active.sample(t_ns)
