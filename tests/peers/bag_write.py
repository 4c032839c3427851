#!/usr/bin/env python3
"""Writes a rosbag2 bag with PyPI rosbags (an independent writer): /joint_trajectory
(trajectory_msgs/msg/JointTrajectory) and /zmp (re_gait_msgs/msg/ZmpState, registered from the
.msg text given with --zmp-msg). Messages are on an irregular schedule (gaps of 2 to 9 ms), each
header.stamp unique (it is the message's log time). Prints one JSON object: the schedule as
[topic, log_time_ns, stamp_ns] in bag order.
"""

import argparse
import json
import sys
from pathlib import Path

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bag")
    ap.add_argument("--storage", choices=["mcap", "sqlite3"], required=True)
    ap.add_argument("--zmp-msg", required=True, help="path of ZmpState.msg")
    ap.add_argument("--count", type=int, default=400, help="messages per topic")
    args = ap.parse_args()

    ts = get_typestore(Stores.ROS2_HUMBLE)
    zmp_text = Path(args.zmp_msg).read_text()
    ts.register(get_types_from_msg(zmp_text, "re_gait_msgs/msg/ZmpState"))
    T = ts.types
    Time = T["builtin_interfaces/msg/Time"]
    Duration = T["builtin_interfaces/msg/Duration"]
    Header = T["std_msgs/msg/Header"]
    JT = T["trajectory_msgs/msg/JointTrajectory"]
    JTP = T["trajectory_msgs/msg/JointTrajectoryPoint"]
    Zmp = T["re_gait_msgs/msg/ZmpState"]
    import numpy as np

    plugin = StoragePlugin.MCAP if args.storage == "mcap" else StoragePlugin.SQLITE3
    schedule = []
    t = 1_700_000_000_000_000_000
    with Writer(Path(args.bag), version=9, storage_plugin=plugin) as w:
        cj = w.add_connection("/joint_trajectory", JT.__msgtype__, typestore=ts)
        cz = w.add_connection("/zmp", Zmp.__msgtype__, typestore=ts)
        for k in range(args.count):
            t += 2_000_000 + (k * 7919) % 7_000_001   # 2 to 9 ms, irregular
            stamp = Time(sec=t // 1_000_000_000, nanosec=t % 1_000_000_000)
            hdr = Header(stamp=stamp, frame_id="world")
            q = np.array([0.01 * k, -0.02 * k, 0.5], dtype=np.float64)
            pt = JTP(positions=q, velocities=q * 2, accelerations=q * 3,
                     effort=np.array([], dtype=np.float64),
                     time_from_start=Duration(sec=0, nanosec=10_000_000))
            msg = JT(header=hdr, joint_names=["a", "b", "c"], points=[pt])
            w.write(cj, t, ts.serialize_cdr(msg, JT.__msgtype__))
            schedule.append(["/joint_trajectory", t, t])
            t2 = t + 500_000
            z = Zmp(header=Header(stamp=Time(sec=t2 // 1_000_000_000,
                                             nanosec=t2 % 1_000_000_000), frame_id="world"),
                    zmp_x=0.1, zmp_y=0.2, desired_x=0.0, desired_y=0.0, com_x=0.0, com_y=0.0,
                    com_z=0.3, margin=0.01, phase=k % 3, gait_time=k * 0.005)
            w.write(cz, t2, ts.serialize_cdr(z, Zmp.__msgtype__))
            schedule.append(["/zmp", t2, t2])
    print(json.dumps({"schedule": schedule}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
