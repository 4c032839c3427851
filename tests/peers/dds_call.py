#!/usr/bin/env python3
"""Call a service of the node the way rmw_cyclonedds does, from an independent DDS participant
(Eclipse Cyclone DDS from PyPI).

rmw_cyclonedds maps service /s to the topics rq/sRequest and rr/sReply, with the types
pkg::srv::dds_::S_Request_ and S_Response_, and puts a 16-byte header {uint64 client id, int64
sequence number} before the body of both; the server echoes the header in its reply. So the
request and response are declared here as structs that begin with those two fields.

    dds_call.py --domain D walk true|false
    dds_call.py --domain D optimize_gait [--apply]

Prints one JSON object: {"answered": bool, "latency_s": s, "response": {...}} (or "error").
Run with CYCLONEDDS_URI pointing at tests/peers/cyclone_lo.xml on loopback.
"""

import argparse
import json
import random
import sys
import time
from dataclasses import asdict, dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int64, sequence, uint32, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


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


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--timeout", type=float, default=15.0, help="for discovery and the answer, s")
    sub = ap.add_subparsers(dest="service", required=True)
    w = sub.add_parser("walk")
    w.add_argument("data", choices=["true", "false"])
    o = sub.add_parser("optimize_gait")
    o.add_argument("--apply", action="store_true")
    args = ap.parse_args()

    client_id = random.getrandbits(63) | 1
    if args.service == "walk":
        req_t, resp_t = SetBoolRequest, SetBoolResponse
        request = SetBoolRequest(client_id, 1, args.data == "true")
    else:
        req_t, resp_t = OptimizeGaitRequest, OptimizeGaitResponse
        request = OptimizeGaitRequest(client_id, 1, 0.0, 0.0, 0.0, 0.0, 0, 0, 0.0, 0, 0, args.apply)

    dp = DomainParticipant(args.domain)
    qos = Qos(
        Policy.Reliability.Reliable(duration(seconds=1)),
        Policy.Durability.Volatile,
        Policy.History.KeepLast(10),
    )
    writer = DataWriter(dp, Topic(dp, f"rq/{args.service}Request", req_t), qos=qos)
    reader = DataReader(dp, Topic(dp, f"rr/{args.service}Reply", resp_t), qos=qos)

    deadline = time.monotonic() + args.timeout
    while not (writer.get_matched_subscriptions() and reader.get_matched_publications()):
        if time.monotonic() > deadline:
            print(json.dumps({"answered": False, "error": f"no /{args.service} server matched"}))
            return 2
        time.sleep(0.05)
    # The server matches our reply reader from the same discovery round; give it a moment.
    time.sleep(0.2)

    sent = time.monotonic()
    writer.write(request)
    while time.monotonic() < deadline:
        for s in reader.take(N=10):
            if not hasattr(s, "client_id"):
                continue  # an invalid sample: a writer left
            if s.client_id == client_id and s.sequence == request.sequence:
                resp = asdict(s)
                del resp["client_id"], resp["sequence"]
                print(json.dumps({"answered": True, "latency_s": time.monotonic() - sent,
                                  "response": resp}))
                return 0
        time.sleep(0.01)
    print(json.dumps({"answered": False, "error": f"/{args.service} did not answer"}))
    return 3


if __name__ == "__main__":
    sys.exit(main())
