#!/usr/bin/env python3
"""Independently of the Rust mcap crate, walks an MCAP file's top-level records (opcode byte,
uint64 length, body) up to where the file ends, and counts the messages in every chunk that is
complete (zstd, lz4 or uncompressed records inside). A chunk cut off by the end of the file is
not counted. Prints one JSON object: complete chunks, messages in them, whether the file ends
with a footer, and [topic, hex of data] of every message in file order (for comparisons).
"""

import argparse
import json
import struct
import sys

MAGIC = b"\x89MCAP0\r\n"


def decompress(kind, data, size):
    if kind == "":
        return data
    if kind == "zstd":
        from backports import zstd
        return zstd.decompress(data)
    if kind == "lz4":
        import lz4.frame
        return lz4.frame.decompress(data)
    raise ValueError(f"compression {kind!r}")


def records(buf, pos, end):
    while pos + 9 <= end:
        op = buf[pos]
        (n,) = struct.unpack_from("<Q", buf, pos + 1)
        if pos + 9 + n > end:
            return
        yield op, buf[pos + 9:pos + 9 + n]
        pos += 9 + n


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mcap")
    args = ap.parse_args()
    buf = open(args.mcap, "rb").read()
    if buf[:8] != MAGIC:
        print(json.dumps({"error": "no MCAP magic"}))
        return 2
    chunks = 0
    messages = []
    footer = False
    topics = {}

    def record(op, body):
        if op == 0x04:  # channel: id u16, schema id u16, topic (uint32 length, bytes), ...
            (cid,) = struct.unpack_from("<H", body, 0)
            (n,) = struct.unpack_from("<I", body, 4)
            topics[cid] = body[8:8 + n].decode()
        elif op == 0x05:  # message: channel u16, sequence u32, log u64, publish u64, data
            (cid,) = struct.unpack_from("<H", body, 0)
            messages.append([topics.get(cid, f"#{cid}"), body[22:].hex()])
    for op, body in records(buf, 8, len(buf)):
        if op == 0x06:  # chunk
            _start, _end, size, _crc = struct.unpack_from("<QQQI", body, 0)
            (clen,) = struct.unpack_from("<I", body, 28)
            kind = body[32:32 + clen].decode()
            (rlen,) = struct.unpack_from("<Q", body, 32 + clen)
            data = body[40 + clen:40 + clen + rlen]
            inner = decompress(kind, data, size)
            chunks += 1
            for iop, ibody in records(inner, 0, len(inner)):
                record(iop, ibody)
        else:
            record(op, body)
        if op == 0x02:
            footer = True
    print(json.dumps({"complete_chunks": chunks, "messages": len(messages), "footer": footer,
                      "data": messages}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
