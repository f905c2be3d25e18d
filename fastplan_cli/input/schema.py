"""A small declarative schema for YAML node trees: typed fields, every problem reported once
with file, 1-based line and column and the field path, and the same description exported as a
JSON Schema (``fastplan schema``) so editors can validate request files.

Used for requests (request.py) and configurations (config.py).
"""

from __future__ import annotations

import datetime as _dt
import math
import re
from dataclasses import dataclass, field
from typing import Any, Callable

import yaml

from .. import units
from ..errors import Problem


class Invalid(Exception):
    """Internal: the value at this node was invalid and a problem has been recorded."""


@dataclass
class Ctx:
    """The file being parsed and the problems found in it so far."""

    file: str
    problems: list[Problem] = field(default_factory=list)

    def fail(self, node, path: str, message: str):
        mark = node.start_mark if node is not None else None
        self.problems.append(Problem(self.file, mark.line + 1 if mark else 0,
                                     mark.column + 1 if mark else 0, path, message))
        raise Invalid


def _close(word: str, known: list[str]) -> list[str]:
    """The known word most like ``word`` (at most one, difflib's ratio of at least 0.6), for a
    did-you-mean; difflib is imported only by a message that needs it."""
    import difflib
    return difflib.get_close_matches(word, known, 1, 0.6)


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


_YAML_TYPE = {"tag:yaml.org,2002:int": "an integer", "tag:yaml.org,2002:float": "a number",
              "tag:yaml.org,2002:bool": "a boolean", "tag:yaml.org,2002:null": "empty",
              "tag:yaml.org,2002:str": "a string", "tag:yaml.org,2002:timestamp": "a timestamp"}


def describe(node) -> str:
    if isinstance(node, yaml.MappingNode):
        return "a mapping"
    if isinstance(node, yaml.SequenceNode):
        return "a list"
    return _YAML_TYPE.get(node.tag, "a scalar")


class Spec:
    description: str = ""

    def parse(self, node, path: str, ctx: Ctx) -> Any:
        raise NotImplementedError

    def json_schema(self) -> dict:
        raise NotImplementedError

    def _scalar(self, node, path, ctx, expected: str) -> str:
        if not isinstance(node, yaml.ScalarNode):
            ctx.fail(node, path, f"expected {expected}, found {describe(node)}")
        return node.value


def _sexagesimal_note(node) -> str:
    if (node.tag in ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float")
            and ":" in node.value and node.style is None):
        return f"unquoted {node.value!r} is read by YAML as a base-60 number; "
    return ""


@dataclass
class Quantity(Spec):
    """A number with its unit in the text (``"15 arcsec/s"``), converted to SI; a unit of
    ``kind`` (:mod:`fastplan_cli.units`), within the bounds given."""

    kind: str
    description: str = ""
    positive: bool = False
    nonnegative: bool = False
    minimum: float | None = None   # SI
    maximum: float | None = None   # SI
    example: str | None = None
    period: bool = False           # a rate whose period must be a whole number of ns

    def parse(self, node, path, ctx):
        ex = self.example or units.example(self.kind)
        text = self._scalar(node, path, ctx, f"a quantity such as {ex!r}")
        hms = self.kind == "duration" and units.is_hms(text)
        if self.kind == "duration" and not hms and re.fullmatch(r" *[0-9]+:[0-9]+ *", text):
            ctx.fail(node, path, f"{text!r} could be minutes:seconds or hours:minutes; write "
                                 f"hours, minutes and seconds such as '00:{text.strip()}' or a "
                                 f"unit, e.g. {ex!r}")
        note = "" if hms else _sexagesimal_note(node)
        if note:
            ctx.fail(node, path, f"{note}write e.g. {ex!r}")
        try:
            q = units.parse_quantity(text, self.kind, ex)
        except units.UnitError as exc:
            ctx.fail(node, path, str(exc))
        if self.positive and not q.si > 0:
            ctx.fail(node, path, f"{text!r} must be greater than zero; write e.g. {ex!r}")
        if self.nonnegative and q.si < 0:
            ctx.fail(node, path, f"{text!r} must not be negative")
        if self.minimum is not None and q.si < self.minimum:
            ctx.fail(node, path, f"{text!r} is below the minimum "
                                 f"{self.minimum / q.factor:g} {q.unit}")
        if self.maximum is not None and q.si > self.maximum:
            ctx.fail(node, path, f"{text!r} is above the maximum "
                                 f"{self.maximum / q.factor:g} {q.unit}")
        if self.period:
            # After the range checks, so that an absurd rate never reaches the period arithmetic.
            try:
                units.period_ns(q)
            except units.UnitError as exc:
                ctx.fail(node, path, str(exc))
        return q

    def json_schema(self):
        return {"type": "string", "description": self.description or f"{self.kind} with unit",
                "pattern": units.quantity_pattern(self.kind),
                "examples": [self.example or units.example(self.kind)]}


@dataclass
class Number(Spec):
    """A dimensionless number."""

    description: str = ""
    minimum: float | None = None
    maximum: float | None = None
    integer: bool = False

    def parse(self, node, path, ctx):
        text = self._scalar(node, path, ctx, "a number")
        note = _sexagesimal_note(node)
        if note:
            ctx.fail(node, path, f"{note}write a plain number")
        want = "an integer" if self.integer else "a number"
        if not text.isascii():
            ctx.fail(node, path, f"expected {want}, found {text!r} (a non-ASCII character); "
                     "write it in ASCII digits")
        if self.integer:
            if node.tag != "tag:yaml.org,2002:int" or not re.fullmatch(r"[+-]?[0-9]+", text):
                ctx.fail(node, path, f"expected an integer, found {text!r}")
            value = int(text)
        else:
            numeric = node.tag in ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float")
            # YAML 1.1 reads 1e8 (no dot, unsigned exponent) as a string: accept plain decimals.
            if not numeric and not (node.tag == "tag:yaml.org,2002:str" and node.style is None
                                    and re.fullmatch(units.NUMBER, text)):
                ctx.fail(node, path, f"expected {want}, found {text!r}")
            try:
                value = float(text.replace("_", ""))
            except ValueError:
                ctx.fail(node, path, f"expected {want}, found {text!r}")
            if not math.isfinite(value):
                ctx.fail(node, path, f"{text!r} is not finite; write {want}")
        if self.minimum is not None and value < self.minimum:
            ctx.fail(node, path, f"{text} is below the minimum {self.minimum:g}")
        if self.maximum is not None and value > self.maximum:
            ctx.fail(node, path, f"{text} is above the maximum {self.maximum:g}")
        return value

    def json_schema(self):
        s: dict = {"type": "integer" if self.integer else "number"}
        if self.minimum is not None:
            s["minimum"] = self.minimum
        if self.maximum is not None:
            s["maximum"] = self.maximum
        if self.description:
            s["description"] = self.description
        return s


@dataclass
class Vector(Spec):
    """A list of ``length`` plain numbers (unit given by the key name, e.g. ``_m``)."""

    length: int
    description: str = ""

    def parse(self, node, path, ctx):
        if not isinstance(node, yaml.SequenceNode) or len(node.value) != self.length:
            ctx.fail(node, path, f"expected a list of {self.length} numbers")
        return tuple(Number().parse(n, f"{path}[{i}]", ctx) for i, n in enumerate(node.value))

    def json_schema(self):
        return {"type": "array", "items": {"type": "number"}, "minItems": self.length,
                "maxItems": self.length, "description": self.description}


@dataclass
class Matrix(Spec):
    """A list of ``rows`` lists of ``cols`` plain numbers."""

    rows: int
    cols: int
    description: str = ""

    def parse(self, node, path, ctx):
        if not isinstance(node, yaml.SequenceNode) or len(node.value) != self.rows:
            ctx.fail(node, path, f"expected a list of {self.rows} rows of {self.cols} numbers")
        return tuple(Vector(self.cols).parse(n, f"{path}[{i}]", ctx)
                     for i, n in enumerate(node.value))

    def json_schema(self):
        return {"type": "array", "items": Vector(self.cols).json_schema(),
                "minItems": self.rows, "maxItems": self.rows, "description": self.description}


@dataclass
class String(Spec):
    """A YAML string (not a number or date YAML would read it as), matching ``pattern`` and at
    most ``max_length`` characters when given."""

    pattern: str | None = None
    max_length: int | None = None
    description: str = ""
    hint: str = ""

    def parse(self, node, path, ctx):
        text = self._scalar(node, path, ctx, "a string")
        if node.tag != "tag:yaml.org,2002:str":
            ctx.fail(node, path, f"expected a string, found {describe(node)} {text!r}; "
                                 f"quote it")
        if self.max_length is not None and len(text) > self.max_length:
            ctx.fail(node, path, f"{text[:20]!r}... is {len(text)} characters, over "
                                 f"{self.max_length}")
        if self.pattern is not None and not re.fullmatch(self.pattern, text):
            ctx.fail(node, path, f"{text!r} is not allowed; {self.hint}")
        return text

    def json_schema(self):
        s: dict = {"type": "string"}
        if self.pattern:
            s["pattern"] = f"^{self.pattern}$"
        if self.max_length:
            s["maxLength"] = self.max_length
        if self.description:
            s["description"] = self.description
        return s


@dataclass
class Enum(Spec):
    """One of ``values``, or an alias of one, in any case."""

    values: tuple[str, ...]
    aliases: dict[str, str] = field(default_factory=dict)
    description: str = ""

    def parse(self, node, path, ctx):
        """The value (case-insensitive, aliases resolved)."""
        return self.resolve(self.spelling(node, path, ctx))

    def spelling(self, node, path, ctx) -> str:
        """The known value or alias that the text names, ignoring case, as the Enum spells it."""
        text = self._scalar(node, path, ctx, f"one of {', '.join(self.values)}")
        known = list(self.values) + list(self.aliases)
        folded = {v.lower(): v for v in known}
        if text.lower() in folded:
            return folded[text.lower()]
        close = _close(text.lower(), list(folded))
        hint = f"; did you mean {folded[close[0]]!r}?" if close else ""
        ctx.fail(node, path, f"{text!r} is not one of {', '.join(self.values)}{hint}")

    def resolve(self, spelling: str) -> str:
        return self.aliases.get(spelling, spelling)

    def json_schema(self):
        return enum_schema(list(self.values) + list(self.aliases), self.description)


def _any_case(word: str) -> str:
    return "".join(f"[{c.lower()}{c.upper()}]" if c.isalpha() else re.escape(c) for c in word)


def enum_schema(names: list[str], description: str = "") -> dict:
    """Names matched ignoring case, as :class:`Enum` reads them: the names themselves (for
    editors' completion) or any other spelling of their letters' case."""
    s: dict = {"anyOf": [{"enum": names},
                         {"type": "string",
                          "pattern": "^(?:" + "|".join(_any_case(n) for n in names) + ")$"}]}
    if description:
        s["description"] = description
    return s


_TIME = re.compile(r"^(\d{4})-(\d{2})-(\d{2})[Tt ](\d{2}):(\d{2})(?::(\d{2})(?:\.(\d{1,9}))?)?"
                   r"\s*(Z|z|[+-]\d{2}:?\d{2})?$")


TIME_YEARS = (1972, 2199)


@dataclass
class Time(Spec):
    """A UTC instant with an explicit zone; returns integer ns since the Unix epoch."""

    description: str = ""

    def parse(self, node, path, ctx):
        text = self._scalar(node, path, ctx, "a time such as '2026-12-13T16:00:00Z'")
        m = _TIME.match(text.strip())
        if not m:
            ctx.fail(node, path, f"{text!r} is not a time; write e.g. '2026-12-13T16:00:00Z'")
        y, mo, d, hh, mm, ss = (int(g or 0) for g in m.groups()[:6])
        frac, zone = m.group(7) or "", m.group(8)
        if zone is None:
            ctx.fail(node, path, f"{text!r} has no time zone; append 'Z' for UTC, e.g. "
                                 f"'{text.strip()}Z'")
        if ss == 60:
            ctx.fail(node, path, f"{text!r} is a leap second, which cannot start or end a "
                                 f"segment; write {hh:02d}:{mm:02d}:59 or the next minute")
        try:
            day = _dt.date(y, mo, d)
            _dt.time(hh, mm, ss)
        except ValueError as exc:
            ctx.fail(node, path, f"{text!r} is not a valid date and time ({exc})")
        if not TIME_YEARS[0] <= y <= TIME_YEARS[1]:
            # Integer ns since 1970 in int64 end in 2262; UTC with leap seconds starts in 1972.
            ctx.fail(node, path, f"{text!r} lies outside the years {TIME_YEARS[0]} to "
                                 f"{TIME_YEARS[1]} that fastplan plans; write a time in them")
        offset_min = 0
        if zone not in ("Z", "z"):
            sign = -1 if zone[0] == "-" else 1
            digits = zone[1:].replace(":", "")
            oh, om = int(digits[:2]), int(digits[2:])
            if oh > 23 or om > 59:
                ctx.fail(node, path, f"{text!r} has an invalid zone offset {zone}; write "
                                     f"'Z' for UTC or an offset such as '+08:00'")
            offset_min = sign * (oh * 60 + om)
        days = day.toordinal() - _dt.date(1970, 1, 1).toordinal()
        secs = days * 86400 + hh * 3600 + mm * 60 + ss - offset_min * 60
        return secs * 10**9 + int(frac.ljust(9, "0") or 0)

    def json_schema(self):
        return {"type": "string", "description": self.description or
                "UTC instant with zone, e.g. 2026-12-13T16:00:00Z",
                "pattern": _TIME.pattern.replace(r"(Z|z|[+-]\d{2}:?\d{2})?$",
                                                 r"(Z|z|[+-]\d{2}:?\d{2})$")}


@dataclass
class Angle(Spec):
    """A right ascension or declination, read from the raw text (sexagesimal forms too)."""

    which: str  # "ra" or "dec"
    description: str = ""

    def parse(self, node, path, ctx):
        text = self._scalar(node, path, ctx, "an angle such as '05h34m31.94s'")
        try:
            return units.parse_ra(text) if self.which == "ra" else units.parse_dec(text)
        except units.UnitError as exc:
            ctx.fail(node, path, str(exc))

    def json_schema(self):
        sexagesimal = units.RA_PATTERN if self.which == "ra" else units.DEC_PATTERN
        return {"type": "string", "description": self.description or
                ("ICRS right ascension: 05h34m31.94s, 05:34:31.94, 05 34 31.94, 5.5755 h or "
                 "83.633 deg" if self.which == "ra" else
                 "ICRS declination: +22d00m52.2s, +22°00′52.2″, +22:00:52.2, +22 00 52.2 or "
                 "22.0145 deg"),
                "pattern": f"{sexagesimal}|{units.quantity_pattern('angle')}"}


_JULIAN = re.compile(r"^[Jj]([0-9]{4}(?:\.[0-9]*)?)$")


@dataclass
class Epoch(Spec):
    """A Julian epoch: a number of years (2016.0) or ``J2000``, ``J2015.5``; returns years."""

    minimum: float
    maximum: float
    description: str = ""

    def parse(self, node, path, ctx):
        text = self._scalar(node, path, ctx, "a Julian epoch such as 'J2000' or 2016.0")
        m = _JULIAN.match(text.strip())
        if m is None and text.strip()[:1] in ("B", "b"):
            ctx.fail(node, path, f"{text!r} is a Besselian epoch; give the position at a "
                                 "Julian epoch (ICRS), e.g. 'J2000'")
        if m is None:
            if not re.fullmatch(units.NUMBER, text.strip()):
                ctx.fail(node, path, f"{text!r} is not a Julian epoch; write e.g. 'J2000' or "
                                     "2016.0")
            return Number(minimum=self.minimum, maximum=self.maximum).parse(node, path, ctx)
        value = float(m.group(1))
        if not self.minimum <= value <= self.maximum:
            ctx.fail(node, path, f"{text!r} lies outside J{self.minimum:g} to "
                                 f"J{self.maximum:g}")
        return value

    def json_schema(self):
        return {"anyOf": [{"type": "number", "minimum": self.minimum, "maximum": self.maximum},
                          {"type": "string", "pattern": _JULIAN.pattern}],
                "description": self.description}


@dataclass
class Map(Spec):
    """A mapping with known keys; unknown keys get a did-you-mean, duplicates are errors.

    ``build`` turns the dict of parsed values into the result (a dataclass, say)."""

    fields: dict[str, Spec]
    required: tuple[str, ...] = ()
    build: Callable[[dict, Any], Any] | None = None
    description: str = ""
    extra_check: Callable[[dict, Any, str, Ctx], None] | None = None
    # What to say about a key that does not belong here but that people write (a duration
    # in a map): key -> message, instead of the did-you-mean.
    misplaced: dict[str, str] = field(default_factory=dict)

    def entries(self, node, path, ctx) -> dict:
        if not isinstance(node, yaml.MappingNode):
            keys = ", ".join(self.required) or ", ".join(self.fields)
            ctx.fail(node, path, f"expected a mapping with {keys}, found {describe(node)}")
        seen: dict[str, Any] = {}
        for knode, vnode in node.value:
            if not isinstance(knode, yaml.ScalarNode):
                ctx.problems.append(Problem(ctx.file, knode.start_mark.line + 1,
                                            knode.start_mark.column + 1, path,
                                            "keys must be plain names"))
                continue
            key = knode.value
            if key in seen:
                first = seen[key][0].start_mark.line + 1
                ctx.problems.append(Problem(ctx.file, knode.start_mark.line + 1,
                                            knode.start_mark.column + 1, _join(path, key),
                                            f"duplicate key (first given on line {first}); "
                                            f"keep one"))
                continue
            seen[key] = (knode, vnode)
        return seen

    def parse(self, node, path, ctx, seen=None):
        if seen is None:
            seen = self.entries(node, path, ctx)
        out: dict[str, Any] = {}
        bad = False
        for key, (knode, vnode) in seen.items():
            if key not in self.fields:
                close = _close(key, list(self.fields))
                hint = f"; did you mean {close[0]!r}?" if close else \
                    f"; known keys: {', '.join(self.fields)}"
                ctx.problems.append(Problem(ctx.file, knode.start_mark.line + 1,
                                            knode.start_mark.column + 1, _join(path, key),
                                            self.misplaced.get(key, f"unknown key{hint}")))
                bad = True
                continue
            try:
                out[key] = self.fields[key].parse(vnode, _join(path, key), ctx)
            except Invalid:
                bad = True
        for key in self.required:
            if key not in seen:
                ctx.problems.append(Problem(ctx.file, node.start_mark.line + 1,
                                            node.start_mark.column + 1, path or key,
                                            f"missing required key {key!r}" if path else
                                            f"missing required key {key!r}"))
                bad = True
        if bad:
            raise Invalid
        if self.extra_check is not None:
            self.extra_check(out, node, path, ctx)
        return self.build(out, node) if self.build else out

    def json_schema(self):
        return {"type": "object", "description": self.description,
                "properties": {k: v.json_schema() for k, v in self.fields.items()},
                "required": list(self.required), "additionalProperties": False}


@dataclass
class List(Spec):
    """A list of ``item`` s, at least ``min_items`` and at most ``max_items`` long."""

    item: Spec
    min_items: int = 0
    max_items: int | None = None
    description: str = ""

    def parse(self, node, path, ctx):
        if not isinstance(node, yaml.SequenceNode):
            ctx.fail(node, path, f"expected a list, found {describe(node)}")
        if len(node.value) < self.min_items:
            ctx.fail(node, path, f"needs at least {self.min_items} item(s)")
        if self.max_items is not None and len(node.value) > self.max_items:
            ctx.fail(node, path, f"has {len(node.value)} items, over the limit of "
                                 f"{self.max_items}")
        out, bad = [], False
        for i, n in enumerate(node.value):
            try:
                out.append(self.item.parse(n, f"{path}[{i}]", ctx))
            except Invalid:
                bad = True
        if bad:
            raise Invalid
        return out

    def json_schema(self):
        s: dict = {"type": "array", "items": self.item.json_schema(), "minItems": self.min_items,
                   "description": self.description}
        if self.max_items is not None:
            s["maxItems"] = self.max_items
        return s


@dataclass
class Tagged(Spec):
    """A mapping whose allowed keys depend on the value of one key (``mode``)."""

    key: str
    variants: dict[str, Map]
    aliases: dict[str, str] = field(default_factory=dict)
    description: str = ""
    build: Callable[[dict], Any] | None = None
    # Keys an alias needs beyond its variant's: alias -> ((key, message if missing), ...).
    alias_requires: dict[str, tuple[tuple[str, str], ...]] = field(default_factory=dict)

    def parse(self, node, path, ctx):
        if not isinstance(node, yaml.MappingNode):
            ctx.fail(node, path, f"expected a mapping with {self.key} ({', '.join(self.variants)})"
                                 f" and that {self.key}'s keys, found {describe(node)}")
        probe = Map(fields={})
        seen = probe.entries(node, path, ctx)
        if self.key not in seen:
            ctx.fail(node, path, f"missing required key {self.key!r} (one of "
                                 f"{', '.join(self.variants)})")
        enum = Enum(tuple(self.variants), self.aliases)
        spelling = enum.spelling(seen[self.key][1], _join(path, self.key), ctx)
        kind = enum.resolve(spelling)
        variant = self.variants[kind]
        rest = dict(seen)
        rest.pop(self.key)
        missing = [(k, m) for k, m in self.alias_requires.get(spelling, ()) if k not in rest]
        for k, message in missing:
            ctx.problems.append(Problem(ctx.file, node.start_mark.line + 1,
                                        node.start_mark.column + 1, path,
                                        f"missing required key {k!r}: {message}"))
        out = variant.parse(node, path, ctx, seen=rest)
        if missing:
            raise Invalid
        if isinstance(out, dict):
            out["_" + self.key] = kind
        return self.build(out) if self.build else out

    def json_schema(self):
        alts = []
        for name, m in self.variants.items():
            s = m.json_schema()
            names = [name] + [a for a, v in self.aliases.items() if v == name]
            s["properties"] = {self.key: enum_schema(names), **s["properties"]}
            s["required"] = [self.key] + list(s["required"])
            needs = [{"if": {"properties": {self.key: {"pattern": f"^{_any_case(a)}$"}}},
                      "then": {"required": [k for k, _ in self.alias_requires[a]]}}
                     for a in names if a in self.alias_requires]
            if needs:
                s["allOf"] = needs
            alts.append(s)
        return {"oneOf": alts, "description": self.description}


@dataclass
class OneOf(Spec):
    """A scalar keyword or one of several mappings, told apart by their keys."""

    keywords: tuple[str, ...]
    maps: tuple[tuple[frozenset, Map], ...]
    description: str = ""

    def parse(self, node, path, ctx):
        if isinstance(node, yaml.ScalarNode):
            if node.value in self.keywords:
                return node.value
            if not self.keywords:
                forms = ", ".join("{" + ", ".join(m.required) + "}" for _, m in self.maps)
                ctx.fail(node, path, f"expected a mapping such as {forms}, found "
                                     f"{describe(node)} {node.value!r}")
            ctx.fail(node, path, f"{node.value!r} is not one of {', '.join(self.keywords)} "
                                 f"or a mapping")
        if isinstance(node, yaml.MappingNode):
            keys = {k.value for k, _ in node.value if isinstance(k, yaml.ScalarNode)}
            for trigger, m in self.maps:
                if keys & trigger:
                    return m.parse(node, path, ctx)
        forms = ", ".join(list(self.keywords) + ["{" + ", ".join(m.required or m.fields) + "}"
                                                 for _, m in self.maps])
        ctx.fail(node, path, f"expected one of {forms}")

    def json_schema(self):
        alts = [{"enum": list(self.keywords)}] if self.keywords else []
        return {"oneOf": alts + [m.json_schema() for _, m in self.maps],
                "description": self.description}


@dataclass
class KeywordOr(Spec):
    """A scalar keyword (returned as the string) or a value of ``spec``; ``refused`` maps
    keywords that are not allowed here to the message that says so."""

    keywords: tuple[str, ...]
    spec: Spec
    description: str = ""
    refused: dict = field(default_factory=dict)

    def parse(self, node, path, ctx):
        if isinstance(node, yaml.ScalarNode):
            if node.value in self.keywords:
                return node.value
            if node.value in self.refused:
                ctx.fail(node, path, self.refused[node.value])
        return self.spec.parse(node, path, ctx)

    def json_schema(self):
        if not self.keywords:
            return self.spec.json_schema()
        return {"oneOf": [{"enum": list(self.keywords)}, self.spec.json_schema()],
                "description": self.description}


def run(spec: Spec, node, file: str):
    """Parse ``node`` with ``spec``; returns ``(value or None, problems)``."""
    ctx = Ctx(file)
    try:
        value = spec.parse(node, "", ctx)
    except Invalid:
        value = None
    ctx.problems.sort(key=lambda p: (p.line, p.column))
    return value, ctx.problems
