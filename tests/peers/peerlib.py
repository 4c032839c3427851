"""What the peer scripts share that needs only the standard library (numpy where a function says
so). The scripts run as `python tests/peers/<script>.py`, which puts this directory on sys.path,
so they import it by name.

The DDS wire types and helpers, which need cyclonedds, are in ddslib.py.
"""

import json
import math
import sys
import xml.etree.ElementTree as ET


def urdf_joints(path):
    """A URDF's actuated joints in file order, read with the standard library (independently of
    the node): (name, lower, upper, velocity), unbounded where the URDF gives no limit."""
    out = []
    for j in ET.parse(path).getroot().findall("joint"):
        kind = j.get("type")
        if kind not in ("revolute", "prismatic", "continuous"):
            continue
        lim = j.find("limit")
        get = lambda k, d: float(lim.get(k, d)) if lim is not None else float(d)
        lo, hi = get("lower", "-inf"), get("upper", "inf")
        if kind == "continuous":
            lo, hi = -math.inf, math.inf
        out.append((j.get("name"), lo, hi, get("velocity", "inf")))
    return out


def stamp_ns(header):
    """A std_msgs/Header's stamp in ns (a Cyclone sample's or a rosbags message's)."""
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def read_walk_csv(path):
    """A walk.csv of `re-gait optimize`: (header names, rows as a 2-D numpy array)."""
    import numpy as np

    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[1] != len(header):
        sys.exit(f"{path}: {data.shape[1]} columns but {len(header)} names in the header")
    return header, data


def print_summary(summary, json_path=None):
    """Print the summary as indented JSON, and write it to json_path too when given."""
    text = json.dumps(summary, indent=1)
    print(text)
    if json_path:
        with open(json_path, "w") as f:
            f.write(text + "\n")
