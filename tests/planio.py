"""Test helpers: read a plan back with the mcap reader into plain arrays."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.reader import make_reader


@dataclass
class PlanData:
    topics: dict = field(default_factory=dict)       # topic -> list of (log_time, dict)
    schemas: dict = field(default_factory=dict)      # topic -> (name, encoding, dict)
    encodings: dict = field(default_factory=dict)
    metadata: dict = field(default_factory=dict)
    attachments: dict = field(default_factory=dict)  # name -> record
    publish_equal_log: bool = True

    def times(self, topic):
        return np.array([t for t, _ in self.topics[topic]], dtype=np.int64)

    def column(self, topic, key):
        return [m[key] for _, m in self.topics[topic]]

    def vec(self, topic, key):
        return np.array([[m[key]["x"], m[key]["y"], m[key]["z"]] for _, m in self.topics[topic]])

    def num(self, topic, key):
        return np.array([np.nan if m[key] is None else m[key] for _, m in self.topics[topic]],
                        dtype=float)

    def arr(self, topic, key):
        return np.array([m[key] for _, m in self.topics[topic]], dtype=float)


def read_plan(path: Path) -> PlanData:
    out = PlanData()
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            out.topics.setdefault(channel.topic, []).append(
                (message.log_time, json.loads(message.data)))
            out.schemas[channel.topic] = (schema.name, schema.encoding, json.loads(schema.data))
            out.encodings[channel.topic] = channel.message_encoding
            if message.publish_time != message.log_time:
                out.publish_equal_log = False
        for m in reader.iter_metadata():
            out.metadata[m.name] = dict(m.metadata)
        for a in reader.iter_attachments():
            out.attachments[a.name] = a
    return out
