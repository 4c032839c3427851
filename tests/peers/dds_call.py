#!/usr/bin/env python3
"""Call a service of the node the way rmw_cyclonedds does, from an independent DDS participant
(Eclipse Cyclone DDS from PyPI). The request and response types, with the header rmw_cyclonedds
puts before their bodies, are in ddslib.py.

    dds_call.py --domain D walk true|false
    dds_call.py --domain D optimize_gait [--apply]

Prints one JSON object: {"answered": bool, "latency_s": s, "response": {...}} (or "error").
Run with CYCLONEDDS_URI pointing at tests/peers/cyclone_lo.xml on loopback.
"""

import json
import sys
import time

from cyclonedds.domain import DomainParticipant

from ddslib import SetBoolRequest, argument_parser, gait_request, new_client_id, reliable, response_body, service_endpoints


def main():
    ap = argument_parser(__doc__)
    ap.add_argument("--timeout", type=float, default=15.0, help="for discovery and the answer, s")
    sub = ap.add_subparsers(dest="service", required=True)
    w = sub.add_parser("walk")
    w.add_argument("data", choices=["true", "false"])
    o = sub.add_parser("optimize_gait")
    o.add_argument("--apply", action="store_true")
    args = ap.parse_args()

    client_id = new_client_id()
    if args.service == "walk":
        request = SetBoolRequest(client_id, 1, args.data == "true")
    else:
        request = gait_request(client_id, 1, {"apply": args.apply})

    dp = DomainParticipant(args.domain)
    writer, reader = service_endpoints(dp, args.service, reliable(10))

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
                print(json.dumps({"answered": True, "latency_s": time.monotonic() - sent,
                                  "response": response_body(s)}))
                return 0
        time.sleep(0.01)
    print(json.dumps({"answered": False, "error": f"/{args.service} did not answer"}))
    return 3


if __name__ == "__main__":
    sys.exit(main())
