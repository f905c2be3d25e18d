"""Render what the shipped Foxglove layout's 3D panels show of a plan at one instant, with
matplotlib: the pictures of docs/viewing.md. Not Foxglove: a perspective projection of the same
entities (/telescope, /feed_path, /scene) posed by the same /tf, through the same camera as the
layout's 3D panels (the 3D panel's spherical camera about the followed frame, as Foxglove sets
it: distance, phi from the frame's +z, thetaOffset, fovy).

    python scripts/render_view.py PLAN.mcap -o docs/viewing-3d.png [--at SECONDS | --max-za]

The plan should be made with --scene (for the cables). With --max-za the instant is the observing
sample of largest zenith angle; --at is seconds after the plan's first sample.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fastplan_cli.output import foxglove  # noqa: E402


def read_topics(path, topics):
    """``{topic: [(log_time, message dict)]}`` of the named topics."""
    import orjson
    from mcap.reader import make_reader
    out = {t: [] for t in topics}
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(topics=list(topics)):
            out[channel.topic].append((message.log_time, orjson.loads(message.data)))
    return out


def quat_matrix(q):
    x, y, z, w = q["x"], q["y"], q["z"], q["w"]
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def poses_at(tf, t_ns):
    """Pose (R, p) in ``site`` of every frame at the last /tf instant at or before ``t_ns``."""
    times = sorted({t for t, _ in tf if t <= t_ns})
    latest = {}
    for t, m in tf:
        if t == times[-1]:
            latest[m["child_frame_id"]] = m
    poses = {"site": (np.eye(3), np.zeros(3))}
    for child in ("cabin", "ab_rotator", "feed"):
        m = latest[child]
        R0, p0 = poses[m["parent_frame_id"]]
        t = np.array([m["translation"][k] for k in "xyz"])
        poses[child] = (R0 @ quat_matrix(m["rotation"]), p0 + R0 @ t)
    return poses


# Screen units (the view's half height is 1) to points, for the 4-inch-high figure.
POINTS_PER_UNIT = 115


class Camera:
    """Foxglove's 3D-panel camera (``cameraState``, follow mode ``follow-position``): it orbits
    the followed frame's origin ``target`` at ``distance``, ``phi`` degrees from the frame's +z
    and ``thetaOffset`` degrees about it (thetaOffset 0: the camera on the frame's -y side),
    in axes ``R`` (the followed frame's orientation when following began)."""

    def __init__(self, state: dict, target, R, aspect: float):
        phi, theta = math.radians(state["phi"]), math.radians(state["thetaOffset"])
        d = state["distance"]
        offset = np.asarray(state["targetOffset"], float)
        self.look = np.asarray(target, float) + R @ offset
        self.eye = self.look + R @ (d * np.array([-math.sin(phi) * math.sin(theta),
                                                  -math.sin(phi) * math.cos(theta),
                                                  math.cos(phi)]))
        forward = (self.look - self.eye) / np.linalg.norm(self.look - self.eye)
        right = np.cross(forward, R[:, 2])
        right /= np.linalg.norm(right)
        self.basis = np.stack([right, np.cross(right, forward), forward])
        self.f = 1 / math.tan(math.radians(state["fovy"]) / 2)
        self.aspect = aspect

    def project(self, points):
        """Screen coordinates (x in [-aspect, aspect], y in [-1, 1] inside the view) and depth
        (m) of site-frame points (..., 3)."""
        c = (np.asarray(points, float) - self.eye) @ self.basis.T
        depth = c[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = self.f * c[..., :2] / depth[..., None]
        return xy, depth


def rgba(c):
    return (c["r"], c["g"], c["b"], c["a"])


def xyz(points):
    return np.array([[p["x"], p["y"], p["z"]] for p in points]).reshape(-1, 3)


def draw(ax, camera, entities, poses, title):
    """Painter's algorithm: every triangle, line piece and cylinder edge by depth."""
    from matplotlib.collections import LineCollection, PolyCollection
    polys, pcolors, pdepth = [], [], []
    segs, scolors, swidth, sdepth = [], [], [], []
    for e in entities:
        R, p = poses[e["frame_id"]]

        def world(q, R=R, p=p):
            return q @ R.T + p
        for tri in e["triangles"]:
            pts = world(xyz(tri["points"]))
            idx = np.array(tri["indices"]).reshape(-1, 3)
            xy, depth = camera.project(pts[idx])
            ok = np.all(depth > 0, axis=1)
            polys += list(xy[ok])
            pcolors += [rgba(tri["color"])] * int(ok.sum())
            pdepth += list(depth[ok].mean(axis=1))
        for ln in e["lines"]:
            pts = world(xyz(ln["points"]))
            if ln["type"] == 1:
                pts = np.vstack([pts, pts[:1]])
            xy, depth = camera.project(pts)
            for k in range(len(pts) - 1):
                if depth[k] > 0 and depth[k + 1] > 0:
                    segs.append(xy[k:k + 2])
                    sdepth.append((depth[k] + depth[k + 1]) / 2)
            n = max(0, len(pts) - 1)
            ok = [depth[k] > 0 and depth[k + 1] > 0 for k in range(n)]
            scolors += [rgba(ln["color"])] * sum(ok)
            width = ln["thickness"] if ln["scale_invariant"] else 1.2
            swidth += [width * 0.6] * sum(ok)
        for cyl in e["cylinders"]:
            c = np.array([cyl["pose"]["position"][k] for k in "xyz"])
            Rc = quat_matrix(cyl["pose"]["orientation"])
            h, r = cyl["size"]["z"], cyl["size"]["x"] / 2
            ring = np.stack([np.cos(np.linspace(0, 2 * np.pi, 25)),
                             np.sin(np.linspace(0, 2 * np.pi, 25)), np.zeros(25)], axis=1)
            for z, scale in ((-h / 2, cyl["bottom_scale"]), (h / 2, cyl["top_scale"])):
                pts = world(c + (r * scale * ring + [0, 0, z]) @ Rc.T)
                xy, depth = camera.project(pts)
                if np.all(depth > 0):
                    polys.append(xy)
                    pcolors.append(rgba(cyl["color"]))
                    pdepth.append(depth.mean())
            axis = world(c + np.array([[0, 0, -h / 2], [0, 0, h / 2]]) @ Rc.T)
            xy, depth = camera.project(axis)
            if np.all(depth > 0):
                segs.append(xy)
                sdepth.append(depth.mean())
                scolors.append(rgba(cyl["color"]))
                # the silhouette's width: the diameter at that distance, in points
                swidth.append(max(1.0, 2 * r * camera.f / depth.mean() * POINTS_PER_UNIT))
        for arrow in e["arrows"]:
            Ra = quat_matrix(arrow["pose"]["orientation"])
            tip = arrow["shaft_length"] + arrow["head_length"]
            pts = world(np.array([[0, 0, 0], [tip, 0, 0]]) @ Ra.T)
            xy, depth = camera.project(pts)
            if np.all(depth > 0):
                segs.append(xy)
                sdepth.append(depth.mean())
                scolors.append(rgba(arrow["color"]))
                swidth.append(2.0)
        for text in e["texts"]:
            pos = world(np.array([text["pose"]["position"][k] for k in "xyz"]))
            xy, depth = camera.project(pos)
            if depth > 0 and abs(xy[0]) < camera.aspect and abs(xy[1]) < 1:
                ax.text(xy[0], xy[1], text["text"], color="white", fontsize=6, ha="center")
    order = np.argsort(pdepth)[::-1]
    ax.add_collection(PolyCollection([polys[i] for i in order],
                                     facecolors=[pcolors[i] for i in order], edgecolors="none"))
    order = np.argsort(sdepth)[::-1]
    ax.add_collection(LineCollection([segs[i] for i in order],
                                     colors=[scolors[i] for i in order],
                                     linewidths=[swidth[i] for i in order]))
    ax.set_xlim(-camera.aspect, camera.aspect)
    ax.set_ylim(-1, 1)
    ax.set_aspect("equal")
    ax.set_facecolor("#15171c")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=8)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("plan")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--at", type=float, default=None, help="seconds after the first sample")
    ap.add_argument("--max-za", action="store_true", help="the observing sample of largest "
                    "zenith angle")
    args = ap.parse_args(argv)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = read_topics(args.plan, ("/tf", "/telescope", "/feed_path", "/scene", "/feed"))
    first = data["/feed"][0][0]
    if args.max_za:
        t_ns = max((m["zenith_angle"], t) for t, m in data["/feed"]
                   if m["segment"] == "observe")[1]
    else:
        t_ns = first + int((args.at or 0.0) * 1e9)
    feed = next(m for t, m in data["/feed"] if t >= t_ns)
    poses = poses_at(data["/tf"], t_ns)
    # follow-position: axes of the cabin frame when following began (the first instant)
    R0 = poses_at(data["/tf"], first)["cabin"][0]
    entities = [e for topic in ("/telescope", "/feed_path") for _, m in data[topic][:1]
                for e in m["entities"]]
    scene = [m for t, m in data["/scene"] if t <= t_ns]
    if scene:
        entities += scene[-1]["entities"]
    layout = json.loads(foxglove.layout_bytes())["configById"]
    fig, axes = plt.subplots(1, 2, figsize=(9.6, 4.0), dpi=100,
                             gridspec_kw={"width_ratios": [1.6, 1.0]})
    for ax, pid, aspect in ((axes[0], "3D!overview", 1.6), (axes[1], "3D!cabin", 1.0)):
        conf = layout[pid]
        camera = Camera(conf["cameraState"], poses[conf["followTf"]][1], R0, aspect)
        draw(ax, camera, entities, poses, conf["foxglovePanelTitle"])
    from fastplan_cli.units import utc
    fig.suptitle(f"{utc(t_ns)}: {feed['segment']} {feed['observation']}, zenith angle "
                 f"{feed['zenith_angle_deg']:.1f} deg (matplotlib rendering of the layout's "
                 "3D panels, not Foxglove)", fontsize=8)
    fig.tight_layout()
    fig.savefig(args.output, facecolor="white")
    print(f"wrote {args.output} at {utc(t_ns)}")


if __name__ == "__main__":
    main()
