"""The 19-beam receiver in written plans: FAST-style MultiBeamOTF maps (RA rows 21.66 arcmin
apart at rotation 23.4 deg, Dec rows at 53.4 deg) interleave into tracks 1.14 arcmin apart,
found from ``/beams`` alone; the same map at rotation 0 has holes and ``info`` says so;
``rotation: auto``; ``/beams`` against ``/feed`` and against astropy's own offsets and frames."""

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from fastplan_cli.app import run_plan
from fastplan_cli.cli import main
from fastplan_cli.output.reader import read_plan
from fastplan_cli.report.coverage import beam_columns

ARCMIN = math.radians(1 / 60)
ARCSEC = ARCMIN / 60
TRACK = 1.1404 * ARCMIN              # 0.19868 x 5.74 arcmin
RA_C, DEC_C = 83.633083, 22.0145      # deg, the map centre (the Crab)

# For a rigid cabin: where the beams fall is a matter of where the feed points, not of how
# it gets there (shaping against the cabin's suspension costs each of these plans seconds).
HEAD = "version: 1\nvibration: off\nrate: 1 Hz\nobservations:\n"


def _map(name, start, direction, rotation):
    return (f"  - name: {name}\n    mode: MultiBeamOTF\n"
            f"    target: {{ra: {RA_C} deg, dec: {DEC_C} deg}}\n    start: {start}\n"
            f"    scan: {{direction: {direction}, speed: 15 arcsec/s, length: 2 arcmin, rows: 3, "
            f"spacing: 21.66 arcmin}}\n    rotation: {rotation}\n")


# (a few minutes apart: the maps take a minute, the switches two; not the 20 min of holds
# that tripled the samples to write and read back)
FAST = HEAD + _map("ra-map", "2026-12-13T16:00:00Z", "ra", "23.4 deg") + \
    _map("dec-map", "2026-12-13T16:06:00Z", "dec", "53.4 deg") + \
    ("  - name: drift-auto\n    mode: drift\n    position: {az: 180 deg, za: 10 deg}\n"
     "    start: 2026-12-13T16:12:00Z\n    duration: 1 min\n    rotation: auto\n")
ZERO = HEAD + _map("ra-map", "2026-12-13T16:00:00Z", "ra", "0 deg") + \
    _map("auto-map", "2026-12-13T16:06:00Z", "dec", "auto")


def _plan(tmp, name, text):
    req = tmp / f"{name}.yaml"
    req.write_text(text)
    out = tmp / f"{name}.mcap"
    run_plan(req, out, None, None, None)
    return out, read_plan(out)


@pytest.fixture(scope="module")
def fast(tmp_path_factory):
    return _plan(tmp_path_factory.mktemp("beams"), "fast", FAST)


@pytest.fixture(scope="module")
def zero(tmp_path_factory):
    return _plan(tmp_path_factory.mktemp("beams0"), "zero", ZERO)


def _tracks(plan, observation, direction, ra_c=RA_C, dec_c=DEC_C):
    """Every beam's mean cross-scan position on every row of ``observation``, from /beams (and
    the rows' times from /segments), sorted."""
    b = plan.topics["/beams"]
    _, ra, dec = beam_columns(b)
    seg = plan.topics["/segments"].columns
    pos = []
    for k in range(len(seg["kind"])):
        if seg["kind"][k] != "observe" or seg["observation"][k] != observation:
            continue
        sel = (b.t_ns >= seg["start_ns"][k]) & (b.t_ns < seg["end_ns"][k])
        assert sel.sum() >= 5
        if direction == "ra":
            pos.append(np.mean(dec[sel], axis=0) - math.radians(dec_c))
        else:
            dra = np.angle(np.exp(1j * (ra[sel] - math.radians(ra_c))))
            pos.append(np.mean(dra, axis=0) * math.cos(math.radians(dec_c)))
    return np.sort(np.concatenate(pos))


@pytest.mark.parametrize("observation, direction", [("ra-map", "ra"), ("dec-map", "dec")])
def test_fast_maps_interleave(fast, observation, direction):
    """3 rows x 19 beams: every gap within 5 % of 1.14 arcmin, but the pattern's own double
    gap next to each of the map's two outermost tracks."""
    gaps = np.diff(_tracks(fast[1], observation, direction))
    assert gaps.size == 56
    np.testing.assert_allclose(gaps[[0, -1]], 2 * TRACK, rtol=0.05)
    np.testing.assert_allclose(gaps[1:-1], 1.14 * ARCMIN, rtol=0.05)


def test_drift_auto_is_even(fast):
    plan = fast[1]
    _, ra, dec = beam_columns(plan.topics["/beams"])
    seg = plan.topics["/segments"].columns
    k = [i for i in range(len(seg["kind"])) if seg["observation"][i] == "drift-auto"
         and seg["kind"][i] == "observe"][0]
    t = plan.topics["/beams"].t_ns
    sel = (t >= seg["start_ns"][k]) & (t < seg["end_ns"][k])
    gaps = np.diff(np.sort(np.mean(dec[sel], axis=0)))
    np.testing.assert_allclose(gaps[[0, -1]], 2 * TRACK, rtol=0.02)
    np.testing.assert_allclose(gaps[1:-1], TRACK, rtol=0.02)


def test_rotation_zero_has_holes_and_info_says_so(zero):
    path, plan = zero
    gaps = np.diff(_tracks(plan, "ra-map", "ra"))
    assert gaps.min() < 0.01 * ARCMIN                       # beams of a row share a track
    assert gaps.max() == pytest.approx(5.74 * math.sqrt(3) / 2 * ARCMIN, rel=0.01)
    res = CliRunner().invoke(main, ["info", str(path)])
    assert res.exit_code == 0, res.output
    assert "warning: ra-map: gaps between tracks up to 4.97 arcmin" in res.output
    info = json.loads(CliRunner().invoke(main, ["info", str(path), "--json"]).output)
    cov = {m["observation"]: m for m in info["coverage"]["maps"]}
    assert cov["ra-map"]["holes"] and not cov["auto-map"]["holes"]
    assert cov["ra-map"]["gap_max"] == pytest.approx(gaps.max(), rel=1e-6)
    assert len(cov["ra-map"]["tracks"]) == 57


def test_auto_dec_map_is_fasts(zero):
    """``rotation: auto`` for Dec rows: 53.4 or 6.6 deg (mod 60), and even tracks."""
    plan = zero[1]
    gaps = np.diff(_tracks(plan, "auto-map", "dec"))
    np.testing.assert_allclose(gaps[1:-1], 1.14 * ARCMIN, rtol=0.05)
    info = json.loads(CliRunner().invoke(main, ["info", zero[0].as_posix(), "--json"]).output)
    rot = next(m["rotation"] for m in info["coverage"]["maps"] if m["observation"] == "auto-map")
    mod = math.degrees(rot) % 60
    assert min(abs(mod - 53.413), abs(mod - 6.587)) < 0.05


def test_m01_is_the_feeds_ra_dec(fast):
    plan = fast[1]
    b, f = plan.topics["/beams"], plan.topics["/feed"]
    _, ra, dec = beam_columns(b)
    i = np.searchsorted(f.t_ns, b.t_ns)
    assert np.all(f.t_ns[i] == b.t_ns)
    ok = np.isfinite(f.columns["ra"][i])
    assert ok.sum() > 50
    d = np.hypot(np.angle(np.exp(1j * (ra[ok, 0] - f.columns["ra"][i][ok]))) * np.cos(dec[ok, 0]),
                 dec[ok, 0] - f.columns["dec"][i][ok])
    assert d.max() < 1e-3 * ARCSEC


def test_beams_against_astropy(fast):
    """From the written feed pose alone: the feed frame rebuilt from /feed's tilt-and-torsion
    angles and /multibeam's angle, each horn's offset on the sky turned into an AltAz offset
    with astropy's ``directional_offset_by``, then astropy's AltAz -> ICRS."""
    astropy = pytest.importorskip("astropy")  # noqa: F841
    import astropy.units as u
    from astropy.coordinates import AltAz, EarthLocation, SkyCoord
    from astropy.time import Time
    from astropy.utils import iers as aiers
    plan = fast[1]
    cfg, meta = plan.config(), plan.metadata
    b, f, m = plan.topics["/beams"], plan.topics["/feed"], plan.topics["/multibeam"]
    _, ra, dec = beam_columns(b)
    pick = np.linspace(0, b.count - 1, 8).round().astype(int)
    i = np.searchsorted(f.t_ns, b.t_ns[pick])
    rec = cfg["receiver"]
    offsets = np.array(rec["offsets"])
    for n, (k, j) in enumerate(zip(pick, i)):
        phi, th, om = (f.columns[c][j] for c in ("tilt_azimuth", "tilt", "torsion"))
        cz, sz = math.cos(phi), math.sin(phi)
        Rz = lambda a: np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0],
                                 [0, 0, 1]])                          # noqa: E731
        Ry = np.array([[math.cos(th), 0, math.sin(th)], [0, 1, 0], [-math.sin(th), 0,
                                                                    math.cos(th)]])
        Rb = Rz(phi) @ Ry @ Rz(om - phi) @ Rz(m.columns["angle"][j])
        p = np.array([f.columns[f"position.{c}"][j] for c in "xyz"])
        s = -p / np.linalg.norm(p)
        az0, alt0 = math.atan2(s[0], s[1]), math.asin(s[2])
        up = np.array([-math.sin(alt0) * math.sin(az0), -math.sin(alt0) * math.cos(az0),
                       math.cos(alt0)])
        east_az = np.array([math.cos(az0), -math.sin(az0), 0.0])
        # Horn k at -r tan|o| o/|o| in the receiver frame (r: the focal-surface radius): its
        # beam is offset along +o by atan(r tan|o| / |p|), |o| itself on the focal surface.
        size = np.hypot(offsets[:, 0], offsets[:, 1])
        sep = np.arctan(cfg["focal_surface_radius"] * np.tan(size) / np.linalg.norm(p))
        u_dir = offsets[:, :1] * Rb[:, 0] + offsets[:, 1:] * Rb[:, 1]
        pa = np.arctan2(u_dir @ east_az, u_dir @ up)
        t = Time(int(b.t_ns[k]) // 10**9, (int(b.t_ns[k]) % 10**9) / 1e9, format="unix",
                 scale="utc")
        t.delta_ut1_utc = float(meta["dut1_s"])
        loc = EarthLocation.from_geodetic(106.856594 * u.deg, 25.652939 * u.deg, 1110.0 * u.m)
        with aiers.earth_orientation_table.set(aiers.IERS_A.open(aiers.IERS_A_FILE)):
            frame = AltAz(obstime=t, location=loc, pressure=float(meta["pressure_hpa"]) * u.hPa,
                          temperature=float(meta["temperature_c"]) * u.deg_C,
                          relative_humidity=float(meta["humidity"]), obswl=0.21 * u.m)
            centre = SkyCoord(az=az0 * u.rad, alt=alt0 * u.rad, frame=frame)
            beam = centre.directional_offset_by(pa * u.rad, sep * u.rad)
            c = beam.icrs
            c0 = centre.icrs
        ours = SkyCoord(ra=ra[k] * u.rad, dec=dec[k] * u.rad, frame="icrs")
        assert np.max(ours.separation(c).to_value(u.arcsec)) < 0.5, n
        # Relative to the beam centre the two agree far better: the offsets themselves.
        ours0 = SkyCoord(ra=ra[k, 0] * u.rad, dec=dec[k, 0] * u.rad, frame="icrs")
        their = np.stack([c0.separation(c).to_value(u.arcsec),
                          c0.position_angle(c).to_value(u.rad)])
        mine = np.stack([ours0.separation(ours).to_value(u.arcsec),
                         ours0.position_angle(ours).to_value(u.rad)])
        np.testing.assert_allclose(mine[0], their[0], atol=0.01)
        np.testing.assert_allclose(np.angle(np.exp(1j * (mine[1, 1:] - their[1, 1:]))), 0,
                                   atol=1e-5)
    assert np.isclose(size[1], rec["beam_spacing"])


def test_plot_beams(fast, tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "beams.png"
    res = CliRunner().invoke(main, ["plot", str(fast[0]), "-o", str(out), "--what", "beams"])
    assert res.exit_code == 0, res.output
    assert out.stat().st_size > 10_000
