#!/usr/bin/env python3
"""Seed inputs for the fuzz targets without a natural corpus (mk/sw.mk, `make fuzz`).

usage: seeds.py TARGET DIR   (TARGET: sock | replay | calib)
sock: a server's response stream of a plausible session (HELLO, MAGIC, VERSION, CAPS, the
configuration writes, interrupts and result sets); replay: register traces; calib: capture
lines with the mode/split byte in front, and a plane template.
"""
import json
import os
import struct
import sys

MAGIC, VERSION = 0x50534452, 0x00010003
CAPS0 = 4 | 4 << 8 | 4 << 16 | 12 << 24
CAPS2 = 1 | 3 << 8 | 25 << 16
CAPS3 = 100 | 10 << 16
SIG = 0x5053524E


def resp(*vals, status=0):
    return b"".join(struct.pack("<iI", status, v & 0xFFFFFFFF) for v in vals)


def sock_seeds():
    head = resp(1, MAGIC, VERSION, CAPS0, CAPS2, CAPS3)
    cfg = resp(*[0] * 40)  # configuration writes and the FLAGS read
    loop = b""
    for seq in range(1, 6):
        loop += resp(seq)  # WAIT_IRQ: interrupt count
        loop += resp(3, 0, SIG, 0, seq)  # IRQ_STATUS, W1C, SCRATCH, FLAGS, tone SEQ
        loop += resp(*[1000 * (i + 1) for i in range(40)])  # sums of squares, Gold words
    yield "session", head + cfg + loop
    yield "timeout", head + cfg + resp(0, status=2) + resp(0, SIG) + loop
    yield "slverr", head + resp(0, status=1)
    yield "restart", head + cfg + resp(1, 3, 0, 0) + cfg + loop


def replay_seeds():
    hdr = "# psdrx register trace v1 (R addr data | W addr data | I count | T)\n"
    ident = f"R 0x0000 0x{MAGIC:08x}\nR 0x0004 0x{VERSION:08x}\n"
    yield "ident", hdr + ident
    body = "".join(f"R 0x{4 * i:04x} 0x{i:08x}\nW 0x{4 * i + 4:04x} 0x{i + 1:08x}\nI 0x{i:08x}\n"
                   for i in range(8))
    yield "ops", hdr + ident + body + "T\n"


def calib_seeds():
    dark = [{"v": [0.01 * (i % 3), 0.02, 0.01, 0.0]} for i in range(4)]
    flat = [{"v": [1.0 + 0.1 * i, 1.2, 0.9, 1.1 - 0.05 * i]} for i in range(4)]
    lines = "\n".join(json.dumps(r) for r in dark + flat)
    for mode in range(3):
        yield f"elec{mode}", bytes([4 << 2 | mode]) + lines.encode()
    pts = [{"template": [x, y], "impact": [0.001 * x + 0.0002 * y, 0.001 * y - 0.0001 * x]}
           for x, y in ((-200, -200), (200, -200), (200, 200), (-200, 200), (0, 50), (60, 0))]
    yield "template", json.dumps({"points": pts}).encode()


def main():
    target, out = sys.argv[1], sys.argv[2]
    os.makedirs(out, exist_ok=True)
    gen = {"sock": sock_seeds, "replay": replay_seeds, "calib": calib_seeds}[target]
    for name, data in gen():
        with open(os.path.join(out, f"seed-{name}"), "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)


if __name__ == "__main__":
    main()
