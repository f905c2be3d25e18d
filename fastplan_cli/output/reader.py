"""Reading a plan MCAP back into columns of numbers, for ``info``, ``diff``, ``plot`` and
``start_from: {plan}``.

The reading counterpart of :mod:`fastplan_cli.output.mcap_io`, and like it an edge that touches
files; the bytes are read by :mod:`fastplan_cli.output.mcap_read`, which checks every CRC.
A topic becomes one array per leaf field, named by its path in the message: ``position.x``,
``cable_lengths[3]``, ``ra``. Numbers become float64 arrays (JSON null as NaN); integers stay
integers (int64, or Python ints in an object array where some are null); strings become object
arrays (null as None). Times are the messages' ``log_time`` in integer ns.

:class:`PlanStream` yields a plan a batch of messages at a time, in file order, so that a
summary, a diff or a plot is reduced as it reads, in bounded memory; :func:`read_plan` holds a
whole plan (tests, small plans).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from operator import itemgetter
from pathlib import Path

import numpy as np

from ..errors import UsageError
from . import mcap_read as R

# Messages of one topic decoded together (a batch); bounds the memory of a streamed read.
BATCH_MESSAGES = 4096
PLAN_TOPICS = ("/segments", "/feed")


@dataclass(frozen=True)
class Topic:
    """One topic of a plan (or a batch of its messages): the schema name, message times (ns)
    and the flattened columns."""

    name: str
    schema: str
    t_ns: np.ndarray
    columns: dict = field(default_factory=dict)    # field path -> (N,) array

    @property
    def count(self) -> int:
        return int(self.t_ns.size)

    def vector(self, key: str) -> np.ndarray:
        """An ``{x, y, z}`` field as an (N, 3) array."""
        return np.stack([self.columns[f"{key}.{c}"] for c in "xyz"], axis=1)

    def array(self, key: str) -> np.ndarray:
        """A fixed-length array field as an (N, K) array (all NaN where it was null)."""
        k = 0
        cols = []
        while f"{key}[{k}]" in self.columns:
            cols.append(self.columns[f"{key}[{k}]"])
            k += 1
        return np.stack(cols, axis=1).astype(float) if cols else np.zeros((self.count, 0))

    def take(self, index) -> "Topic":
        """The messages at ``index`` (a slice or an index array)."""
        return Topic(self.name, self.schema, self.t_ns[index],
                     {k: v[index] for k, v in self.columns.items()})


def _null_column(n: int, like: np.ndarray | None = None) -> np.ndarray:
    if like is not None and like.dtype == float:
        return np.full(n, np.nan)
    return np.full(n, None, dtype=object)


def concat(parts: list[Topic]) -> Topic:
    """One topic from consecutive batches; a field missing from a batch is null there, and
    columns whose types differ between batches are promoted (int -> float -> object)."""
    first = parts[0]
    if len(parts) == 1:
        return first
    keys = list(dict.fromkeys(k for p in parts for k in p.columns))
    cols = {}
    for k in keys:
        like = next(p.columns[k] for p in parts if k in p.columns)
        pieces = [p.columns[k] if k in p.columns else _null_column(p.count, like)
                  for p in parts]
        kinds = {a.dtype.kind for a in pieces}
        if "O" in kinds and len(kinds) > 1:
            pieces = [a.astype(object) for a in pieces]
        cols[k] = np.concatenate(pieces)
    return Topic(first.name, first.schema, np.concatenate([p.t_ns for p in parts]), cols)


@dataclass(frozen=True)
class PlanFile:
    """A plan as read back: topics, the ``fastplan`` metadata record, attachments (bytes), and
    the header's library string. From :class:`PlanStream` after a streamed read, ``topics``
    is empty and ``counts`` gives the messages per topic."""

    path: str
    library: str
    topics: dict                    # topic name -> Topic
    metadata: dict                  # str -> str
    attachments: dict               # name -> bytes
    schemas: dict = field(default_factory=dict)   # topic name -> JSON Schema (dict)
    counts: dict = field(default_factory=dict)    # topic name -> messages

    def config(self) -> dict:
        """The ``config.json`` attachment, decoded (empty if absent or not JSON)."""
        import json
        data = self.attachments.get("config.json")
        try:
            return json.loads(data) if data else {}
        except ValueError:
            return {}


def _array_width(schema: dict) -> int:
    for s in ([schema] + list(schema.get("oneOf", []))):
        if s.get("type") == "array" and "maxItems" in s:
            return int(s["maxItems"])
    return 0


def _types(schema: dict) -> set:
    t = schema.get("type", ())
    out = {t} if isinstance(t, str) else set(t)
    if "enum" in schema:
        out |= {type(v).__name__.replace("str", "string") for v in schema["enum"]}
    return out


def _leaf(values: list, schema: dict) -> np.ndarray:
    """One column: int64 when every value is an integer, object for strings, integers with
    nulls and all-null non-number fields, else float64 with NaN for null."""
    probe = values[0] if values[0] is not None else next((v for v in values if v is not None),
                                                         None)
    if isinstance(probe, (int, float)) and not isinstance(probe, bool):
        arr = np.array(values)           # one pass in C; object dtype when anything else
        if arr.dtype.kind in "fi":
            return arr.astype(np.int64) if arr.dtype.kind == "i" else arr
    present = [v for v in values if v is not None]
    if not present:
        if _types(schema) & {"number"} and not _types(schema) & {"string", "integer"}:
            return np.full(len(values), np.nan)
        return _objects(values)
    if all(type(v) is int for v in present):
        if len(present) == len(values):
            try:
                return np.array(values, dtype=np.int64)
            except OverflowError:
                pass
        return _objects(values)
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return np.array([np.nan if v is None else v for v in values], dtype=float)
    return _objects(values)


def _objects(values: list) -> np.ndarray:
    out = np.empty(len(values), dtype=object)
    out[:] = values
    return out


def _pick(values: list, key) -> list:
    """``v[key]`` of each value (None where a value is null or lacks it)."""
    try:
        return list(map(itemgetter(key), values))
    except (KeyError, IndexError, TypeError):
        if isinstance(key, int):
            return [v[key] if isinstance(v, list) and key < len(v) else None for v in values]
        return [v.get(key) if isinstance(v, dict) else None for v in values]


def _items_schema(schema: dict) -> dict:
    items = schema.get("items")
    if isinstance(items, dict):
        return items
    arr = next((s for s in schema.get("oneOf", []) if s.get("type") == "array"), {})
    return arr.get("items", {}) if isinstance(arr.get("items"), dict) else {}


def _add(out: dict, path: str, values: list, schema: dict) -> None:
    probe = values[0] if values[0] is not None else next((v for v in values if v is not None),
                                                         None)
    if isinstance(probe, dict):
        props = schema.get("properties", {})
        for k in list(probe):
            _add(out, f"{path}.{k}", _pick(values, k), props.get(k, {}))
    elif isinstance(probe, list) or (probe is None and _array_width(schema)):
        if probe is not None:
            try:                     # every value a list of numbers of one length: in C
                arr = np.array(values, dtype=float)
            except (TypeError, ValueError):
                arr = None
            if arr is not None and arr.ndim == 2 and not (probe and
                                                          isinstance(probe[0], bool)):
                for k in range(arr.shape[1]):
                    out[f"{path}[{k}]"] = arr[:, k]
                return
        width = len(probe) if probe is not None else _array_width(schema)
        items = _items_schema(schema)
        for k in range(width):
            _add(out, f"{path}[{k}]", _pick(values, k), items)
    else:
        out[path] = _leaf(values, schema)


def flatten(messages: list, schema: dict) -> dict:
    """Columns of every leaf field, in the order of the first message's keys."""
    out: dict = {}
    if not messages or not isinstance(messages[0], dict):
        return out
    props = schema.get("properties", {})
    for key in messages[0]:
        _add(out, key, _pick(messages, key), props.get(key, {}))
    return out


class PlanStream:
    """A plan read in one pass: iterate for batches ``{topic: Topic}`` (at most
    :data:`BATCH_MESSAGES` messages of one topic each, in file order); afterwards
    :attr:`plan` holds everything but the messages (metadata, attachments, schemas, counts).

    ``topics`` limits the topics decoded (the others are counted only); ``progress(bytes
    read)`` is called after each batch. Raises
    :class:`UsageError` (one line naming the file) for anything unreadable, and, with
    ``require`` (default), for a file that is not a fastplan plan."""

    def __init__(self, path, topics=None, require=PLAN_TOPICS, batch: int = BATCH_MESSAGES,
                 progress=None):
        self.path = str(path)
        self.progress = progress
        self.topics = None if topics is None else set(topics)
        self.require = tuple(require)
        self.batch = batch
        self.plan: PlanFile | None = None

    def __iter__(self):
        try:
            with R.open_regular(self.path) as f:
                yield from self._read(f)
        except UsageError:
            raise
        except (R.McapFormatError, OSError, ValueError, EOFError, MemoryError) as exc:
            raise R.fail(self.path, exc) from None

    def _read(self, f):
        import orjson
        records = R.Records(f, R.file_size(f))
        schemas: dict = {}
        channels: dict = {}
        pending: dict = {}     # channel id -> ([log_time], [data])
        counts: dict = {}
        meta, meta_seen, attachments = {}, False, {}
        for op, body in records:
            if op == R.MESSAGE:
                cid, t, data = R.message_fields(body)
                ch = channels.get(cid)
                if ch is None:
                    raise R.McapFormatError(f"a message names channel {cid}, which the file "
                                            "does not define")
                counts[ch.topic] = counts.get(ch.topic, 0) + 1
                if self.topics is not None and ch.topic not in self.topics:
                    continue
                times, datas = pending.setdefault(cid, ([], []))
                times.append(t)
                datas.append(data)
                if len(times) >= self.batch:
                    yield {ch.topic: self._decode(orjson, ch, schemas, pending.pop(cid))}
                    if self.progress is not None:
                        self.progress(f.tell())
            elif op == R.SCHEMA:
                s = R.schema_record(body)
                schemas[s.id] = s
            elif op == R.CHANNEL:
                ch = R.channel_record(body)
                channels[ch.id] = ch
                counts.setdefault(ch.topic, 0)
            elif op == R.METADATA:
                name, values = R.metadata_record(body)
                if name == "fastplan":
                    meta, meta_seen = values, True
            elif op == R.ATTACHMENT:
                name, data = R.attachment_record(body)
                attachments[name] = data
        for cid in list(pending):
            ch = channels[cid]
            yield {ch.topic: self._decode(orjson, ch, schemas, pending.pop(cid))}
        if self.progress is not None:
            self.progress(records.size)
        missing = [t for t in self.require if t not in counts]
        if missing:
            raise R.McapFormatError(f"not a fastplan plan: no {missing[0]} topic")
        if self.require and not meta_seen:
            raise R.McapFormatError("not a fastplan plan: no fastplan metadata record")
        by_topic = {ch.topic: ch for ch in channels.values()}
        self.plan = PlanFile(self.path, records.library, {}, meta, attachments,
                             {t: _schema_json(schemas.get(ch.schema_id))
                              for t, ch in by_topic.items()}, counts)

    def _decode(self, orjson, ch, schemas, pending) -> Topic:
        times, datas = pending
        if ch.message_encoding != "json":
            raise R.McapFormatError(f"not a fastplan plan: topic {ch.topic} is "
                                    f"{ch.message_encoding!r}, not JSON")
        try:
            messages = orjson.loads(b"[" + b",".join(datas) + b"]")
        except orjson.JSONDecodeError:
            raise R.McapFormatError(f"a {ch.topic} message is not valid JSON (NaN, Infinity "
                                    "or a corrupt message)") from None
        schema = schemas.get(ch.schema_id)
        return Topic(ch.topic, schema.name if schema else "", np.array(times, dtype=np.int64),
                     flatten(messages, _schema_json(schema)))


def _schema_json(schema) -> dict:
    import orjson
    if schema is None or not schema.data:
        return {}
    try:
        out = orjson.loads(schema.data)
    except orjson.JSONDecodeError:
        return {}
    return out if isinstance(out, dict) else {}


def read_plan(path: Path | str, require=PLAN_TOPICS) -> PlanFile:
    """A whole plan in memory (each topic's messages in time order).

    Raises :class:`UsageError` (one line) when the file cannot be read, is corrupt or is not a
    fastplan plan."""
    stream = PlanStream(path, require=require)
    parts: dict = {}
    for batch in stream:
        for name, topic in batch.items():
            parts.setdefault(name, []).append(topic)
    topics = {}
    for name in stream.plan.counts:
        if name not in parts:
            continue
        t = concat(parts.pop(name))
        order = np.argsort(t.t_ns, kind="stable")
        topics[name] = t if np.all(order[1:] > order[:-1]) else t.take(order)
    p = stream.plan
    return PlanFile(p.path, p.library, topics, p.metadata, p.attachments, p.schemas, p.counts)


def _summary(f):
    """(size, channels by id, chunk indexes, metadata indexes, attachment indexes) from the
    file's summary section; an index is (name, offset, length)."""
    size = R.file_size(f)
    channels, chunks, metas, attachments = {}, [], [], []
    for op, body in R.summary_records(f, size):
        if op == R.CHANNEL:
            ch = R.channel_record(body)
            channels[ch.id] = ch
        elif op == R.CHUNK_INDEX:
            chunks.append(R.chunk_index(body))
        elif op == R.METADATA_INDEX:
            c = R.Body(body)
            offset, length = c.u("<QQ")
            metas.append((c.string(), offset, length))
        elif op == R.ATTACHMENT_INDEX:
            c = R.Body(body)
            offset, length, _log, _create, _size = c.u("<QQQQQ")
            attachments.append((c.string(), offset, length))
    return size, channels, chunks, metas, attachments


def read_attachment(path: Path | str, name: str) -> bytes | None:
    """The data of attachment ``name`` (its CRC checked), found through the file's summary
    without reading the messages; None if the file is missing, unreadable, has no summary or
    no such attachment."""
    try:
        with R.open_regular(path) as f:
            size, _, _, _, index = _summary(f)
            for got, offset, length in index:
                if got == name:
                    body = R.read_record_at(f, size, offset, length, R.ATTACHMENT)
                    return R.attachment_record(body)[1]
    except (UsageError, R.McapFormatError, OSError, ValueError):
        return None
    return None


def read_metadata(path: Path | str) -> dict | None:
    """The ``fastplan`` metadata record of an MCAP file, from its summary, without reading the
    messages; None if the file is missing, unreadable or has no such record."""
    try:
        with R.open_regular(path) as f:
            size, _, _, metas, _ = _summary(f)
            for name, offset, length in metas:
                if name == "fastplan":
                    body = R.read_record_at(f, size, offset, length, R.METADATA)
                    return R.metadata_record(body)[1]
    except (UsageError, R.McapFormatError, OSError, ValueError):
        return None
    return None


def _last_messages(path, topics) -> dict:
    """The last message (log_time, JSON data) of each of ``topics``: from the chunks that end
    last, through the summary's chunk index, else by reading the whole file."""
    last: dict = {}
    with R.open_regular(path) as f:
        size, channels, chunks, _, _ = _summary(f)
        if chunks and channels:
            end = max(c.end_ns for c in chunks)
            for c in sorted(chunks, key=lambda c: c.offset):
                if c.end_ns != end:
                    continue
                body = R.read_record_at(f, size, c.offset, c.length, R.CHUNK)
                for op, rec in R.inner_records(R.chunk_records(body)):
                    if op == R.MESSAGE:
                        cid, t, data = R.message_fields(rec)
                        ch = channels.get(cid)
                        if ch is not None and ch.topic in topics and \
                                t >= last.get(ch.topic, (-1,))[0]:
                            last[ch.topic] = (t, data)
            if len(last) == len(topics):
                return last
    for batch in PlanStream(path, topics=topics, require=()):
        for name, topic in batch.items():
            last[name] = topic
    return {name: (int(t.t_ns[-1]), t) for name, t in last.items()}


def read_end_state(path: Path | str):
    """End state of an earlier plan: (feed position (3,), multibeam angle, feed speed, the
    last sample's time in ns). Raises :class:`UsageError` for an unreadable file or one whose
    last samples are missing or not finite."""
    import orjson
    path = str(path)
    try:
        last = _last_messages(path, ("/feed", "/multibeam"))
        if "/feed" not in last or "/multibeam" not in last:
            raise R.McapFormatError("it has no /feed and /multibeam setpoints")
        values = []
        for topic, keys in (("/feed", ("position", "velocity")), ("/multibeam", ("angle",))):
            _, data = last[topic]
            msg = orjson.loads(data) if isinstance(data, bytes) else None
            for k in keys:
                if msg is not None:
                    v = msg.get(k)
                    v = [v.get(c) for c in "xyz"] if isinstance(v, dict) else v
                else:
                    v = (data.vector(k)[-1].tolist() if f"{k}.x" in data.columns
                         else data.columns.get(k, [None])[-1])
                values.append(np.array(v, dtype=float))
    except UsageError:
        raise
    except (R.McapFormatError, OSError, orjson.JSONDecodeError, TypeError, ValueError,
            AttributeError) as exc:
        raise R.fail(path, exc) from None
    p, v, angle = values
    if p.shape != (3,) or v.shape != (3,) or angle.shape != ():
        raise UsageError(f"{R.path_text(path)}: its last /feed sample has no position and velocity")
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(v)) and np.isfinite(angle)):
        raise UsageError(f"{R.path_text(path)}: its last samples are not finite (position "
                         f"{p.tolist()}, multibeam angle {float(angle)!r})")
    return p, float(angle), float(np.linalg.norm(v)), int(last["/feed"][0])
