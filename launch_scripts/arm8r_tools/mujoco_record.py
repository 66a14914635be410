"""What mujoco_arm keeps of a run and what it makes of it at the end: the JSON summary,
a text report, a matplotlib plot and (where offscreen OpenGL works) MuJoCo renderings."""

import math
import os

import numpy as np

GOAL_TOLERANCE = 0.01  # m: "reached" for the summary's time to the goal


class Recording:
    """Samples at every published joint state; frames for a video at `video_fps`."""

    def __init__(self, sim, video_fps=0.0):
        self.sim = sim
        self.t, self.q, self.qd, self.effort, self.tool = [], [], [], [], []
        self.cmd_t, self.cmd = [], []
        self.goals = []  # (t, (x, y)) at each change
        self.frames = []  # (t, qpos, mocap_pos, geom alpha of obstacles) for rendering
        self.video_dt = 1.0 / video_fps if video_fps > 0 else None
        self.obstacles_seen = {}  # key -> (x, y, r, kind), last position

    def command(self, t, v):
        self.cmd_t.append(t)
        self.cmd.append(list(v))

    def goal(self, t, xy):
        if not self.goals or self.goals[-1][1] != xy:
            self.goals.append((t, xy))

    def sample(self):
        s = self.sim
        self.t.append(s.time)
        self.q.append(s.positions())
        self.qd.append(s.velocities())
        self.effort.append(s.efforts())
        self.tool.append(s.tool_xy())
        self.obstacles_seen.update(s.obstacles())
        if self.video_dt and (not self.frames or s.time - self.frames[-1][0] >= self.video_dt):
            self.frames.append((s.time, s.data.qpos.copy(), s.data.mocap_pos.copy(),
                                s.model.geom_rgba[:, 3].copy(), s.model.geom_size.copy()))

    def goal_figures(self, tol=GOAL_TOLERANCE):
        """The last goal, when it came, the final tool error and when the tool came within
        `tol` of it for good (None if it never settled there)."""
        if not self.goals or not self.t:
            return None
        since, goal = self.goals[-1]
        err = [math.hypot(x - goal[0], y - goal[1]) for x, y in self.tool]
        reached = None
        for t, e in zip(reversed(self.t), reversed(err)):
            if e >= tol or t < since:
                break
            reached = t
        return {"goal": list(goal), "goal_since_s": since, "tolerance_m": tol,
                "initial_error_m": err[0], "final_error_m": err[-1],
                "reached_at_s": reached, "min_error_m": min(err)}


def summary(arm_node, wall):
    sim, rec = arm_node.sim, arm_node.rec
    m = sim.model
    n_steps = max(1, sim.steps)
    return {
        "urdf": os.path.abspath(arm_node.args.urdf),
        "joints": arm_node.names,
        "config": {
            "timestep_s": m.opt.timestep,
            "joint_states_rate_hz": arm_node.args.rate,
            "speed": arm_node.args.speed,
            "kv_nms_per_rad": sim.kv.tolist(),
            "tau_s": None if sim.config.kv is not None else sim.config.tau,
            "damping_nms_per_rad": m.dof_damping[sim.dof_adr].tolist(),
            "armature_kgm2": m.dof_armature[sim.dof_adr].tolist(),
            "effort_limit_nm": sim.effort.tolist(),
            "velocity_limit_rad_s": sim.vmax.tolist(),
            "inertia_stretched_kgm2": sim.inertia_diagonal([0.0] * len(sim.joints)).tolist(),
        },
        "sim_time_s": sim.time,
        "wall_time_s": wall,
        "real_time_factor": sim.time / wall if wall > 0 else None,
        "lost_sim_time_s": arm_node.lost_steps * m.opt.timestep,
        "joint_states": {"published": arm_node.published,
                         "rate_hz": arm_node.published / wall if wall > 0 else None},
        "commands": {"received": arm_node.commands, "rejected": arm_node.rejected,
                     "clamped_to_velocity_limit": sim.peaks.clamped_commands,
                     "rate_hz": arm_node.commands / wall if wall > 0 else None},
        "peak_joint_acceleration_rad_s2": sim.peaks.accel.tolist(),
        "acceleration_window_s": len(sim._qvel_ring) * m.opt.timestep,
        "peak_joint_acceleration_window_rad_s2": sim.peaks.accel_window.tolist(),
        "effort_acceleration_bound_rad_s2": sim.peaks.effort_accel_bound.tolist(),
        "peak_acceleration_over_effort_bound": sim.peaks.effort_accel_ratio,
        "peak_effort_nm": sim.peaks.effort.tolist(),
        "effort_saturated_fraction": (sim.peaks.saturated_steps / n_steps).tolist(),
        "contacts": sim.judge.summary(),
        "obstacles_seen": {f"{k[0]}/{k[1]}": list(v) for k, v in sorted(rec.obstacles_seen.items())},
        "goal": rec.goal_figures(),
        "tool_final": list(sim.tool_xy()),
    }


def text(s):
    c, g = s["contacts"], s["goal"]
    lines = [
        f"mujoco_arm: {s['sim_time_s']:.2f} s simulated in {s['wall_time_s']:.2f} s wall "
        f"(lost {s['lost_sim_time_s']:.3f} s to stalls); joint_states {s['joint_states']['published']} at "
        f"{s['joint_states']['rate_hz'] or 0:.1f} Hz; commands {s['commands']['received']} at "
        f"{s['commands']['rate_hz'] or 0:.1f} Hz ({s['commands']['rejected']} rejected, "
        f"{s['commands']['clamped_to_velocity_limit']} clamped)",
        "  peak |q̈| rad/s²: " + " ".join(f"{v:.3g}" for v in s["peak_joint_acceleration_rad_s2"])
        + f"   (≤ {s['peak_acceleration_over_effort_bound']:.3f} × what the efforts permit)",
        f"  peak |q̈| over {1000 * s['acceleration_window_s']:g} ms, rad/s²: "
        + " ".join(f"{v:.3g}" for v in s["peak_joint_acceleration_window_rad_s2"]),
        "  peak |τ| N·m:    " + " ".join(f"{v:.3g}" for v in s["peak_effort_nm"])
        + "   (at the limit: " + " ".join(f"{100 * v:.0f}%" for v in s["effort_saturated_fraction"]) + ")",
        f"  contacts: {c['events']} event(s), {c['time_in_contact_s']:.3f} s in contact, "
        f"deepest penetration {1000 * c['deepest_penetration_m']:.1f} mm",
    ]
    for key, v in c["min_clearance_m"].items():
        lines.append(f"    {key}: clearance ≥ {1000 * v:.1f} mm (MuJoCo's distance to the nearest link)")
    for key, v in c["per_obstacle"].items():
        lines.append(f"    {key}: {v['events']} event(s), {v['steps']} steps, deepest "
                     f"{1000 * v['deepest_m']:.1f} mm, links {', '.join(v['links'])}, "
                     f"{v['first_s']:.2f}-{v['last_s']:.2f} s")
    if g:
        reached = f"reached (< {1000 * g['tolerance_m']:g} mm) at {g['reached_at_s']:.2f} s" \
            if g["reached_at_s"] is not None else "not reached"
        lines.append(f"  goal ({g['goal'][0]:g}, {g['goal'][1]:g}) since {g['goal_since_s']:.2f} s: "
                     f"error {g['initial_error_m']:.3f} → {g['final_error_m']:.4f} m, {reached}")
    else:
        lines.append("  goal: unknown (no /diagnostics from the node)")
    return "\n".join(lines)


def plot(rec, urdf_path, out):
    """Arm poses and tool path (left); joint velocity command vs measured, torque and tool
    error over time (right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from . import common as a8
    from . import plot as p

    with open(urdf_path) as f:
        arm = a8.Arm.from_urdf(f.read())
    fig = plt.figure(figsize=(14, 7))
    ax = fig.add_subplot(1, 2, 1)
    goals = [g for _, g in rec.goals]
    obstacles = [(x, y, r) for x, y, r, _ in rec.obstacles_seen.values()]
    if rec.t:
        p.draw_arm_view(ax, arm, [arm.fk(q) for q in rec.q], obstacles, goals,
                        title=f"MuJoCo arm: {rec.t[-1]:.1f} s, {len(rec.t)} joint states")
    t = np.array(rec.t)
    qd = np.array(rec.qd) if rec.qd else np.zeros((0, len(arm.joint_names)))
    tau = np.array(rec.effort) if rec.effort else qd
    axes = [fig.add_subplot(3, 2, k) for k in (2, 4, 6)]
    colors = plt.get_cmap("tab10")
    for j in range(qd.shape[1]):
        axes[0].plot(t, qd[:, j], color=colors(j), lw=1, label=arm.joint_names[j])
        if rec.cmd:
            axes[0].plot(rec.cmd_t, [c[j] for c in rec.cmd], color=colors(j), lw=0.8, ls="--")
        axes[1].plot(t, tau[:, j], color=colors(j), lw=1)
    axes[0].set_ylabel("q̇ [rad/s]\n(dashed: command)")
    axes[0].legend(fontsize=6, ncol=4, loc="upper right")
    axes[1].set_ylabel("τ [N·m]")
    if rec.goals and rec.tool:
        gx, gy = rec.goals[-1][1]
        axes[2].semilogy(t, [max(1e-5, math.hypot(x - gx, y - gy)) for x, y in rec.tool], "k-")
    axes[2].set_ylabel("tool error [m]")
    axes[2].set_xlabel("simulated time [s]")
    for a in axes:
        a.grid(True, alpha=0.3)
    os.makedirs(os.path.dirname(os.path.abspath(out)) or ".", exist_ok=True)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def camera_for(rec, reach):
    """A top-down free camera framing everything the arm and the obstacles covered."""
    import mujoco

    sim = rec.sim
    pts = [(0.0, 0.0)] + list(rec.tool) + [(x, y) for x, y, _, _ in rec.obstacles_seen.values()]
    pts += [g for _, g in rec.goals]
    lim = reach * 1.15
    pts = [(x, y) for x, y in pts if abs(x) <= lim and abs(y) <= lim]
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = [(min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2, 0.0]
    span = max(max(xs) - min(xs), max(ys) - min(ys), 1.0) + 1.0
    fovy = sim.model.vis.global_.fovy
    cam.distance = span / 2 / math.tan(math.radians(fovy) / 2)
    cam.elevation, cam.azimuth = -90.0, 90.0  # looking down, +x right, +y up
    return cam


def render(rec, png=None, gif=None, size=(720, 720), progress=None):
    """MuJoCo's own pictures of the run; returns (ok, why not). `progress(text)`, if
    given, hears how far the GIF's frames are (drawing a 40 s run takes about 20 s)."""
    try:
        import mujoco
        from PIL import Image
    except ImportError as e:
        return False, str(e)
    sim = rec.sim
    m, d = sim.model, sim.data
    try:
        m.vis.global_.offwidth, m.vis.global_.offheight = max(size[0], 640), max(size[1], 480)
        renderer = mujoco.Renderer(m, size[1], size[0])
    except Exception as e:  # noqa: BLE001 - no GL context: EGL/OSMesa missing
        return False, f"{type(e).__name__}: {e}"
    try:
        cam = camera_for(rec, sim.reach)
        if png:
            mujoco.mj_forward(m, d)
            renderer.update_scene(d, camera=cam)
            os.makedirs(os.path.dirname(os.path.abspath(png)) or ".", exist_ok=True)
            Image.fromarray(renderer.render()).save(png)
        if gif and rec.frames:
            alpha, size_now = m.geom_rgba[:, 3].copy(), m.geom_size.copy()
            qpos, mocap = d.qpos.copy(), d.mocap_pos.copy()
            images = []
            total = len(rec.frames)
            if progress:
                progress(f"drawing {total} frames of {gif} (about 0.05 s each)...")
            for k, (_, q, mp, a, gsz) in enumerate(rec.frames, 1):
                if progress and k % 100 == 0:
                    progress(f"  {k}/{total} frames")
                d.qpos[:], d.mocap_pos[:] = q, mp
                m.geom_rgba[:, 3], m.geom_size[:] = a, gsz
                mujoco.mj_forward(m, d)
                renderer.update_scene(d, camera=cam)
                images.append(Image.fromarray(renderer.render()).quantize(colors=64))
            d.qpos[:], d.mocap_pos[:] = qpos, mocap
            m.geom_rgba[:, 3], m.geom_size[:] = alpha, size_now
            mujoco.mj_forward(m, d)
            os.makedirs(os.path.dirname(os.path.abspath(gif)) or ".", exist_ok=True)
            step = rec.frames[1][0] - rec.frames[0][0] if len(rec.frames) > 1 else 0.1
            images[0].save(gif, save_all=True, append_images=images[1:], duration=int(1000 * step), loop=0)
        return True, ""
    finally:
        renderer.close()
