"""``fastplan info`` and ``fastplan diff`` on small plans, and the pure diff on edited plans."""

import json
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner

from fastplan_cli.report import info as inspect
from fastplan_cli.cli import main
from fastplan_cli.output.reader import read_plan
from fastplan_cli.plan.timeline import LIMIT_SET
from fastplan_cli.units import utc
from test_cli import short_track


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    """A 2-minute track at 1 Hz, the same planned again, and one from a changed request."""
    d = tmp_path_factory.mktemp("plans")
    out = {}
    for name, dec in (("a", "+22d00m52.2s"), ("a2", "+22d00m52.2s"), ("b", "+22d00m55.2s")):
        (d / name).mkdir()
        req = short_track(d / name, dec=dec)
        out[name] = d / f"{name}.mcap"
        r = invoke("plan", req, "-o", out[name], "-q")
        assert r.exit_code == 0, r.output
    return out


def test_info_json(plans):
    r = invoke("info", plans["a"], "--json")
    assert r.exit_code == 0, r.output
    info = json.loads(r.stdout)
    plan = read_plan(plans["a"])
    assert info["metadata"] == plan.metadata
    assert info["metadata"]["rate_hz"] == "1.0"
    span = info["span"]
    assert span["samples"] == plan.topics["/feed"].count and span["rate_hz"] == 1.0
    assert [o["name"] for o in info["observations"]] == ["src"]
    obs = info["observations"][0]
    assert obs["start_ns"] == 1797177600 * 10**9 and obs["observe_s"] == 120.0
    assert obs["end_ns"] == obs["start_ns"] + 120 * 10**9
    kinds = [s["kind"] for s in info["segments"]]
    assert "observe" in kinds
    assert sum(s["duration_s"] for s in info["segments"]) == pytest.approx(span["duration_s"])
    assert info["efficiency"] == pytest.approx(120.0 / span["duration_s"])
    feed = {e["kind"]: e for e in info["feed"]}
    limits = plan.config()["limits"]["feed"]
    for kind, e in feed.items():
        assert e["limit_set"] == LIMIT_SET[kind]
        for q in ("speed", "acceleration", "jerk"):
            assert e[q]["limit"] == limits[e["limit_set"]][q]
            assert 0 <= e[q]["peak"] <= e[q]["limit"] * (1 + 1e-9)
    # Sidereal tracking: about 15 arcsec/s of 162 m, i.e. near 12 mm/s at most.
    assert 5e-3 < feed["observe"]["speed"]["peak"] < 13e-3
    tensions = plan.topics["/cable_robot"].array("cable_tensions")
    if np.isnan(tensions).all():      # statics not planned: null tensions
        assert info["cables"]["tensions"] == {"min": None, "max": None}
    else:
        assert info["cables"]["tensions"] == {"min": np.nanmin(tensions),
                                              "max": np.nanmax(tensions)}
    lengths = plan.topics["/cable_robot"].array("cable_lengths")
    assert info["cables"]["lengths"] == {"min": lengths.min(), "max": lengths.max()}
    theta_a = plan.topics["/ab_rotator"].columns["theta_a"]
    assert info["ab_rotator"]["theta_a"] == {"min": theta_a.min(), "max": theta_a.max()}


def test_info_text(plans):
    r = invoke("info", plans["a"])
    assert r.exit_code == 0, r.output
    lines = r.stdout.splitlines()
    assert lines[0] == f"plan {plans['a']}"
    assert lines[1].startswith("  span 2026-12-13T")
    assert lines[2].startswith("  observing efficiency ") and \
        lines[2].endswith("% of observing plus moving time")
    assert lines[3].startswith("  time: 120 s observing, ") and lines[3].endswith(" s idle (holds)")
    # With the config's suspension model each observation also shows its worst residual.
    src = next(line for line in lines if line.startswith("  src  "))
    head, _, worst = src.partition("  worst residual ")
    assert head == "  src              2026-12-13T16:00:00.000Z to 2026-12-13T16:02:00.000Z  " \
        "observe 120 s"
    assert worst.endswith(" mm") and 0.0 <= float(worst[:-3]) <= 1.0
    assert any(line.startswith("  observe       [observe] speed ") for line in lines)
    tension = next(line for line in lines if line.startswith("  tension "))
    assert tension == "  tension not planned (null)" or tension.endswith(" kN")
    assert f"  request_sha256: {read_plan(plans['a']).metadata['request_sha256']}" in lines
    assert invoke("info", plans["a"], "-q").output == ""


def test_diff_of_a_plan_with_itself_and_its_replan(plans):
    r = invoke("diff", plans["a"], plans["a"])
    assert r.exit_code == 0 and r.output == ""
    r = invoke("diff", plans["a"], plans["a2"], "-v")
    assert r.exit_code == 0 and r.stdout.splitlines()[-1] == "equal within tolerance"


def test_diff_of_a_changed_request(plans):
    r = invoke("diff", plans["a"], plans["b"])
    assert r.exit_code == 1
    out = r.stdout
    lines = out.splitlines()
    assert lines[:2] == [f"--- A {plans['a']}", f"+++ B {plans['b']}"]
    n = read_plan(plans["a"]).topics["/feed"].count
    feed = next(i for i, line in enumerate(lines) if line.startswith("/feed: "))
    assert lines[feed].startswith(f"/feed: {n} messages in A, {n} in B; ")
    # Declination 3 arcsec higher: dec differs by 3 arcsec on every observing sample, one line.
    verbose = invoke("diff", plans["a"], plans["b"], "-v").stdout.splitlines()
    dec = [line for line in verbose if line.startswith("  dec: ")]
    assert len(dec) == 1 and dec[0].endswith("(difference 1.45444e-05)"), dec
    observing = int((read_plan(plans["a"]).topics["/feed"].columns["segment"] ==
                     "observe").sum())
    assert dec[0].startswith(f"  dec: {observing} messages differ; largest dec at 2026-12-13T")
    # Times as UTC and integer ns: the first differing message's log_time.
    import re
    first = re.search(r"the first at (\S+) \((\d+) ns, message (\d+)\)$", lines[feed])
    t = read_plan(plans["a"]).topics["/feed"].t_ns
    assert first and int(first[2]) == t[int(first[3])]
    assert first[1] == utc(int(first[2]), digits=3)
    assert any(line.startswith("  position.* (3 fields): ") for line in lines[feed:])
    meta = lines.index("metadata:")
    assert lines[meta + 1].startswith("  request_sha256: '")
    assert not any(line.startswith("attachment request.yaml") for line in lines)
    assert invoke("diff", plans["a"], plans["b"], "-q").output == ""


def test_diff_shows_the_request_first_and_groups_fields(plans):
    lines = invoke("diff", plans["a"], plans["b"]).stdout.splitlines()
    # The request's line diff (one line of context) before everything else.
    assert lines[2] == "request.yaml:" and lines[3] == "  @@ -5,3 +5,3 @@"
    assert lines[4:8] == ["       mode: track",
                          '  -    target: {ra: "05h34m31.94s", dec: "+22d00m52.2s"}',
                          '  +    target: {ra: "05h34m31.94s", dec: "+22d00m55.2s"}',
                          "       start: 2026-12-13T16:00:00Z"]
    assert lines[8].startswith("/")
    # At most six field groups a topic, the rest counted; -v shows them all.
    topics = [i for i, line in enumerate(lines) if line.startswith("/")] + [
        lines.index("metadata:")]
    for i, j in zip(topics, topics[1:]):
        body = lines[i + 1:j]
        groups = [line for line in body if " differ" in line]
        assert len(groups) <= 6, body
        if len(body) > len(groups):
            assert body[-1].startswith("  ... and ") and body[-1].endswith(
                " more field groups (-v shows all)")
    verbose = invoke("diff", plans["a"], plans["b"], "-v").stdout.splitlines()
    assert len(verbose) > len(lines) and not any(" more field groups" in v for v in verbose)
    cab = [v for v in verbose if v.startswith("  cable_lengths[*] (6 fields): ")]
    assert len(cab) == 1 and " messages differ; largest cable_lengths[" in cab[0]
    assert inspect.field_group("entities[0].lines[4].points[13].x") == \
        "entities[*].lines[*].points[*].*"
    assert inspect.field_group("beams[3].ra") == "beams[*].ra"


def test_diff_tolerances_and_version(plans):
    a = read_plan(plans["a"])
    cols = dict(a.topics["/feed"].columns)
    x = cols["position.x"].copy()
    x[5] += 1e-10
    cols["position.x"] = x
    b = replace(a, topics={**a.topics, "/feed": replace(a.topics["/feed"], columns=cols)},
                metadata={**a.metadata, "version": "9.9", "numpy_version": "0"})
    assert not inspect.diff(a, b, atol=0, rtol=0, ignore_version=True).equal
    report = inspect.diff(a, b, atol=1e-9, rtol=0, ignore_version=True)
    assert report.equal
    report = inspect.diff(a, b)
    assert [(d.field, d.a, d.b) for d in report.metadata] == [
        ("version", a.metadata["version"], "9.9"),
        ("numpy_version", a.metadata["numpy_version"], "0")]
    strict = inspect.diff(a, b, atol=0, rtol=0, ignore_version=True)
    t = next(t for t in strict.topics if t.topic == "/feed")
    assert t.n_differing == 1 and [d.field for d in t.first] == ["position.x"]
    assert t.first[0].index == 5 and t.first[0].t_ns == a.topics["/feed"].t_ns[5]
    assert t.largest["position.x"].delta == pytest.approx(1e-10, rel=1e-3)
    # A missing message is a count difference; nulls equal nulls only.
    short = replace(a.topics["/feed"], t_ns=a.topics["/feed"].t_ns[:-1],
                    columns={k: v[:-1] for k, v in a.topics["/feed"].columns.items()})
    t = inspect.diff_topic("/feed", a.topics["/feed"], short, 0, 0)
    assert not t.equal and (t.count_a, t.count_b) == (short.count + 1, short.count)
    nan = np.array([np.nan, 1.0])
    assert inspect._close(nan, nan, 0, 0).tolist() == [True, True]
    assert inspect._close(nan, np.array([0.0, 1.0]), 1, 0).tolist() == [False, True]


def test_unreadable_plans_are_usage_errors(tmp_path, plans):
    r = invoke("info", tmp_path / "nope.mcap")
    assert r.exit_code == 2
    assert r.stderr == f"error: {tmp_path / 'nope.mcap'}: cannot read plan: No such file or " \
                       "directory\n"
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    r = invoke("diff", plans["a"], junk)
    assert r.exit_code == 2
    assert r.stderr == f"error: {junk}: not an MCAP file (no MCAP magic at its start)\n"
    assert len(r.stderr.splitlines()) == 1


def test_reader_matches_the_mcap_library(plans):
    from planio import read_plan as library_read

    ours, ref = read_plan(plans["a"]), library_read(plans["a"])
    assert set(ours.topics) == set(ref.topics)
    for name, topic in ours.topics.items():
        assert topic.schema == ref.schemas[name][0]
        assert topic.t_ns.tolist() == sorted(ref.times(name).tolist())
    feed = ours.topics["/feed"]
    assert np.array_equal(feed.vector("position"), ref.vec("/feed", "position"))
    assert np.array_equal(feed.columns["ra"], ref.num("/feed", "ra"), equal_nan=True)
    assert feed.columns["segment"].tolist() == ref.column("/feed", "segment")
    cab = ours.topics["/cable_robot"]
    assert np.array_equal(cab.array("cable_lengths"), ref.arr("/cable_robot", "cable_lengths"))
    assert cab.array("cable_tensions").shape == (cab.count, 6)
    tensions = [[np.nan] * 6 if m is None else m for m in ref.column("/cable_robot",
                                                                      "cable_tensions")]
    assert np.array_equal(cab.array("cable_tensions"), np.array(tensions, dtype=float),
                          equal_nan=True)
    assert ours.metadata == ref.metadata["fastplan"]
    assert ours.attachments == {k: a.data for k, a in ref.attachments.items()}


def _peak(values, t_ns):
    v = np.max(np.abs(np.atleast_2d(np.asarray(values, dtype=float).T).T), axis=1) \
        if np.ndim(values) > 1 else np.abs(values)
    k = int(np.argmax(v))
    return float(v[k]), int(t_ns[k])


def test_info_mechanisms_against_the_plans_config(plans):
    plan = read_plan(plans["a"])
    info = json.loads(invoke("info", plans["a"], "--json").stdout,
                      parse_constant=lambda c: pytest.fail(c))
    mech = info["mechanisms"]
    limits = plan.config()["limits"]
    cases = (("multibeam", "/multibeam", "multibeam",
              {"angle": (["angle"], "range"), "rate": (["rate"], "speed"),
               "acceleration": (["accel"], "acceleration")}),
             ("ab_rotator", "/ab_rotator", "ab_rotator",
              {"angle": (["theta_a", "theta_b"], "range"), "rate": (["rate_a", "rate_b"], "speed"),
               "acceleration": (["accel_a", "accel_b"], "acceleration")}),
             ("cabin", "/cable_robot", "cabin",
              {"angle": (["cabin_tilt"], "max_tilt"), "rate": (["cabin_angular_rate"], "speed"),
               "acceleration": (["cabin_angular_accel"], "acceleration")}))
    for name, topic, lim_set, quantities in cases:
        t = plan.topics[topic]
        for q, (cols, key) in quantities.items():
            values = np.stack([t.columns[c] for c in cols], axis=1)
            peak, when = _peak(values, t.t_ns)
            got = mech[name][q]
            assert got["peak"] == peak and got["t_ns"] == when, (name, q)
            assert got["limit"] == limits[lim_set][key]
            assert got["fraction"] == pytest.approx(peak / limits[lim_set][key])
            assert got["peak"] <= got["limit"] * (1 + 1e-9)
    assert mech["ab_rotator"]["ranges"]["theta_b"] == info["ab_rotator"]["theta_b"]
    assert mech["cabin"]["rate"]["peak"] > 0          # the switch from park turns the cabin
    text = invoke("info", plans["a"]).stdout.splitlines()
    i = text.index("cabin (peak / limit)")
    assert text[i + 2].startswith("  |rate| ") and " / 0.1000 deg/s (" in text[i + 2]
    assert "A-B rotator (peak / limit)" in text and "multibeam rotator (peak / limit)" in text


def test_info_limits_come_from_the_plans_config(plans):
    plan = read_plan(plans["a"])
    config = plan.config()
    config["limits"]["multibeam"]["speed"] = 0.25
    config["limits"]["cabin"]["speed"] = 0.125
    edited = replace(plan, attachments={**plan.attachments,
                                        "config.json": json.dumps(config).encode()})
    mech = inspect.summary(edited)["mechanisms"]
    assert mech["multibeam"]["rate"]["limit"] == 0.25
    assert mech["cabin"]["rate"]["limit"] == 0.125


def test_cabin_angular_rate_matches_its_orientation(plans):
    """The written cabin angular rate against finite differences of the written orientation
    R_C = Rz(phi) Ry(theta) Rz(-phi): the rotation angle between consecutive samples over the
    step, at the step's middle."""
    cab = read_plan(plans["a"]).topics["/cable_robot"]
    phi, theta = cab.columns["cabin_tilt_azimuth"], cab.columns["cabin_tilt"]

    def rz(a):
        c, s, z, o = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
        return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1),
                         np.stack([z, z, o], -1)], -2)

    def ry(a):
        c, s, z, o = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
        return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1),
                         np.stack([-s, z, c], -1)], -2)

    R = rz(phi) @ ry(theta) @ rz(-phi)
    step = np.swapaxes(R[:-1], 1, 2) @ R[1:]
    angle = np.arccos(np.clip((np.trace(step, axis1=1, axis2=2) - 1) / 2, -1, 1))
    fd = angle / (np.diff(cab.t_ns) / 1e9)
    w = cab.columns["cabin_angular_rate"]
    mid = (w[:-1] + w[1:]) / 2
    assert w.max() > 1e-3                             # it turns: the check means something
    assert np.all(np.abs(fd - mid) <= 0.02 * mid + 1e-5)


def test_info_segment_table_parks_and_time(mixed_plan):
    r = invoke("info", mixed_plan, "--json")
    assert r.exit_code == 0, r.output
    info = json.loads(r.stdout, parse_constant=lambda c: pytest.fail(c))
    segs = info["segments"]
    assert [s["detail"] for s in segs if s["kind"] == "observe"] == ["on", "off", "row 0",
                                                                      "row 1"]
    park = [s for s in segs if s["observation"] == "rest"]
    assert [(s["kind"], s["detail"]) for s in park] == [
        ("switch_focal", "to park"), ("switch_line", "to park"), ("hold", "parked")]
    assert all(s["park"] for s in park) and not any(s["park"] for s in segs if s not in park)
    rest = next(o for o in info["observations"] if o["name"] == "rest")
    assert rest["mode"] == "park"
    assert (rest["parked_from_ns"], rest["parked_until_ns"]) == (park[-1]["start_ns"],
                                                                 park[-1]["end_ns"])
    assert rest["parked_s"] > 1000         # it stays parked until the map must leave
    # segments_info's entries, each beside its segment.
    entries = json.loads(info["metadata"]["segments_info"])
    with_info = [s for s in segs if s["limited_by"] is not None]
    assert len(with_info) == len(entries)
    for s, e in zip(with_info, entries):
        assert (s["kind"], s["observation"]) == (e["kind"], e["observation"])
        assert s["duration_s"] == pytest.approx(e["duration_s"], abs=1e-9)
        assert s["feed_min_s"] == e.get("feed_min_s") and s["limited_by"] == e["limited_by"]
    # Time observing, moving, idle.
    use = info["time"]
    span = info["span"]["duration_s"]
    assert use["observe_s"] + use["moving_s"] + use["idle_s"] == pytest.approx(span)
    assert use["parked_s"] == pytest.approx(rest["parked_s"])
    assert use["observe_s"] == 52.0
    assert use["efficiency_active"] == pytest.approx(52.0 / (52.0 + use["moving_s"]))
    assert info["efficiency"] == use["efficiency"] == pytest.approx(52.0 / span)
    lines = invoke("info", mixed_plan).stdout.splitlines()
    assert lines[3].startswith("  time: 52 s observing, ") and " s of it parked)" in lines[3]
    assert any(line.startswith("  rest             parked 2026-12-13T16:0") for line in lines)
    table = lines.index("segments")
    # With the config's suspension model: the rigid duration and the residual at the end.
    assert lines[table + 1].split() == ["kind", "observation", "detail", "start", "(UTC)",
                                        "duration_s", "feed_min_s", "rigid_s", "residual_mm",
                                        "limited_by"]
    rows = [line.split() for line in lines[table + 2:table + 2 + len(segs)]]
    assert [r[2] for r in rows if r[0] == "hold" and r[1] == "rest"] == ["parked"]
    assert [r[2] for r in rows if r[0] == "observe"] == ["on", "off", "row", "row"]
    for line, s in zip(lines[table + 2:], segs):
        assert line.split()[0] == s["kind"]
        slowed = "" if s["slowed_to"] is None else (
            f" (slowed to {s['slowed_to']:.0%} over {s['slowed_over_m']:.0f} m of the ramp)")
        assert line.endswith(f"  {s['limited_by']}{slowed}") if s["limited_by"] else \
            f"{s['duration_s']:g}" in line.split()
    assert "  segments_info: (in the segment table: feed_min_s, limited_by)" in lines
