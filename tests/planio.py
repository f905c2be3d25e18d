"""Test helpers: read a plan back with the mcap package's reader (not fastplan's own) into
plain arrays. Messages are decoded with orjson, which is strict JSON (no NaN) and fast."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import orjson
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


def read_plan(path: Path, topics=None) -> PlanData:
    """The plan's messages (of ``topics`` only, if given), metadata and attachments."""
    out = PlanData()
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(topics=topics,
                                                             log_time_order=False):
            out.topics.setdefault(channel.topic, []).append(
                (message.log_time, orjson.loads(message.data)))
            if channel.topic not in out.schemas:
                out.schemas[channel.topic] = (schema.name, schema.encoding,
                                              json.loads(schema.data))
                out.encodings[channel.topic] = channel.message_encoding
            if message.publish_time != message.log_time:
                out.publish_equal_log = False
        for m in reader.iter_metadata():
            out.metadata[m.name] = dict(m.metadata)
        for a in reader.iter_attachments():
            out.attachments[a.name] = a
    return out


def _round(x):
    if isinstance(x, float):
        return float(f"{x:.10g}")
    if isinstance(x, dict):
        return {k: _round(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_round(v) for v in x]
    return x


def golden_dump(plan: PlanData, samples: int = 40) -> dict:
    """A small human-readable summary of a plan for golden files: the segments, the metadata
    that does not depend on the installation, and about ``samples`` evenly spaced setpoints."""
    feed = plan.topics["/feed"]
    n = len(feed)
    idx = sorted(set(np.linspace(0, n - 1, min(n, samples)).round().astype(int).tolist()))
    keep = ("format_version", "refraction", "pressure_hpa", "temperature_c", "humidity",
            "rate_hz")
    out = {"metadata": {k: plan.metadata["fastplan"][k] for k in keep},
           "segments": [m for _, m in plan.topics["/segments"]], "samples": []}
    for i in idx:
        row = {"t_ns": feed[i][0]}
        for topic in ("/feed", "/cable_robot", "/ab_rotator", "/multibeam"):
            row[topic] = _round(plan.topics[topic][i][1])
        out["samples"].append(row)
    return out


TENSION_RTOL = 1e-8
# Durations found by a search (transitions, stretches, shaped segments) are fixed to about
# 1e-6 of themselves, and a CPU with other SIMD paths for exp and sin lands elsewhere in that
# window: 25 us on a 24 s transition. Segment edges and durations are compared to SEARCH_S.
SEARCH_S = 1e-4
SHIFTED = ("_deg", ".position.", ".control_point.", ".cabin_center.")


def compare(a, b, path="", atol=1e-6, rtol=1e-9) -> list[str]:
    """Differences between two decoded dumps, numbers within atol + rtol |b|."""
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return [f"{path}: keys {sorted(set(a) ^ set(b))} differ"]
        return [d for k in a for d in compare(a[k], b[k], f"{path}.{k}", atol, rtol)]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} items against {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b))
                for d in compare(x, y, f"{path}[{i}]", atol, rtol)]
    if isinstance(a, bool) or isinstance(b, bool) or isinstance(a, str) or a is None:
        return [] if a == b else [f"{path}: {a!r} != {b!r}"]
    if isinstance(a, int) and isinstance(b, int) and path.endswith("_ns"):
        tol = SEARCH_S * 1e9 if path.startswith(".segments") else 1000
        return [] if abs(a - b) <= tol else [f"{path}: {a} != {b}"]
    if path.startswith(".segments") and path.endswith("_s") and isinstance(a, (int, float)):
        return [] if abs(a - b) <= SEARCH_S else [f"{path}: {a!r} != {b!r}"]
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        # Tensions and what is derived from them come from the catenary solve, converged to
        # 1e-10 of the cabin's weight in the wrench balance (mechanisms/statics.py): about 1e-9
        # of a tension, which libm and SIMD builds move by as much.
        r = max(rtol, TENSION_RTOL) if "tension" in path or "power" in path else rtol
        # A segment that moves by SEARCH_S moves its samples by its speed times that: 10 um
        # and 1e-5 deg (a thousandth of the 10 mm and 8 arcsec FAST needs), see SEARCH_S.
        if any(k in path for k in SHIFTED):
            atol = max(atol, 1e-5)
        return [] if abs(a - b) <= atol + r * abs(b) else [f"{path}: {a!r} != {b!r}"]
    return [f"{path}: {a!r} != {b!r}"]
