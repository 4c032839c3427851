#!/usr/bin/env python3
"""Generate the two URDF models used by re-gait.

    python3 urdf/make_urdf.py           write robo_erectus.urdf and re_sagittal7.urdf
    python3 urdf/make_urdf.py --check   verify the files on disk (up to date, and
                                        the structural / physical checks below)

Standard library only.  The output is deterministic: running the script again
writes byte-identical files.

Conventions (other code relies on these):
  * x forward, y left, z up.  Every joint origin is a pure translation
    (rpy = 0 0 0), so all link frames are parallel to the root at the zero pose.
  * Zero pose: standing straight, legs vertical, arms hanging down.
  * Axes: yaw joints +z, roll joints +x, pitch joints and knees +y, identical
    on both sides.  Positive knee bends the knee like a human knee.
  * Position limits mirror: roll/yaw right = [-upper_left, -lower_left];
    pitch joints identical on both sides.

Provenance of the numbers:
  [P]  the paper (biped gait optimisation by EDA, Robo-Erectus): 600 mm,
       4.6 kg, 23 DOF (6 per leg, 4 per arm, 1 head, 2 waist), 30 kg cm
       servos, a notebook PC carried on the robot; and the simplified 7-link
       model L_h = 10 cm, L0 = 4 cm, L1 = L2 = 8 cm, L3 = 20 cm,
       M0 = 0.1 kg, M1 = M2 = 0.2 kg, M3 = 1 kg.
  [A]  our assumption.  No public model of the robot exists; these values are
       chosen to be plausible for a kid-size humanoid built from ~60 g hobby
       servos and aluminium brackets, and to meet the [P] totals exactly.
"""

import decimal
import math
import os
import sys
import xml.etree.ElementTree as ET

HERE = os.path.dirname(os.path.abspath(__file__))
BIG_FILE = os.path.join(HERE, "robo_erectus.urdf")
SAG_FILE = os.path.join(HERE, "re_sagittal7.urdf")

SIDES = ("left", "right")

# ---------------------------------------------------------------------------
# Limits common to every joint
# ---------------------------------------------------------------------------
# [P] servo torque 30 kg cm: 0.30 kg m * 9.80665 m/s^2 = 2.942 N m, written 2.94.
EFFORT = 2.94
# [A] a typical hobby servo turns 60 degrees in about 0.2 s with no load:
# (pi / 3) / 0.2 = 5.236 rad/s, rounded to 5.24.
VELOCITY = 5.24

# ---------------------------------------------------------------------------
# Position limits [lower, upper] in rad, written for the LEFT side.
# The right side is derived by the mirror rule (see mirror_limits).
# Signs at the zero pose:
#   hip/ankle/knee pitch about +y: a positive angle swings the lower end
#     backwards, so thigh forward (hip flexion) is negative, knee bend is
#     positive, toes up (dorsiflexion) is negative;
#   left hip roll positive moves the foot outwards (abduction);
#   left ankle roll positive lifts the outer edge of the foot (eversion);
#   left hip yaw positive turns the toes outwards;
#   waist pitch positive tilts the torso forward (the moving part is above
#     the joint); shoulder pitch negative raises the arm forward; left
#     shoulder roll positive raises the arm sideways; elbow pitch negative
#     bends the forearm forward.
# [A] all values: hobby servos turn about +-150 deg (+-2.6 rad); the
# brackets and the neighbouring links reduce that per joint.  The crouched
# stance (hip -0.35, knee 0.7, ankle -0.35), +-0.4 rad of hip/ankle roll and
# +-0.5 rad of hip yaw are all at least 0.2 rad inside.
# ---------------------------------------------------------------------------
LIMITS_LEFT = {
    "hip_yaw": (-0.8, 1.2),
    "hip_roll": (-0.6, 1.0),
    "hip_pitch": (-2.0, 0.7),
    "knee": (-0.05, 2.3),
    "ankle_pitch": (-1.4, 1.0),
    "ankle_roll": (-0.8, 0.6),
    "waist_yaw": (-1.57, 1.57),
    "waist_pitch": (-0.5, 1.2),
    "shoulder_pitch": (-2.5, 1.2),
    "shoulder_roll": (-0.2, 2.4),
    "elbow_yaw": (-1.57, 1.57),
    "elbow_pitch": (-2.3, 0.05),
    "head_yaw": (-1.57, 1.57),
}

AXES = {"yaw": (0.0, 0.0, 1.0), "roll": (1.0, 0.0, 0.0), "pitch": (0.0, 1.0, 0.0)}


def axis_kind(joint_base):
    """Which axis a joint turns about, from its name (knee is a pitch joint)."""
    if joint_base == "knee" or joint_base.endswith("pitch"):
        return "pitch"
    if joint_base.endswith("roll"):
        return "roll"
    if joint_base.endswith("yaw"):
        return "yaw"
    raise ValueError(joint_base)


def mirror_limits(joint_base, side):
    lo, hi = LIMITS_LEFT[joint_base]
    if side == "right" and axis_kind(joint_base) in ("roll", "yaw"):
        return (-hi, -lo)
    return (lo, hi)


# ---------------------------------------------------------------------------
# Robo-Erectus (product robot) geometry, all [A] unless marked [P].
# Heights above the floor at the zero pose (soles at z = 0):
#   ankle 0.035, knee 0.155, hip 0.275, pelvis frame 0.305, waist yaw 0.335,
#   waist pitch / torso frame 0.37, neck / head frame 0.52, head top 0.60 [P].
# ---------------------------------------------------------------------------
ANKLE_HEIGHT = 0.035   # [A] ankle axis above the sole
SHANK = 0.12           # [A] knee to ankle
THIGH = 0.12           # [A] hip to knee
HIP_Y = 0.045          # [A] hip point at y = +-0.045: hip spacing 0.09 m
HIP_BELOW_PELVIS = 0.03  # [A] hip point below the pelvis frame
WAIST_YAW_Z = 0.03     # [A] waist yaw above the pelvis frame
WAIST_PITCH_Z = 0.035  # [A] waist pitch above the waist yaw
NECK_Z = 0.15          # [A] head yaw above the torso frame (top of the torso)
SHOULDER_Y = 0.075     # [A] shoulder pitch, just outside the torso side
SHOULDER_Z = 0.125     # [A] shoulder pitch above the torso frame
SHOULDER_ROLL_Y = 0.02  # [A] shoulder roll outboard of shoulder pitch
ELBOW_YAW_Z = 0.07     # [A] elbow yaw below the shoulder roll
ELBOW_PITCH_Z = 0.035  # [A] elbow pitch below the elbow yaw

# [A] kid-size sole: 0.13 long x 0.08 wide x 0.02 thick, its centre 0.01 m in
# front of the ankle (the ankle sits a little behind the middle of the foot).
SOLE_SIZE = (0.13, 0.08, 0.02)
SOLE_FORWARD = 0.01

SERVO = 0.06  # [A] one hobby servo, 55-65 g class

# Each link: list of solid mass boxes (mass, size xyz, centre xyz in the link
# frame) and one visual box (size, centre).  For links made of one box the
# visual box is that box.  The collision box is the visual box, cut back for
# the links in COLLISION_TRIM below.  Left-side values; the right side is the
# mirror image in y.  Masses [A]; they total 4.6 kg [P].
#
# Which servo body each link carries (23 in all [P]):
#   pelvis: both hip yaw servos + waist yaw servo (3)
#   hip_yaw_link: hip roll servo; hip_roll_link: hip pitch servo;
#   thigh: knee servo; shank: ankle pitch servo; ankle_link: ankle roll servo
#   waist_link: waist pitch servo
#   torso: both shoulder pitch servos + head yaw servo (3)
#   shoulder_link: shoulder roll servo; upper_arm: elbow yaw servo;
#   elbow_link: elbow pitch servo
BIG_LINKS = {
    # 3 servos (0.18) + frame and wiring (0.17) in the pelvis box, and the
    # battery pack (0.25, a 2-3 cell LiPo) in front, low in the pelvis.
    "pelvis": {
        "parts": [
            (3 * SERVO + 0.17, (0.10, 0.14, 0.05), (0.0, 0.0, 0.0)),
            (0.25, (0.03, 0.10, 0.03), (0.03, 0.0, 0.0)),
        ],
        "box": ((0.10, 0.14, 0.05), (0.0, 0.0, 0.0)),
    },
    # servo + U bracket, between the pelvis and the hip point
    "hip_yaw_link": {"parts": [(SERVO + 0.03, (0.05, 0.04, 0.03), (0.0, 0.0, 0.01))]},
    # servo + cross block around the hip point (roll and pitch axes meet here)
    "hip_roll_link": {"parts": [(SERVO + 0.06, (0.045, 0.05, 0.045), (0.0, 0.0, 0.0))]},
    # servo + two side plates, hip to knee
    "thigh": {"parts": [(SERVO + 0.11, (0.05, 0.055, THIGH), (0.0, 0.0, -THIGH / 2))]},
    # servo + two side plates, knee to ankle
    "shank": {"parts": [(SERVO + 0.10, (0.05, 0.055, SHANK), (0.0, 0.0, -SHANK / 2))]},
    # servo + cross block around the ankle point
    "ankle_link": {"parts": [(SERVO + 0.04, (0.045, 0.05, 0.04), (0.0, 0.0, 0.0))]},
    # aluminium sole plate, force sensors, rubber pads
    "foot": {"parts": [(0.13, SOLE_SIZE,
                        (SOLE_FORWARD, 0.0, -ANKLE_HEIGHT + SOLE_SIZE[2] / 2))]},
    # servo + bracket between pelvis and torso
    "waist_link": {"parts": [(SERVO + 0.03, (0.05, 0.07, 0.035), (0.0, 0.0, 0.0175))]},
    # chest: 3 servos (0.18) + frame, controller boards, cabling (0.42);
    # backpack: the notebook PC [P] in its carrier on the back (0.95).
    # Heaviest link, 1.55 kg.  The chest is built forward of the waist axis
    # and the battery sits at the front of the pelvis so that the whole-body
    # COM stays within about 5 mm of the ankles in x at the zero pose.
    "torso": {
        "parts": [
            (3 * SERVO + 0.42, (0.08, 0.12, 0.15), (0.015, 0.0, 0.075)),
            (0.95, (0.03, 0.14, 0.14), (-0.04, 0.0, 0.08)),
        ],
        "box": ((0.11, 0.14, 0.15), (0.0, 0.0, 0.075)),
    },
    "shoulder_link": {"parts": [(SERVO + 0.02, (0.04, 0.03, 0.04), (0.0, 0.015, 0.0))]},
    "upper_arm": {"parts": [(SERVO + 0.04, (0.04, 0.035, 0.08), (0.0, 0.0, -0.04))]},
    "elbow_link": {"parts": [(SERVO + 0.02, (0.035, 0.035, 0.04), (0.0, 0.0, -0.02))]},
    # bracket + simple hand
    "forearm": {"parts": [(0.07, (0.035, 0.03, 0.10), (0.0, 0.0, -0.05))]},
    # camera, its bracket and the head shell
    "head": {"parts": [(0.16, (0.07, 0.07, 0.08), (0.0, 0.0, 0.04))]},
}
def trim(box, x=(0.0, 0.0), y=(0.0, 0.0), z=(0.0, 0.0)):
    """The box (size, centre) with (from the - face, from the + face) cut off
    along each axis, m."""
    size, centre = box
    cuts = (x, y, z)
    return (tuple(round(size[k] - cuts[k][0] - cuts[k][1], 12) for k in range(3)),
            tuple(round(centre[k] + (cuts[k][0] - cuts[k][1]) / 2, 12) + 0.0 for k in range(3)))


# Collision boxes.  A link's visual box is its mass box (or its "box" above);
# its collision box is that box with some faces cut back, so that no two
# collision boxes of links more than one joint apart touch anywhere in the
# joint ranges the gait uses.  Simulators (MuJoCo, and most others) skip only
# parent/child pairs; without the cuts the boxes at the compound hip (yaw, roll,
# pitch) and ankle (pitch, roll) overlap at the stand and throughout a walk.
# There the solid boxes stand for brackets that nest around each other (a U
# bracket straddles the cross block, the next U bracket straddles that) and
# whose ends are rounded about the joint axes; a box cannot be rounded, so it
# stops where the rounding starts.  The inertias are still those of the full
# mass boxes (mass_properties reads "parts" only), and the foot boxes, which
# define the soles, are not cut.
# [A] cuts in m, (from the - face, from the + face) per axis, left side:
COLLISION_TRIM = {
    # 15 mm off the bottom: the box now ends 20 mm above the hip points, not
    # 5 mm (the lower part holds the hip yaw servo horns, cut out around the
    # hip yaw brackets).  Clears the rolled hip cross block and the thigh.
    "pelvis": {"z": (0.015, 0.0)},
    # 5 mm off the bottom: the hip yaw bracket ends at the hip point, where its
    # arms hold the roll shaft.  Clears the thigh's upper end at hip flexion.
    "hip_yaw_link": {"z": (0.005, 0.0)},
    # the cross block's core, 0.045 x 0.03 x 0.02 (10 mm off each side in y,
    # 12.5 mm off top and bottom): its shafts run into the brackets around it.
    # Its corners stay below the pelvis box through hip roll.
    "hip_roll_link": {"y": (0.01, 0.01), "z": (0.0125, 0.0125)},
    # 35 mm off the top: the box runs from the knee to 35 mm below the hip
    # point.  Clears the pelvis and hip yaw boxes at hip flexion with roll.
    "thigh": {"z": (0.0, 0.035)},
    # 20 mm off the bottom: the box runs from the knee to 20 mm above the
    # ankle axis, 35 mm above the foot box (was 15 mm, touching it at about
    # 31 deg of ankle dorsiflexion, while the stand is at 32 deg).
    "shank": {"z": (0.02, 0.0)},
}
# Checked by python3 urdf/make_urdf.py --check (zero pose, no rotation) and in
# MuJoCo over a walk and the gait's joint ranges by tests/peers/collision_scan.py.
for _name, _cuts in COLLISION_TRIM.items():
    _spec = BIG_LINKS[_name]
    _box = _spec.get("box", (_spec["parts"][0][1], _spec["parts"][0][2]))
    _spec["collision"] = trim(_box, **_cuts)

BIG_TOTAL_MASS = 4.6   # [P]
BIG_HEIGHT = 0.60      # [P]

# ---------------------------------------------------------------------------
# Paper's simplified 7-link sagittal model [P], feet [A].
# ---------------------------------------------------------------------------
L_H = 0.10   # [P] hip width: hip points at y = +-0.05
L0 = 0.04    # [P] ankle height
L1 = 0.08    # [P] shank
L2 = 0.08    # [P] thigh
L3 = 0.20    # [P] torso, from the hip line upwards
M0 = 0.1     # [P] foot
M1 = 0.2     # [P] shank
M2 = 0.2     # [P] thigh
M3 = 1.0     # [P] torso
# [A] the paper gives no foot length: sole 0.10 x 0.06 x 0.02, bottom at the
# sole frame, centre 0.01 m in front of the ankle.
SAG_SOLE_SIZE = (0.10, 0.06, 0.02)
SAG_SOLE_FORWARD = 0.01
SAG_LINKS = {
    "torso": {"parts": [(M3, (0.06, 0.14, L3), (0.0, 0.0, L3 / 2))]},  # box [A]
    "thigh": {"parts": [(M2, (0.03, 0.03, L2), (0.0, 0.0, -L2 / 2))]},  # box [A]
    "shank": {"parts": [(M1, (0.03, 0.03, L1), (0.0, 0.0, -L1 / 2))]},  # box [A]
    "foot": {"parts": [(M0, SAG_SOLE_SIZE,
                        (SAG_SOLE_FORWARD, 0.0, -L0 + SAG_SOLE_SIZE[2] / 2))]},
}
SAG_TOTAL_MASS = 2.0   # [P] 1 + 2 * (0.2 + 0.2 + 0.1)
SAG_HEIGHT = 0.40      # [P] L0 + L1 + L2 + L3


# ---------------------------------------------------------------------------
# Mass properties
# ---------------------------------------------------------------------------
def mass_properties(parts):
    """Mass, centre of mass and inertia tensor about the COM of a sum of solid
    axis-aligned boxes (parallel-axis theorem).  Returns (m, com, I 3x3)."""
    # rounded to 12 decimals so that 0.18 + 0.42 + 0.95 is written 1.55
    m = round(sum(p[0] for p in parts), 12)
    com = tuple(sum(p[0] * p[2][k] for p in parts) / m for k in range(3))
    inertia = [[0.0] * 3 for _ in range(3)]
    for pm, (sx, sy, sz), c in parts:
        box = (pm / 12.0 * (sy * sy + sz * sz),
               pm / 12.0 * (sx * sx + sz * sz),
               pm / 12.0 * (sx * sx + sy * sy))
        d = [c[k] - com[k] for k in range(3)]
        d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
        for i in range(3):
            for j in range(3):
                term = pm * ((d2 if i == j else 0.0) - d[i] * d[j])
                inertia[i][j] += term + (box[i] if i == j else 0.0)
    return m, com, inertia


def mirror_y(v):
    return (v[0], -v[1], v[2])


def side_link(spec, side):
    """Link spec for one side (right = mirror image of left in y): the mass
    boxes, the visual box ("box") and the collision box (the visual box unless
    trimmed, see COLLISION_TRIM)."""
    parts = spec["parts"]
    box = spec.get("box", (parts[0][1], parts[0][2]) if len(parts) == 1 else None)
    if box is None:
        raise ValueError("multi-box link needs an explicit visual/collision box")
    collision = spec.get("collision", box)
    if side == "right":
        parts = [(pm, size, mirror_y(c)) for pm, size, c in parts]
        box = (box[0], mirror_y(box[1]))
        collision = (collision[0], mirror_y(collision[1]))
    return {"parts": parts, "box": box, "collision": collision}


# ---------------------------------------------------------------------------
# Model description: (links, joints) in file order
# ---------------------------------------------------------------------------
def big_model():
    links = {"pelvis": side_link(BIG_LINKS["pelvis"], "left")}
    joints = []

    def add(name, jtype, parent, child, xyz, base=None, side="left", link_key=None):
        if link_key is not None:
            links[child] = side_link(BIG_LINKS[link_key], side)
        else:
            links[child] = None  # frame only (sole)
        j = {"name": name, "type": jtype, "parent": parent, "child": child,
             "xyz": xyz}
        if jtype == "revolute":
            j["axis"] = AXES[axis_kind(base)]
            j["limits"] = mirror_limits(base, side)
        joints.append(j)

    for side in SIDES:
        sy = 1.0 if side == "left" else -1.0
        s = side + "_"
        add(s + "hip_yaw", "revolute", "pelvis", s + "hip_yaw_link",
            (0.0, sy * HIP_Y, -HIP_BELOW_PELVIS), "hip_yaw", side, "hip_yaw_link")
        add(s + "hip_roll", "revolute", s + "hip_yaw_link", s + "hip_roll_link",
            (0.0, 0.0, 0.0), "hip_roll", side, "hip_roll_link")
        add(s + "hip_pitch", "revolute", s + "hip_roll_link", s + "thigh",
            (0.0, 0.0, 0.0), "hip_pitch", side, "thigh")
        add(s + "knee", "revolute", s + "thigh", s + "shank",
            (0.0, 0.0, -THIGH), "knee", side, "shank")
        add(s + "ankle_pitch", "revolute", s + "shank", s + "ankle_link",
            (0.0, 0.0, -SHANK), "ankle_pitch", side, "ankle_link")
        add(s + "ankle_roll", "revolute", s + "ankle_link", s + "foot",
            (0.0, 0.0, 0.0), "ankle_roll", side, "foot")
        add(s + "sole_joint", "fixed", s + "foot", s + "sole",
            (0.0, 0.0, -ANKLE_HEIGHT))

    add("waist_yaw", "revolute", "pelvis", "waist_link",
        (0.0, 0.0, WAIST_YAW_Z), "waist_yaw", "left", "waist_link")
    add("waist_pitch", "revolute", "waist_link", "torso",
        (0.0, 0.0, WAIST_PITCH_Z), "waist_pitch", "left", "torso")

    for side in SIDES:
        sy = 1.0 if side == "left" else -1.0
        s = side + "_"
        add(s + "shoulder_pitch", "revolute", "torso", s + "shoulder_link",
            (0.0, sy * SHOULDER_Y, SHOULDER_Z), "shoulder_pitch", side, "shoulder_link")
        add(s + "shoulder_roll", "revolute", s + "shoulder_link", s + "upper_arm",
            (0.0, sy * SHOULDER_ROLL_Y, 0.0), "shoulder_roll", side, "upper_arm")
        add(s + "elbow_yaw", "revolute", s + "upper_arm", s + "elbow_link",
            (0.0, 0.0, -ELBOW_YAW_Z), "elbow_yaw", side, "elbow_link")
        add(s + "elbow_pitch", "revolute", s + "elbow_link", s + "forearm",
            (0.0, 0.0, -ELBOW_PITCH_Z), "elbow_pitch", side, "forearm")

    add("head_yaw", "revolute", "torso", "head",
        (0.0, 0.0, NECK_Z), "head_yaw", "left", "head")
    return "robo_erectus", "pelvis", links, joints


def sagittal_model():
    links = {"torso": side_link(SAG_LINKS["torso"], "left")}
    joints = []
    for side in SIDES:
        sy = 1.0 if side == "left" else -1.0
        s = side + "_"
        chain = [
            (s + "hip_pitch", "torso", s + "thigh", (0.0, sy * L_H / 2, 0.0), "hip_pitch", "thigh"),
            (s + "knee", s + "thigh", s + "shank", (0.0, 0.0, -L2), "knee", "shank"),
            (s + "ankle_pitch", s + "shank", s + "foot", (0.0, 0.0, -L1), "ankle_pitch", "foot"),
        ]
        for name, parent, child, xyz, base, key in chain:
            links[child] = side_link(SAG_LINKS[key], side)
            joints.append({"name": name, "type": "revolute", "parent": parent,
                           "child": child, "xyz": xyz, "axis": AXES["pitch"],
                           "limits": mirror_limits(base, side)})
        links[s + "sole"] = None
        joints.append({"name": s + "sole_joint", "type": "fixed", "parent": s + "foot",
                       "child": s + "sole", "xyz": (0.0, 0.0, -L0)})
    return "re_sagittal7", "torso", links, joints


# ---------------------------------------------------------------------------
# URDF text
# ---------------------------------------------------------------------------
def fmt(x):
    """Shortest round-trip digits of a float (Python's repr), but always
    written positionally (0.00001875, not 1.875e-05), and never "-0.0"."""
    x = float(x)
    if x == 0.0:
        return "0.0"
    text = format(decimal.Decimal(repr(x)), "f")
    return text if "." in text else text + ".0"


def vec(v):
    return " ".join(fmt(c) for c in v)


def comment(text):
    if "--" in text or text.endswith("-"):
        raise ValueError("'--' is not allowed in an XML comment: " + text)
    return "<!-- " + text + " -->"


HEADER = {
    "robo_erectus": [
        "Generated by python3 urdf/make_urdf.py. Do not edit by hand: change the script and rerun it.",
        "Robo-Erectus kid-size humanoid, 23 revolute joints. Height 0.60 m and mass 4.6 kg",
        "and 23 DOF are from the paper; the dimensions, masses and limits are our assumptions",
        "(see urdf/README.md). Frames x forward, y left, z up; all joint origins are pure",
        "translations; zero pose = standing straight, arms hanging.",
    ],
    "re_sagittal7": [
        "Generated by python3 urdf/make_urdf.py. Do not edit by hand: change the script and rerun it.",
        "The paper's simplified 7-link biped: L_h 0.10, L0 0.04, L1 = L2 0.08, L3 0.20 m;",
        "M0 0.1, M1 = M2 0.2, M3 1.0 kg; 2.0 kg, 0.40 m. Foot length and all box",
        "cross-sections are our assumptions (see urdf/README.md).",
    ],
}

LIMIT_NOTE = ("effort 2.94 N m = 30 kg cm servo (paper); velocity 5.24 rad/s = "
              "a hobby servo at no load, 60 deg in 0.2 s")


def link_xml(name, spec, out):
    if spec is None:
        out.append('  <link name="%s"/>' % name)
        return
    m, com, inertia = mass_properties(spec["parts"])
    out.append('  <link name="%s">' % name)
    out.append('    <inertial>')
    out.append('      <origin xyz="%s" rpy="0 0 0"/>' % vec(com))
    out.append('      <mass value="%s"/>' % fmt(m))
    out.append('      <inertia ixx="%s" ixy="%s" ixz="%s" iyy="%s" iyz="%s" izz="%s"/>'
               % (fmt(inertia[0][0]), fmt(inertia[0][1]), fmt(inertia[0][2]),
                  fmt(inertia[1][1]), fmt(inertia[1][2]), fmt(inertia[2][2])))
    out.append('    </inertial>')
    for tag in ("visual", "collision"):
        size, centre = spec["box" if tag == "visual" else "collision"]
        out.append('    <%s>' % tag)
        out.append('      <origin xyz="%s" rpy="0 0 0"/>' % vec(centre))
        out.append('      <geometry>')
        out.append('        <box size="%s"/>' % vec(size))
        out.append('      </geometry>')
        out.append('    </%s>' % tag)
    out.append('  </link>')


def joint_xml(j, out):
    out.append('  <joint name="%s" type="%s">' % (j["name"], j["type"]))
    out.append('    <parent link="%s"/>' % j["parent"])
    out.append('    <child link="%s"/>' % j["child"])
    out.append('    <origin xyz="%s" rpy="0 0 0"/>' % vec(j["xyz"]))
    if j["type"] == "revolute":
        lo, hi = j["limits"]
        out.append('    <axis xyz="%s"/>' % vec(j["axis"]))
        out.append('    <limit lower="%s" upper="%s" effort="%s" velocity="%s"/>'
                   % (fmt(lo), fmt(hi), fmt(EFFORT), fmt(VELOCITY)))
    out.append('  </joint>')


def urdf_text(model):
    name, root, links, joints = model
    out = [comment(line) for line in HEADER[name]]
    out.append('<robot name="%s">' % name)
    out.append('  ' + comment(LIMIT_NOTE))
    link_xml(root, links[root], out)
    for j in joints:
        joint_xml(j, out)
        link_xml(j["child"], links[j["child"]], out)
    out.append('</robot>')
    return "\n".join(out) + "\n"


def write_all():
    for path, model in ((BIG_FILE, big_model()), (SAG_FILE, sagittal_model())):
        with open(path, "w", encoding="utf-8", newline="\n") as f:
            f.write(urdf_text(model))
        print("wrote", os.path.relpath(path))


# ---------------------------------------------------------------------------
# Checks (python3 urdf/make_urdf.py --check): parse the files on disk
# ---------------------------------------------------------------------------
def floats(s):
    return tuple(float(t) for t in s.split())


def sym_eigenvalues(a):
    """Eigenvalues of a symmetric 3x3 matrix (closed form), ascending."""
    p1 = a[0][1] ** 2 + a[0][2] ** 2 + a[1][2] ** 2
    q = (a[0][0] + a[1][1] + a[2][2]) / 3.0
    if p1 == 0.0:
        return sorted([a[0][0], a[1][1], a[2][2]])
    p2 = sum((a[i][i] - q) ** 2 for i in range(3)) + 2.0 * p1
    p = math.sqrt(p2 / 6.0)
    b = [[(a[i][j] - (q if i == j else 0.0)) / p for j in range(3)] for i in range(3)]
    detb = (b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[2][1])
            - b[0][1] * (b[1][0] * b[2][2] - b[1][2] * b[2][0])
            + b[0][2] * (b[1][0] * b[2][1] - b[1][1] * b[2][0]))
    r = max(-1.0, min(1.0, detb / 2.0))
    phi = math.acos(r) / 3.0
    e1 = q + 2.0 * p * math.cos(phi)
    e3 = q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)
    e2 = 3.0 * q - e1 - e3
    return sorted([e1, e2, e3])


class Checker:
    def __init__(self):
        self.failures = 0

    def ok(self, cond, what):
        print(("  ok    " if cond else "  FAIL  ") + what)
        if not cond:
            self.failures += 1
        return cond


def parse_urdf(path):
    tree = ET.parse(path)
    robot = tree.getroot()
    links = {}
    for l in robot.findall("link"):
        info = {"inertial": None, "collision": [], "visual": []}
        ine = l.find("inertial")
        if ine is not None:
            t = ine.find("inertia").attrib
            info["inertial"] = {
                "mass": float(ine.find("mass").get("value")),
                "com": floats(ine.find("origin").get("xyz")),
                "rpy": floats(ine.find("origin").get("rpy")),
                "I": [[float(t["ixx"]), float(t["ixy"]), float(t["ixz"])],
                      [float(t["ixy"]), float(t["iyy"]), float(t["iyz"])],
                      [float(t["ixz"]), float(t["iyz"]), float(t["izz"])]],
            }
        for tag in ("collision", "visual"):
            for g in l.findall(tag):
                box = g.find("geometry/box")
                org = g.find("origin")
                info[tag].append({
                    "size": floats(box.get("size")) if box is not None else None,
                    "xyz": floats(org.get("xyz")),
                    "rpy": floats(org.get("rpy")),
                })
        links[l.get("name")] = info
    joints = []
    for j in robot.findall("joint"):
        d = {"name": j.get("name"), "type": j.get("type"),
             "parent": j.find("parent").get("link"),
             "child": j.find("child").get("link"),
             "xyz": floats(j.find("origin").get("xyz")),
             "rpy": floats(j.find("origin").get("rpy"))}
        if j.find("axis") is not None:
            d["axis"] = floats(j.find("axis").get("xyz"))
        lim = j.find("limit")
        if lim is not None:
            d["limit"] = {k: float(v) for k, v in lim.attrib.items()}
        joints.append(d)
    return robot.get("name"), links, joints


ZERO_POSE_CLEARANCE = 0.005  # m


def check_common(c, path, expected_names, root_name, total_mass, height,
                 sole_gap_min, pitch_only):
    name, links, joints = parse_urdf(path)
    print("%s (robot %s)" % (os.path.relpath(path), name))
    with open(path, encoding="utf-8") as f:
        c.ok(f.read().startswith("<!-- Generated by python3 urdf/make_urdf.py"),
             "file starts with the generated-by comment")

    names = [j["name"] for j in joints]
    c.ok(names == expected_names, "joint names and order (%d joints)" % len(names))
    rev = [j for j in joints if j["type"] == "revolute"]
    fixed = [j for j in joints if j["type"] == "fixed"]
    c.ok(len(rev) == len(expected_names) - 2, "%d revolute joints" % len(rev))
    c.ok(sorted(j["name"] for j in fixed) == ["left_sole_joint", "right_sole_joint"],
         "only fixed joints are the two sole joints")
    c.ok(all(j["type"] in ("revolute", "fixed") for j in joints), "no other joint types")
    c.ok(all(j["rpy"] == (0.0, 0.0, 0.0) for j in joints), "all joint origins rpy = 0 0 0")

    # tree structure
    children = [j["child"] for j in joints]
    c.ok(len(children) == len(set(children)), "each child link has exactly one parent")
    c.ok(all(j["parent"] in links and j["child"] in links for j in joints),
         "joints reference existing links")
    roots = [l for l in links if l not in children]
    c.ok(roots == [root_name], "single root link: %s" % roots)
    parent_of = {j["child"]: j for j in joints}

    def depth_ok(l):
        hops = 0
        while l in parent_of:
            l = parent_of[l]["parent"]
            hops += 1
            if hops > len(links):
                return False
        return l == root_name
    c.ok(all(depth_ok(l) for l in links), "every link reaches the root (no cycles)")

    # axes
    def base(n):
        for s in ("left_", "right_"):
            if n.startswith(s):
                return n[len(s):]
        return n
    ax_ok = all(j["axis"] == AXES[axis_kind(base(j["name"]))] for j in rev)
    c.ok(ax_ok, "axes: yaw +z, roll +x, pitch/knee +y, same on both sides")
    if pitch_only:
        c.ok(all(j["axis"] == (0.0, 1.0, 0.0) for j in rev), "all joints pitch about +y")

    # limits
    c.ok(all(j["limit"]["effort"] == 2.94 and j["limit"]["velocity"] == 5.24 for j in rev),
         "effort 2.94 and velocity 5.24 on every revolute joint")
    c.ok(all(-2.6 <= j["limit"]["lower"] < 0.0 < j["limit"]["upper"] <= 2.6 for j in rev),
         "limits within [-2.6, 2.6] and bracket the zero pose")
    by_name = {j["name"]: j for j in joints}
    mirror_ok = True
    for j in rev:
        if not j["name"].startswith("left_"):
            continue
        r = by_name["right_" + j["name"][5:]]
        lo, hi = j["limit"]["lower"], j["limit"]["upper"]
        if axis_kind(base(j["name"])) in ("roll", "yaw"):
            want = (-hi, -lo)
        else:
            want = (lo, hi)
        mirror_ok &= (r["limit"]["lower"], r["limit"]["upper"]) == want
    c.ok(mirror_ok, "right limits mirror the left (roll/yaw negated and swapped, pitch equal)")
    poses = [("hip_pitch", -0.35), ("knee", 0.7), ("ankle_pitch", -0.35),
             ("hip_roll", 0.4), ("hip_roll", -0.4), ("ankle_roll", 0.4),
             ("ankle_roll", -0.4), ("hip_yaw", 0.5), ("hip_yaw", -0.5)]
    margin = min(
        min(q - j["limit"]["lower"], j["limit"]["upper"] - q)
        for b, q in poses for s in SIDES
        for j in [by_name.get(s + "_" + b)] if j is not None)
    c.ok(margin >= 0.15, "crouch (-0.35, 0.7, -0.35), roll +-0.4, yaw +-0.5 inside "
         "the limits, smallest margin %.3f rad" % margin)

    # links: inertial / collision / visual
    massive = [l for l in links if not l.endswith("_sole")]
    soles = [l for l in links if l.endswith("_sole")]
    c.ok(sorted(soles) == ["left_sole", "right_sole"], "two sole links")
    c.ok(all(links[s]["inertial"] is None and not links[s]["collision"]
             and not links[s]["visual"] for s in soles),
         "sole links have no inertial, collision or visual")
    c.ok(all(links[l]["inertial"] is not None and links[l]["inertial"]["mass"] > 0.0
             for l in massive), "every other link has an inertial with positive mass")
    c.ok(all(len(links[l]["collision"]) == 1 and len(links[l]["visual"]) == 1
             and links[l]["collision"][0]["size"] is not None
             and links[l]["visual"][0]["size"] is not None for l in massive),
         "one collision box and one visual box per massive link")

    def within(l):
        b, v = links[l]["collision"][0], links[l]["visual"][0]
        return all(v["xyz"][k] - v["size"][k] / 2 - 1e-12 <= b["xyz"][k] - b["size"][k] / 2
                   and b["xyz"][k] + b["size"][k] / 2 <= v["xyz"][k] + v["size"][k] / 2 + 1e-12
                   for k in range(3))
    trimmed = [l for l in massive if links[l]["collision"][0] != links[l]["visual"][0]]
    c.ok(all(within(l) for l in massive),
         "each collision box lies within its visual box (trimmed: %s)"
         % (", ".join(trimmed) or "none"))
    c.ok(all(links[l]["inertial"]["rpy"] == (0.0, 0.0, 0.0)
             and links[l]["collision"][0]["rpy"] == (0.0, 0.0, 0.0) for l in massive),
         "inertial and collision origins have rpy = 0 0 0")

    def inside(l):
        p = links[l]["inertial"]["com"]
        b = links[l]["collision"][0]
        return all(abs(p[k] - b["xyz"][k]) < b["size"][k] / 2 for k in range(3))
    bad = [l for l in massive if not inside(l)]
    c.ok(not bad, "centre of mass strictly inside the link's collision box %s" % (bad or ""))

    worst_eig, worst_tri, worst_tri_diag = float("inf"), float("inf"), float("inf")
    for l in massive:
        inertia = links[l]["inertial"]["I"]
        e = sym_eigenvalues(inertia)
        worst_eig = min(worst_eig, e[0] / e[2])
        worst_tri = min(worst_tri, (e[0] + e[1] - e[2]) / e[2])
        d = [inertia[k][k] for k in range(3)]
        worst_tri_diag = min(worst_tri_diag,
                             min(d[0] + d[1] - d[2], d[1] + d[2] - d[0],
                                 d[0] + d[2] - d[1]) / max(d))
    c.ok(worst_eig > 0.0, "inertia positive definite (smallest min/max eigenvalue %.4f)"
         % worst_eig)
    c.ok(worst_tri > 0.0 and worst_tri_diag > 0.0,
         "strict triangle inequalities, principal moments (worst %.4f) and diagonal "
         "(worst %.4f), relative to the largest" % (worst_tri, worst_tri_diag))

    m_total = sum(links[l]["inertial"]["mass"] for l in massive)
    c.ok(abs(m_total - total_mass) < 1e-9, "total mass %.12f kg (want %s)"
         % (m_total, total_mass))

    # zero-pose world positions, soles on the floor
    pos = {root_name: (0.0, 0.0, 0.0)}
    for j in joints:  # file order is parent before child
        p = pos[j["parent"]]
        pos[j["child"]] = tuple(p[k] + j["xyz"][k] for k in range(3))
    zs = (pos["left_sole"][2], pos["right_sole"][2])
    c.ok(zs[0] == zs[1], "both soles at the same height")
    shift = -zs[0]
    pos = {l: (p[0], p[1], p[2] + shift) for l, p in pos.items()}

    def world_box(l):
        b = links[l]["collision"][0]
        ctr = tuple(pos[l][k] + b["xyz"][k] for k in range(3))
        return tuple((ctr[k] - b["size"][k] / 2, ctr[k] + b["size"][k] / 2) for k in range(3))
    boxes = {l: world_box(l) for l in massive}
    top = max(b[2][1] for b in boxes.values())
    bottom = min(b[2][0] for b in boxes.values())
    c.ok(abs(top - height) < 1e-9, "standing height (top of the highest box, soles at z = 0) "
         "%.6f m (want %s)" % (top, height))
    c.ok(abs(bottom) < 1e-9, "lowest box face at the floor: %.6f m" % bottom)
    feet_bottom = [boxes[s + "_foot"][2][0] for s in SIDES]
    c.ok(all(abs(z) < 1e-9 for z in feet_bottom), "foot box bottoms at the sole frames (z = 0)")
    c.ok(all(abs(pos[s + "_sole"][0] - pos[s + "_foot"][0]) < 1e-12
             and abs(pos[s + "_sole"][1] - pos[s + "_foot"][1]) < 1e-12 for s in SIDES),
         "sole frames directly below the ankles")
    lf, rf = boxes["left_foot"], boxes["right_foot"]
    gap = lf[1][0] - rf[1][1]
    c.ok(gap >= sole_gap_min, "foot boxes do not overlap, gap in y %.4f m" % gap)

    # Simulators skip only parent/child pairs, so every other pair of collision
    # boxes must be apart (at the zero pose here; tests/peers/collision_scan.py
    # scans the walk's joint ranges in MuJoCo).
    def box_gap(a, b):
        return max(max(a[k][0] - b[k][1], b[k][0] - a[k][1]) for k in range(3))
    near = [(box_gap(boxes[a], boxes[b]), a, b)
            for i, a in enumerate(massive) for b in massive[i + 1:]
            if not (parent_of.get(a, {}).get("parent") == b
                    or parent_of.get(b, {}).get("parent") == a)]
    g, a, b = min(near)
    c.ok(g >= ZERO_POSE_CLEARANCE, "zero pose: collision boxes of links more than one joint "
         "apart are >= %g m apart (closest %s/%s, %.4f m)" % (ZERO_POSE_CLEARANCE, a, b, g))

    com = [sum(links[l]["inertial"]["mass"] * (pos[l][k] + links[l]["inertial"]["com"][k])
               for l in massive) / m_total for k in range(3)]
    root_z = pos[root_name][2]
    hips = [j for j in joints if j["name"].endswith("hip_pitch")]
    hip_pts = [pos[j["child"]] for j in hips]
    info = {
        "height": top, "mass": m_total, "root_z": root_z, "com": com,
        "hip_spacing": hip_pts[0][1] - hip_pts[1][1], "hip_z": hip_pts[0][2],
        "foot_box": links["left_foot"]["collision"][0],
        "foot_world": lf, "gap": gap, "pos": pos, "links": links, "joints": joints,
    }
    com = [round(v, 6) + 0.0 for v in com]  # no "-0.0000" in the printout
    print("  info  root link %s at z = %.4f m; whole-body COM (%.4f, %.4f, %.4f) m; "
          "hip spacing %.4f m, hip height %.4f m"
          % (root_name, root_z, com[0], com[1], com[2], info["hip_spacing"], info["hip_z"]))
    print("  info  left foot box x [%.4f, %.4f], y [%.4f, %.4f]; left sole frame x %.4f"
          % (lf[0][0], lf[0][1], lf[1][0], lf[1][1], pos["left_sole"][0]))
    return info


def check_chain_geometry(c, joints, leg, thigh, shank, ankle):
    by = {j["name"]: j for j in joints}
    ok = True
    for s in SIDES:
        p = s + "_"
        if leg == "full":
            ok &= by[p + "hip_roll"]["xyz"] == (0.0, 0.0, 0.0)
            ok &= by[p + "hip_pitch"]["xyz"] == (0.0, 0.0, 0.0)
            ok &= by[p + "ankle_roll"]["xyz"] == (0.0, 0.0, 0.0)
        ok &= by[p + "knee"]["xyz"] == (0.0, 0.0, -thigh)
        ok &= by[p + "ankle_pitch"]["xyz"] == (0.0, 0.0, -shank)
        ok &= by[p + "sole_joint"]["xyz"] == (0.0, 0.0, -ankle)
    c.ok(ok, "leg chain origins: hip axes meet, knee 0 0 -%s, ankle 0 0 -%s, sole 0 0 -%s"
         % (thigh, shank, ankle))


def big_expected_names():
    names = []
    for s in SIDES:
        names += [s + "_" + n for n in ("hip_yaw", "hip_roll", "hip_pitch", "knee",
                                        "ankle_pitch", "ankle_roll", "sole_joint")]
    names += ["waist_yaw", "waist_pitch"]
    for s in SIDES:
        names += [s + "_" + n for n in ("shoulder_pitch", "shoulder_roll",
                                        "elbow_yaw", "elbow_pitch")]
    names += ["head_yaw"]
    return names


def sag_expected_names():
    names = []
    for s in SIDES:
        names += [s + "_" + n for n in ("hip_pitch", "knee", "ankle_pitch", "sole_joint")]
    return names


def check_all():
    c = Checker()
    for path, model in ((BIG_FILE, big_model()), (SAG_FILE, sagittal_model())):
        with open(path, encoding="utf-8") as f:
            c.ok(f.read() == urdf_text(model),
                 "%s is up to date with the generator" % os.path.relpath(path))

    big = check_common(c, BIG_FILE, big_expected_names(), "pelvis", BIG_TOTAL_MASS,
                       BIG_HEIGHT, 0.005, False)
    check_chain_geometry(c, big["joints"], "full", THIGH, SHANK, ANKLE_HEIGHT)
    fb = big["foot_box"]
    c.ok(fb["size"] == SOLE_SIZE and abs(fb["xyz"][0] - SOLE_FORWARD) < 1e-12
         and fb["xyz"][1] == 0.0, "foot box %s, centre %.3f m ahead of the ankle"
         % (fb["size"], fb["xyz"][0]))
    c.ok(0.08 <= big["hip_spacing"] <= 0.09, "hip spacing %.3f m in [0.08, 0.09]"
         % big["hip_spacing"])
    torso_m = big["links"]["torso"]["inertial"]["mass"]
    heaviest = max(big["links"], key=lambda l: (big["links"][l]["inertial"] or {"mass": 0})["mass"])
    c.ok(heaviest == "torso" and 1.3 <= torso_m <= 1.6,
         "torso is the heaviest link, %.3f kg" % torso_m)

    sag = check_common(c, SAG_FILE, sag_expected_names(), "torso", SAG_TOTAL_MASS,
                       SAG_HEIGHT, 0.005, True)
    check_chain_geometry(c, sag["joints"], "sagittal", L2, L1, L0)
    sl = sag["links"]
    c.ok(sl["torso"]["inertial"]["mass"] == M3
         and all(sl[s + "_thigh"]["inertial"]["mass"] == M2
                 and sl[s + "_shank"]["inertial"]["mass"] == M1
                 and sl[s + "_foot"]["inertial"]["mass"] == M0 for s in SIDES),
         "paper masses M3 1.0, M2 0.2, M1 0.2, M0 0.1 kg")
    tb = sl["torso"]["collision"][0]
    c.ok(abs(tb["xyz"][2] - tb["size"][2] / 2) < 1e-12 and tb["size"][2] == L3,
         "torso box from the hip line up %.2f m" % L3)
    c.ok(abs(sag["hip_spacing"] - L_H) < 1e-12, "hip width %.2f m" % sag["hip_spacing"])
    sfb = sag["foot_box"]
    c.ok(sfb["size"] == SAG_SOLE_SIZE and abs(sfb["xyz"][0] - SAG_SOLE_FORWARD) < 1e-12
         and sfb["xyz"][1] == 0.0, "foot box %s (assumed), centre %.3f m ahead of the ankle"
         % (sfb["size"], sfb["xyz"][0]))

    # big-robot table
    print("robo_erectus links (mass kg, collision box size m, its centre m, COM m in the link frame):")
    for l, info in big["links"].items():
        if info["inertial"] is None:
            continue
        b = info["collision"][0]
        print("  %-20s %6.3f  %-22s %-26s %s" % (
            l, info["inertial"]["mass"], "x".join("%g" % v for v in b["size"]),
            "(%s)" % ", ".join("%g" % v for v in b["xyz"]),
            "(%s)" % ", ".join("%.4f" % v for v in info["inertial"]["com"])))
    print("FAILURES: %d" % c.failures if c.failures else "ALL CHECKS PASSED")
    return c.failures == 0


def main(argv):
    if argv[1:] == ["--check"]:
        return 0 if check_all() else 1
    if argv[1:]:
        print(__doc__)
        return 2
    write_all()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
