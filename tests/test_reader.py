"""Reading plans back: every CRC checked, every broken file one line and exit 2, the streamed
summary and diff equal to the in-memory ones, integers kept exact."""

from __future__ import annotations

import json
import os
import random
import struct
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from fastplan_cli.app import run_plan
from fastplan_cli.cli import main
from fastplan_cli.errors import UsageError
from fastplan_cli.output import reader
from fastplan_cli.output.reader import PlanStream, read_end_state, read_plan
from fastplan_cli.report import info
from fastplan_cli.units import utc
from test_cli import short_track


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture
def plan(short_plan):
    return short_plan


def _stream_summary(path, batch=reader.BATCH_MESSAGES):
    stream = PlanStream(path, batch=batch)
    acc = info.Summary()
    for b in stream:
        acc.add(b)
    return acc.result(stream.plan)


def test_streamed_summary_equals_the_in_memory_one(plan):
    whole = info.summary(read_plan(plan))
    assert info.summarise(plan) == whole
    # Tiny batches: every reduction crosses batch boundaries.
    assert _stream_summary(plan, batch=7) == whole
    assert whole["span"]["samples"] == read_plan(plan).topics["/feed"].count


def test_summary_values_against_the_independent_reader(plan):
    from planio import read_plan as library_read
    ref = library_read(plan)
    s = info.summarise(plan)
    segs = [m for _, m in ref.topics["/segments"]]
    assert [x["start_ns"] for x in s["segments"]] == [m["start_ns"] for m in segs]
    assert all(type(x["start_ns"]) is int for x in s["segments"])
    kinds = np.array(ref.column("/feed", "segment"))
    speed = np.linalg.norm(ref.vec("/feed", "velocity"), axis=1)
    for e in s["feed"]:
        assert e["samples"] == int((kinds == e["kind"]).sum())
        assert e["speed"]["peak"] == speed[kinds == e["kind"]].max()
    lengths = ref.arr("/cable_robot", "cable_lengths")
    assert s["cables"]["lengths"] == {"min": lengths.min(), "max": lengths.max()}


def test_integers_stay_integers(plan):
    p = read_plan(plan)
    seg = p.topics["/segments"]
    assert seg.columns["start_ns"].dtype == np.int64
    assert seg.columns["label"].dtype == object and seg.columns["row"].dtype == object
    # A segment moved by 1.5 s is a difference whatever the relative tolerance.
    cols = dict(seg.columns)
    cols["end_ns"] = cols["end_ns"].copy()
    cols["end_ns"][0] += 1_500_000_000
    b = replace(p, topics={**p.topics, "/segments": replace(seg, columns=cols)})
    report = info.diff(p, b, atol=1e-9, rtol=1e-6)
    t = next(t for t in report.topics if t.topic == "/segments")
    assert t.n_differing == 1 and t.largest["end_ns"].delta == 1_500_000_000
    text = info.format_diff(report)
    assert "(difference 1500000000 ns, 1.5 s)" in text
    end = p.topics["/segments"].columns["end_ns"][0]
    assert "end_ns at " in text and f": {end} ({utc(int(end), digits=3)}) -> " in text


def test_info_json_is_strict_and_exact(plan):
    r = invoke("info", plan, "--json")
    assert r.exit_code == 0
    assert "NaN" not in r.stdout and "Infinity" not in r.stdout
    data = json.loads(r.stdout, parse_constant=lambda c: pytest.fail(c))
    from planio import read_plan as library_read
    segs = [m for _, m in library_read(plan).topics["/segments"]]
    assert [s["start_ns"] for s in data["segments"]] == [m["start_ns"] for m in segs]
    assert data["segments"][0]["label"] is None


def test_streamed_diff_equals_the_in_memory_one(tmp_path, plan):
    other = tmp_path / "q.mcap"
    run_plan(short_track(tmp_path, dec="+22d00m55.2s"), other, None, None, None)
    a, b = read_plan(plan), read_plan(other)
    for x, y in ((plan, other), (plan, plan), (other, plan)):
        px, py = read_plan(x), read_plan(y)
        assert info.diff_files(x, y) == info.diff(px, py)
    assert not info.diff_files(plan, other).equal and info.diff(a, a).equal


def test_diff_compares_json_metadata_with_the_tolerances(plan):
    a = read_plan(plan)
    seg_info = json.loads(a.metadata["segments_info"])
    moved = json.dumps(json.loads(json.dumps(seg_info),
                                  parse_float=lambda t: float(t) * (1 + 1e-12)))
    b = replace(a, metadata={**a.metadata, "segments_info": moved, "numpy_version": "0"})
    assert moved != a.metadata["segments_info"]
    assert info.diff(a, b, ignore_version=True).equal
    assert not info.diff(a, b, atol=0, rtol=0, ignore_version=True).equal


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_diff_refuses_non_finite_tolerances(plan, value):
    r = invoke("diff", plan, plan, "--atol", value)
    assert r.exit_code == 2
    assert len(r.stderr.splitlines()) == 1 and r.stderr.startswith("error: ")
    assert "--atol" in r.stderr


def _flip(data: bytes, bit: int) -> bytes:
    b = bytearray(data)
    b[bit // 8] ^= 1 << (bit % 8)
    return bytes(b)


def test_every_single_bit_flip_is_caught_or_harmless(tmp_path, plan):
    data = plan.read_bytes()
    good = info.summarise(plan)
    good_plan = read_plan(plan)
    rng = random.Random(17)
    caught = 0
    for i in range(200):
        bit = rng.randrange(len(data) * 8)
        path = tmp_path / f"f{i}.mcap"
        path.write_bytes(_flip(data, bit))
        try:
            s = info.summarise(path)
        except UsageError as exc:
            assert "\n" not in str(exc) and str(path) in str(exc)
            caught += 1
            continue
        # Not caught: only bytes no value depends on (message indexes, the summary's copies).
        assert s == {**good, "file": str(path)}
        assert info.diff(read_plan(path), good_plan).equal
    assert caught >= 150


def _mcap_without_segments(path):
    from mcap.writer import Writer
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("x", "jsonschema", b"{}")
        cid = w.register_channel("/other", "json", sid)
        w.add_message(cid, 1, b"{}", 1)
        w.finish()


def test_broken_files_are_one_line_exit_2(tmp_path, plan):
    data = plan.read_bytes()
    cases = {"empty": b"", "magic only": data[:8], "half": data[:len(data) // 2],
             "no footer magic": data[:-1], "text": b"hello\n" * 100,
             "long record": data[:8] + struct.pack("<BQ", 1, 1 << 60) + data[17:]}
    for cut in range(9, len(data), max(1, len(data) // 37)):
        cases[f"cut {cut}"] = data[:cut]
    _mcap_without_segments(tmp_path / "foreign.mcap")
    cases["foreign"] = (tmp_path / "foreign.mcap").read_bytes()
    for name, content in cases.items():
        path = tmp_path / "broken.mcap"
        path.write_bytes(content)
        for cmd in (["info", path], ["info", path, "--json"], ["diff", plan, path]):
            r = invoke(*cmd)
            assert r.exit_code == 2, (name, cmd, r.output, r.exception)
            assert len(r.stderr.splitlines()) == 1, (name, r.stderr)
            assert r.stderr.startswith(f"error: {path}: "), (name, r.stderr)
            assert "Traceback" not in r.output
    path.write_bytes(cases["foreign"])
    assert invoke("info", path).stderr == \
        f"error: {path}: not a fastplan plan: no /segments topic\n"
    path.write_bytes(b"")
    assert invoke("info", path).stderr == f"error: {path}: the file is empty\n"


def test_special_files_are_refused_before_reading(tmp_path):
    fifo = tmp_path / "fifo.mcap"
    os.mkfifo(fifo)
    for target in (fifo, "/dev/zero", tmp_path):
        r = invoke("info", target)
        assert r.exit_code == 2, r.output
        assert r.stderr.startswith("error: ") and str(target) in r.stderr
        assert len(r.stderr.splitlines()) == 1


def test_file_names_with_newlines_are_quoted(tmp_path):
    odd = tmp_path / "a\nb.mcap"
    odd.write_bytes(b"")
    r = invoke("info", odd)
    assert r.exit_code == 2 and len(r.stderr.splitlines()) == 1
    assert repr(str(odd)) in r.stderr


def test_end_state_refuses_non_finite_samples(tmp_path, plan):
    p, angle, speed, t = read_end_state(plan)
    assert np.all(np.isfinite(p)) and speed == 0.0
    # The last /feed message with an overflowing number (1e999 decodes to infinity).
    from mcap.writer import Writer
    src = read_plan(plan)
    bad = tmp_path / "inf.mcap"
    with open(bad, "wb") as f:
        w = Writer(f)
        w.start()
        ids = {}
        for topic in ("/feed", "/multibeam", "/segments"):
            sid = w.register_schema(topic, "jsonschema", b"{}")
            ids[topic] = w.register_channel(topic, "json", sid)
        t_end = int(src.topics["/feed"].t_ns[-1])
        w.add_message(ids["/feed"], t_end, b'{"position":{"x":1e999,"y":0,"z":-160},'
                      b'"velocity":{"x":0,"y":0,"z":0}}', t_end)
        w.add_message(ids["/multibeam"], t_end, b'{"angle":0}', t_end)
        w.finish()
    with pytest.raises(UsageError) as exc:
        read_end_state(bad)
    assert str(bad) in str(exc.value) and "\n" not in str(exc.value)


def test_written_plans_carry_a_data_section_crc(plan):
    data = plan.read_bytes()
    import zlib
    summary_start = struct.unpack("<Q", data[-8 - 20:-8 - 12])[0]
    stated = struct.unpack("<I", data[summary_start - 4:summary_start])[0]
    assert stated != 0 and stated == zlib.crc32(data[:summary_start - 13])


def test_json_times_also_as_sec_nsec(plan):
    data = json.loads(invoke("info", plan, "--json").stdout)
    for seg in data["segments"]:
        t = seg["start_time"]
        assert t["sec"] * 10**9 + t["nsec"] == seg["start_ns"] and 0 <= t["nsec"] < 10**9
    sp = data["span"]
    assert sp["end_time"]["sec"] * 10**9 + sp["end_time"]["nsec"] == sp["end_ns"]


@pytest.mark.parametrize("name", ["basketweave", "crab-track"])
def test_info_keeps_only_the_beams_its_coverage_reads(name, example_plan, monkeypatch):
    # The request attachment, read first through the summary, names the maps and drifts:
    # only their observing /beams samples are kept (a plan of tracks keeps none), and the
    # summary is the one of the whole plan in memory.
    path = example_plan(name)
    kept = []
    add = info.Kept.add

    def spy(self, batch):
        add(self, batch)
        kept[:] = [sum(t.count for t in parts) for parts in self.parts.values()]
    monkeypatch.setattr(info.Kept, "add", spy)
    streamed = info.summarise(path)
    whole = read_plan(path)
    beams = whole.topics["/beams"]
    maps = {o["observation"] for o in streamed["coverage"]["maps"]}
    want = int(np.sum((beams.columns["segment"] == "observe")
                      & np.isin(beams.columns["observation"], list(maps))))
    assert kept == [want] and (want > 0) == (name != "crab-track")
    assert want < beams.count
    monkeypatch.setattr(info.Kept, "add", add)
    assert json.dumps(streamed, sort_keys=True, default=str) == \
        json.dumps(info.summary(whole), sort_keys=True, default=str)


def test_an_attachment_is_read_through_the_summary(plan):
    assert reader.read_attachment(plan, "request.yaml") == \
        read_plan(plan).attachments["request.yaml"]
    assert reader.read_attachment(plan, "no such") is None
    assert reader.read_attachment(Path(plan).with_name("missing.mcap"), "request.yaml") is None
