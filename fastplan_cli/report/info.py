"""What a plan holds and how two plans differ: pure functions on a decoded
:class:`~fastplan_cli.output.reader.PlanFile`, for ``fastplan info`` and ``fastplan diff``.

``summary`` returns plain JSON-able data (SI units, rad, integer ns); ``format_summary`` and
``format_diff`` turn it into text for people (mm/s, deg, UTC).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field

import numpy as np

from . import coverage
from ..plan.timeline import LIMIT_SET
from ..units import NS, utc

# Differing fields shown per message among the first differing messages of a topic.
FIELDS_SHOWN = 4

# Metadata fields that name software versions, ignored by ``diff --ignore-version``.
VERSION_FIELDS = ("version", "numpy_version", "pyerfa_version", "mcap_version")


def _f(x) -> float | None:
    """A float for JSON: NaN and infinities -> None."""
    x = float(x)
    return x if math.isfinite(x) else None


def strict_json(x):
    """``x`` with every non-finite float as None and numpy scalars as Python numbers, so that
    ``json.dumps(..., allow_nan=False)`` writes RFC 8259 JSON."""
    if isinstance(x, dict):
        return {k: strict_json(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [strict_json(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return _f(x)
    return x


def with_times(x):
    """``x`` with each integer ``NAME_ns`` field joined by ``NAME_time``, the same instant as
    Foxglove's ``{sec, nsec}``: JavaScript's JSON.parse (Foxglove, Node) keeps integers only up
    to 2^53, and nanoseconds since 1970 are about 1.8e18."""
    if isinstance(x, dict):
        out = {}
        for k, v in x.items():
            out[k] = with_times(v)
            if k.endswith("_ns") and isinstance(v, int) and not isinstance(v, bool):
                out[f"{k[:-3]}_time"] = {"sec": v // NS, "nsec": v % NS}
        return out
    if isinstance(x, list):
        return [with_times(v) for v in x]
    return x


def dumps(x) -> str:
    """RFC 8259 JSON text (no NaN or Infinity), indented, each ``*_ns`` time also as
    ``*_time`` ``{sec, nsec}`` (:func:`with_times`)."""
    return json.dumps(with_times(strict_json(x)), indent=2, allow_nan=False)


class Extremes:
    """min and max over every finite entry seen (None when there is none, e.g. null
    tensions)."""

    def __init__(self):
        self.lo, self.hi = math.inf, -math.inf

    def add(self, values) -> "Extremes":
        v = np.asarray(values, dtype=float)
        v = v[np.isfinite(v)]
        if v.size:
            self.lo, self.hi = min(self.lo, float(v.min())), max(self.hi, float(v.max()))
        return self

    def result(self) -> dict:
        if self.lo > self.hi:
            return {"min": None, "max": None}
        return {"min": self.lo, "max": self.hi}


def _extremes(values: np.ndarray) -> dict:
    return Extremes().add(values).result()


# --------------------------------------------------------------------------------------------
# info
#
# The summary is reduced as the plan is read: each part takes batches of messages
# (``{topic: Topic}``, any subset of the topics) and gives its result at the end, so a plan of
# any length is summarised in bounded memory. ``summary`` of a plan held in memory is the same
# reduction over one batch.


class SegmentTable:
    """The /segments messages (a few per observation: kept whole)."""

    def __init__(self):
        self.parts = []

    def add(self, batch):
        t = batch.get("/segments")
        if t is not None and t.count:
            self.parts.append(t)

    def result(self) -> list[dict]:
        out = []
        for topic in self.parts:
            c = topic.columns
            for i in range(topic.count):
                row = c["row"][i] if "row" in c else None
                out.append({"kind": c["kind"][i], "observation": c["observation"][i],
                            "label": c["label"][i] if "label" in c else None,
                            "row": None if row is None or (isinstance(row, float) and
                                                           math.isnan(row)) else int(row),
                            "start_ns": int(c["start_ns"][i]), "end_ns": int(c["end_ns"][i]),
                            "duration_s": float(c["duration_s"][i])})
        return out


class _FeedPeaks:
    """Per segment kind: samples and the peak speed, acceleration and jerk."""

    QUANTITIES = (("speed", "velocity"), ("acceleration", "acceleration"), ("jerk", "jerk"))

    def __init__(self):
        self.kinds: dict = {}      # kind -> [samples, {quantity: peak}]
        self.samples = 0

    def add(self, batch):
        feed = batch.get("/feed")
        if feed is None or feed.count == 0:
            return
        self.samples += feed.count
        kinds = feed.columns["segment"]
        norms = {q: np.linalg.norm(feed.vector(key), axis=1) for q, key in self.QUANTITIES}
        for kind in dict.fromkeys(kinds.tolist()):
            sel = kinds == kind
            entry = self.kinds.setdefault(kind, [0, {q: -math.inf for q in norms}])
            entry[0] += int(sel.sum())
            for q, n in norms.items():
                entry[1][q] = max(entry[1][q], float(n[sel].max()))

    def result(self, config: dict) -> list[dict]:
        limits = config.get("limits", {}).get("feed", {})
        out = []
        for kind, (samples, peaks) in self.kinds.items():
            lim_set = LIMIT_SET.get(kind)
            lim = limits.get(lim_set, {})
            entry = {"kind": kind, "samples": samples, "limit_set": lim_set}
            for q, peak in peaks.items():
                limit = lim.get(q)
                entry[q] = {"peak": peak, "limit": limit,
                            "fraction": peak / limit if limit else None}
            out.append(entry)
        return out


class _Cables:
    FIELDS = (("lengths", "cable_lengths", False), ("abs_rates", "cable_rates", True),
              ("abs_accels", "cable_accels", True), ("tensions", "cable_tensions", False))

    def __init__(self):
        self.seen = False
        self.ext = {name: Extremes() for name, _, _ in self.FIELDS}

    def add(self, batch):
        cab = batch.get("/cable_robot")
        if cab is None or cab.count == 0:
            return
        self.seen = True
        for name, key, absolute in self.FIELDS:
            v = cab.array(key)
            self.ext[name].add(np.abs(v) if absolute else v)

    def result(self) -> dict:
        return {k: e.result() for k, e in self.ext.items()} if self.seen else {}


class _AB:
    def __init__(self):
        self.seen = False
        self.ext = {k: Extremes() for k in ("theta_a", "theta_b")}

    def add(self, batch):
        ab = batch.get("/ab_rotator")
        if ab is None or ab.count == 0:
            return
        self.seen = True
        for k, e in self.ext.items():
            e.add(ab.columns[k])

    def result(self) -> dict:
        return {k: e.result() for k, e in self.ext.items()} if self.seen else {}


class _Zenith:
    """Per observation, the zenith-angle range of the pointing and the largest
    back-illumination angle on its observing samples; a warning for each beyond the config's
    full-gain zenith angle, where the 300 m illuminated aperture leaves the dish."""

    def __init__(self):
        self.seen = False
        self.obs: dict = {}      # name -> [Extremes of za, largest illumination angle or None]

    def add(self, batch):
        feed = batch.get("/feed")
        if feed is None or feed.count == 0:
            return
        self.seen = True
        c = feed.columns
        observing = c["segment"] == "observe"
        beta = c.get("illumination_angle")
        for name in dict.fromkeys(c["observation"][observing].tolist()):
            sel = observing & (c["observation"] == name)
            entry = self.obs.setdefault(name, [Extremes(), None])
            entry[0].add(c["zenith_angle"][sel])
            if beta is not None:
                b = float(beta[sel].max())
                entry[1] = b if entry[1] is None else max(entry[1], b)

    def result(self, config: dict) -> dict:
        out: dict = {"full_gain_zenith_angle": None, "observations": [], "warnings": []}
        if not self.seen:
            return out
        full = config.get("full_gain_zenith_angle")
        out["full_gain_zenith_angle"] = full
        for name, (za, beta) in self.obs.items():
            r = za.result()
            entry = {"name": name, "min": r["min"], "max": r["max"], "illumination_max": beta}
            out["observations"].append(entry)
            if full is not None and entry["max"] is not None and entry["max"] > full:
                tilt = ("" if not beta else f", the feed back-illuminating by up to "
                        f"{math.degrees(beta):.1f} deg")
                out["warnings"].append(
                    f"observation {name!r} reaches a zenith angle of "
                    f"{math.degrees(entry['max']):.2f} deg, beyond the full-gain "
                    f"{math.degrees(full):.1f} deg: the illuminated aperture is reduced there "
                    f"(lower gain){tilt}")
        return out


class Peak:
    """The largest |value| seen, and when (None until a finite value is seen)."""

    def __init__(self):
        self.value, self.t_ns = None, None

    def add(self, t_ns: np.ndarray, values) -> "Peak":
        v = np.abs(np.asarray(values, dtype=float))
        if v.ndim > 1:
            v = np.max(v, axis=1)
        v = np.where(np.isfinite(v), v, -np.inf)
        if v.size and np.isfinite(v.max()):
            k = int(np.argmax(v))
            if self.value is None or v[k] > self.value:
                self.value, self.t_ns = float(v[k]), int(t_ns[k])
        return self

    def result(self, limit) -> dict:
        return {"peak": self.value, "t_ns": self.t_ns, "limit": limit,
                "fraction": self.value / limit if limit and self.value is not None else None}


# The mechanisms besides the feed and the cables: (name in info, topic, config limit set,
# {quantity: (columns, config limit key)}); angles give their range, rates their peak |value|.
# A column a plan lacks (an older plan) is left out.
MECHANISMS = (
    ("multibeam", "/multibeam", "multibeam",
     {"angle": (("angle",), "range"), "rate": (("rate",), "speed"),
      "acceleration": (("accel",), "acceleration")}),
    ("ab_rotator", "/ab_rotator", "ab_rotator",
     {"angle": (("theta_a", "theta_b"), "range"), "rate": (("rate_a", "rate_b"), "speed"),
      "acceleration": (("accel_a", "accel_b"), "acceleration")}),
    ("cabin", "/cable_robot", "cabin",
     {"angle": (("cabin_tilt",), "max_tilt"), "rate": (("cabin_angular_rate",), "speed"),
      "acceleration": (("cabin_angular_accel",), "acceleration")}),
)


class _Mechanisms:
    """Per mechanism (multibeam, A-B rotator, cabin): the range of its angles and its peak
    |angle|, |rate| and |acceleration| with when they occur, against the plan's config limits
    (``limits.<mechanism>``: the angle against ``range`` or, for the cabin's tilt,
    ``max_tilt``)."""

    def __init__(self):
        self.parts = {name: {"ranges": {}, "peaks": {}} for name, *_ in MECHANISMS}

    def add(self, batch):
        for name, topic, _, quantities in MECHANISMS:
            t = batch.get(topic)
            if t is None or t.count == 0:
                continue
            part = self.parts[name]
            for q, (cols, _) in quantities.items():
                present = [c for c in cols if c in t.columns]
                if not present:
                    continue
                values = np.stack([t.columns[c].astype(float) for c in present], axis=1)
                part["peaks"].setdefault(q, Peak()).add(t.t_ns, values)
                if q == "angle":
                    for c in present:
                        part["ranges"].setdefault(c, Extremes()).add(t.columns[c])

    def result(self, config: dict) -> dict:
        limits = config.get("limits", {})
        out = {}
        for name, _, lim_set, quantities in MECHANISMS:
            part = self.parts[name]
            if not part["peaks"]:
                continue
            lim = limits.get(lim_set, {})
            entry = {"ranges": {c: e.result() for c, e in part["ranges"].items()}}
            for q, (_, key) in quantities.items():
                if q in part["peaks"]:
                    entry[q] = part["peaks"][q].result(lim.get(key))
            out[name] = entry
        return out


class Kept:
    """Topics kept whole (low-rate ones: /beams is at 1 Hz), for parts that need all of a
    topic at once; ``plan(p)`` is ``p`` holding them. ``rows(topic)``: which of a batch's
    messages to keep (a boolean mask), all of them without it."""

    def __init__(self, topics: tuple[str, ...], rows=None):
        self.parts: dict = {t: [] for t in topics}
        self.rows = rows

    def add(self, batch):
        for name, parts in self.parts.items():
            t = batch.get(name)
            if t is not None and self.rows is not None:
                t = t.take(np.nonzero(self.rows(t))[0])
            if t is not None and t.count:
                parts.append(t)

    def plan(self, plan):
        from dataclasses import replace

        from ..output.reader import concat
        return replace(plan, topics={**plan.topics, **{name: concat(parts) for name, parts
                                                       in self.parts.items() if parts}})


class Summary:
    """The reduction behind :func:`summary`: ``add`` each batch, then ``result(plan)``.
    ``maps``: the observations whose beams the coverage reads (maps and drifts), when known
    before reading; then only their observing samples of ``/beams`` are kept (a day of
    tracks keeps none), else all of them."""

    def __init__(self, maps: set | None = None):
        self.segments, self.feed, self.cables, self.ab = SegmentTable(), _FeedPeaks(), \
            _Cables(), _AB()
        self.zenith = _Zenith()
        self.mechanisms = _Mechanisms()
        self.kept = Kept(("/beams",), None if maps is None else
                         lambda t: _observing_in(t, maps))

    def add(self, batch: dict) -> "Summary":
        for part in (self.segments, self.feed, self.cables, self.ab, self.zenith,
                     self.mechanisms, self.kept):
            part.add(batch)
        return self

    def result(self, plan) -> dict:
        segs = self.segments.result()
        start = min((s["start_ns"] for s in segs), default=None)
        end = max((s["end_ns"] for s in segs), default=None)
        span_s = (end - start) / NS if segs else 0.0
        modes = _modes(plan)
        table = annotate(segs, _segments_info(plan), modes)
        use = time_use(table, span_s)
        parks = _parks(table)
        observations: dict = {}
        for s in segs:
            o = observations.setdefault(s["observation"], {
                "name": s["observation"], "mode": modes.get(s["observation"]),
                "start_ns": None, "end_ns": None, "observe_s": 0.0})
            if s["kind"] == "observe":
                o["start_ns"] = s["start_ns"] if o["start_ns"] is None else o["start_ns"]
                o["end_ns"] = s["end_ns"]
                o["observe_s"] += s["duration_s"]
        for name, (a, b) in parks.items():
            observations[name].update(parked_from_ns=a, parked_until_ns=b,
                                      parked_s=(b - a) / NS)
        rate = plan.metadata.get("rate_hz")
        out = {
            "file": plan.path,
            "metadata": dict(plan.metadata),
            "span": {"start_ns": start, "end_ns": end, "duration_s": span_s,
                     "samples": self.feed.samples,
                     "rate_hz": _number(rate) if rate is not None else None},
            "observations": list(observations.values()),
            "segments": [{k: s[k] for k in SEGMENT_FIELDS} for s in table],
            "efficiency": use["efficiency"],
            "time": use,
            "feed": self.feed.result(plan.config()),
            "cables": self.cables.result(),
            "ab_rotator": self.ab.result(),
            "mechanisms": self.mechanisms.result(plan.config()),
            "zenith": self.zenith.result(plan.config()),
            "coverage": coverage.summary(self.kept.plan(plan), segs),
        }
        return _with_vibration(out, plan.metadata)


def _with_vibration(out: dict, metadata: dict) -> dict:
    """``out`` with what a plan's suspension model (its ``vibration`` metadata) says: per
    segment its rigid duration and the modelled residual at its end, per observation the
    worst residual while observing, and the model itself."""
    text = metadata.get("vibration")
    if not text:
        return out
    vib = json.loads(text)
    # in the same order as /segments, which carries the same segments
    same = len(vib["segments"]) == len(out["segments"])
    for i, s in enumerate(out["segments"]):
        v = vib["segments"][i] if same else {}
        s["rigid_s"], s["residual_m"] = v.get("rigid_s"), v.get("residual_m")
    worst = {o["name"]: o for o in vib["observations"]}
    for o in out["observations"]:
        w = worst.get(o["name"])
        o["worst_residual_m"] = None if w is None else w["worst_residual_m"]
        o["worst_residual_ns"] = None if w is None else w["at_ns"]
    out["vibration"] = {k: vib[k] for k in ("band_hz", "damping_ratio", "max_residual_m",
                                             "frequencies")}
    return out


def _modes(plan) -> dict:
    """Observation name -> its mode, from the plan's ``request.yaml`` (empty if it has none)."""
    return {name: o.mode for name, o in coverage.requested_observations(plan).items()}


def _segments_info(plan) -> list[dict]:
    """The metadata's ``segments_info`` entries (empty when absent or not JSON)."""
    try:
        entries = json.loads(plan.metadata.get("segments_info", "[]"))
    except ValueError:
        return []
    return [e for e in entries if isinstance(e, dict)] if isinstance(entries, list) else []


SEGMENT_INFO_FIELDS = ("limited_by", "feed_min_s", "change", "slowed_to", "slowed_over_m")
SEGMENT_FIELDS = ("kind", "observation", "label", "row", "detail", "park", "start_ns",
                  "end_ns", "duration_s") + SEGMENT_INFO_FIELDS


def annotate(segs: list[dict], entries: list[dict], modes: dict) -> list[dict]:
    """The segments with what the table shows beside them: ``detail`` (the on/off label, the
    scan row, or for a park's segments ``to park`` and ``parked``), ``park``, and the
    ``segments_info`` entry of start, termination, switch and transition segments
    (``limited_by``, ``feed_min_s``, ``change``, and for a switch slowed over the
    back-illumination ramp ``slowed_to`` (of the switching speed) and ``slowed_over_m``; None
    elsewhere), matched in order by kind and observation."""
    out = [dict(s, park=modes.get(s["observation"]) == "park",
                **dict.fromkeys(SEGMENT_INFO_FIELDS)) for s in segs]
    j = 0
    for e in entries:
        k = next((i for i in range(j, len(out)) if out[i]["kind"] == e.get("kind") and
                  out[i]["observation"] == e.get("observation")), None)
        if k is None:
            continue
        out[k].update({f: e.get(f) for f in SEGMENT_INFO_FIELDS})
        j = k + 1
    moved = {s["observation"] for s in out if s["park"] and s["kind"].startswith("switch")}
    arrived: set = set()        # parks whose move to the park position has been seen
    for s in out:
        if not s["park"]:
            parts = [s["label"] or "", f"row {s['row']}" if s["row"] is not None else ""]
        elif s["kind"].startswith("switch"):
            parts = ["to park"]
            arrived.add(s["observation"])
        elif s["kind"] == "hold":
            at_park = s["observation"] in arrived or s["observation"] not in moved
            parts = ["parked" if at_park else "waiting to park"]
        else:
            parts = ["park"]
        s["detail"] = " ".join(p for p in parts if p)
    return out


def time_use(segs: list[dict], span_s: float) -> dict:
    """How the plan's span is spent: observing, moving (switches, starts, terminations,
    transitions) and idle (holds, of which parked: holds at a park), in s; ``efficiency``
    observing over the span, ``efficiency_active`` observing over observing plus moving."""
    observe = sum(s["duration_s"] for s in segs if s["kind"] == "observe")
    idle = sum(s["duration_s"] for s in segs if s["kind"] == "hold")
    parked = sum(s["duration_s"] for s in segs if s["kind"] == "hold" and
                 s.get("detail") == "parked")
    moving = sum(s["duration_s"] for s in segs if s["kind"] not in ("observe", "hold"))
    return {"observe_s": observe, "moving_s": moving, "idle_s": idle, "parked_s": parked,
            "efficiency": observe / span_s if span_s > 0 else None,
            "efficiency_active": observe / (observe + moving) if observe + moving > 0
            else None}


def _parks(segs: list[dict]) -> dict:
    """Park name -> (parked from, parked until) in ns, for parks that reach the park
    position."""
    out: dict = {}
    for s in segs:
        if s["park"] and s["detail"] == "parked":
            a, b = out.get(s["observation"], (s["start_ns"], s["end_ns"]))
            out[s["observation"]] = (min(a, s["start_ns"]), max(b, s["end_ns"]))
    return out


def _number(text) -> float | None:
    try:
        return _f(text)
    except ValueError:
        return None


def summary(plan) -> dict:
    """Everything ``fastplan info`` shows, as JSON-able data in SI units (rad, ns), of a plan
    held in memory (:class:`~fastplan_cli.output.reader.PlanFile`); :func:`summarise` reads
    and reduces a file in bounded memory and gives the same.

    Keys: ``file``, ``metadata``, ``span`` (start_ns, end_ns, duration_s, samples, rate_hz),
    ``observations`` (name, mode, start_ns, end_ns, observe_s; a park that reaches the park
    position also parked_from_ns, parked_until_ns, parked_s), ``segments`` (kind,
    observation, label, row, detail, park, start_ns, end_ns, duration_s and segments_info's
    limited_by, feed_min_s, change: :func:`annotate`), ``efficiency`` (observing time over the
    plan's span), ``time`` (:func:`time_use`), ``feed`` (per segment kind: peak speed,
    acceleration and jerk with the limit set and its limits), ``cables`` (lengths, |rates|,
    |accels|, tensions: extremes over all six), ``ab_rotator`` (ranges of theta_a, theta_b),
    ``mechanisms`` (multibeam, A-B rotator, cabin: angle ranges and peaks against the limits,
    :class:`_Mechanisms`), ``zenith`` (each observation's zenith-angle
    range while observing and its back-illumination, with warnings where the illuminated
    aperture is reduced), ``coverage`` (each map's and drift's beam
    tracks across the scan and their gaps, with warnings: report/coverage.py).
    """
    return Summary().add(plan.topics).result(plan)


def _observing_in(topic, names: set) -> np.ndarray:
    """Which messages of a ``/beams`` batch are observing samples of one of ``names``."""
    obs, seg = topic.columns.get("observation"), topic.columns.get("segment")
    if obs is None or seg is None:
        return np.zeros(topic.count, dtype=bool)
    return (seg == "observe") & np.isin(obs, list(names))


def summarise(path, progress=None) -> dict:
    """:func:`summary` of the plan file ``path``, reduced as it is read (bounded memory: of
    ``/beams`` only the maps' and drifts' observing samples are kept, known from the request
    attachment read first through the file's summary). ``progress(done_bytes)`` is called now
    and then."""
    from ..output.reader import PlanStream, read_attachment
    stream = PlanStream(path, progress=progress)
    data = read_attachment(path, "request.yaml")
    acc = Summary(None if data is None else coverage.mapped(data))
    for batch in stream:
        acc.add(batch)
    return acc.result(stream.plan)


def _deg(x):
    return "-" if x is None else f"{math.degrees(x):.4f}"


def _num(x, scale=1.0, fmt=".4g"):
    return "-" if x is None else format(x * scale, fmt)


def format_summary(info: dict) -> str:
    """The human-readable ``fastplan info`` report."""
    lines = []
    sp = info["span"]
    lines.append(f"plan {info['file']}")
    if sp["start_ns"] is not None:
        lines.append(f"  span {utc(sp['start_ns'], digits=3)} to {utc(sp['end_ns'], digits=3)} "
                     f"({sp['duration_s']:g} s), {sp['samples']} samples per topic at "
                     f"{_num(sp['rate_hz'], fmt='g')} Hz")
    lines += _efficiency_lines(info)
    lines.append("")
    vib = info.get("vibration")
    lines.append("observations")
    for o in info["observations"]:
        worst = (f"  worst residual {_num(o.get('worst_residual_m'), 1e3, '.3f')} mm"
                 if vib and o.get("worst_residual_m") is not None else "")
        lines.append(f"  {_observation_line(o)}{worst}")
    lines.append("")
    lines += _segment_table(info["segments"], vib is not None)
    if vib:
        lines.append("")
        lines.append(f"vibration model: band {vib['band_hz'][0]:g}-{vib['band_hz'][1]:g} Hz "
                     f"({vib['frequencies']} frequencies), damping ratio "
                     f"{vib['damping_ratio']:g}, max residual while observing "
                     f"{vib['max_residual_m'] * 1e3:g} mm")
    lines.append("")
    lines.append("feed peaks per segment kind (limit set: peak / limit)")
    for e in info["feed"]:
        parts = []
        for q, unit in (("speed", "mm/s"), ("acceleration", "mm/s^2"), ("jerk", "mm/s^3")):
            v = e[q]
            frac = f" ({v['fraction'] * 100:.0f}%)" if v["fraction"] is not None else ""
            parts.append(f"{q} {_num(v['peak'], 1e3)} / {_num(v['limit'], 1e3)} {unit}{frac}")
        lines.append(f"  {e['kind']:<13} [{e['limit_set']}] " + ", ".join(parts))
    c = info["cables"]
    if c:
        lines.append("")
        lines.append("cables (extremes over all six)")
        lines.append(f"  length {_num(c['lengths']['min'], fmt='.6g')} to "
                     f"{_num(c['lengths']['max'], fmt='.6g')} m; |rate| up to "
                     f"{_num(c['abs_rates']['max'], 1e3)} mm/s; |accel| up to "
                     f"{_num(c['abs_accels']['max'], 1e3)} mm/s^2")
        t = c["tensions"]
        lines.append("  tension " + ("not planned (null)" if t["min"] is None else
                                     f"{t['min'] / 1e3:.4g} to {t['max'] / 1e3:.4g} kN"))
    lines += _mechanism_lines(info.get("mechanisms") or {})
    z = info.get("zenith") or {}
    if z.get("observations"):
        lines.append("")
        lines.append("zenith angle while observing")
        for e in z["observations"]:
            back = ("" if not e["illumination_max"] else
                    f", back-illumination up to {_deg(e['illumination_max'])} deg")
            lines.append(f"  {e['name']:<16} {_deg(e['min'])} to {_deg(e['max'])} deg{back}")
        lines += [f"  warning: {w}" for w in z["warnings"]]
    lines += coverage.format_lines(info["coverage"])
    lines.append("")
    lines.append("metadata")
    for k, v in info["metadata"].items():
        if k == "vibration":      # shown above, per segment and observation
            continue
        shown = "(in the segment table: feed_min_s, limited_by)" if k == "segments_info" else v
        lines.append(f"  {k}: {shown}")
    return "\n".join(lines)


def _efficiency_lines(info: dict) -> list[str]:
    """Observing over the span and over observing plus moving time, and the idle time."""
    use = info.get("time")
    if not use:
        return [f"  observing efficiency {_num(info['efficiency'], 100, '.1f')}%"]
    parked = f", {use['parked_s']:g} s of it parked" if use["parked_s"] else ""
    return [f"  observing efficiency {_num(use['efficiency'], 100, '.1f')}% of the span, "
            f"{_num(use['efficiency_active'], 100, '.1f')}% of observing plus moving time",
            f"  time: {use['observe_s']:g} s observing, {use['moving_s']:g} s moving, "
            f"{use['idle_s']:g} s idle (holds{parked})"]


def _observation_line(o: dict) -> str:
    if o.get("parked_from_ns") is not None:
        when = (f"parked {utc(o['parked_from_ns'], digits=3)} to "
                f"{utc(o['parked_until_ns'], digits=3)} ({o['parked_s']:g} s)")
    elif o.get("mode") == "park":
        when = "park (does not reach the park position)"
    elif o["start_ns"] is not None:
        when = (f"{utc(o['start_ns'], digits=3)} to {utc(o['end_ns'], digits=3)}  "
                f"observe {o['observe_s']:g} s")
    else:
        when = "not observed"
    return f"{o['name']:<16} {when}"


def _segment_table(segs: list[dict], vibration: bool = False) -> list[str]:
    """The segment table: kind, observation, what it is (on/off, row, park), start, duration
    and, from ``segments_info``, the feed's own minimum time and what set the duration; with a
    vibration model also the rigid duration the segment would have had and the modelled
    residual oscillation at its end."""
    extra = f" {'rigid_s':>10} {'residual_mm':>11}" if vibration else ""
    lines = ["segments",
             f"  {'kind':<13} {'observation':<16} {'detail':<10} {'start (UTC)':<25} "
             f"{'duration_s':>10} {'feed_min_s':>10}{extra}  limited_by"]
    for s in segs:
        fmin = s.get("feed_min_s")
        why = s.get("limited_by") or ""
        if s.get("slowed_to") is not None:
            why += (f" (slowed to {s['slowed_to']:.0%} over {s['slowed_over_m']:.0f} m of the "
                    "ramp)")
        extra = (f" {_num(s.get('rigid_s'), fmt='g'):>10} "
                 f"{_num(s.get('residual_m'), 1e3, '.3f'):>11}") if vibration else ""
        lines.append((f"  {s['kind']:<13} {s['observation']:<16} {s.get('detail') or '':<10} "
                      f"{utc(s['start_ns'], digits=3):<25} {s['duration_s']:>10g} "
                      f"{'' if fmin is None else format(fmin, 'g'):>10}{extra}  "
                      f"{why}").rstrip())
    return lines


MECHANISM_TITLES = (("multibeam", "multibeam rotator", {"angle": "angle"}),
                    ("ab_rotator", "A-B rotator", {"theta_a": "A", "theta_b": "B"}),
                    ("cabin", "cabin", {"cabin_tilt": "tilt"}))


def _peak_text(name: str, p: dict | None, unit: str) -> str:
    if p is None or p["peak"] is None:
        return f"{name} -"
    frac = f" ({p['fraction'] * 100:.0f}%)" if p["fraction"] is not None else ""
    when = f" at {utc(p['t_ns'], digits=3)}" if p["t_ns"] is not None and p["peak"] else ""
    return f"{name} {_deg(p['peak'])} / {_deg(p['limit'])} {unit}{frac}{when}"


def _mechanism_lines(mech: dict) -> list[str]:
    """Per mechanism its angle ranges, and peak |angle|, |rate| and |acceleration| against
    the config's limits (deg, deg/s, deg/s^2)."""
    lines = []
    for key, title, names in MECHANISM_TITLES:
        m = mech.get(key)
        if not m:
            continue
        lines += ["", f"{title} (peak / limit)"]
        ranges = ", ".join(f"{names.get(c, c)} {_deg(r['min'])} to {_deg(r['max'])}"
                           for c, r in m["ranges"].items())
        lines.append(f"  {ranges or 'angle -'} deg; "
                     + _peak_text("|angle|", m.get("angle"), "deg"))
        lines.append("  " + _peak_text("|rate|", m.get("rate"), "deg/s") + "; " +
                     _peak_text("|acceleration|", m.get("acceleration"), "deg/s^2"))
    return lines


# --------------------------------------------------------------------------------------------
# diff


@dataclass(frozen=True)
class Difference:
    """One differing value: in a topic's message (``index``, ``t_ns``) or elsewhere."""

    where: str              # topic name, "metadata" or "attachment NAME"
    field: str
    a: object
    b: object
    t_ns: int | None = None
    index: int | None = None

    @property
    def delta(self) -> float | int | None:
        """b - a: exact for two integers, float for other numbers, None otherwise."""
        a, b = self.a, self.b
        if not (_is_number(a) and _is_number(b)):
            return None
        if isinstance(a, int) and isinstance(b, int):
            return b - a
        return float(b) - float(a)


@dataclass(frozen=True)
class TopicDiff:
    topic: str
    count_a: int
    count_b: int
    first: list = field(default_factory=list)      # [Difference], first differing messages
    largest: dict = field(default_factory=dict)    # field -> Difference of largest |delta|
    n_differing: int = 0                           # messages with at least one difference
    problems: list = field(default_factory=list)   # structural: times, fields, schemas
    groups: dict = field(default_factory=dict)     # field group -> messages differing in it

    @property
    def equal(self) -> bool:
        return self.count_a == self.count_b and not self.n_differing and not self.problems


@dataclass(frozen=True)
class PlanDiff:
    a: str
    b: str
    topics: list                    # [TopicDiff]
    metadata: list                  # [Difference]
    attachments: list               # [Difference] (field: a key path or 'line N')
    request_diff: list = field(default_factory=list)   # unified diff lines of request.yaml

    @property
    def equal(self) -> bool:
        return all(t.equal for t in self.topics) and not self.metadata and \
            not self.attachments


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _same(x, y, atol: float, rtol: float) -> bool:
    """Two decoded values equal: integers and everything but numbers exactly, other numbers
    within ``atol + rtol max(|x|, |y|)``, NaN equal only to NaN."""
    if not (_is_number(x) and _is_number(y)):
        return x == y
    if isinstance(x, int) and isinstance(y, int):
        return x == y
    x, y = float(x), float(y)
    if math.isnan(x) or math.isnan(y):
        return math.isnan(x) and math.isnan(y)
    return x == y or abs(x - y) <= atol + rtol * max(abs(x), abs(y))


def _close(a: np.ndarray, b: np.ndarray, atol: float, rtol: float) -> np.ndarray:
    """|a - b| <= atol + rtol max(|a|, |b|), with NaN (null) equal only to NaN."""
    with np.errstate(invalid="ignore"):
        ok = (a == b) | (np.abs(a - b) <= atol + rtol * np.maximum(np.abs(a), np.abs(b)))
    na, nb = np.isnan(a), np.isnan(b)
    return np.where(na | nb, na & nb, ok)


def _mismatch(a: np.ndarray, b: np.ndarray, atol: float, rtol: float) -> np.ndarray:
    """Per message, whether two columns differ: integers and strings exactly, numbers within
    the tolerances."""
    if a.dtype == object or b.dtype == object:
        return np.array([not _same(x, y, atol, rtol) for x, y in zip(a.tolist(), b.tolist())],
                        dtype=bool)
    if a.dtype.kind in "iu" and b.dtype.kind in "iu":
        return a != b
    return ~_close(a.astype(float), b.astype(float), atol, rtol)


def _distance(a: np.ndarray, b: np.ndarray, mismatch: np.ndarray) -> np.ndarray:
    """|b - a| per message where comparable (inf where one is null), 1/0 for other types."""
    if a.dtype == object or b.dtype == object:
        return mismatch.astype(float)
    with np.errstate(invalid="ignore"):
        d = np.abs(b.astype(float) - a.astype(float))
    return np.where(np.isnan(d), np.where(mismatch, np.inf, 0.0), d)


def _value(x):
    """A column entry as a plain Python value (NaN -> None)."""
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and math.isnan(x):
        return None
    return x


def field_group(name: str) -> str:
    """The group a field's differences are counted in: array indices and the components of
    vectors and quaternions as ``*`` (``cable_lengths[*]``, ``position.*``,
    ``beams[*].ra``)."""
    return re.sub(r"\.[xyzw]$", ".*", re.sub(r"\[\d+\]", "[*]", name))


class TopicCompare:
    """Two topics compared message by message as their batches arrive (any sizes, from A and
    B in any order); :meth:`result` gives the :class:`TopicDiff`."""

    def __init__(self, name: str, atol: float, rtol: float, first: int = 3):
        self.name, self.atol, self.rtol, self.first = name, atol, rtol, first
        self.schema = {"a": None, "b": None}
        self.fields = {"a": {}, "b": {}}
        self.count = {"a": 0, "b": 0}
        self.buffer = {"a": [], "b": []}
        self.compared = 0
        self.n_differing = 0
        self.firsts: list = []
        self.first_messages = 0
        self.largest: dict = {}       # field -> (distance, Difference)
        self.groups: dict = {}        # field group -> messages differing in it
        self.ended: set = set()

    def add(self, side: str, topic) -> None:
        self.count[side] += topic.count
        self.schema[side] = self.schema[side] or topic.schema
        self.fields[side].update(dict.fromkeys(topic.columns))
        if topic.count and not self.ended - {side}:
            self.buffer[side].append(topic)
        while self.buffer["a"] and self.buffer["b"]:
            ta, tb = self.buffer["a"][0], self.buffer["b"][0]
            n = min(ta.count, tb.count)
            self._compare(ta.take(slice(0, n)), tb.take(slice(0, n)))
            for side_, t in (("a", ta), ("b", tb)):
                if t.count == n:
                    self.buffer[side_].pop(0)
                else:
                    self.buffer[side_][0] = t.take(slice(n, None))

    def end(self, side: str) -> None:
        """``side`` has no more messages: the other side's unmatched ones are only counted."""
        self.ended.add(side)
        self.buffer = {"a": [], "b": []}

    def _compare(self, ta, tb) -> None:
        n = ta.count
        per_field = {}
        t_bad = ta.t_ns != tb.t_ns
        if np.any(t_bad):
            per_field["log_time"] = (t_bad, ta.t_ns, tb.t_ns)
        for f, a in ta.columns.items():
            b = tb.columns.get(f)
            if b is None:
                continue
            m = _mismatch(a, b, self.atol, self.rtol)
            if np.any(m):
                per_field[f] = (m, a, b)
        if not per_field:
            self.compared += n
            return
        bad = np.zeros(n, dtype=bool)
        by_group: dict = {}
        for f, (m, _, _) in per_field.items():
            bad |= m
            g = field_group(f)
            by_group[g] = by_group[g] | m if g in by_group else m
        self.n_differing += int(bad.sum())
        for g, m in by_group.items():
            self.groups[g] = self.groups.get(g, 0) + int(m.sum())
        for k in np.nonzero(bad)[0][:max(0, self.first - self.first_messages)].tolist():
            self.first_messages += 1
            for f, (m, a, b) in per_field.items():
                if m[k]:
                    self.firsts.append(Difference(self.name, f, _value(a[k]), _value(b[k]),
                                                  int(ta.t_ns[k]), self.compared + k))
        for f, (m, a, b) in per_field.items():
            d = _distance(a, b, m)
            k = int(np.argmax(np.where(m, d, -1.0)))
            if f not in self.largest or d[k] > self.largest[f][0]:
                self.largest[f] = (float(d[k]), Difference(
                    self.name, f, _value(a[k]), _value(b[k]), int(ta.t_ns[k]),
                    self.compared + k))
        self.compared += n

    def result(self, count_a: int | None = None, count_b: int | None = None) -> TopicDiff:
        ca = self.count["a"] if count_a is None else count_a
        cb = self.count["b"] if count_b is None else count_b
        fa, fb = self.fields["a"], self.fields["b"]
        problems = []
        if self.schema["a"] is not None and self.schema["b"] is not None and \
                self.schema["a"] != self.schema["b"]:
            problems.append(f"schema {self.schema['a']} in A, {self.schema['b']} in B")
        problems += [f"field {f} only in A" for f in fa if f not in fb]
        problems += [f"field {f} only in B" for f in fb if f not in fa]
        order = ["log_time"] + list(fa)
        largest = {f: self.largest[f][1] for f in order if f in self.largest}
        return TopicDiff(self.name, ca, cb, self.firsts, largest, self.n_differing, problems,
                         dict(self.groups))


def diff_topic(name: str, ta, tb, atol: float, rtol: float, first: int = 3) -> TopicDiff:
    """Compare two topics held in memory message by message (up to the shorter count)."""
    if ta is None or tb is None:
        present = "A" if tb is None else "B"
        return TopicDiff(name, ta.count if ta else 0, tb.count if tb else 0,
                         problems=[f"only in {present}"])
    comp = TopicCompare(name, atol, rtol, first)
    comp.add("a", ta)
    comp.add("b", tb)
    return comp.result()


def _json_paths(x, prefix=""):
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _json_paths(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield from _json_paths(v, f"{prefix}[{i}]")
    else:
        yield prefix, x


def _json_differences(where: str, ja, jb, atol, rtol, prefix: str = "") -> list:
    """Differences between two decoded JSON values, leaf by leaf (numbers within the
    tolerances, integers exactly)."""
    pa, pb = dict(_json_paths(ja, prefix)), dict(_json_paths(jb, prefix))
    return [Difference(where, k, pa.get(k), pb.get(k))
            for k in list(pa) + [k for k in pb if k not in pa]
            if (k in pa) != (k in pb) or not _same(pa.get(k), pb.get(k), atol, rtol)]


def _json_value(text: str):
    """A metadata value as JSON when it is a JSON array, object or a short number (hashes and
    names stay text); else None."""
    t = text.strip()
    if not t or (t[0] not in "[{" and len(t) > 32):
        return None
    try:
        v = json.loads(t)
    except ValueError:
        return None
    if isinstance(v, (dict, list)) or (_is_number(v) and math.isfinite(v)):
        return v
    return None


def _diff_metadata(ma: dict, mb: dict, skip: set, atol, rtol) -> list:
    out = []
    for k in list(ma) + [k for k in mb if k not in ma]:
        va, vb = ma.get(k), mb.get(k)
        if k in skip or va == vb:
            continue
        ja = _json_value(va) if isinstance(va, str) else None
        jb = _json_value(vb) if isinstance(vb, str) else None
        if ja is not None and jb is not None:
            out += _json_differences("metadata", ja, jb, atol, rtol, k)
        else:
            out.append(Difference("metadata", k, va, vb))
    return out


def _diff_attachment(name: str, a: bytes | None, b: bytes | None, atol, rtol) -> list:
    where = f"attachment {name}"
    if a is None or b is None:
        return [Difference(where, "", "present" if a is not None else "absent",
                           "present" if b is not None else "absent")]
    if a == b:
        return []
    if name.endswith(".json"):
        try:
            ja, jb = json.loads(a), json.loads(b)
        except ValueError:
            ja = jb = None
        if ja is not None:
            return _json_differences(where, ja, jb, atol, rtol)
    la, lb = a.decode(errors="replace").splitlines(), b.decode(errors="replace").splitlines()
    for i in range(max(len(la), len(lb))):
        va = la[i] if i < len(la) else None
        vb = lb[i] if i < len(lb) else None
        if va != vb:
            return [Difference(where, f"line {i + 1}", va, vb)]
    return [Difference(where, "bytes", f"{len(a)} bytes", f"{len(b)} bytes")]


def _plan_diff(a, b, topics: list, atol, rtol, ignore_version) -> PlanDiff:
    skip = set(VERSION_FIELDS) if ignore_version else set()
    ma, mb = dict(a.metadata), dict(b.metadata)
    if not ignore_version:
        ma["(header) library"], mb["(header) library"] = a.library, b.library
    att = []
    for name in list(a.attachments) + [n for n in b.attachments if n not in a.attachments]:
        att += _diff_attachment(name, a.attachments.get(name), b.attachments.get(name), atol,
                                rtol)
    return PlanDiff(a.path, b.path, topics, _diff_metadata(ma, mb, skip, atol, rtol), att,
                    request_diff(a.attachments.get("request.yaml"),
                                 b.attachments.get("request.yaml")))


def request_diff(a: bytes | None, b: bytes | None) -> list[str]:
    """The line diff of two requests (unified, one line of context), empty when they are the
    same or one is missing."""
    import difflib
    if a is None or b is None or a == b:
        return []
    la = a.decode(errors="replace").splitlines()
    lb = b.decode(errors="replace").splitlines()
    return list(difflib.unified_diff(la, lb, "A request.yaml", "B request.yaml", n=1,
                                     lineterm=""))


def diff(a, b, atol: float = 1e-9, rtol: float = 1e-9, ignore_version: bool = False,
         first: int = 3) -> PlanDiff:
    """Compare two plans held in memory (:class:`~fastplan_cli.output.reader.PlanFile`):
    topics, message counts and values (numbers within ``atol + rtol * max(|a|, |b|)``, in the
    field's SI unit; integers, strings and times exactly), the ``fastplan`` metadata (text
    exactly, JSON numbers within the tolerances; ``ignore_version`` skips
    :data:`VERSION_FIELDS` and the header's library string) and the attachments (config.json
    numbers within tolerance, everything else byte for byte). :func:`diff_files` compares
    two files as it reads them and gives the same."""
    names = list(a.topics) + [t for t in b.topics if t not in a.topics]
    topics = [diff_topic(t, a.topics.get(t), b.topics.get(t), atol, rtol, first) for t in names]
    return _plan_diff(a, b, topics, atol, rtol, ignore_version)


def diff_files(path_a, path_b, atol: float = 1e-9, rtol: float = 1e-9,
               ignore_version: bool = False, first: int = 3, progress=None) -> PlanDiff:
    """:func:`diff` of two plan files, read side by side and compared message by message in
    bounded memory. ``progress(done_bytes)`` is called now and then (both files' bytes)."""
    from ..output.reader import PlanStream
    done = {"a": 0, "b": 0}

    def tick(side):
        def f(n):
            done[side] = n
            if progress is not None:
                progress(done["a"] + done["b"])
        return f

    streams = {"a": PlanStream(path_a, progress=tick("a")),
               "b": PlanStream(path_b, progress=tick("b"))}
    live = {side: iter(s) for side, s in streams.items()}
    comps: dict = {}
    while live:
        for side in list(live):
            batch = next(live[side], None)
            if batch is None:
                del live[side]
                for comp in comps.values():
                    comp.end(side)
                continue
            for name, topic in batch.items():
                comp = comps.get(name)
                if comp is None:
                    comp = comps[name] = TopicCompare(name, atol, rtol, first)
                    comp.ended |= {s for s in "ab" if s not in live}
                comp.add(side, topic)
    pa, pb = streams["a"].plan, streams["b"].plan
    names = list(pa.counts) + [t for t in pb.counts if t not in pa.counts]
    topics = []
    for name in names:
        if name not in pa.counts or name not in pb.counts:
            topics.append(TopicDiff(name, pa.counts.get(name, 0), pb.counts.get(name, 0),
                                    problems=[f"only in {'A' if name in pa.counts else 'B'}"]))
            continue
        comp = comps.get(name) or TopicCompare(name, atol, rtol, first)
        topics.append(comp.result(pa.counts[name], pb.counts[name]))
    return _plan_diff(pa, pb, topics, atol, rtol, ignore_version)


def _show(x, name: str = "") -> str:
    """A value for the report; an integer time (``*_ns``, ``log_time``) also in UTC."""
    if isinstance(x, float):
        return repr(x)
    if x is None:
        return "null"
    if isinstance(x, int) and _is_time(name):
        return f"{x} ({utc(x, digits=3)})"
    return str(x) if not isinstance(x, str) else repr(x)


def _is_time(name: str) -> bool:
    return name.endswith("_ns") or name == "log_time"


def _when(d: Difference) -> str:
    """Where a difference is: the message's time in UTC and integer ns, and its index."""
    return f"at {utc(d.t_ns, digits=3)} ({d.t_ns} ns, message {d.index})"


def _delta_text(d: Difference) -> str:
    delta = d.delta
    if delta is None:
        return ""
    if isinstance(delta, int) and _is_time(d.field):
        return f" (difference {delta} ns, {delta / NS:g} s)"
    if isinstance(delta, int):
        return f" (difference {delta})"
    return f" (difference {delta:.6g})"


def _line(d: Difference) -> str:
    when = f"{_when(d)} " if d.t_ns is not None else ""
    return f"{when}{d.field}: {_show(d.a, d.field)} -> {_show(d.b, d.field)}{_delta_text(d)}"


def _largest_line(d: Difference) -> str:
    return (f"{d.field} {_when(d)}: {_show(d.a, d.field)} -> {_show(d.b, d.field)}"
            f"{_delta_text(d)}")


def _grouped(names: list[str]) -> list[tuple[str, list[str]]]:
    """(group, its fields) in the fields' order."""
    out: dict = {}
    for f in names:
        out.setdefault(field_group(f), []).append(f)
    return list(out.items())


def _topic_lines(t: TopicDiff, groups: int | None) -> list[str]:
    """One topic's report: its counts and first difference, then one line per field group
    (the messages that differ in it and its largest difference), at most ``groups`` of them
    (those with the most differing messages), and the structural problems, grouped too."""
    compared = min(t.count_a, t.count_b)
    head = f"{t.topic}: {t.count_a} messages in A, {t.count_b} in B"
    if t.n_differing:
        head += f"; {t.n_differing} of the {compared} compared differ"
        if t.first:
            head += f", the first {_when(t.first[0])}"
    lines = [head]
    problems = [p for p in t.problems if not p.startswith("field ")]
    for side in ("A", "B"):
        only = [p.split()[1] for p in t.problems if p.startswith("field ") and
                p.endswith(f" only in {side}")]
        problems += [f"field {fs[0]} only in {side}" if len(fs) == 1 else
                     f"{len(fs)} fields only in {side}: {g}" for g, fs in _grouped(only)]
    lines += [f"  {p}" for p in problems]
    rows = []
    for g, fields in _grouped(list(t.largest)):
        d = max((t.largest[f] for f in fields), key=_size)
        n = t.groups.get(g, 0)
        what = f"{g} ({len(fields)} fields)" if len(fields) > 1 else g
        rows.append((n, f"  {what}: {n} message{'s differ' if n != 1 else ' differs'}; "
                        f"{'largest' if d.delta is not None else 'e.g.'} {_largest_line(d)}"))
    order = sorted(range(len(rows)), key=lambda i: -rows[i][0])     # most differing first
    chosen = set(order if groups is None else order[:groups])
    lines += [text for i, (_, text) in enumerate(rows) if i in chosen]
    if len(chosen) < len(rows):
        lines.append(f"  ... and {len(rows) - len(chosen)} more field groups (-v shows all)")
    return lines


def _size(d: Difference) -> float:
    delta = d.delta
    if delta is None:
        return math.inf if d.a != d.b else 0.0
    return abs(float(delta))


def format_diff(report: PlanDiff, groups: int | None = 6) -> str:
    """The human-readable report: only what differs; the requests' line diff first, then per
    topic the differences grouped by field (at most ``groups`` groups a topic, None: all),
    the metadata and the attachments; A's value first."""
    lines = [f"--- A {report.a}", f"+++ B {report.b}"]
    if report.request_diff:
        lines.append("request.yaml:")
        lines += [f"  {line}" for line in report.request_diff[2:]]
    for t in report.topics:
        if not t.equal:
            lines += _topic_lines(t, groups)
    if report.metadata:
        lines.append("metadata:")
        lines += [f"  {_line(d)}" for d in report.metadata]
    for d in report.attachments:
        if not (report.request_diff and d.where == "attachment request.yaml"):
            lines.append(f"{d.where}: {_line(d)}")
    if report.equal:
        lines.append("equal within tolerance")
    return "\n".join(lines)
