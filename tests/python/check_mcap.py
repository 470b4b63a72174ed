#!/usr/bin/env python3
"""Checks a hemocosim run recording with the reference Python MCAP reader.

Usage: check_mcap.py RUN.mcap [--exchanges N]

Checks: one channel per topic (hemocosim/<run id>/<topic>), `json` messages with `jsonschema`
schemas that are valid JSON Schema (draft 2020-12) and named after the message type, every
message valid against its schema, the run metadata with the schema version, and — with
--exchanges N — exactly N interface states and N lesion responses.

Needs the PyPI packages `mcap` and `jsonschema`.
"""
import argparse
import json
import sys
from collections import Counter

import jsonschema
from mcap.reader import make_reader

TOPICS = {"interface", "response", "header", "iteration", "timing", "heart_load", "heart_output"}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("path")
    ap.add_argument("--exchanges", type=int, default=None)
    args = ap.parse_args()

    with open(args.path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None:
            print("no summary section: the recorder did not finish", file=sys.stderr)
            return 1
        channels = summary.channels
        schemas = summary.schemas
        topics = {c.topic.rsplit("/", 1)[-1]: c for c in channels.values()}
        assert set(topics) == TOPICS, f"channels {sorted(topics)} != {sorted(TOPICS)}"
        validators = {}
        for cid, c in channels.items():
            assert c.message_encoding == "json", c
            s = schemas[c.schema_id]
            assert s.encoding == "jsonschema", s
            assert s.name.startswith("hemocosim::"), s.name
            doc = json.loads(s.data)
            jsonschema.Draft202012Validator.check_schema(doc)
            validators[cid] = jsonschema.Draft202012Validator(doc)

        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert "hemocosim" in meta and "schema_version" in meta["hemocosim"], meta

        counts = Counter()
        for schema, channel, message in reader.iter_messages():
            validators[channel.id].validate(json.loads(message.data))
            counts[channel.topic.rsplit("/", 1)[-1]] += 1
        if args.exchanges is not None:
            assert counts["interface"] == args.exchanges, counts
            assert counts["response"] == args.exchanges, counts
        print(json.dumps({"channels": len(channels), "counts": counts}, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
