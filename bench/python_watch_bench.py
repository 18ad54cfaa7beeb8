#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# The Python half of client_watch_bench: acceld.Client.watch at full rate for a warm-up, then for
# --seconds measured. Prints "measuring" when the measured window starts, and at its end one JSON line:
# samples received, lost (seq jumps), dropped (of those, this client's), this process's CPU seconds (time.process_time) and the window's.
import argparse
import json
import sys
import time

import acceld

parser = argparse.ArgumentParser()
parser.add_argument("--socket", required=True)
parser.add_argument("--seconds", type=float, default=10)
parser.add_argument("--warmup", type=float, default=2)
args = parser.parse_args()

with acceld.Client(args.socket) as c:
    stream = c.watch(rate_hz=0, timeout=5)
    warm_end = time.monotonic() + args.warmup
    last = None
    for s in stream:
        last = s.seq
        if time.monotonic() >= warm_end:
            break
    print("measuring", flush=True)
    received = lost = dropped = 0
    cpu0, t0 = time.process_time(), time.monotonic()
    end = t0 + args.seconds
    for s in stream:
        lost += s.seq - last - 1
        dropped += s.dropped
        last = s.seq
        received += 1
        if time.monotonic() >= end:
            break
    cpu, seconds = time.process_time() - cpu0, time.monotonic() - t0
print(json.dumps({"received": received, "lost": lost, "dropped": dropped, "cpu_s": cpu, "seconds": seconds,
                  "python": sys.version.split()[0]}), flush=True)
sys.exit(0)
