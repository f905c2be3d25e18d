"""Figures of a plan in the spirit of Figs. 16-17 of Yao et al. (2020): the feed's speed and
acceleration against time with the segments shaded, the cables' length rates and
accelerations, the A-B rotator angles, and the feed's track on the focal cap seen from above.

matplotlib is the optional extra ``plot`` and is imported only here, with the Agg backend.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import UsageError

VIEWS = ("feed", "cables", "rotator", "beams", "sky", "all")
INSTALL_HINT = "plotting needs matplotlib; install it with: pip install 'fastplan[plot]'"

# Under the curves, per segment kind (plan/timeline.py SEGMENT_KINDS).
SEGMENT_SHADES = {"observe": "#d9ead3", "start": "#fce5cd", "termination": "#f4cccc",
                  "transition": "#d9d2e9", "switch_line": "#cfe2f3", "switch_focal": "#c9daf8",
                  "hold": "#eeeeee"}


def pyplot():
    try:
        import matplotlib
    except ImportError:
        raise UsageError(INSTALL_HINT) from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


# Curves are reduced as the plan is read: at most about BINS bins of consecutive samples, each
# kept as its first time and the min and max of every series (a min/max envelope, which keeps
# every peak); a plan of fewer samples keeps every sample.
BINS = 4000


class Envelope:
    """Consecutive samples of some series binned into at most ``2 * bins`` bins (bins of
    ``width`` samples, the width doubling as the plan grows); per bin: the first time, the
    min and max of each series column, and the first sample of each ``keep`` series."""

    def __init__(self, bins: int = BINS):
        self.bins = bins
        self.width = 1
        self.t: list = []        # per bin: first time (ns)
        self.n: list = []        # per bin: samples in it
        self.lo: list = []       # per bin: (K,) minima
        self.hi: list = []       # per bin: (K,) maxima
        self.first: list = []    # per bin: the first sample's kept values
        self.last = None         # the last sample's kept values

    def add(self, t_ns: np.ndarray, values: np.ndarray, keep: list) -> None:
        """``values``: (N, K) series; ``keep``: per sample, values kept as they are."""
        n = t_ns.size
        if n == 0:
            return
        values = np.asarray(values, dtype=float).reshape(n, -1)
        i = 0
        with _quiet():
            if self.n and self.n[-1] < self.width:
                i = min(n, self.width - self.n[-1])
                self.lo[-1] = np.fmin(self.lo[-1], np.nanmin(values[:i], axis=0))
                self.hi[-1] = np.fmax(self.hi[-1], np.nanmax(values[:i], axis=0))
                self.n[-1] += i
            w = self.width
            starts = list(range(i, n, w))
            full = (n - i) // w
            blocks = values[i:i + full * w].reshape(full, w, values.shape[1])
            lo, hi = list(np.nanmin(blocks, axis=1)), list(np.nanmax(blocks, axis=1))
            if full < len(starts):
                lo.append(np.nanmin(values[i + full * w:], axis=0))
                hi.append(np.nanmax(values[i + full * w:], axis=0))
        self.t += t_ns[i::w].tolist()
        self.n += [min(w, n - k) for k in starts]
        self.lo += lo
        self.hi += hi
        self.first += [keep[k] for k in starts]
        self.last = keep[n - 1]
        while len(self.t) > 2 * self.bins:
            self._halve()

    def _halve(self) -> None:
        m = len(self.t) // 2 * 2
        lo, hi = np.array(self.lo[:m]), np.array(self.hi[:m])
        self.lo = list(np.fmin(lo[0::2], lo[1::2])) + self.lo[m:]
        self.hi = list(np.fmax(hi[0::2], hi[1::2])) + self.hi[m:]
        self.t = self.t[0:m:2] + self.t[m:]
        self.n = [a + b for a, b in zip(self.n[0:m:2], self.n[1:m:2])] + self.n[m:]
        self.first = self.first[0:m:2] + self.first[m:]
        self.width *= 2

    def curve(self, column: int) -> tuple[np.ndarray, np.ndarray]:
        """(times ns, values) drawing the envelope of one column: each bin's min then max at
        its first time (each sample once while bins are single samples)."""
        t = np.array(self.t, dtype=np.int64)
        lo = np.array([v[column] for v in self.lo])
        if self.width == 1:
            return t, lo
        hi = np.array([v[column] for v in self.hi])
        return np.repeat(t, 2), np.stack([lo, hi], axis=1).ravel()


class _quiet:
    """Silence numpy's "All-NaN slice" warning (null tensions are all NaN)."""

    def __enter__(self):
        import warnings
        self._w = warnings.catch_warnings()
        self._w.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)

    def __exit__(self, *exc):
        return self._w.__exit__(*exc)


# Series per topic: name -> column of that topic's envelope.
FEED_SERIES = ("speed", "acceleration", "zenith_angle")
AB_SERIES = ("theta_a", "theta_b", "rate_a", "rate_b")
MULTIBEAM_SERIES = ("angle", "rate")


class Sky:
    """The beam centre's ICRS (``/feed`` ra, dec) on observing samples, with the time and the
    observation, at most one sample per ``every_ns`` (the first of each such interval), so
    that a long plan stays small; the rows come from the segments when drawn."""

    def __init__(self, every_ns: int = 1_000_000_000):
        self.every_ns = every_ns
        self.parts: list = []
        self.last = None

    def add(self, feed) -> None:
        ra = feed.columns["ra"].astype(float)
        k = np.nonzero(np.isfinite(ra))[0]
        slot = feed.t_ns[k] // self.every_ns
        first = np.ones(slot.size, dtype=bool)
        first[1:] = slot[1:] != slot[:-1]
        if slot.size:
            first[0] = slot[0] != self.last
            self.last = int(slot[-1])
        k = k[first]
        if k.size:
            self.parts.append((feed.t_ns[k], ra[k], feed.columns["dec"][k].astype(float),
                               feed.columns["observation"][k]))

    def columns(self):
        """(t_ns, ra, dec, observation) of every kept sample."""
        if not self.parts:
            return (np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0),
                    np.zeros(0, dtype=object))
        return tuple(np.concatenate([p[i] for p in self.parts]) for i in range(4))


# The topics the figures read; /beams only for the beams view, which draws every sample.
TOPICS = ("/feed", "/cable_robot", "/ab_rotator", "/multibeam", "/vibration", "/segments")


class Curves:
    """The reduction behind a figure: ``add`` each batch of a plan, then draw. ``beams``:
    keep every /beams sample (the beams view); a day's are a few tens of MB."""

    def __init__(self, bins: int = BINS, beams: bool = True):
        from .info import Kept, SegmentTable
        self.feed, self.cables, self.ab = Envelope(bins), Envelope(bins), Envelope(bins)
        self.multibeam = Envelope(bins)
        self.sky = Sky()
        self.vib = Envelope(bins)      # /vibration: the modelled residual oscillation
        self.vib_limit = None
        self.segments = SegmentTable()
        self.kept = Kept(("/beams",) if beams else ())
        self.t0 = None

    def add(self, batch: dict) -> "Curves":
        self.segments.add(batch)
        self.kept.add(batch)
        feed = batch.get("/feed")
        if feed is not None and feed.count:
            if self.t0 is None:
                self.t0 = int(feed.t_ns[0])
            p = feed.vector("position")
            values = np.stack([np.linalg.norm(feed.vector("velocity"), axis=1),
                               np.linalg.norm(feed.vector("acceleration"), axis=1),
                               feed.columns["zenith_angle"].astype(float)], axis=1)
            keep = list(zip(p[:, 0].tolist(), p[:, 1].tolist(),
                            feed.columns["segment"].tolist(),
                            feed.columns["observation"].tolist()))
            self.feed.add(feed.t_ns, values, keep)
            self.sky.add(feed)
        cab = batch.get("/cable_robot")
        if cab is not None and cab.count:
            values = np.concatenate([cab.array("cable_rates"), cab.array("cable_accels")],
                                    axis=1)
            self.cables.add(cab.t_ns, values, [None] * cab.count)
        ab = batch.get("/ab_rotator")
        if ab is not None and ab.count:
            values = np.stack([ab.columns[k].astype(float) for k in AB_SERIES], axis=1)
            self.ab.add(ab.t_ns, values, [None] * ab.count)
        mb = batch.get("/multibeam")
        if mb is not None and mb.count:
            values = np.stack([mb.columns[k].astype(float) for k in MULTIBEAM_SERIES], axis=1)
            self.multibeam.add(mb.t_ns, values, [None] * mb.count)
        vib = batch.get("/vibration")
        if vib is not None and vib.count:
            self.vib.add(vib.t_ns, vib.columns["residual"].astype(float), [None] * vib.count)
            self.vib_limit = float(vib.columns["limit"][0])
        return self

    @staticmethod
    def times(t_ns) -> np.ndarray:
        """matplotlib's date numbers (days, UTC) of integer ns times, for the time axes."""
        import matplotlib.dates as mdates
        return mdates.date2num(np.asarray(t_ns, dtype=np.int64).astype("datetime64[ns]"))


def _shade(ax, curves, segs, legend=False):
    seen = set()
    for s in segs:
        x0, x1 = curves.times([s["start_ns"], s["end_ns"]])
        label = s["kind"] if legend and s["kind"] not in seen else None
        seen.add(s["kind"])
        ax.axvspan(x0, x1, color=SEGMENT_SHADES.get(s["kind"], "#eeeeee"), alpha=0.6, lw=0,
                   label=label)


def _vibration(ax, curves, segs):
    """The modelled cabin oscillation (the band's envelope, /vibration) on a log scale, with
    its limit while observing."""
    _shade(ax, curves, segs)
    t, r = curves.vib.curve(0)
    ax.semilogy(curves.times(t), np.maximum(r * 1e3, 1e-4), color="k", lw=1)
    ax.axhline(curves.vib_limit * 1e3, ls="--", color="tab:red", lw=0.8,
               label="limit while observing")
    ax.set_ylabel("cabin oscillation (mm)")
    ax.legend(loc="upper right", fontsize="small")
    ax.grid(alpha=0.3, which="both")


def _feed(axes, curves, segs):
    """Speed in the first of ``axes``, acceleration in the last."""
    for ax, col, ylabel in ((axes[0], 0, "feed speed (mm/s)"),
                            (axes[-1], 1, "feed accel. (mm/s$^2$)")):
        _shade(ax, curves, segs, legend=ax is axes[0])
        t, v = curves.feed.curve(col)
        ax.plot(curves.times(t), v * 1e3, color="k", lw=1)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize="small")
    _label_observations(axes[0], curves, segs)


def observation_spans(segs) -> dict:
    """Observation name -> (first, last) ns of its observing segments, or of all its segments
    when it has none (a park)."""
    out = {}
    for name in dict.fromkeys(s["observation"] for s in segs):
        own = [s for s in segs if s["observation"] == name]
        use = [s for s in own if s["kind"] == "observe"] or own
        out[name] = (min(s["start_ns"] for s in use), max(s["end_ns"] for s in use))
    return out


def _label_observations(ax, curves, segs):
    """Each observation's name over its observing time, at the top of ``ax``."""
    spans = observation_spans(segs)
    vertical = len(spans) > 4
    for name, (a, b) in spans.items():
        x0, x1 = curves.times([a, b])
        ax.annotate(name, ((x0 + x1) / 2, 0.97), xycoords=("data", "axes fraction"),
                    ha="center", va="top", fontsize="x-small", rotation=90 if vertical else 0,
                    bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none",
                          "alpha": 0.7})


def _time_axis(ax):
    """UTC on a time axis (matplotlib date numbers)."""
    import datetime as dt

    import matplotlib.dates as mdates
    locator = mdates.AutoDateLocator(tz=dt.timezone.utc)
    ax.xaxis.set_major_locator(locator)
    ax.xaxis.set_major_formatter(mdates.ConciseDateFormatter(locator, tz=dt.timezone.utc))
    ax.set_xlabel("time (UTC)")


def _track(ax, curves, config):
    """The feed's track on the focal cap from above: the whole cap inside the zenith-angle
    limit's circle, each observation named where it starts observing, and the track
    magnified in an inset when it is small on the cap."""
    env = curves.feed
    pts = env.first + [env.last]
    x = np.array([q[0] for q in pts])
    y = np.array([q[1] for q in pts])
    kinds = np.array([q[2] for q in pts], dtype=object)
    names = np.array([q[3] for q in pts], dtype=object)
    r = config.get("focal_surface_radius", float(np.hypot(x[0], y[0])))
    zmax = config.get("max_zenith_angle", math.radians(40))
    rim = r * math.sin(zmax)
    half = 1.08 * max(rim, float(np.abs(np.concatenate([x, y])).max()))
    _track_points(ax, x, y, kinds, rim, zmax, legend=True)
    for name in dict.fromkeys(names.tolist()):
        sel = np.nonzero((names == name) & (kinds == "observe"))[0]
        if sel.size:
            ax.annotate(name, (x[sel[0]], y[sel[0]]), xytext=(4, 4),
                        textcoords="offset points", fontsize="x-small")
    ax.set_xlim(-half, half)
    ax.set_ylim(-half, half)
    ax.set_aspect("equal")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.set_title("feed track on the focal cap, from above")
    ax.legend(loc="lower left", fontsize="x-small")
    ax.grid(alpha=0.3)
    # On the whole cap a short track is a dot: magnify it (at least 20 m across).
    lo = np.array([x.min(), y.min()])
    hi = np.array([x.max(), y.max()])
    extent = max(20.0, 1.2 * float((hi - lo).max()))
    if extent < 0.5 * half:
        inset = ax.inset_axes([0.62, 0.62, 0.36, 0.36])
        _track_points(inset, x, y, kinds, rim, zmax, legend=False)
        mid = (lo + hi) / 2
        inset.set_xlim(mid[0] - extent / 2, mid[0] + extent / 2)
        inset.set_ylim(mid[1] - extent / 2, mid[1] + extent / 2)
        inset.set_aspect("equal")
        inset.tick_params(labelsize="xx-small")
        inset.set_title(f"{extent:.0f} m across", fontsize="xx-small")
        ax.indicate_inset_zoom(inset, edgecolor="grey")


def _track_points(ax, x, y, kinds, rim, zmax, legend):
    circle = np.linspace(0, 2 * math.pi, 361)
    ax.plot(rim * np.cos(circle), rim * np.sin(circle), "--", color="grey", lw=0.8,
            label=f"{math.degrees(zmax):g} deg zenith angle" if legend else None)
    for i, kind in enumerate(dict.fromkeys(kinds.tolist())):
        sel = kinds == kind
        ax.plot(x[sel], y[sel], ".", ms=2, label=kind if legend else None,
                color="k" if kind == "observe" else f"C{i}")
    ax.plot(x[0], y[0], "o", color="tab:green", ms=5, label="first sample" if legend else None)
    ax.plot(x[-1], y[-1], "s", color="tab:red", ms=5, label="last sample" if legend else None)


def _zenith(ax, curves, segs, config):
    _shade(ax, curves, segs)
    t, v = curves.feed.curve(2)
    ax.plot(curves.times(t), np.degrees(v), color="k", lw=1)
    zmax = config.get("max_zenith_angle")
    if zmax is not None:
        ax.axhline(math.degrees(zmax), ls="--", color="grey", lw=0.8)
    ax.set_ylabel("zenith angle (deg)")
    _time_axis(ax)
    ax.grid(alpha=0.3)


def _cables(axes, curves, segs):
    width = len(curves.cables.lo[0]) // 2 if curves.cables.lo else 0
    for ax, offset, ylabel in ((axes[0], 0, "cable rate (mm/s)"),
                               (axes[1], width, "cable accel. (mm/s$^2$)")):
        _shade(ax, curves, segs)
        for i in range(width):
            t, v = curves.cables.curve(offset + i)
            ax.plot(curves.times(t), v * 1e3, lw=1, label=f"cable {i + 1}")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize="small", ncol=3)


def _rotator(axes, curves, segs):
    """A-B angles and rates, then the multibeam rotator's angle and rate (four axes)."""
    for ax, env, cols, labels, scale, ylabel in (
            (axes[0], curves.ab, (0, 1), ("A", "B"), 1.0, "A-B angle (deg)"),
            (axes[1], curves.ab, (2, 3), ("A", "B"), 3600.0, "A-B rate (arcsec/s)"),
            (axes[2], curves.multibeam, (0,), ("multibeam",), 1.0, "multibeam angle (deg)"),
            (axes[3], curves.multibeam, (1,), ("multibeam",), 1.0,
             "multibeam rate (deg/s)")):
        _shade(ax, curves, segs)
        for col, label in zip(cols, labels):
            if env.lo:
                t, v = env.curve(col)
                ax.plot(curves.times(t), np.degrees(v) * scale, lw=1, label=label)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize="small")


def _beams(ax, plan, entry, segs):
    """One map's (or drift's) beam tracks on the sky during its observing rows: RA offset
    (east to the left, as on the sky) against Dec offset from the map centre, in arcmin, rows
    coloured; the beams' half-power footprints at the middle of its first row."""
    from .coverage import beam_columns
    topic = plan.topics["/beams"]
    names, ra, dec = beam_columns(topic)
    t = topic.t_ns
    ra_c, dec_c = entry["centre"]
    x = np.degrees(np.angle(np.exp(1j * (ra - ra_c)))) * 60 * math.cos(dec_c)
    y = np.degrees(dec - dec_c) * 60
    rows = [s for s in segs if s["observation"] == entry["observation"] and
            s["kind"] == "observe" and (entry["mode"] != "basketweave" or
                                         s["label"] == entry["direction"])]
    colours = _colours(len(rows))
    first = None
    for i, s in enumerate(rows):
        k = np.nonzero((t >= s["start_ns"]) & (t < s["end_ns"]))[0]
        if not k.size:
            continue
        first = k if first is None else first
        ax.plot(x[k], y[k], lw=0.7, color=colours[i])
        ax.plot([], [], color=colours[i], label=f"row {s['row'] if s['row'] is not None else i}")
    hpbw = entry["half_power_width"]
    if first is not None and hpbw:
        k = int(first[first.size // 2])
        circle = np.linspace(0, 2 * math.pi, 73)
        rad = math.degrees(hpbw) * 60 / 2
        for b, name in enumerate(names):
            ax.plot(x[k, b] + rad * np.cos(circle), y[k, b] + rad * np.sin(circle), color="k",
                    lw=0.7)
            ax.annotate(name, (x[k, b], y[k, b]), ha="center", va="center", fontsize=6)
    ax.invert_xaxis()
    ax.set_aspect("equal")
    ax.set_xlabel("RA offset (arcmin, east to the left)")
    ax.set_ylabel("Dec offset (arcmin)")
    ax.set_title(f"{entry['observation']} ({entry['direction']}), rotation "
                 f"{math.degrees(entry['rotation']):.1f} deg; gaps "
                 f"{math.degrees(entry['gap_min']) * 60:.2f}-"
                 f"{math.degrees(entry['gap_max']) * 60:.2f} arcmin", fontsize="small")
    ax.legend(loc="upper right", fontsize="x-small")
    ax.grid(alpha=0.3)


def _colours(n):
    import matplotlib
    cmap = matplotlib.colormaps["viridis"]
    return [cmap(i / max(1, n - 1) * 0.9) for i in range(n)]


def _beams_figure(plt, plan, segs):
    from .coverage import summary
    maps = summary(plan, segs)["maps"]
    if not maps:
        raise UsageError(f"{plan.path}: the plan has no map or drift with /beams to plot")
    cols = min(3, len(maps))
    nrows = -(-len(maps) // cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(6 * cols, 5.5 * nrows), squeeze=False,
                             layout="constrained")
    for ax, entry in zip(axes.ravel(), maps):
        _beams(ax, plan, entry, segs)
    for ax in axes.ravel()[len(maps):]:
        ax.set_visible(False)
    return fig


SKY_MODES = ("otf", "basketweave", "drift", "onoff")


def _sky(ax, name, mode, target, t, ra, dec, segs):
    """One map's beam centre on the sky: ICRS RA (east to the left) against Dec in deg, each
    observing row (or on/off position) in its own colour and named at its start."""
    rows = [s for s in segs if s["observation"] == name and s["kind"] == "observe"]
    colours = _colours(len(rows))
    dec0 = float(np.mean(dec))
    ra0 = float(np.angle(np.mean(np.exp(1j * ra))))
    x = ra0 + np.angle(np.exp(1j * (ra - ra0)))     # no wrap at 0 h
    seen = set()
    for i, s in enumerate(rows):
        k = np.nonzero((t >= s["start_ns"]) & (t < s["end_ns"]))[0]
        if not k.size:
            continue
        what = " ".join(p for p in (s["label"] or "",
                                    f"row {s['row']}" if s["row"] is not None else "") if p)
        ax.plot(np.degrees(x[k]), np.degrees(dec[k]), lw=1.2, color=colours[i],
                marker=".", ms=3,
                label=what if what and what not in seen else None)
        seen.add(what)
        ax.annotate(what, (np.degrees(x[k[0]]), np.degrees(dec[k[0]])), fontsize="xx-small",
                    xytext=(2, 2), textcoords="offset points")
    if target is not None:
        tra = ra0 + float(np.angle(np.exp(1j * (target.ra - ra0))))
        ax.plot(math.degrees(tra), math.degrees(target.dec), "+", color="k", ms=10,
                label="target")
    ax.invert_xaxis()
    ax.set_aspect(1 / max(math.cos(dec0), 1e-3), adjustable="datalim")
    ax.ticklabel_format(useOffset=False)
    ax.set_xlabel("RA (deg, ICRS, east to the left)")
    ax.set_ylabel("Dec (deg, ICRS)")
    ax.set_title(f"{name} ({mode}): beam centre", fontsize="small")
    if len(rows) <= 12:
        ax.legend(loc="best", fontsize="x-small")
    ax.grid(alpha=0.3)


def _sky_figure(plt, curves, plan, segs):
    """The beam centre on the sky (``/feed`` ra, dec while observing, one sample a second)
    of each map (otf, basketweave, drift, onoff), a panel each."""
    from .coverage import requested_observations
    requested = requested_observations(plan)
    t, ra, dec, names = curves.sky.columns()
    maps = [(n, o) for n, o in requested.items() if o.mode in SKY_MODES and
            np.any(names == n)]
    if not maps:
        raise UsageError(f"{plan.path}: the plan has no map to plot on the sky (--what sky "
                         f"draws {', '.join(SKY_MODES)} observations)")
    cols = min(3, len(maps))
    nrows = -(-len(maps) // cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(6 * cols, 5.5 * nrows), squeeze=False,
                             layout="constrained")
    for ax, (name, obs) in zip(axes.ravel(), maps):
        sel = names == name
        _sky(ax, name, obs.mode, obs.target, t[sel], ra[sel], dec[sel], segs)
    for ax in axes.ravel()[len(maps):]:
        ax.set_visible(False)
    return fig


def plot(plan, path, what: str = "all", title: str | None = None) -> None:
    """Draw ``what`` (feed, cables, rotator, beams, sky or all) of a plan held in memory
    (:class:`~fastplan_cli.output.reader.PlanFile`) into an image file (format from the
    suffix: any matplotlib writes, see :func:`check_format`); :func:`plot_file` reads a file
    in bounded memory."""
    _check_view(what)
    check_format(path)
    draw(Curves().add(plan.topics), plan, path, what, title)


def plot_file(plan_path, path, what: str = "all", title: str | None = None,
              progress=None) -> None:
    """:func:`plot` of the plan file ``plan_path``, reduced as it is read."""
    from ..output.reader import PlanStream
    _check_view(what)
    check_format(path)
    beams = what == "beams"
    stream = PlanStream(plan_path, TOPICS + (("/beams",) if beams else ()), progress=progress)
    curves = Curves(beams=beams)
    for batch in stream:
        curves.add(batch)
    draw(curves, stream.plan, path, what, title)


def _check_view(what: str) -> None:
    if what not in VIEWS:
        raise UsageError(f"--what: {what!r} is not one of {', '.join(VIEWS)}")


def formats() -> dict:
    """The image formats matplotlib writes here: suffix -> description."""
    pyplot()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    return dict(FigureCanvasAgg.get_supported_filetypes())


def _format(path) -> str:
    from pathlib import Path
    return Path(path).suffix.lstrip(".").lower() or "png"


def check_format(path) -> None:
    """Raise :class:`UsageError` naming the formats matplotlib writes when the suffix of
    ``path`` is none of them (no suffix: PNG)."""
    known = formats()
    if _format(path) not in known:
        raise UsageError(f"{path}: matplotlib cannot write .{_format(path)}; use one of "
                         + ", ".join(f".{k}" for k in known))


def draw(curves: Curves, plan, path, what: str, title: str | None) -> None:
    """The figure of reduced ``curves``; ``plan`` gives the file name and the config."""
    if curves.t0 is None:
        raise UsageError(f"{plan.path}: the plan has no /feed samples to plot")
    plt = pyplot()
    segs = curves.segments.result()
    config = plan.config()
    if what in ("beams", "sky"):
        fig = (_beams_figure(plt, curves.kept.plan(plan), segs) if what == "beams" else
               _sky_figure(plt, curves, plan, segs))
        fig.suptitle(title or plan.path)
        _save(fig, path)
        plt.close(fig)
        return
    if what in ("all", "feed"):
        # With a vibration model the modelled oscillation goes under the speed panel.
        vib = 1 if curves.vib.t else 0
        rows = (8 if what == "all" else 2) + vib
        fig = plt.figure(figsize=(14, 2.3 * rows + 1), layout="constrained")
        grid = fig.add_gridspec(rows, 3)
        left = [fig.add_subplot(grid[0, 0:2])]
        left += [fig.add_subplot(grid[i, 0:2], sharex=left[0]) for i in range(1, rows)]
        _feed(left[0:2 + vib], curves, segs)
        if vib:
            _vibration(left[1], curves, segs)
        if what == "all":
            _track(fig.add_subplot(grid[0:4, 2]), curves, config)
            _zenith(fig.add_subplot(grid[4:6, 2], sharex=left[0]), curves, segs, config)
            _cables(left[2 + vib:4 + vib], curves, segs)
            _rotator(left[4 + vib:8 + vib], curves, segs)
        else:
            _track(fig.add_subplot(grid[:, 2]), curves, config)
        bottom = left[-1]
    else:
        n = 4 if what == "rotator" else 2
        fig, axes = plt.subplots(n, 1, figsize=(10, 3 * n), sharex=True, layout="constrained")
        (_cables if what == "cables" else _rotator)(list(axes), curves, segs)
        _label_observations(axes[0], curves, segs)
        left, bottom = list(axes), axes[-1]
    _time_axis(bottom)
    for ax in left[:-1]:       # the times once, under the bottom axes
        ax.tick_params(labelbottom=False)
        ax.xaxis.offsetText.set_visible(False)
    fig.suptitle(title or plan.path)
    _save(fig, path)
    plt.close(fig)


# Metadata that would otherwise carry the matplotlib version or the wall-clock time, per
# format (the others take none).
_NO_METADATA = {"png": {"Software": None},
                "pdf": {"Creator": None, "Producer": None, "CreationDate": None},
                "svg": {"Creator": None, "Date": None}, "svgz": {"Creator": None, "Date": None},
                "ps": {"Creator": None}, "eps": {"Creator": None}}


def _save(fig, path) -> None:
    """Write the figure atomically, in the format its suffix names; a format matplotlib
    lists but cannot write here (a missing library) is a usage error naming it."""
    from ..output.mcap_io import atomic
    fmt = _format(path)
    check_format(path)
    kwargs = {"metadata": _NO_METADATA[fmt]} if fmt in _NO_METADATA else {}
    try:
        with atomic(path) as stream:
            fig.savefig(stream, format=fmt, dpi=100, **kwargs)
    except (RuntimeError, ValueError, OSError, ImportError) as exc:
        if isinstance(exc, OSError) and exc.filename:
            raise
        raise UsageError(f"{path}: matplotlib cannot write .{fmt} here ({exc}); use .png, "
                         ".pdf or .svg") from None
