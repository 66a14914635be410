"""Drawing a recorded run with matplotlib (Agg: no display needed), shared by
record_plot and mujoco_arm.

The arm view is clipped to the arm's reach plus a margin: a goal or obstacle far outside
(a goal at (20, 20) for an 8 m arm) gets an arrow at the edge of the view pointing at it,
labelled with its coordinates, instead of shrinking the arm to a few pixels.
"""

import math

from . import common as a8

MARGIN = 0.15  # of the reach, around the square the arm can sweep


def view_limits(arm, points):
    """(xmin, xmax, ymin, ymax): the bounding box of `points` (with some padding), never
    beyond the arm's reach plus MARGIN, and square-ish enough to read."""
    limit = arm.reach * (1.0 + MARGIN)
    inside = [(x, y) for x, y in points if abs(x) <= limit and abs(y) <= limit] or [(0.0, 0.0)]
    xs, ys = [p[0] for p in inside], [p[1] for p in inside]
    pad = 0.08 * arm.reach
    x0, x1 = max(-limit, min(xs) - pad), min(limit, max(xs) + pad)
    y0, y1 = max(-limit, min(ys) - pad), min(limit, max(ys) + pad)
    return x0, x1, y0, y1


def outside(p, lim):
    x0, x1, y0, y1 = lim
    return not (x0 <= p[0] <= x1 and y0 <= p[1] <= y1)


def edge_point(p, lim):
    """Where the segment from the view's centre to p leaves the view (pulled in a little)."""
    x0, x1, y0, y1 = lim
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    dx, dy = p[0] - cx, p[1] - cy
    ts = []
    if dx:
        ts += [(x1 - cx) / dx if dx > 0 else (x0 - cx) / dx]
    if dy:
        ts += [(y1 - cy) / dy if dy > 0 else (y0 - cy) / dy]
    t = 0.93 * min(ts) if ts else 0.0
    return cx + t * dx, cy + t * dy


def draw_arm_view(ax, arm, poses, obstacles=(), goals=(), influence=(), npose=12, title=None):
    """Arm poses (FK points per sample, oldest first), the end-effector path, obstacles as
    (x, y, radius) discs, goals as stars (an arrow when out of view) and influence
    circles (lists of points). Returns the view limits."""
    import matplotlib.pyplot as plt

    everything = [p for pts in poses for p in pts] + [(x, y) for x, y, _ in obstacles] + list(goals)
    lim = view_limits(arm, everything)
    k = max(1, len(poses) // max(1, npose - 1))
    shown = poses[::k] + [poses[-1]] if poses else []
    cmap = plt.get_cmap("viridis")
    for i, pts in enumerate(shown):
        c = cmap(i / max(1, len(shown) - 1))
        ax.plot([p[0] for p in pts], [p[1] for p in pts], "-o", color=c, ms=2, lw=1, alpha=0.8)
    if poses:
        ax.plot([p[-1][0] for p in poses], [p[-1][1] for p in poses], "r-", lw=1.5, label="end effector")
    for x, y, r in obstacles:
        ax.add_patch(plt.Circle((x, y), max(r, 0.03), color="grey", alpha=0.5))
    for pts in influence:
        ax.plot([p[0] for p in pts], [p[1] for p in pts], "k:", lw=0.8)
    seen_goals = list(dict.fromkeys((round(g[0], 6), round(g[1], 6)) for g in goals))
    near = [g for g in seen_goals if not outside(g, lim)]
    if near:
        ax.plot([g[0] for g in near], [g[1] for g in near], "g*", ms=10, label="goal(s)")
    for g in seen_goals:
        if outside(g, lim):
            ex, ey = edge_point(g, lim)
            cx, cy = (lim[0] + lim[1]) / 2, (lim[2] + lim[3]) / 2
            d = math.hypot(g[0] - cx, g[1] - cy)
            tail = (ex - 0.08 * arm.reach * (g[0] - cx) / d, ey - 0.08 * arm.reach * (g[1] - cy) / d)
            ax.annotate(f"goal ({g[0]:g}, {g[1]:g})\nout of view", xy=(ex, ey), xytext=tail,
                        color="g", ha="center", fontsize=8,
                        arrowprops=dict(arrowstyle="->", color="g", lw=1.5))
    ax.set_xlim(lim[0], lim[1])
    ax.set_ylim(lim[2], lim[3])
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title)
    if poses or near:
        ax.legend(loc="best")
    return lim


def clearance_series(arm, samples, obstacles_at):
    """(times, clearance): per sample (t, q), the distance from the arm to the nearest
    obstacle surface of ``obstacles_at(t)`` (a list of (x, y, r))."""
    times, clear = [], []
    for t, q in samples:
        obs = obstacles_at(t)
        if obs:
            pts = arm.fk(q)
            times.append(t)
            clear.append(min(a8.arm_distance(pts, (x, y)) - r for x, y, r in obs))
    return times, clear
