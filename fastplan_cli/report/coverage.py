"""Does a map have holes? The beams' tracks across the scan direction of every map and drift
in a plan, from its ``/beams`` topic: pure functions on a decoded
:class:`~fastplan_cli.output.reader.PlanFile`, for ``fastplan info`` and ``plot --what beams``.

Each row's tracks are the beams' mean cross-scan positions over the row (sky/beams.py,
:func:`~fastplan_cli.sky.beams.cross_scan_positions`), relative to the map centre (the
target) or, for a drift, to the central beam's own track; all rows of a map are sorted
together and the gaps between neighbours measured.
"""

from __future__ import annotations

import math

import numpy as np

from ..sky import beams as B

MODES = ("otf", "basketweave", "drift")


def beam_columns(topic) -> tuple[tuple, np.ndarray, np.ndarray]:
    """(names, ra (N, K), dec (N, K)) of a decoded ``/beams`` topic."""
    names, ra, dec = [], [], []
    k = 0
    while f"beams[{k}].ra" in topic.columns:
        names.append(str(topic.columns[f"beams[{k}].name"][0]))
        ra.append(topic.columns[f"beams[{k}].ra"])
        dec.append(topic.columns[f"beams[{k}].dec"])
        k += 1
    return tuple(names), np.stack(ra, axis=1), np.stack(dec, axis=1)


def requested_observations(plan) -> dict:
    """Observation name -> the request's Observation, from the ``request.yaml`` attachment
    (empty when it is missing or no longer parses)."""
    return observations_of(plan.attachments.get("request.yaml"))


def mapped(data: bytes | None) -> set:
    """The observations whose beams :func:`summary` reads (maps and drifts), from a
    ``request.yaml`` attachment's bytes."""
    return {name for name, o in observations_of(data).items() if o.mode in MODES}


def observations_of(data: bytes | None) -> dict:
    """:func:`requested_observations` of a ``request.yaml`` attachment's bytes."""
    from ..errors import FastplanError
    from ..input.request import parse_request
    if data is None:
        return {}
    try:
        req = parse_request(data, "request.yaml")
    except FastplanError:
        return {}
    return {o.name: o for o in req.observations}


def _parts(obs, segs: list[dict]) -> list[tuple[str, list[dict]]]:
    """(cross-scan kind, observe segments) of each map of an observation: otf one map along its
    scan direction, basketweave its RA map then its Dec map, a drift its one segment (RA)."""
    observe = [s for s in segs if s["kind"] == "observe"]
    if obs.mode == "otf":
        return [(obs.scan.direction, observe)]
    if obs.mode == "basketweave":
        return [(d, [s for s in observe if s["label"] == d]) for d in ("ra", "dec")]
    return [("ra", observe)]


def _rotation(ra: np.ndarray, dec: np.ndarray, names: tuple) -> float:
    """The pattern's rotation on the sky (rad, east towards north, 0..2 pi): the direction of
    M02 from M01 in the tangent plane at M01."""
    i, j = names.index("M01"), names.index("M02")
    east = math.sin(ra[j] - ra[i]) * math.cos(dec[j])
    north = math.cos(dec[i]) * math.sin(dec[j]) - math.sin(dec[i]) * math.cos(dec[j]) * \
        math.cos(ra[j] - ra[i])
    return math.atan2(north, east) % (2 * math.pi)


def summary(plan, segs: list[dict]) -> dict:
    """``coverage`` of ``fastplan info``: for each map (otf, each half of a basketweave) and
    drift, the rows, each track's cross-scan position (rad, sorted) with its beam and row, the
    smallest and largest gap between neighbouring tracks, the pattern's rotation on the sky and
    whether the largest gap exceeds the beam's half-power width; and warnings."""
    topic = plan.topics.get("/beams")
    requested = requested_observations(plan)
    receiver = plan.config().get("receiver", {})
    hpbw = receiver.get("half_power_width")
    out: dict = {"maps": [], "warnings": []}
    if topic is None or topic.count == 0 or not requested:
        return out
    names, ra, dec = beam_columns(topic)
    for name, obs in requested.items():
        if obs.mode not in MODES:
            continue
        for direction, parts in _parts(obs, [s for s in segs if s["observation"] == name]):
            entry = _map(name, obs, direction, parts, topic.t_ns, ra, dec, names, hpbw)
            if entry is None:
                continue
            out["maps"].append(entry)
            if entry["holes"]:
                out["warnings"].append(
                    f"{name}: gaps between tracks up to {math.degrees(entry['gap_max']) * 60:.2f}"
                    f" arcmin (at {math.degrees(entry['gap_max_at']) * 60:+.2f} arcmin) exceed "
                    f"the beam's half-power width of {math.degrees(hpbw) * 60:.2f} arcmin: the "
                    f"map has holes; FAST's even rotations are 23.4 deg for RA rows and drifts, "
                    f"53.4 deg for Dec rows (or `rotation: auto`)")
    return out


def _map(name, obs, direction, segs, t_ns, ra, dec, names, hpbw) -> dict | None:
    sel = [np.nonzero((t_ns >= s["start_ns"]) & (t_ns < s["end_ns"]))[0] for s in segs]
    sel = [(s, k) for s, k in zip(segs, sel) if k.size]
    if not sel:
        return None
    centre = names.index("M01")
    if obs.mode == "drift" or obs.target is None:
        allk = np.concatenate([k for _, k in sel])
        ra_c, dec_c = float(ra[allk[0], centre]), float(np.mean(dec[allk, centre]))
    else:
        ra_c, dec_c = obs.target.ra, obs.target.dec
    rows = [B.cross_scan_positions(ra[k], dec[k], ra_c, dec_c, direction) for _, k in sel]
    cov = B.coverage(rows)
    row_ids = [s["row"] if s["row"] is not None else i for i, (s, _) in enumerate(sel)]
    mid = sel[0][1][sel[0][1].size // 2]
    g = int(np.argmax(cov.gaps)) if cov.gaps.size else 0
    return {
        "observation": name, "mode": obs.mode, "direction": direction, "rows": len(sel),
        "centre": [ra_c, dec_c],
        "rotation": _rotation(ra[mid], dec[mid], names),
        "tracks": cov.positions.tolist(),
        "track_beams": [names[b] for b in cov.beams.tolist()],
        "track_rows": [row_ids[r] for r in cov.rows.tolist()],
        "gap_min": cov.gap_min if cov.gaps.size else None,
        "gap_max": cov.gap_max if cov.gaps.size else None,
        "gap_max_at": (float(cov.positions[g] + cov.positions[g + 1]) / 2
                       if cov.gaps.size else None),
        "half_power_width": hpbw,
        "holes": bool(cov.gaps.size and hpbw is not None and cov.gap_max > hpbw),
    }


def _arcmin(x) -> str:
    return "-" if x is None else f"{math.degrees(x) * 60:.3f}"


def format_lines(cov: dict, width: int = 96) -> list[str]:
    """The ``coverage`` part of the ``fastplan info`` report."""
    if not cov["maps"]:
        return []
    lines = ["", "coverage (beam tracks across the scan, arcmin from the map centre)"]
    for m in cov["maps"]:
        what = {"ra": "RA rows", "dec": "Dec rows"}[m["direction"]]
        if m["mode"] == "drift":
            what = "drift"
        lines.append(f"  {m['observation']} ({what}, {m['rows']} row(s), rotation "
                     f"{math.degrees(m['rotation']):.2f} deg): {len(m['tracks'])} tracks, "
                     f"gaps {_arcmin(m['gap_min'])} to {_arcmin(m['gap_max'])} arcmin")
        text = "    tracks:"
        for x in m["tracks"]:
            item = f" {math.degrees(x) * 60:+.2f}"
            if len(text) + len(item) > width:
                lines.append(text)
                text = "           "
            text += item
        lines.append(text)
    lines += [f"  warning: {w}" for w in cov["warnings"]]
    return lines
