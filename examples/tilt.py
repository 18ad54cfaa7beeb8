#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Prints pitch and roll from acceld ten times a second: the smallest whole program with the acceld
# package. Usage: tilt.py [COUNT]   (COUNT samples, default 10; 0: until interrupted)
import sys

import acceld

count = int(sys.argv[1]) if len(sys.argv) > 1 else 10
try:
    with acceld.Client() as c:  # $ACCELD_SOCKET, else /run/acceld/acceld.sock
        for i, s in enumerate(c.watch(rate_hz=10, timeout=5), start=1):
            print(f"pitch {s.pitch:+7.2f}  roll {s.roll:+7.2f}  {'calibrated' if s.calibrated else 'uncalibrated'}",
                  flush=True)
            if i == count:
                break
except (OSError, acceld.AcceldError) as e:
    sys.exit(f"tilt.py: {e}")
