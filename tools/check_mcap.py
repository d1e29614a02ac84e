#!/usr/bin/env python3
"""Reads graspmap MCAP logs with the official Python `mcap` reader and checks them: every
channel present with its schema, every message decodes as JSON and validates against its
JSON schema, metadata and attachments present. Usage: check_mcap.py LOG.mcap [...]
Needs: pip install mcap jsonschema. Exit 1 on the first problem, naming the file."""
import json
import sys

from mcap.reader import make_reader
import jsonschema

CHANNELS = {"/trial", "/joint_states", "/contacts", "/tactile/palm", "/wrist", "/vf", "/events", "/tf", "/scene"}


def check(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic for c in summary.channels.values()}
        missing = CHANNELS - topics
        if missing:
            raise SystemExit(f"{path}: missing channels {sorted(missing)}")
        validators = {}
        counts = {}
        for schema, channel, message in reader.iter_messages():
            if schema.encoding != "jsonschema" or channel.message_encoding != "json":
                raise SystemExit(f"{path}: {channel.topic}: expected jsonschema/json, got {schema.encoding}/{channel.message_encoding}")
            v = validators.get(schema.id)
            if v is None:
                s = json.loads(schema.data)
                if s.get("type") != "object":
                    raise SystemExit(f"{path}: schema {schema.name} is not an object schema")
                v = validators[schema.id] = jsonschema.Draft202012Validator(s)
            doc = json.loads(message.data)
            errors = list(v.iter_errors(doc))
            if errors:
                raise SystemExit(f"{path}: {channel.topic} message {message.sequence}: {errors[0].message}")
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
        names = [a.name for a in reader.iter_attachments()]
        if not any(n.endswith(".urdf") for n in names) or not any(n.startswith("scenes/") for n in names):
            raise SystemExit(f"{path}: attachments incomplete: {names}")
        md = {m.name: m.metadata for m in reader.iter_metadata()}
        g = md.get("graspmap", {})
        for key in ("graspmap_version", "rapier_version", "sweep_spec", "trial_seed", "sim_params"):
            if key not in g:
                raise SystemExit(f"{path}: metadata 'graspmap' lacks {key}")
        return counts, len(names)


def main():
    if len(sys.argv) < 2:
        raise SystemExit("usage: check_mcap.py LOG.mcap [...]")
    total = 0
    for p in sys.argv[1:]:
        counts, n_att = check(p)
        total += sum(counts.values())
    print(f"check_mcap: {len(sys.argv) - 1} logs, {total} messages, all valid against their schemas")


if __name__ == "__main__":
    main()
