#!/usr/bin/env python3
"""The simulated robot as a ROS 2 peer: MuJoCo (the model of sim/robot_model.py, the same as the
offline check tests/peers/mujoco_walk.py) driven by /joint_trajectory, publishing the sensors a
real robot's drivers would, and offers /robot_sim/stand_up (std_srvs/Trigger: a handler stands
a fallen robot up). See sim/README.md for the topics, frames, options and the summary.

    robot_sim.py [--urdf URDF] [--lockstep] [--control-rate HZ] [--duration S | --max-steps N]
                 [--trace CSV] [disturbances] [IMU options]

Runs under ROS 2 (rclpy) with mujoco and numpy installed, e.g. the venv of
tests/peers/setup_ros.sh: `$(bash tests/peers/setup_ros.sh | tail -n1) sim/robot_sim.py`.
Prints one JSON summary on stdout at the end (a duration, a step count, a fall, or SIGINT);
progress and problems on stderr. Exit status: 0 after a run (fallen or not: the summary says),
2 for a bad option, 3 when lock-step waited longer than --wait-timeout for a trajectory, 4 when no
trajectory came within --first-timeout.
"""

import argparse
import bisect
import json
import math
import signal
import sys
import threading
import time
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from robot_model import (  # noqa: E402
    DT,
    HEIGHT_FALL_RATIO,
    MIN_AIR_S,
    SETTLE_S,
    SOLES,
    TILT_FALL_DEG,
    FastContacts,
    FloorSteps,
    build_model,
    floor_geoms,
    foot_geom,
    hull,
    lowest_corner,
    margin_fast,
)
from trajectory import Follower  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
G = 9.80665
DEG = math.pi / 180.0

# MPU-6050 (InvenSense datasheet PS-MPU-6000A, rev. 3.4), the IMU of many kid-size robots:
GYRO_NOISE_DENSITY = 0.005 * DEG  # rad/s/sqrt(Hz) (0.005 deg/s/sqrt(Hz), "rate noise spectral density")
ACCEL_NOISE_DENSITY = 400e-6 * G  # m/s^2/sqrt(Hz) (400 ug/sqrt(Hz), "noise power spectral density")
# Constant biases with --imu-bias mpu6050: the datasheet's initial tolerances, applied with a
# fixed sign pattern (a sensor that was never calibrated is the worst case the part allows):
GYRO_BIAS_MPU = np.array([20.0, -20.0, 20.0]) * DEG  # rad/s ("initial ZRO tolerance" +-20 deg/s)
ACCEL_BIAS_MPU = np.array([0.05, -0.05, 0.08]) * G  # m/s^2 ("initial calibration tolerance" +-50 mg x/y, +-80 mg z)
# A gyro bias after the usual start-up calibration (averaging at rest), for --imu-bias calibrated:
GYRO_BIAS_CAL = np.array([0.5, -0.5, 0.3]) * DEG
ACCEL_BIAS_CAL = np.array([0.01, -0.01, 0.02]) * G

CLOCK_REPEAT_S = 0.2  # lock-step: /clock t is sent again this often while no answer has come

DIRECTIONS = {"forward": 0.0, "left": 90.0, "backward": 180.0, "right": 270.0}


def fail(msg):
    print(f"robot_sim: {msg}", file=sys.stderr)
    sys.exit(2)


def parse_push(text):
    """FORCE,DIRECTION,START,DURATION: N, deg or forward|backward|left|right, s, s."""
    parts = text.split(",")
    if len(parts) != 4:
        fail(f"--push {text!r}: expected FORCE_N,DIRECTION,START_S,DURATION_S")
    try:
        force = float(parts[0])
        d = parts[1].strip()
        direction = DIRECTIONS[d] if d in DIRECTIONS else float(d)
        start, duration = float(parts[2]), float(parts[3])
    except ValueError:
        fail(f"--push {text!r}: a field is not a number (direction: degrees or {'|'.join(DIRECTIONS)})")
    if not (0 <= force <= 1000):
        fail(f"--push {text!r}: force = {force} N is out of bounds: must be in [0, 1000] N")
    if not (start >= 0 and math.isfinite(start)):
        fail(f"--push {text!r}: start = {start} s is out of bounds: must be >= 0 s")
    if not (0 < duration <= 10):
        fail(f"--push {text!r}: duration = {duration} s is out of bounds: must be in (0, 10] s")
    return {"force_N": force, "direction_deg": direction, "start_s": start, "duration_s": duration,
            "impulse_Ns": force * duration}


def vec3(text, name):
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        v = []
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        fail(f"{name} {text!r}: expected three finite numbers X,Y,Z")
    return np.array(v)


def args_parser():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--urdf", default=str(REPO / "urdf/robo_erectus.urdf"), help="the robot (default the checked-in Robo-Erectus)")
    ap.add_argument("--lockstep", action="store_true",
                    help="own the time: publish /clock each control period and wait for the trajectory stamped then")
    ap.add_argument("--control-rate", type=float, default=100.0,
                    help="sensor publishing rate, and the lock-step period, Hz (default 100, the node's servo rate)")
    ap.add_argument("--duration", type=float, default=None, help="stop after this much simulated time since the robot was placed, s")
    ap.add_argument("--max-steps", type=int, default=None, help="stop after this many touchdowns")
    ap.add_argument("--no-stop-on-fall", action="store_true", help="go on after a fall (default: stop there)")
    ap.add_argument("--first-timeout", type=float, default=30.0, help="wait this long for the first trajectory, s (default 30)")
    ap.add_argument("--wait-timeout", type=float, default=5.0,
                    help="lock-step: longest wait for the trajectory of a period, s (default 5)")
    ap.add_argument("--start-time", type=float, default=0.0, help="lock-step: the first /clock time, s (default 0)")
    ap.add_argument("--trace", help="write a per-millisecond trace (CSV) here")
    ap.add_argument("--json", help="write the summary here too")
    ap.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    d = ap.add_argument_group("disturbances")
    d.add_argument("--stiffness", type=float, default=1.0,
                   help="servo stiffness scale: kp and kv times this (default 1; e.g. 0.7, 1.4)")
    d.add_argument("--push", action="append", default=[], metavar="F,DIR,START,DUR",
                   help="a push on the torso: force N, direction (deg from +x towards +y, or "
                   "forward|backward|left|right), start s, duration s; repeatable")
    d.add_argument("--push-from", choices=("placement", "walk"), default="placement",
                   help="what a push's start counts from: the placement (default) or the walk's "
                   "start, as /zmp's gait_time tells it (no push before the walk starts)")
    d.add_argument("--floor-steps", type=float, default=0.0, metavar="H",
                   help="a floor of tiles at random heights in [-H, +H], m (e.g. 0.005); 0: flat")
    d.add_argument("--floor-tile", type=float, default=0.1, help="tile size of --floor-steps, m (default 0.1)")
    d.add_argument("--floor-seed", type=int, default=1, help="seed of the tile heights (default 1)")
    d.add_argument("--friction", type=float, default=1.0, help="floor sliding friction (default 1.0; e.g. 0.5)")
    fl = ap.add_argument_group("falls")
    fl.add_argument("--fall-tilt-rad", type=float, default=0.5,
                    help="the true torso tilt the summary's `past_fall_thresholds` times, rad "
                    "(default 0.5, the node's node.fall.tilt_rad)")
    fl.add_argument("--fall-rate-rad-s", type=float, default=3.0,
                    help="... and the true roll/pitch rate, rad/s (default 3.0, node.fall.rate_rad_s)")
    i = ap.add_argument_group("IMU (defaults: an MPU-6050's white noise, no bias)")
    i.add_argument("--imu-noise", choices=("mpu6050", "none"), default="mpu6050",
                   help="white noise: the MPU-6050's densities at the publishing rate, or none")
    i.add_argument("--imu-gyro-noise", type=float, default=None, help="gyro noise, rad/s per sample (overrides --imu-noise)")
    i.add_argument("--imu-accel-noise", type=float, default=None, help="accelerometer noise, m/s^2 per sample (overrides)")
    i.add_argument("--imu-orientation-noise", type=float, default=0.0, help="orientation noise, rad per axis per sample (default 0)")
    i.add_argument("--imu-bias", choices=("none", "calibrated", "mpu6050"), default="none",
                   help="constant biases: none, a calibrated part's residual, or the datasheet's initial tolerance")
    i.add_argument("--imu-gyro-bias", help="gyro bias X,Y,Z rad/s (overrides --imu-bias)")
    i.add_argument("--imu-accel-bias", help="accelerometer bias X,Y,Z m/s^2 (overrides --imu-bias)")
    i.add_argument("--imu-seed", type=int, default=1, help="seed of the IMU noise (default 1)")
    i.add_argument("--imu-dropout-at", type=float, default=None, help="stop publishing /imu at this time, s")
    i.add_argument("--imu-dropout-for", type=float, default=math.inf, help="... for this long, s (default: for good)")
    i.add_argument("--imu-nan-at", type=float, default=None, help="publish NaN in every /imu field from this time, s")
    i.add_argument("--imu-nan-for", type=float, default=math.inf, help="... for this long, s (default: for good)")
    return ap


def check_args(a):
    if not (1 <= a.control_rate <= 1000):
        fail(f"--control-rate = {a.control_rate} Hz is out of bounds: must be in [1, 1000] Hz")
    sub = 1.0 / (a.control_rate * DT)
    if abs(sub - round(sub)) > 1e-9:
        fail(f"--control-rate = {a.control_rate} Hz: the period must be a whole number of 1 ms physics steps")
    if a.duration is not None and not (0 < a.duration <= 3600):
        fail(f"--duration = {a.duration} s is out of bounds: must be in (0, 3600] s")
    if a.max_steps is not None and a.max_steps < 1:
        fail(f"--max-steps = {a.max_steps} is out of bounds: must be >= 1")
    if a.duration is None and a.max_steps is None:
        a.duration = 60.0
    for name in ("first_timeout", "wait_timeout"):
        v = getattr(a, name)
        if not (0 < v <= 600):
            fail(f"--{name.replace('_', '-')} = {v} s is out of bounds: must be in (0, 600] s")
    if not (0 < a.stiffness <= 10):
        fail(f"--stiffness = {a.stiffness} is out of bounds: must be in (0, 10]")
    if not (0 < a.friction <= 10):
        fail(f"--friction = {a.friction} is out of bounds: must be in (0, 10]")
    if not (0 <= a.floor_steps <= 0.05):
        fail(f"--floor-steps = {a.floor_steps} m is out of bounds: must be in [0, 0.05] m")
    for name in ("imu_gyro_noise", "imu_accel_noise"):
        v = getattr(a, name)
        if v is not None and not (0 <= v <= 100):
            fail(f"--{name.replace('_', '-')} = {v} is out of bounds: must be in [0, 100]")
    if not (0 <= a.imu_orientation_noise <= 1):
        fail(f"--imu-orientation-noise = {a.imu_orientation_noise} rad is out of bounds: must be in [0, 1] rad")
    if not (0 < a.fall_tilt_rad <= math.pi):
        fail(f"--fall-tilt-rad = {a.fall_tilt_rad} rad is out of bounds: must be in (0, pi] rad")
    if not (0 < a.fall_rate_rad_s <= 1000):
        fail(f"--fall-rate-rad-s = {a.fall_rate_rad_s} rad/s is out of bounds: must be in (0, 1000] rad/s")
    a.pushes = [parse_push(p) for p in a.push]


class Imu:
    """The IMU model: the true values from MuJoCo's sensors at the `imu` site (pelvis origin,
    pelvis axes), plus constant bias and white noise, with dropout and NaN faults."""

    def __init__(self, a, rate):
        if a.imu_noise == "mpu6050":
            bw = rate / 2.0  # the sampled bandwidth: white noise of density d has sigma d sqrt(rate/2)
            self.gyro_sigma = GYRO_NOISE_DENSITY * math.sqrt(bw)
            self.accel_sigma = ACCEL_NOISE_DENSITY * math.sqrt(bw)
        else:
            self.gyro_sigma = self.accel_sigma = 0.0
        if a.imu_gyro_noise is not None:
            self.gyro_sigma = a.imu_gyro_noise
        if a.imu_accel_noise is not None:
            self.accel_sigma = a.imu_accel_noise
        self.orient_sigma = a.imu_orientation_noise
        bias = {"none": (np.zeros(3), np.zeros(3)), "calibrated": (GYRO_BIAS_CAL, ACCEL_BIAS_CAL),
                "mpu6050": (GYRO_BIAS_MPU, ACCEL_BIAS_MPU)}[a.imu_bias]
        self.gyro_bias = vec3(a.imu_gyro_bias, "--imu-gyro-bias") if a.imu_gyro_bias else bias[0].copy()
        self.accel_bias = vec3(a.imu_accel_bias, "--imu-accel-bias") if a.imu_accel_bias else bias[1].copy()
        self.rng = np.random.default_rng(a.imu_seed)
        self.dropout = (a.imu_dropout_at, a.imu_dropout_at + a.imu_dropout_for) if a.imu_dropout_at is not None else None
        self.nan = (a.imu_nan_at, a.imu_nan_at + a.imu_nan_for) if a.imu_nan_at is not None else None
        self.published = self.dropped = self.nan_sent = 0

    def describe(self):
        return {
            "frame": "pelvis", "gyro_noise_rad_s": self.gyro_sigma, "accel_noise_m_s2": self.accel_sigma,
            "orientation_noise_rad": self.orient_sigma, "gyro_bias_rad_s": self.gyro_bias.tolist(),
            "accel_bias_m_s2": self.accel_bias.tolist(), "dropout_s": list(self.dropout) if self.dropout else None,
            "nan_s": list(self.nan) if self.nan else None,
        }

    def reading(self, quat_wxyz, gyro, accel, t_s):
        """(quaternion wxyz, gyro, accel) as the sensor reports them at t_s, or None (dropout)."""
        if self.dropout and self.dropout[0] <= t_s < self.dropout[1]:
            self.dropped += 1
            return None
        self.published += 1
        if self.nan and self.nan[0] <= t_s < self.nan[1]:
            self.nan_sent += 1
            n = np.full(3, math.nan)
            return np.full(4, math.nan), n, n
        g = gyro + self.gyro_bias + self.rng.normal(0.0, self.gyro_sigma, 3) if self.gyro_sigma else gyro + self.gyro_bias
        acc = accel + self.accel_bias + (self.rng.normal(0.0, self.accel_sigma, 3) if self.accel_sigma else 0.0)
        q = quat_wxyz.copy()
        if self.orient_sigma:
            dq = np.zeros(4)
            mujoco.mju_axisAngle2Quat(dq, *_axis_angle(self.rng.normal(0.0, self.orient_sigma, 3)))
            out = np.zeros(4)
            mujoco.mju_mulQuat(out, q, dq)
            q = out
        return q, g, acc


def _axis_angle(v):
    a = float(np.linalg.norm(v))
    return (v / a if a > 0 else np.array([1.0, 0.0, 0.0])), a


def add_imu(spec):
    """An `imu` site at the pelvis origin with orientation, gyro and accelerometer sensors."""
    site = spec.body("pelvis").add_site(name="imu", pos=[0, 0, 0])
    del site
    for kind, name in ((mujoco.mjtSensor.mjSENS_FRAMEQUAT, "imu_quat"), (mujoco.mjtSensor.mjSENS_GYRO, "imu_gyro"),
                       (mujoco.mjtSensor.mjSENS_ACCELEROMETER, "imu_accel")):
        s = spec.add_sensor(name=name, type=kind, objtype=mujoco.mjtObj.mjOBJ_SITE, objname="imu")
        del s


class Sim:
    """The physics, the follower, the measurements; no ROS in here."""

    def __init__(self, a):
        self.a = a
        urdf_text = open(a.urdf).read()
        self.floor_steps = FloorSteps(a.floor_steps, a.floor_tile, a.floor_seed) if a.floor_steps > 0 else None
        self.spec, self.model, self.servo = build_model(
            urdf_text, None, kp_scale=a.stiffness, friction=a.friction, floor_steps=self.floor_steps, customize=add_imu)
        m = self.model
        self.data = mujoco.MjData(m)
        self.names = [m.actuator(i).name for i in range(m.nu)]
        self.qadr = np.array([m.jnt_qposadr[m.actuator_trnid[i, 0]] for i in range(m.nu)])
        self.dadr = np.array([m.jnt_dofadr[m.actuator_trnid[i, 0]] for i in range(m.nu)])
        self.pelvis = m.body("pelvis").id
        self.torso = m.body("torso").id if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "torso") >= 0 else self.pelvis
        self.sole_body = {s: m.body(f"{s}_sole").id for s in SOLES}
        self.feet = {s: foot_geom(m, s) for s in SOLES}
        self.foot_of_geom = {g: s for s, g in self.feet.items()}
        self.floors = floor_geoms(m)
        self.fast = FastContacts(m, self.floors, self.feet)
        self.check_every = int(round(1.0 / (a.control_rate * DT)))
        self.sens = {n: (m.sensor_adr[m.sensor(n).id], m.sensor_dim[m.sensor(n).id]) for n in ("imu_quat", "imu_gyro", "imu_accel")}
        self.effort = np.array([self.servo[n]["effort"] for n in self.names])
        self.mass = float(m.body_subtreemass[0])
        self.weight = self.mass * 9.81
        self.contact_threshold = 0.02 * self.weight
        self.follower = Follower(self.names)
        self.lock = threading.Lock()
        self.placed = False
        self.k = 0  # physics steps since placement
        self.t0_ns = None
        self.phase_stamps, self.phases = [], []  # from /zmp, stamps increasing
        self.wrench = {s: (np.zeros(3), np.zeros(3)) for s in SOLES}
        self.trace = [] if a.trace else None
        self.stand_request = False  # set by /robot_sim/stand_up, taken by the loop
        self._init_stats()

    # ------------------------------------------------------------------ placement and stepping

    def place(self, q):
        """Put the robot at joint angles q, pelvis level, the lowest sole corner on the floor."""
        d = self.data
        d.qpos[:] = 0
        d.qpos[3] = 1.0
        d.qpos[self.qadr] = q
        d.qpos[2] = 1.0
        mujoco.mj_kinematics(self.model, d)
        low = min(lowest_corner(d, self.model, self.feet[s]) for s in SOLES)
        floor_z = self.floor_steps.height_at(0.0, 0.0) if self.floor_steps else 0.0
        d.qpos[2] = 1.0 - low + floor_z
        d.qvel[:] = 0
        mujoco.mj_forward(self.model, d)
        self.placed = True
        self.start_xy = d.xpos[self.pelvis][:2].copy()
        self.sole_start = {s: d.xpos[self.sole_body[s]][:2].copy() for s in SOLES}

    def stand_up(self):
        """A handler puts the robot back on its feet where it lies, as one does with a fallen
        kid-size robot: pelvis level, heading kept, the joints as they are, the lowest sole corner
        on the floor, at rest. The record says how far the joints were from the streamed setpoint
        and how far below its standing height the pelvis is put (the crouch's drop, if the joints
        are at a crouch)."""
        m, d = self.model, self.data
        q = d.qpos[self.qadr].copy()
        err = float(np.max(np.abs(q - self.last_setpoint))) if self.last_setpoint is not None else None
        # The heading: the pelvis's orientation with its tilt taken out (the least rotation that
        # brings its z axis up), which is defined however it lies.
        R = d.xmat[self.pelvis].reshape(3, 3)
        b = R[:, 2]
        axis = np.cross(b, [0.0, 0.0, 1.0])
        sn, cs = float(np.linalg.norm(axis)), float(b[2])
        if sn > 1e-9:
            k = axis / sn
            K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
            Ru = (np.eye(3) + sn * K + (1.0 - cs) * K @ K) @ R
        else:
            Ru = R if cs > 0 else np.diag([1.0, -1.0, -1.0]) @ R
        yaw = math.atan2(Ru[1, 0], Ru[0, 0])
        x, y = float(d.qpos[0]), float(d.qpos[1])
        d.qpos[3:7] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        d.qpos[2] = 1.0
        mujoco.mj_kinematics(m, d)
        low = min(lowest_corner(d, m, self.feet[s]) for s in SOLES)
        floor_z = self.floor_steps.height_at(x, y) if self.floor_steps else 0.0
        d.qpos[2] = 1.0 - low + floor_z
        d.qvel[:] = 0
        mujoco.mj_forward(m, d)
        self.down = False
        self.crossed = False
        self.in_air = {s: 0 for s in SOLES}
        self.anchor = {}
        z = float(d.xpos[self.pelvis][2]) - floor_z
        self.stand_ups.append({
            "t_s": round(self.t_s(), 4), "stamp_s": self.t_ns() * 1e-9, "joint_error_rad": err,
            "pelvis_below_stand_m": (self.stand_z - z) if self.stand_z is not None else None,
            "setpoint": self.last_setpoint.tolist() if self.last_setpoint is not None else None})

    def take_stand_request(self):
        """Stand the robot up if /robot_sim/stand_up asked; True when it did."""
        with self.lock:
            asked, self.stand_request = self.stand_request, False
        if asked and self.placed:
            self.stand_up()
            return True
        return False

    def t_ns(self):
        return self.t0_ns + int(round(self.k * DT * 1e9))

    def t_s(self):
        return self.k * DT

    def walk_start_s(self):
        """When the node's walk began (from /zmp's gait_time), s of simulated time; None: not
        heard."""
        with self.lock:
            w = self.walk_start_ns
        return None if w is None or self.t0_ns is None else (w - self.t0_ns) * 1e-9

    def push_origin_s(self):
        """What the pushes' start times count from, s of simulated time (None: not yet known)."""
        return 0.0 if self.a.push_from == "placement" else self.walk_start_s()

    def apply_pushes(self):
        t = self.t_s()
        f = np.zeros(3)
        origin = self.push_origin_s()
        for p in self.a.pushes if origin is not None else []:
            start = p["start_s"] + origin
            if start <= t < start + p["duration_s"]:
                ang = p["direction_deg"] * DEG
                f += p["force_N"] * np.array([math.cos(ang), math.sin(ang), 0.0])
        self.data.xfrc_applied[self.torso, :3] = f

    def step(self):
        """One 1 ms physics step with the setpoint of the trajectory at its start."""
        d = self.data
        with self.lock:
            sp = self.follower.sample(self.t_ns(), d.qpos[self.qadr])
        if sp is not None:
            d.ctrl[:] = sp[0]
            self.last_setpoint = sp[0]
        self.apply_pushes()
        mujoco.mj_step(self.model, d)
        self.k += 1
        self._measure()

    # ------------------------------------------------------------------------- measurements

    def _init_stats(self):
        self.stand_z = None
        self.worst_tilt = (0.0, 0.0)
        self.min_height = (1.0, 0.0)
        self.fell, self.fall_t, self.fall_reason = False, None, None
        self.down = False  # fallen and not stood up since
        self.falls = []  # every fall: when, why
        self.crossed = False  # past the node's fall thresholds since the last placement
        self.crossings = []  # when the true state first passed them, after each placement
        self.stand_ups = []
        self.node_falls = []  # the node's reports of falls on /diagnostics
        self.node_touchdown = {}  # the node's last touchdown timing counts on /diagnostics
        self.in_air = {s: 0 for s in SOLES}
        self.footsteps = []
        self.cop_samples = 0
        self.cop_inside = 0
        self.cop_inside_planned = 0
        self.cop_planned_samples = 0
        self.margins = []
        self.worst_margin = (math.inf, None)
        self.worst_margin_planned = (math.inf, None)
        self.unloaded_ms = 0
        self.other_contact_periods = 0
        self.self_contact_periods = 0
        self.sat_ms = 0
        self.max_slip = 0.0
        self.anchor = {}
        self.last_setpoint = None
        self._hull_cache = None
        self.walk_start_ns = None

    def add_planned_phase(self, stamp_ns, phase, gait_time=0.0):
        """A /zmp message's stamp, phase and gait time (from the ROS thread)."""
        with self.lock:
            if self.walk_start_ns is None and gait_time > 0.0:
                self.walk_start_ns = stamp_ns - int(round(gait_time * 1e9))
            if self.phase_stamps and stamp_ns <= self.phase_stamps[-1]:
                return  # out of order or repeated: keep the stamps increasing
            self.phase_stamps.append(stamp_ns)
            self.phases.append(phase)
            if len(self.phase_stamps) > 20000:
                del self.phase_stamps[:10000], self.phases[:10000]

    def phase_at(self, t_ns):
        """The node's planned phase at t (the latest /zmp stamped at or before t), or None."""
        with self.lock:
            i = bisect.bisect_right(self.phase_stamps, t_ns)
            return self.phases[i - 1] if i > 0 else None

    def _measure(self):
        m, d = self.model, self.data
        t = self.t_s()
        zz = d.xmat[self.pelvis][8]
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, zz))))
        z = float(d.xpos[self.pelvis][2])
        if self.stand_z is None and t >= SETTLE_S:
            self.stand_z = z
            self.start_xy = d.xpos[self.pelvis][:2].copy()
        w = self.fast.foot_wrenches(m, d)
        if self.k % self.check_every == 0:
            # Touches of other links (the floor, each other): sampled once a control period.
            _, other, self_touch = self.fast.wrenches(d)
            self.self_contact_periods += self_touch
            self.other_contact_periods += other
        # Sole-frame wrenches for /left_foot/wrench and /right_foot/wrench: the moment taken
        # about the sole frame's origin, both in the sole's axes.
        for k, s in enumerate(SOLES):
            R = d.xmat[self.sole_body[s]].reshape(3, 3)
            o = d.xpos[self.sole_body[s]]
            F, Mo = w[k][0], w[k][1]
            M = Mo - np.array([o[1] * F[2] - o[2] * F[1], o[2] * F[0] - o[0] * F[2], o[0] * F[1] - o[1] * F[0]])
            self.wrench[s] = (R.T @ F, R.T @ M)
        F = w[0][0] + w[1][0]
        M = w[0][1] + w[1][1]
        cop, m_k, m_plan = None, None, None
        loaded = [w[k][0][2] > self.contact_threshold for k in range(len(SOLES))]
        measuring = t >= SETTLE_S
        if F[2] > self.contact_threshold:
            cop = np.array([-M[1] / F[2], M[0] / F[2]])
            if measuring:
                feet = [k for k in range(len(SOLES)) if loaded[k]] or [0, 1]
                m_k = margin_fast(self._support(feet), cop)
                self.cop_samples += 1
                self.cop_inside += m_k > 0
                self.margins.append(m_k)
                if m_k < self.worst_margin[0]:
                    self.worst_margin = (m_k, t)
                ph = self.phase_at(self.t_ns())
                if ph is not None:
                    pf = [ph] if ph in (0, 1) else [0, 1]
                    m_plan = m_k if pf == feet else margin_fast(self._support(pf), cop)
                    self.cop_planned_samples += 1
                    self.cop_inside_planned += m_plan > 0
                    if m_plan < self.worst_margin_planned[0]:
                        self.worst_margin_planned = (m_plan, t)
        elif measuring:
            self.unloaded_ms += 1
        for k, s in enumerate(SOLES):
            if not loaded[k]:
                self.in_air[s] += 1
                self.anchor.pop(s, None)
                continue
            p = d.xpos[self.sole_body[s]]
            if self.in_air[s] * DT >= MIN_AIR_S:
                self.footsteps.append({"side": s, "t_s": round(t, 4), "x_m": float(p[0]), "y_m": float(p[1])})
                self.anchor.pop(s, None)
            self.in_air[s] = 0
            a0 = self.anchor.get(s)
            if a0 is None:
                self.anchor[s] = p[:2].copy()
            else:
                self.max_slip = max(self.max_slip, math.hypot(p[0] - a0[0], p[1] - a0[1]))
        self.sat_ms += int(np.any(np.abs(d.actuator_force) >= self.effort * 0.999))
        if measuring:
            if tilt > self.worst_tilt[0]:
                self.worst_tilt = (tilt, t)
            if z / self.stand_z < self.min_height[0]:
                self.min_height = (z / self.stand_z, t)
            if not self.down and (tilt > TILT_FALL_DEG or z < HEIGHT_FALL_RATIO * self.stand_z):
                self.down = True
                reason = (f"tilt {tilt:.1f} deg" if tilt > TILT_FALL_DEG
                          else f"height {z / self.stand_z:.2f} of standing")
                self.falls.append({"t_s": round(t, 4), "reason": reason})
                if not self.fell:
                    self.fell, self.fall_t, self.fall_reason = True, t, reason
            if not self.crossed:
                # The true state against the node's fall thresholds (the noise-free gyro at the
                # IMU's site, pelvis axes): when a perfect detector would see the fall.
                g = d.sensordata[self.sens["imu_gyro"][0]: self.sens["imu_gyro"][0] + 3]
                rate = math.hypot(g[0], g[1])
                tilt_rad = math.radians(tilt)
                if tilt_rad > self.a.fall_tilt_rad or rate > self.a.fall_rate_rad_s:
                    self.crossed = True
                    self.crossings.append({
                        "t_s": round(t, 4), "stamp_s": self.t_ns() * 1e-9,
                        "cause": "tilt" if tilt_rad > self.a.fall_tilt_rad else "rate",
                        "tilt_rad": tilt_rad, "rate_rad_s": rate})
        if self.trace is not None:
            nan2 = [math.nan, math.nan]
            self.trace.append([t, *d.xpos[self.pelvis], tilt, *(cop if cop is not None else nan2),
                               m_k if m_k is not None else math.nan, m_plan if m_plan is not None else math.nan,
                               w[0][0][2], w[1][0][2], int(loaded[0]), int(loaded[1]),
                               *d.xfrc_applied[self.torso, :2]])

    def _support(self, feet):
        """The support polygon (CCW) of the soles `feet` (indices into SOLES)."""
        if len(feet) == 1:
            return self.fast.sole(self.data, feet[0])
        pts = np.vstack([self.fast.sole(self.data, k) for k in feet])
        # The hull is the costly part at 1 kHz; both feet stand still in double support, so it is
        # kept while no corner has moved by more than 0.05 mm.
        c = self._hull_cache
        if c is None or np.max(np.abs(c[0] - pts)) > 5e-5:
            c = self._hull_cache = (pts, hull(pts))
        return c[1]

    def sensors(self):
        """Joint state, IMU truth and foot wrenches now."""
        d = self.data
        get = lambda n: d.sensordata[self.sens[n][0] : self.sens[n][0] + self.sens[n][1]].copy()
        return {
            "q": d.qpos[self.qadr].copy(), "qd": d.qvel[self.dadr].copy(), "tau": d.actuator_force.copy(),
            "quat": get("imu_quat"), "gyro": get("imu_gyro"), "accel": get("imu_accel"),
            "wrench": dict(self.wrench),
        }

    def summary(self):
        d = self.data
        steps = len(self.footsteps)
        prog = float(d.xpos[self.pelvis][0] - self.start_xy[0])
        ms = np.array(self.margins)
        survived = None
        pushes = []
        origin = self.push_origin_s()
        for p in self.a.pushes:
            start = p["start_s"] + (origin if origin is not None else math.inf)
            end = start + p["duration_s"]
            applied = self.t_s() > start
            ok = None
            if applied:
                # Survived: still up 1 s after it ended (a later push may topple it); not
                # survived: fell from its start to 1 s after its end; None: fell before it, or
                # the run ended too soon to tell.
                if self.fell and start <= self.fall_t < end + 1.0:
                    ok = False
                elif self.fell and self.fall_t < start:
                    ok = None
                elif (self.fall_t if self.fell else self.t_s()) >= end + 1.0:
                    ok = True
            pushes.append({**p, "at_s": start if origin is not None else None, "applied": applied,
                           "survived": ok})
            if ok and (survived is None or p["impulse_Ns"] > survived):
                survived = p["impulse_Ns"]
        return {
            "fell": self.fell,
            "fall_time_s": self.fall_t,
            "fall_reason": self.fall_reason,
            "simulated_s": self.t_s(),
            "steps": steps,
            "touchdowns": {s: sum(1 for f in self.footsteps if f["side"] == s) for s in SOLES},
            "footsteps": self.footsteps,
            "progress_m": prog,
            "lateral_drift_m": float(d.xpos[self.pelvis][1] - self.start_xy[1]),
            "standing_height_m": self.stand_z,
            "worst_tilt_deg": self.worst_tilt[0],
            "worst_tilt_time_s": self.worst_tilt[1],
            "min_height_ratio": self.min_height[0],
            "cop": {
                "samples": self.cop_samples,
                "support": "the loaded soles' hull",
                "inside_fraction": self.cop_inside / self.cop_samples if self.cop_samples else None,
                "margin_mean_m": float(np.mean(ms)) if self.margins else None,
                "margin_p01_m": float(np.percentile(ms, 1)) if self.margins else None,
                "worst_margin_m": self.worst_margin[0] if self.cop_samples else None,
                "worst_margin_time_s": self.worst_margin[1],
                "planned_support_samples": self.cop_planned_samples,
                "inside_planned_fraction": (self.cop_inside_planned / self.cop_planned_samples
                                            if self.cop_planned_samples else None),
                "worst_planned_margin_m": self.worst_margin_planned[0] if self.cop_planned_samples else None,
                "worst_planned_margin_time_s": self.worst_margin_planned[1],
            },
            "unloaded_ms": self.unloaded_ms,
            "non_foot_floor_contact_periods": self.other_contact_periods,
            "self_contact_periods": self.self_contact_periods,
            "saturated_ms": self.sat_ms,
            "max_stance_slip_m": self.max_slip,
            "pushes": pushes,
            "largest_push_survived_Ns": survived,
            "falls": self.falls,
            "past_fall_thresholds": self.crossings,
            "fall_thresholds": {"tilt_rad": self.a.fall_tilt_rad, "rate_rad_s": self.a.fall_rate_rad_s},
            "node_falls": self.node_falls,
            "node_touchdown": self.node_touchdown,
            "stand_ups": self.stand_ups,
            "walk_start_s": self.walk_start_s(),
            "trajectories": {"accepted": self.follower.accepted, "rejected": self.follower.rejected,
                             "last_error": self.follower.last_error},
        }

    def write_trace(self, path):
        names = ["t", "pelvis_x", "pelvis_y", "pelvis_z", "tilt_deg", "cop_x", "cop_y", "cop_margin",
                 "cop_margin_planned", "fz_left", "fz_right", "loaded_left", "loaded_right", "push_x", "push_y"]
        with open(path, "w") as f:
            f.write(",".join(names) + "\n")
            for r in self.trace:
                f.write(",".join(f"{x:.6g}" for x in r) + "\n")


# ------------------------------------------------------------------------------------ ROS 2


class Peer:
    """The ROS 2 side: subscriptions (a thread spins them), publishers, message building."""

    def __init__(self, sim, a):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from geometry_msgs.msg import WrenchStamped
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import Imu as ImuMsg
        from sensor_msgs.msg import JointState
        from std_srvs.srv import Trigger
        from trajectory_msgs.msg import JointTrajectory
        from diagnostic_msgs.msg import DiagnosticArray

        self.sim, self.a = sim, a
        self.types = {"JointState": JointState, "Imu": ImuMsg, "WrenchStamped": WrenchStamped, "Clock": Clock}
        rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node("robot_sim")
        qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                         history=HistoryPolicy.KEEP_LAST, depth=10)
        self.cond = threading.Condition()
        self.node.create_subscription(JointTrajectory, "/joint_trajectory", self.on_trajectory, qos)
        try:
            from re_gait_msgs.msg import ZmpState

            self.node.create_subscription(ZmpState, "/zmp", self.on_zmp, qos)
            self.zmp = True
        except ImportError:
            self.zmp = False
        self.pub = {
            "joint_states": self.node.create_publisher(JointState, "/joint_states", qos),
            "imu": self.node.create_publisher(ImuMsg, "/imu", qos),
            "left": self.node.create_publisher(WrenchStamped, "/left_foot/wrench", qos),
            "right": self.node.create_publisher(WrenchStamped, "/right_foot/wrench", qos),
        }
        if a.lockstep:
            self.pub["clock"] = self.node.create_publisher(Clock, "/clock", qos)
        # The node's reports of falls, and a handler's hands.
        self.node_down = False
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.on_diagnostics, qos)
        self.node.create_service(Trigger, "/robot_sim/stand_up", self.on_stand_up)
        self.first_positions = None
        self.rejections_logged = 0
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        try:
            self.executor.spin()
        except Exception:  # shutdown while spinning
            pass

    def now_ns(self):
        return self.node.get_clock().now().nanoseconds

    def on_trajectory(self, msg):
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        pts = [(p.time_from_start.sec + p.time_from_start.nanosec * 1e-9, list(p.positions), list(p.velocities))
               for p in msg.points]
        s = self.sim
        now = s.t_ns() if s.placed else (stamp if self.a.lockstep else self.now_ns())
        with s.lock:
            err = s.follower.accept(stamp, list(msg.joint_names), pts, now)
        if err:
            if self.rejections_logged < 5:
                self.rejections_logged += 1
                print(f"robot_sim: /joint_trajectory refused: {err}", file=sys.stderr)
            return
        with self.cond:
            if self.first_positions is None:
                p = np.zeros(len(s.names))
                p[[s.follower.index[n] for n in msg.joint_names]] = pts[0][1]
                self.first_positions = (stamp, p)
            self.cond.notify_all()

    def on_diagnostics(self, msg):
        """Note each fall the node reports (`fallen` turning true): when it arrived (simulated
        time) and the tick stamp the node gives (`fall_stamp`)."""
        for st in msg.status:
            kv = {v.key: v.value for v in st.values}
            if "fallen" not in kv:
                continue
            touchdown = {k: kv[k] for k in ("touchdown", "touchdowns_early", "touchdowns_late",
                                            "touchdown_shift_s", "touchdown_unreachable")
                         if k in kv}
            if touchdown:
                with self.sim.lock:
                    self.sim.node_touchdown = touchdown
            down = kv["fallen"] == "true"
            if down and not self.node_down:
                try:
                    stamp = float(kv.get("fall_stamp", "nan"))
                except ValueError:
                    stamp = math.nan
                s = self.sim
                with s.lock:
                    s.node_falls.append({"received_s": round(s.t_s(), 4), "fall_stamp_s": stamp,
                                         "level": int.from_bytes(st.level, "little") if isinstance(st.level, bytes) else int(st.level),
                                         "message": st.message})
            self.node_down = down

    def on_stand_up(self, _request, response):
        """/robot_sim/stand_up: stand the robot up at the next control period."""
        with self.sim.lock:
            self.sim.stand_request = True
        response.success = True
        response.message = "the robot is stood up at the next control period"
        return response

    def on_zmp(self, msg):
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self.sim.add_planned_phase(stamp, int(msg.phase), float(msg.gait_time))

    def wait(self, pred, timeout):
        with self.cond:
            return self.cond.wait_for(pred, timeout)

    def _header(self, msg, t_ns, frame):
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
        msg.header.frame_id = frame

    def publish_sensors(self, t_ns, imu):
        s = self.sim
        v = s.sensors()
        T = self.types
        js = T["JointState"]()
        self._header(js, t_ns, "")
        js.name = s.names
        js.position, js.velocity, js.effort = v["q"].tolist(), v["qd"].tolist(), v["tau"].tolist()
        self.pub["joint_states"].publish(js)
        r = imu.reading(v["quat"], v["gyro"], v["accel"], s.t_s())
        if r is not None:
            m = T["Imu"]()
            self._header(m, t_ns, "pelvis")
            q, g, acc = r
            m.orientation.w, m.orientation.x, m.orientation.y, m.orientation.z = (float(x) for x in q)
            m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = (float(x) for x in g)
            m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = (float(x) for x in acc)
            m.orientation_covariance = _diag(imu.orient_sigma ** 2)
            m.angular_velocity_covariance = _diag(imu.gyro_sigma ** 2)
            m.linear_acceleration_covariance = _diag(imu.accel_sigma ** 2)
            self.pub["imu"].publish(m)
        for side in SOLES:
            f, tq = v["wrench"][side]
            w = T["WrenchStamped"]()
            self._header(w, t_ns, f"{side}_sole")
            w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = (float(x) for x in f)
            w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z = (float(x) for x in tq)
            self.pub[side].publish(w)

    def publish_clock(self, t_ns):
        c = self.types["Clock"]()
        c.clock.sec, c.clock.nanosec = divmod(t_ns, 1_000_000_000)
        self.pub["clock"].publish(c)

    def close(self):
        """Stop the spinning thread first, then the node and rclpy (in another order the C++
        side can abort at exit)."""
        try:
            self.executor.shutdown(timeout_sec=2.0)
        except Exception:
            pass
        self.thread.join(timeout=5.0)
        try:
            self.node.destroy_node()
            self.rclpy.try_shutdown()
        except Exception:
            pass


def finite(x):
    """The summary for JSON: a float that is not finite (no sample) becomes null."""
    if isinstance(x, dict):
        return {k: finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _diag(v):
    return [float(v), 0.0, 0.0, 0.0, float(v), 0.0, 0.0, 0.0, float(v)]


# ------------------------------------------------------------------------------- the loops


class Stop(Exception):
    pass


def run(a):
    sim = Sim(a)
    imu = Imu(a, a.control_rate)
    peer = Peer(sim, a)
    sub = int(round(1.0 / (a.control_rate * DT)))
    period_ns = sub * 1_000_000
    stopping = {"signal": None}

    def on_signal(signum, _frame):
        stopping["signal"] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    timing = {"periods": 0, "step_ms_max": 0.0, "step_ms_sum": 0.0}
    exit_code = 0
    error = None
    log = (lambda *x: None) if a.quiet else (lambda msg: print(f"robot_sim: {msg}", file=sys.stderr, flush=True))
    log(f"{'lock-step' if a.lockstep else 'real time'}, {a.control_rate:g} Hz, stiffness {a.stiffness:g}, "
        f"friction {a.friction:g}, floor steps {a.floor_steps * 1000:g} mm; waiting for /joint_trajectory")

    def done():
        if stopping["signal"] is not None:
            return "signal"
        if sim.fell and not a.no_stop_on_fall:
            return "fell"
        if a.duration is not None and sim.t_s() >= a.duration - 1e-9:
            return "duration"
        if a.max_steps is not None and len(sim.footsteps) >= a.max_steps:
            return "steps"
        return None

    def advance():
        t_wall = time.perf_counter()
        for _ in range(sub):
            sim.step()
        dt_ms = (time.perf_counter() - t_wall) * 1000
        timing["periods"] += 1
        timing["step_ms_sum"] += dt_ms
        timing["step_ms_max"] = max(timing["step_ms_max"], dt_ms)

    reason = None
    waits = {"periods_waited": 0, "wait_s_sum": 0.0, "wait_s_max": 0.0}
    lag = {"max_ms": 0.0, "late_periods": 0}
    try:
        if a.lockstep:
            t0 = int(round(a.start_time * 1e9))
            t = t0
            while True:
                if sim.placed:
                    peer.publish_sensors(t, imu)
                peer.publish_clock(t)
                w0 = time.perf_counter()
                limit = a.first_timeout if not sim.placed else a.wait_timeout
                answered = lambda: sim.follower.latest_stamp_ns is not None and sim.follower.latest_stamp_ns >= t
                # Wait in slices, publishing /clock t again after each: a /clock sent before the
                # node's subscription matched (at the start), or lost, is not waited for in vain.
                ok = peer.wait(answered, min(limit, CLOCK_REPEAT_S))
                while not ok and time.perf_counter() - w0 < limit and stopping["signal"] is None:
                    peer.publish_clock(t)
                    ok = peer.wait(answered, min(CLOCK_REPEAT_S, max(0.0, limit - (time.perf_counter() - w0))))
                waited = time.perf_counter() - w0
                if not ok:
                    if stopping["signal"] is not None:
                        reason = "signal"
                        break
                    error = (f"lock-step: no /joint_trajectory stamped >= {t / 1e9:.3f} s within {limit:g} s"
                             + ("" if sim.placed else " (none at all: is the node running with use_sim_time?)"))
                    exit_code = 3 if sim.placed else 4
                    break
                waits["periods_waited"] += 1
                waits["wait_s_sum"] += waited
                waits["wait_s_max"] = max(waits["wait_s_max"], waited)
                if not sim.placed:
                    sim.t0_ns = t
                    sim.place(peer.first_positions[1])
                    log(f"placed the robot at t = {t / 1e9:.3f} s")
                if sim.take_stand_request():
                    log(f"stood the robot up at {sim.t_s():.3f} s")
                advance()
                t = sim.t_ns()
                reason = done()
                if reason:
                    peer.publish_sensors(t, imu)
                    break
        else:
            w0 = time.perf_counter()
            got = lambda: peer.first_positions is not None
            while not peer.wait(got, 0.2) and stopping["signal"] is None and time.perf_counter() - w0 < a.first_timeout:
                pass
            if stopping["signal"] is not None and not got():
                reason = "signal"
            elif not got():
                error = f"no /joint_trajectory within {a.first_timeout:g} s"
                exit_code = 4
            else:
                sim.t0_ns = peer.now_ns()
                sim.place(peer.first_positions[1])
                log("placed the robot; running in real time")
                wall0 = time.perf_counter()
                n = 0
                while True:
                    if sim.take_stand_request():
                        log(f"stood the robot up at {sim.t_s():.3f} s")
                    advance()
                    n += 1
                    peer.publish_sensors(sim.t_ns(), imu)
                    reason = done()
                    if reason:
                        break
                    target = wall0 + n * period_ns * 1e-9
                    behind = time.perf_counter() - target
                    if behind > 0:
                        lag["max_ms"] = max(lag["max_ms"], behind * 1000)
                        if behind * 1e9 > period_ns:
                            lag["late_periods"] += 1
                    else:
                        time.sleep(-behind)
    finally:
        summary = sim.summary() if sim.placed else {"fell": False, "steps": 0}
        summary.update({
            "mode": "lockstep" if a.lockstep else "realtime",
            "stop_reason": reason or ("error" if error else None),
            "error": error,
            "control_rate_hz": a.control_rate,
            "model": {"mass_kg": sim.mass, "stiffness_scale": a.stiffness, "friction": a.friction,
                      "floor_steps_m": a.floor_steps, "floor_tile_m": a.floor_tile, "floor_seed": a.floor_seed,
                      "servo_kp_Nm_per_rad": float(sim.servo[sim.names[0]]["kp"]),
                      "servo_kv_Nms_per_rad": float(sim.servo[sim.names[0]]["kv"])},
            "imu": {**imu.describe(), "published": imu.published, "dropped": imu.dropped, "nan_sent": imu.nan_sent},
            "planned_phase_from_zmp": peer.zmp and bool(sim.phase_stamps),
            "timing": {
                "periods": timing["periods"],
                "physics_ms_per_period_mean": timing["step_ms_sum"] / timing["periods"] if timing["periods"] else None,
                "physics_ms_per_period_max": timing["step_ms_max"],
            },
        })
        if a.lockstep:
            summary["lockstep"] = {**waits, "wait_s_mean": waits["wait_s_sum"] / waits["periods_waited"] if waits["periods_waited"] else None}
        else:
            summary["realtime"] = {"max_behind_wall_clock_ms": lag["max_ms"], "periods_more_than_one_late": lag["late_periods"]}
        peer.close()
        if a.trace and sim.trace is not None:
            sim.write_trace(a.trace)
        text = json.dumps(finite(summary), indent=1, allow_nan=False)
        print(text, flush=True)
        if a.json:
            with open(a.json, "w") as f:
                f.write(text + "\n")
        if error:
            print(f"robot_sim: {error}", file=sys.stderr)
    return exit_code


def main():
    a = args_parser().parse_args()
    check_args(a)
    sys.exit(run(a))


if __name__ == "__main__":
    main()
