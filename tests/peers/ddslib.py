"""The DDS side the Cyclone DDS peers share: the wire types of the node's topics and services as
rosidl maps them to DDS (declared here, independently of the node), the QoS they use, and the
argument and service-call plumbing. Run the peers with CYCLONEDDS_URI pointing at
tests/peers/cyclone_lo.xml (loopback only).

rmw_cyclonedds maps service /s to the topics rq/sRequest and rr/sReply, with the types
pkg::srv::dds_::S_Request_ and S_Response_, and puts a 16-byte header {uint64 client id, int64
sequence number} before the body of both; the server echoes the header in its reply. So the
requests and responses below begin with those two fields.
"""

import argparse
import random
from dataclasses import asdict, dataclass

from cyclonedds.core import InstanceState, Policy, Qos, ReadCondition, SampleState, ViewState, WaitSet
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float64, int32, int64, sequence, uint8, uint32, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


# --- topics --------------------------------------------------------------------------------------

@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class JointTrajectoryPoint(IdlStruct, typename="trajectory_msgs::msg::dds_::JointTrajectoryPoint_"):
    positions: sequence[float64]
    velocities: sequence[float64]
    accelerations: sequence[float64]
    effort: sequence[float64]
    time_from_start: Duration


@dataclass
class JointTrajectory(IdlStruct, typename="trajectory_msgs::msg::dds_::JointTrajectory_"):
    header: Header
    joint_names: sequence[str]
    points: sequence[JointTrajectoryPoint]


@dataclass
class ZmpState(IdlStruct, typename="re_gait_msgs::msg::dds_::ZmpState_"):
    header: Header
    zmp_x: float64
    zmp_y: float64
    desired_x: float64
    desired_y: float64
    com_x: float64
    com_y: float64
    com_z: float64
    margin: float64
    phase: uint8
    gait_time: float64


@dataclass
class KeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    key: str
    value: str


@dataclass
class DiagnosticStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    level: uint8
    name: str
    message: str
    hardware_id: str
    values: sequence[KeyValue]


@dataclass
class DiagnosticArray(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    header: Header
    status: sequence[DiagnosticStatus]


@dataclass
class Clock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    clock: Time


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64
    y: float64
    z: float64
    w: float64


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Wrench(IdlStruct, typename="geometry_msgs::msg::dds_::Wrench_"):
    force: Vector3
    torque: Vector3


@dataclass
class WrenchStamped(IdlStruct, typename="geometry_msgs::msg::dds_::WrenchStamped_"):
    header: Header
    wrench: Wrench


@dataclass
class Imu(IdlStruct, typename="sensor_msgs::msg::dds_::Imu_"):
    header: Header
    orientation: Quaternion
    orientation_covariance: array[float64, 9]
    angular_velocity: Vector3
    angular_velocity_covariance: array[float64, 9]
    linear_acceleration: Vector3
    linear_acceleration_covariance: array[float64, 9]


@dataclass
class Log(IdlStruct, typename="rcl_interfaces::msg::dds_::Log_"):
    stamp: Time
    level: uint8
    name: str
    msg: str
    file: str
    function: str
    line: uint32


# --- services ------------------------------------------------------------------------------------

@dataclass
class SetBoolRequest(IdlStruct, typename="std_srvs::srv::dds_::SetBool_Request_"):
    client_id: uint64
    sequence: int64
    data: bool


@dataclass
class SetBoolResponse(IdlStruct, typename="std_srvs::srv::dds_::SetBool_Response_"):
    client_id: uint64
    sequence: int64
    success: bool
    message: str


@dataclass
class OptimizeGaitRequest(IdlStruct, typename="re_gait_msgs::srv::dds_::OptimizeGait_Request_"):
    client_id: uint64
    sequence: int64
    step_length: float64
    step_height: float64
    step_period: float64
    zmp_weight: float64
    population: uint32
    selected: uint32
    learning_rate: float64
    iterations: uint32
    seed: uint64
    apply: bool
    start: str


@dataclass
class OptimizeGaitResponse(IdlStruct, typename="re_gait_msgs::srv::dds_::OptimizeGait_Response_"):
    client_id: uint64
    sequence: int64
    success: bool
    message: str
    feasible: bool
    cost: float64
    zmp_cost: float64
    torque_cost: float64
    iterations: uint32
    evaluations: uint32
    elapsed: float64
    seed: uint64
    joint_names: sequence[str]
    key_poses: sequence[float64]
    started_from: str
    cached: bool


@dataclass
class TriggerRequest(IdlStruct, typename="std_srvs::srv::dds_::Trigger_Request_"):
    client_id: uint64
    sequence: int64
    structure_needs_at_least_one_member: uint8


@dataclass
class TriggerResponse(IdlStruct, typename="std_srvs::srv::dds_::Trigger_Response_"):
    client_id: uint64
    sequence: int64
    success: bool
    message: str


# The node's services: name -> (request type, response type).
SERVICES = {
    "reset": (TriggerRequest, TriggerResponse),
    "optimize_gait": (OptimizeGaitRequest, OptimizeGaitResponse),
    "walk": (SetBoolRequest, SetBoolResponse),
}

GAIT_FLOATS = ("step_length", "step_height", "step_period", "zmp_weight", "learning_rate")
GAIT_INTS = ("population", "selected", "iterations", "seed")


def gait_request(client_id, seq, fields):
    """An /optimize_gait request from {field: value}; missing fields are 0 / false, and floats may
    be given as "nan", "inf", "-inf"."""
    unknown = set(fields) - set(GAIT_FLOATS) - set(GAIT_INTS) - {"apply", "start"}
    if unknown:
        raise SystemExit(f"unknown request fields {sorted(unknown)}")
    f = {k: float(fields.get(k, 0.0)) for k in GAIT_FLOATS}  # float("nan"), float("-inf") work
    i = {k: int(fields.get(k, 0)) for k in GAIT_INTS}
    return OptimizeGaitRequest(client_id, seq, f["step_length"], f["step_height"],
                               f["step_period"], f["zmp_weight"], i["population"], i["selected"],
                               f["learning_rate"], i["iterations"], i["seed"],
                               bool(fields.get("apply", False)), str(fields.get("start", "")))


def new_client_id():
    """A random non-zero client id for the request header."""
    return random.getrandbits(63) | 1


def response_body(sample):
    """A service reply as a dict, without the request header."""
    d = asdict(sample)
    del d["client_id"], d["sequence"]
    return d


# --- plumbing ------------------------------------------------------------------------------------

def argument_parser(doc):
    """An ArgumentParser described by the doc's first line, with the required --domain."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--domain", type=int, required=True)
    return ap


def reliable(depth):
    """Reliable (1 s blocking), volatile, keep-last `depth`: what the node offers and asks."""
    return Qos(
        Policy.Reliability.Reliable(duration(seconds=1)),
        Policy.Durability.Volatile,
        Policy.History.KeepLast(depth),
    )


def reader(dp, topic, kind, qos):
    return DataReader(dp, Topic(dp, topic, kind), qos=qos)


def service_endpoints(dp, service, qos):
    """The request writer and reply reader of a service of the node."""
    req_t, resp_t = SERVICES[service]
    writer = DataWriter(dp, Topic(dp, f"rq/{service}Request", req_t), qos=qos)
    return writer, reader(dp, f"rr/{service}Reply", resp_t, qos)


def wait_set(dp, readers):
    """A WaitSet that wakes on any sample of any of the readers."""
    ws = WaitSet(dp)
    for r in readers:
        ws.attach(ReadCondition(r, SampleState.Any | ViewState.Any | InstanceState.Any))
    return ws

