"""Drops wall-clock figures from a JSON summary, so that two runs of the same code compare
equal: keys that measure elapsed or wall time, the run's start date, and the count of
heartbeat headers (one per second of wall time), and the log and publish times of recorded
messages. Floats are written
with Python's shortest round-trip repr (bits preserved).

A CSV file (IN.csv) loses the columns of such names instead.

Usage: normalise.py IN.json|IN.csv OUT"""
import json
import re
import sys

WALL = re.compile(r"(wall|elapsed|duration|cpu_time|_seconds_total|timestamp|started|date|rtt|overhead|per_s$|speed|real_time_factor|time_ns$|^header$)", re.I)


def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if not WALL.search(k)}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v


def csv_columns(src, dst):
    """Copies a CSV file without its wall-clock columns; the other cells stay as written."""
    with open(src) as f:
        rows = [line.rstrip("\n").split(",") for line in f]
    keep = [i for i, name in enumerate(rows[0]) if not WALL.search(name)]
    with open(dst, "w") as f:
        for r in rows:
            f.write(",".join(r[i] for i in keep) + "\n")


if sys.argv[1].endswith(".csv"):
    csv_columns(sys.argv[1], sys.argv[2])
else:
    with open(sys.argv[1]) as f:
        data = json.load(f)
    with open(sys.argv[2], "w") as f:
        json.dump(strip(data), f, indent=1, sort_keys=True)
        f.write("\n")
