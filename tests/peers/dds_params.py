#!/usr/bin/env python3
"""The node's parameter services the way rmw_cyclonedds calls them (the 16-byte request header
before the body, see ddslib.py), from an independent Cyclone DDS participant: what `ros2 param`
does under RMW_IMPLEMENTATION=rmw_cyclonedds_cpp. The rcl_interfaces types are declared here.

    dds_params.py --domain D [--node re_gait] [--set NAME=INT ...] [--set-double NAME=REAL ...]

Lists the parameters, then sets each --set (an integer) and --set-double (a double), one request
each, and gets optimizer.iterations. Prints one JSON object: {"names": [...], "set": [{"name",
"successful", "reason"}, ...], "iterations": {"type", "value"}} (or "error").
Run with CYCLONEDDS_URI pointing at tests/peers/cyclone_lo.xml on loopback.
"""

import json
import sys
import time
from dataclasses import dataclass

from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int64, sequence, uint8, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic

from ddslib import argument_parser, new_client_id, reader, reliable


@dataclass
class ParameterValue(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterValue_"):
    type: uint8
    bool_value: bool
    integer_value: int64
    double_value: float64
    string_value: str
    byte_array_value: sequence[uint8]
    bool_array_value: sequence[bool]
    integer_array_value: sequence[int64]
    double_array_value: sequence[float64]
    string_array_value: sequence[str]


@dataclass
class Parameter(IdlStruct, typename="rcl_interfaces::msg::dds_::Parameter_"):
    name: str
    value: ParameterValue


@dataclass
class SetParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::SetParametersResult_"):
    successful: bool
    reason: str


@dataclass
class ListParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::ListParametersResult_"):
    names: sequence[str]
    prefixes: sequence[str]


@dataclass
class ListRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Request_"):
    client_id: uint64
    sequence: int64
    prefixes: sequence[str]
    depth: uint64


@dataclass
class ListResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Response_"):
    client_id: uint64
    sequence: int64
    result: ListParametersResult


@dataclass
class SetRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Request_"):
    client_id: uint64
    sequence: int64
    parameters: sequence[Parameter]


@dataclass
class SetResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Response_"):
    client_id: uint64
    sequence: int64
    results: sequence[SetParametersResult]


@dataclass
class GetRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Request_"):
    client_id: uint64
    sequence: int64
    names: sequence[str]


@dataclass
class GetResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Response_"):
    client_id: uint64
    sequence: int64
    values: sequence[ParameterValue]


def value(integer=None, double=None):
    """A ParameterValue of type INTEGER (2) or DOUBLE (3)."""
    t = 2 if integer is not None else 3
    return ParameterValue(t, False, integer or 0, double or 0.0, "", [], [], [], [], [])


class Service:
    def __init__(self, dp, name, req_t, resp_t, deadline):
        qos = reliable(10)
        self.name = name
        self.writer = DataWriter(dp, Topic(dp, f"rq/{name}Request", req_t), qos=qos)
        self.reader = reader(dp, f"rr/{name}Reply", resp_t, qos)
        self.deadline = deadline
        self.client_id = new_client_id()
        self.seq = 0

    def wait_matched(self):
        while not (self.writer.get_matched_subscriptions()
                   and self.reader.get_matched_publications()):
            if time.monotonic() > self.deadline:
                raise TimeoutError(f"no {self.name} server matched")
            time.sleep(0.05)

    def call(self, make):
        self.seq += 1
        self.writer.write(make(self.client_id, self.seq))
        while time.monotonic() < self.deadline:
            for s in self.reader.take(N=10):
                if getattr(s, "client_id", None) == self.client_id and s.sequence == self.seq:
                    return s
            time.sleep(0.01)
        raise TimeoutError(f"{self.name} did not answer")


def main():
    ap = argument_parser(__doc__)
    ap.add_argument("--node", default="re_gait")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--set-double", action="append", default=[])
    ap.add_argument("--timeout", type=float, default=20.0)
    args = ap.parse_args()

    dp = DomainParticipant(args.domain)
    deadline = time.monotonic() + args.timeout
    node = args.node
    services = {
        "list": Service(dp, f"{node}/list_parameters", ListRequest, ListResponse, deadline),
        "set": Service(dp, f"{node}/set_parameters", SetRequest, SetResponse, deadline),
        "get": Service(dp, f"{node}/get_parameters", GetRequest, GetResponse, deadline),
    }
    try:
        for s in services.values():
            s.wait_matched()
        # The server matches our reply readers from the same discovery round; give it a moment.
        time.sleep(0.3)
        listed = services["list"].call(lambda c, q: ListRequest(c, q, [], 0))
        sets = [(n, value(integer=int(v))) for n, v in (a.split("=", 1) for a in args.set)]
        sets += [(n, value(double=float(v))) for n, v in (a.split("=", 1) for a in args.set_double)]
        results = []
        for name, v in sets:
            r = services["set"].call(lambda c, q: SetRequest(c, q, [Parameter(name, v)]))
            results.append({"name": name, "successful": r.results[0].successful,
                            "reason": r.results[0].reason})
        got = services["get"].call(lambda c, q: GetRequest(c, q, ["optimizer.iterations"]))
    except TimeoutError as e:
        print(json.dumps({"error": str(e)}))
        return 2
    it = got.values[0]
    print(json.dumps({"names": list(listed.result.names), "set": results,
                      "iterations": {"type": it.type, "value": it.integer_value}}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
