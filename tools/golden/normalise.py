"""Drops wall-clock figures from a JSON summary, so that two runs of the same code compare
equal: keys that measure elapsed or wall time, and the run's start date. Floats are written
with Python's shortest round-trip repr (bits preserved).

Usage: normalise.py IN.json OUT.json"""
import json
import re
import sys

WALL = re.compile(r"(wall|elapsed|duration|cpu_time|_seconds_total|timestamp|started|date|rtt|overhead|per_s$|speed)", re.I)


def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if not WALL.search(k)}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v


with open(sys.argv[1]) as f:
    data = json.load(f)
with open(sys.argv[2], "w") as f:
    json.dump(strip(data), f, indent=1, sort_keys=True)
    f.write("\n")
