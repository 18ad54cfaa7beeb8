#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Logs acceld's tilt to CSV, one row a sample, for a spreadsheet or a plot: survives a daemon restart
# (the stream resumes) and says in the file when samples were lost or the daemon was away.
#   tilt_logger.py --rate 5 --output tilt.csv           # until Ctrl-C
#   tilt_logger.py --rate 40 --count 400 --socket /tmp/acceld.sock
import argparse
import csv
import datetime
import signal
import sys

import acceld

COLUMNS = ["utc", "seq", "pitch_deg", "roll_deg", "gx", "gy", "gz", "calibrated", "lost_before"]


def main() -> int:
    parser = argparse.ArgumentParser(description="Log acceld's tilt as CSV.")
    parser.add_argument("--rate", type=float, default=1.0, help="samples a second (0: every sample)")
    parser.add_argument("--count", type=int, default=0, help="stop after this many rows (0: never)")
    parser.add_argument("--socket", default=None, help="acceld's socket (default: $ACCELD_SOCKET or /run/acceld/acceld.sock)")
    parser.add_argument("--output", default="-", help="CSV file to append to (default: standard output)")
    args = parser.parse_args()

    # SIGTERM ends the log as Ctrl-C does: the last row is whole and flushed.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    out = sys.stdout if args.output == "-" else open(args.output, "a", newline="", encoding="utf-8")
    writer = csv.writer(out)
    if out is sys.stdout or out.tell() == 0:
        writer.writerow(COLUMNS)
    rows = 0
    try:
        with acceld.Client(args.socket) as client:
            previous = None
            for s in client.watch(rate_hz=args.rate, reconnect=True, reconnect_timeout=None):
                # Lost before this row: what the daemon dropped for us; at a full-rate watch (rate 0)
                # also whatever the seq numbers skip. A restarted daemon counts again from its start.
                lost = s.dropped
                if args.rate == 0 and previous is not None and s.seq > previous:
                    lost = max(lost, s.seq - previous - 1)
                previous = s.seq
                utc = datetime.datetime.fromtimestamp(s.time, datetime.timezone.utc).isoformat(timespec="milliseconds")
                writer.writerow([utc, s.seq, f"{s.pitch:.3f}", f"{s.roll:.3f}", f"{s.g[0]:.5f}", f"{s.g[1]:.5f}",
                                 f"{s.g[2]:.5f}", int(s.calibrated), lost])
                out.flush()
                rows += 1
                if rows == args.count:
                    break
    except KeyboardInterrupt:
        pass
    except (OSError, acceld.AcceldError) as e:
        print(f"tilt_logger: {e}", file=sys.stderr)
        return 69
    finally:
        if out is not sys.stdout:
            out.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
