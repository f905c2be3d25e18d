"""Observation modes (scans, drift, on/off, basketweave, multibeam rotation): the observed sky
path against astropy, rows at their offsets and speeds, transitions against the rest-to-rest
floor, position angles held on the sky, continuity, and the mode names FAST uses."""

import math
from pathlib import Path

import numpy as np
import pytest

from fastplan_cli.sky import beams, scans
from fastplan_cli.plan.checks import violations
from fastplan_cli.plan.planner import Options, build_plan, chunks, setpoints
from fastplan_cli.input.request import parse_request
from fastplan_cli.units import NS

ROOT = Path(__file__).resolve().parents[1]
REQ = ROOT / "configs" / "requests"
ARCSEC = math.pi / 180 / 3600

astropy = pytest.importorskip("astropy")
import astropy.units as u  # noqa: E402
from astropy.coordinates import AltAz, EarthLocation, SkyCoord  # noqa: E402
from astropy.time import Time  # noqa: E402
from astropy.utils import iers as aiers  # noqa: E402


def plan_of(name, text, rate_hz=1):
    """The request ``text`` planned; the bundled examples' plans are tests/conftest.py's
    ``example_build``."""
    return build_plan(parse_request(text.encode(), str(REQ / f"{name}.yaml")),
                      Options(rate_hz=rate_hz))


@pytest.fixture(scope="module")
def otf_ra(example_build):
    return example_build("otf-ra")


def observe_samples(plan, res, seg, n=40):
    t = seg.start_ns + np.linspace(0, seg.end_ns - seg.start_ns - 1, n).astype(np.int64)
    return t, setpoints(plan, res.config, t, res.rule)


def pointing(sp):
    """The pointing of the setpoints: the radial direction -p/|p| (the feed's own axis leans
    from it by the back-illumination angle)."""
    return -sp.p / np.linalg.norm(sp.p, axis=1, keepdims=True)


def icrs_by_astropy(t_ns, axis, meta):
    """ICRS of the feed axis (pointing) by astropy's AltAz -> ICRS, with the plan's own UT1-UTC
    and weather, and astropy's IERS table from astropy-iers-data (the plan's own source)."""
    with aiers.earth_orientation_table.set(aiers.IERS_A.open(aiers.IERS_A_FILE)):
        t = Time(t_ns // NS, (t_ns % NS) / NS, format="unix", scale="utc")
        t.delta_ut1_utc = float(meta["dut1_s"])
        loc = EarthLocation.from_geodetic(106.856594 * u.deg, 25.652939 * u.deg, 1110.0 * u.m)
        frame = AltAz(obstime=t, location=loc, pressure=float(meta["pressure_hpa"]) * u.hPa,
                      temperature=float(meta["temperature_c"]) * u.deg_C,
                      relative_humidity=float(meta["humidity"]), obswl=0.21 * u.m)
        za = np.arctan2(np.hypot(axis[:, 0], axis[:, 1]), axis[:, 2])
        az = np.arctan2(axis[:, 0], axis[:, 1])
        c = SkyCoord(az=az * u.rad, alt=(np.pi / 2 - za) * u.rad, frame=frame).icrs
        return c.ra.to_value(u.rad), c.dec.to_value(u.rad)


def test_ra_rows_on_the_sky(otf_ra):
    plan, res = otf_ra
    obs = parse_request((REQ / "otf-ra.yaml").read_bytes(), "x").observations[0]
    rows = [s for s in plan.segments if s.kind == "observe"]
    assert [s.row for s in rows] == [0, 1, 2, 3]
    spacing = obs.scan.spacing
    for seg in rows:
        t, sp = observe_samples(plan, res, seg)
        ra, dec = icrs_by_astropy(t, pointing(sp), plan.metadata)
        want_dec = obs.target.dec + (seg.row - 1.5) * spacing
        assert np.max(np.abs(dec - want_dec)) < 0.5 * ARCSEC, seg.row
        # The beam centre moves along the row at the requested true speed (to 0.1 %).
        dra = np.unwrap(ra)
        speed = np.abs(np.diff(dra)) * np.cos(dec[1:]) / (np.diff(t) / NS)
        assert np.max(np.abs(speed / obs.scan.speed - 1)) < 1e-3, seg.row
        # Zigzag: even rows towards increasing RA, odd rows back.
        assert np.sign(dra[-1] - dra[0]) == (1 if seg.row % 2 == 0 else -1)
        # The reported beam centre agrees with astropy's inverse of the pointing.
        assert np.max(np.abs(sp.dec - dec)) < 0.5 * ARCSEC
        # The feed is -r s of that direction.
        np.testing.assert_allclose(sp.p, -res.config.focal_surface_radius * pointing(sp), atol=1e-9)
    # Rows sit symmetrically about the map centre in RA too.
    first = rows[0]
    t0, sp0 = observe_samples(plan, res, first, 2)
    mid_ra = 0.5 * (sp0.ra[0] + sp0.ra[-1])
    assert abs((mid_ra - obs.target.ra) * math.cos(sp0.dec[0])) < 0.1 * obs.scan.length / 40


def test_transitions_continuous_short_and_within_limits(otf_ra):
    plan, res = otf_ra
    lim = res.config.feed_limits["transition"]
    segs = plan.segments
    for i, seg in enumerate(segs):
        if seg.kind != "transition":
            continue
        prev, nxt = segs[i - 1], segs[i + 1]
        for a, b in ((prev, seg), (seg, nxt)):
            t = np.array([b.start_ns])
            x, y = a.feed.at(t), b.feed.at(t)
            assert np.linalg.norm(x.p - y.p) < 1e-9
            assert np.linalg.norm(x.v - y.v) < 1e-9
            assert np.linalg.norm(x.a - y.a) < 1e-9
        # Floor: rest to rest over the sky-relative distance from the end of one row to the
        # start of the next, at the same limits.
        end_ra, end_dec = prev.sky.at(np.array([prev.end_ns]))
        st_ra, st_dec = nxt.sky.at(np.array([nxt.start_ns]))
        ang = math.acos(min(1.0, math.sin(end_dec[0]) * math.sin(st_dec[0]) + math.cos(end_dec[0])
                            * math.cos(st_dec[0]) * math.cos(end_ra[0] - st_ra[0])))
        floor = scans.floor_duration(ang * res.config.focal_surface_radius, lim)
        # The rigid transition (what vibration: off plans) keeps within 1.25 x the floor; the
        # plan shapes it against the cabin's suspension (issue 13) and stays well short of
        # FAST's operational row switch of 54-90 s.
        rigid_s = seg.info.get("rigid_s", seg.duration_s)
        assert rigid_s <= 1.25 * floor, (rigid_s, floor)
        assert rigid_s <= seg.duration_s < 54.0
        t = np.linspace(seg.start_ns, seg.end_ns, 200).astype(np.int64)
        fs = seg.feed.at(t)
        assert np.max(np.linalg.norm(fs.a, axis=1)) <= lim.acceleration * (1 + 1e-9)
        assert np.max(np.linalg.norm(fs.j, axis=1)) <= lim.jerk * (1 + 1e-9)
        r = np.linalg.norm(fs.p, axis=1)
        assert np.max(np.abs(r - res.config.focal_surface_radius)) < 1e-9
    for sp in chunks(plan, res.config, rule=res.rule):
        assert violations(sp, res.config) == []


def pa_on_sky(plan, res, seg, t):
    sp = setpoints(plan, res.config, t, res.rule)
    north, east = [], []
    for k, tk in enumerate(t):
        ra, dec = seg.sky.at(np.array([tk]))
        path = scans.fit_sky(scans.SkyLine(float(ra[0]), float(dec[0]), int(tk)),
                             int(tk) - 5 * NS, int(tk) + 5 * NS, res.site,
                             plan_eop(plan), res.atmosphere, True)
        n, e = scans.position_angle_frame(path, np.array([tk]))
        north.append(n[0])
        east.append(e[0])
    R = sp.cabin_rotation @ sp.ab_rotation
    return beams.sky_rotation(R, sp.multibeam[0], np.array(north), np.array(east)), sp


def plan_eop(plan):
    from fastplan_cli.sky import astrometry as A
    m = plan.metadata
    return A.EarthOrientation(float(m["dut1_s"]), math.radians(float(m["polar_motion_x_arcsec"])
                                                             / 3600),
                              math.radians(float(m["polar_motion_y_arcsec"]) / 3600), "plan")


def test_multibeam_holds_the_position_angle(otf_ra):
    plan, res = otf_ra
    for seg in [s for s in plan.segments if s.kind == "observe"][:2]:
        t = seg.start_ns + np.linspace(0, seg.end_ns - seg.start_ns - 1, 5).astype(np.int64)
        pa, sp = pa_on_sky(plan, res, seg, t)
        err = np.degrees(np.angle(np.exp(1j * (pa - math.radians(23.4)) * 6))) / 6
        assert np.max(np.abs(err)) < 0.01
        assert np.max(np.abs(sp.multibeam[0])) <= res.config.multibeam.range


def test_position_angle_through_the_zenith(example_build):
    """A source that passes within arcseconds of the zenith: the feed frame turns smoothly, the
    multibeam holds the position angle within 0.01 deg with rates within limits."""
    from fastplan_cli.sky import astrometry as A
    t_transit = 1797177600 * NS   # 2026-12-13T16:00:00Z
    _, res0 = example_build("crab-track")
    ra, dec = A.observed_to_icrs(np.array([0.0]), np.array([1e-9]), np.array([t_transit]),
                                 res0.site, plan_eop(_), res0.atmosphere)
    ra = f"{math.degrees(float(np.ravel(ra)[0])):.7f} deg"
    dec = f"{math.degrees(float(np.ravel(dec)[0])):.7f} deg"
    text = ("version: 1\nrate: 1 Hz\nobservations:\n  - name: zenith\n    mode: track\n"
            f"    target: {{ra: \"{ra}\", dec: \"{dec}\"}}\n"
            "    start: 2026-12-13T15:55:00Z\n    duration: 10 min\n    rotation: 23.4 deg\n")
    plan, res = plan_of("zenith", text)
    seg = next(s for s in plan.segments if s.kind == "observe")
    t = seg.start_ns + np.linspace(0, seg.end_ns - seg.start_ns - 1, 11).astype(np.int64)
    pa, sp = pa_on_sky(plan, res, seg, t)
    err = np.degrees(np.angle(np.exp(1j * (pa - math.radians(23.4)) * 6))) / 6
    assert np.max(np.abs(err)) < 0.01
    assert np.min(sp.zenith_angle) < 60 * ARCSEC
    for sp in chunks(plan, res.config, rule=res.rule):
        assert violations(sp, res.config) == []
        observing = np.array(sp.segment) == "observe"
        # The feed frame turns smoothly through the zenith: about 0.002 deg/s.
        assert np.max(np.abs(np.degrees(sp.multibeam[1][observing]))) < 0.005


def test_dec_rows_and_raster(example_build):
    plan, res = example_build("otf-dec")
    obs = parse_request((REQ / "otf-dec.yaml").read_bytes(), "x").observations[0]
    rows = [s for s in plan.segments if s.kind == "observe"]
    for seg in rows:
        t, sp = observe_samples(plan, res, seg, 20)
        ra, dec = icrs_by_astropy(t, pointing(sp), plan.metadata)
        want_ra = obs.target.ra + (seg.row - 1) * obs.scan.spacing / math.cos(obs.target.dec)
        assert np.max(np.abs((ra - want_ra) * np.cos(dec))) < 0.5 * ARCSEC
        assert dec[-1] > dec[0]          # raster: every row towards increasing Dec
        speed = np.abs(np.diff(dec)) / (np.diff(t) / NS)
        assert np.max(np.abs(speed / obs.scan.speed - 1)) < 1e-3
    kinds = [s.kind for s in plan.segments]
    assert kinds.count("transition") == 2


def test_drift_crosses_at_mid_drift(example_build):
    plan, res = example_build("drift")
    obs = parse_request((REQ / "drift.yaml").read_bytes(), "x").observations
    d1 = next(s for s in plan.segments if s.kind == "observe" and s.observation == "b0329-drift")
    mid = (d1.start_ns + d1.end_ns) // 2
    t = np.array([d1.start_ns, mid, d1.end_ns - 1])
    fs = d1.feed.at(t)
    assert np.max(np.linalg.norm(fs.v, axis=1)) == 0.0
    sp = setpoints(plan, res.config, t, res.rule)
    ra, dec = icrs_by_astropy(t, pointing(sp), plan.metadata)
    sep = np.hypot((ra[1] - obs[0].target.ra) * math.cos(dec[1]), dec[1] - obs[0].target.dec)
    assert sep < 0.5 * ARCSEC
    # The sky drifts through the beam at the sidereal rate.
    assert abs((ra[2] - ra[0]) / ((t[2] - t[0]) / NS) - 7.2921e-5) < 2e-7
    np.testing.assert_allclose(sp.ra, ra, atol=0.5 * ARCSEC / math.cos(dec[0]))
    d2 = next(s for s in plan.segments if s.observation == "zenith-drift" and s.kind == "observe")
    p = d2.feed.at(np.array([d2.start_ns])).p[0]
    np.testing.assert_allclose(p, [0, 0, -res.config.focal_surface_radius], atol=1e-9)


def test_onoff_sequence_and_offset(example_build):
    plan, res = example_build("onoff")
    obs = parse_request((REQ / "onoff.yaml").read_bytes(), "x").observations[0]
    obs_segs = [s for s in plan.segments if s.kind == "observe"]
    assert [s.label for s in obs_segs] == ["on", "off", "on", "off"]
    assert obs_segs[0].start_ns == obs.start_ns
    assert all(abs(s.duration_s - 60.0) < 1e-9 for s in obs_segs)
    changes = [s for s in plan.segments if s.kind == "switch_focal" and s.start_ns > obs.start_ns]
    assert len(changes) == 3 and all(c.limits == "switch" for c in changes)
    # FAST allows 30 s per change: the rigid change (what vibration: off plans) fits. Shaped
    # against the cabin's suspension (issue 13) it takes 32.4 s at max_residual 1 mm, over
    # that target (docs/design.md "Vibration"); it must stay shaped, and under FAST's 54 s.
    assert max(c.info["rigid_s"] for c in changes) < 30.0
    assert all(c.info["rigid_s"] < c.duration_s < 54.0 and c.info["limited_by"] == "vibration"
               for c in changes)
    off = obs_segs[1]
    ra, dec = off.sky.at(np.array([off.start_ns]))
    # 30 arcmin east on the sky (a true angle along the great circle through the target).
    sep = math.acos(math.sin(dec[0]) * math.sin(obs.target.dec) + math.cos(dec[0])
                    * math.cos(obs.target.dec) * math.cos(ra[0] - obs.target.ra))
    assert abs(sep - math.radians(0.5)) < 0.5 * ARCSEC and ra[0] > obs.target.ra
    for sp in chunks(plan, res.config, rule=res.rule):
        assert violations(sp, res.config) == []


@pytest.mark.parametrize("dec_deg", [0.0, 30.0, 60.0])
def test_onoff_offsets_are_tangent_plane_coordinates(dec_deg):
    """docs/request-format.md: one axis alone is the exact great-circle angle; both give the
    point at (tan e, tan n) in the tangent plane, 8.9 arcmin from astropy's spherical
    offsets at (10 deg, 10 deg)."""
    ra0, dec0 = math.radians(80.0), math.radians(dec_deg)
    centre = SkyCoord(ra0 * u.rad, dec0 * u.rad)
    ten = math.radians(10.0)

    def at(e, n):
        ra, dec = scans.offset(ra0, dec0, e, n)
        return SkyCoord(ra * u.rad, dec * u.rad)

    assert abs(at(ten, 0.0).separation(centre).rad - ten) < 1e-12
    assert abs(at(0.0, ten).dec.rad - (dec0 + ten)) < 1e-12
    both = at(ten, ten)
    assert abs(both.separation(centre).rad - math.atan(math.sqrt(2) * math.tan(ten))) < 1e-12
    assert abs(centre.position_angle(both).deg - 45.0) < 1e-9
    spherical = centre.spherical_offsets_by(ten * u.rad, ten * u.rad)
    assert both.separation(spherical).arcsec == pytest.approx(536.1, abs=0.1)
    one = centre.spherical_offsets_by(math.radians(1) * u.rad, math.radians(1) * u.rad)
    assert at(math.radians(1), math.radians(1)).separation(one).arcsec == pytest.approx(
        0.55, abs=0.01)


def test_basketweave_is_an_ra_map_then_a_dec_map(example_build):
    plan, res = example_build("basketweave")
    obs_segs = [s for s in plan.segments if s.kind == "observe"]
    assert [(s.label, s.row) for s in obs_segs] == [("ra", 0), ("ra", 1), ("ra", 2),
                                                    ("dec", 0), ("dec", 1), ("dec", 2)]
    for sp in chunks(plan, res.config, rule=res.rule):
        assert violations(sp, res.config) == []


def test_fast_mode_names_are_aliases():
    for fast, ours in (("Tracking", "track"), ("TrackingWithAngle", "track"),
                       ("OnTheFlyMapping", "otf"), ("MultiBeamOTF", "otf"),
                       ("Drift", "drift"), ("DriftWithAngle", "drift"), ("OnOff", "onoff"),
                       ("BasketWeaving", "basketweave")):
        text = (REQ / f"{ {'track': 'crab-track', 'otf': 'otf-ra', 'drift': 'drift', 'onoff': 'onoff', 'basketweave': 'basketweave'}[ours]}.yaml").read_text()
        import re
        text = re.sub(r"mode: \w+", f"mode: {fast}", text, count=1)
        if fast.endswith("WithAngle") and "rotation:" not in text:
            # The *WithAngle modes need the angle (issue 19).
            text = re.sub(r"(\n( *)duration: .*\n)", r"\1\2rotation: 23.4 deg\n", text,
                          count=1)
        r = parse_request(text.encode(), "x.yaml")
        assert r.observations[0].mode == ours


def test_proper_motion_target_points_where_erfa_says():
    """A target with proper motion at epoch 2016.0: the feed axis on the observing segment
    agrees with ERFA's full transform given the same space motion (catalogue mu_alpha*)."""
    import erfa
    from fastplan_cli.sky import astrometry as A
    text = ("version: 1\nrate: 1 Hz\nobservations:\n  - name: pm\n    mode: track\n"
            "    target: {ra: \"05h34m31.94s\", dec: \"+22d00m52.2s\", pm_ra_cosdec: 2000 mas/yr, "
            "pm_dec: -3000 mas/yr, parallax: 50 mas, epoch: 2016.0}\n"
            "    start: 2026-12-13T16:00:00Z\n    duration: 2 min\n")
    plan, res = plan_of("pm", text)
    seg = next(s for s in plan.segments if s.kind == "observe")
    t = seg.start_ns + np.linspace(0, seg.end_ns - seg.start_ns - 1, 5).astype(np.int64)
    sp = setpoints(plan, res.config, t, res.rule)
    tgt = A.Target.from_pm_ra_cosdec(1.4596726677614609, 0.3842255081802917,
                                     2.0 * ARCSEC, -3.0 * ARCSEC, 0.05, 0.0, 2016.0)
    eop = plan_eop(plan)
    jd1, jd2 = A.utc_jd(t)
    atm = res.atmosphere
    aob, zob, *_ = erfa.atco13(*tgt.at_j2000(), jd1, jd2, eop.dut1_s, res.site.longitude,
                               res.site.latitude, res.site.height, eop.xp_rad, eop.yp_rad,
                               atm.pressure_hpa, atm.temperature_c, atm.humidity,
                               atm.wavelength_um)
    s = np.stack([np.sin(zob) * np.sin(aob), np.sin(zob) * np.cos(aob), np.cos(zob)], 1)
    sep = np.arctan2(np.linalg.norm(np.cross(s, pointing(sp)), axis=1),
                     np.sum(s * pointing(sp), 1))
    assert np.max(sep) < 0.05 * ARCSEC
    # Without the proper motion the pointing would be off by about 2 x 10.95 yr x 3.6"/yr.
    aob0, zob0, *_ = erfa.atco13(1.4596726677614609, 0.3842255081802917, 0, 0, 0, 0, jd1, jd2,
                                 eop.dut1_s, res.site.longitude, res.site.latitude,
                                 res.site.height, eop.xp_rad, eop.yp_rad, atm.pressure_hpa,
                                 atm.temperature_c, atm.humidity, atm.wavelength_um)
    s0 = np.stack([np.sin(zob0) * np.sin(aob0), np.sin(zob0) * np.cos(aob0), np.cos(zob0)], 1)
    assert np.arctan2(np.linalg.norm(np.cross(s0, s)[0]), s0[0] @ s[0]) > 20 * ARCSEC
