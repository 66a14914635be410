"""The arm of ``urdf/arm8r.urdf`` in MuJoCo, as a velocity-controlled robot, without ROS.

``Sim.load(urdf)`` compiles the URDF as MuJoCo reads it (8 hinges about z, one box per
link, the URDF's masses and inertias, joint ranges as hard stops, ``effort`` as the joint
force limit) and adds:

- one velocity actuator per joint: torque = kv (q̇_cmd − q̇), clamped to ± the URDF's
  ``effort``; the command clamped to ± its ``velocity`` limit (a drive saturates);
- a pool of mocap bodies, each with a sphere and a cylinder geom, for the obstacles
  (``set_obstacle`` / ``remove_obstacles``); unused ones are parked far below the arm;
- a tool site at the URDF's tool frame, a light, a floor and a goal marker for pictures.

Arm geoms collide with obstacle geoms only (no self-collision: the node's planar model
has none either). ``ContactJudge`` watches MuJoCo's own contact list after every step.
See docs/mujoco.md for the choices (gains, time step, damping) and why.
"""

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import mujoco
import numpy as np

PARK_Z = -100.0  # m: where unused obstacle bodies wait (far from everything)
POINT_RADIUS = 0.001  # m: a point obstacle (radius 0) as MuJoCo sees it
CYL_HALF_HEIGHT = 0.25  # m: obstacle cylinders stand well above and below the links
CLEARANCE_CAP = 1.0  # m: arm–obstacle distances are measured up to this
ARM = 1  # arm geoms: contype ARM, conaffinity 0; live obstacles: contype 0, conaffinity ARM


@dataclass
class SimConfig:
    timestep: float = 0.001  # s: physics step (a 1 kHz servo loop)
    tau: float = 0.02  # s: velocity loop time constant at the joint's largest inertia
    kv: float | None = None  # N·m·s/rad for every joint; None: from tau (see gains())
    damping: float | None = None  # N·m·s/rad joint friction; None: the URDF's <dynamics>
    armature: float = 0.0  # kg·m² reflected rotor inertia added to every joint
    max_obstacles: int = 16
    spheres_as_discs: bool = False  # mirror SPHERE markers as cylinders (the node's model)
    accel_window: float = 0.1  # s: acceleration also measured as the mean over this window


@dataclass
class UrdfJoint:
    name: str
    lower: float
    upper: float
    velocity: float
    effort: float
    damping: float = 0.0
    friction: float = 0.0


def urdf_joints(path):
    """The movable joints of a URDF with their limits and dynamics, in file order."""
    out = []
    for j in ET.parse(path).getroot().findall("joint"):
        if j.get("type") not in ("revolute", "continuous", "prismatic"):
            continue
        lim, dyn = j.find("limit"), j.find("dynamics")

        def num(el, key, default):
            return float(el.get(key, default)) if el is not None else default

        out.append(UrdfJoint(j.get("name"), num(lim, "lower", -math.pi), num(lim, "upper", math.pi),
                             num(lim, "velocity", 0.0), num(lim, "effort", 0.0),
                             num(dyn, "damping", 0.0), num(dyn, "friction", 0.0)))
    return out


def tool_offset(path):
    """(link, xyz) of the URDF's tool frame: the last fixed joint's child, on its parent."""
    fixed = [j for j in ET.parse(path).getroot().findall("joint") if j.get("type") == "fixed"]
    if not fixed:
        return None
    j = fixed[-1]
    o = j.find("origin")
    xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
    return j.find("parent").get("link"), xyz


class ContactJudge:
    """MuJoCo's contacts between arm links and obstacle geoms, per obstacle key.

    A contact counts when MuJoCo reports it with distance < 0 (penetration). An *event*
    is the start of a spell of contact of one obstacle; steps count physics steps in
    contact; depth is the deepest penetration seen [m]. Clearance is MuJoCo's own distance
    (mj_geomDistance) between the obstacle's geom and the nearest arm geom, smallest over
    the run, up to CLEARANCE_CAP (farther counts as that). Each event's span is kept (the
    first MAX_SPANS per obstacle) in simulated time, and on the wall clock when `clock`
    (e.g. time.time) is set, so a peer's stamped messages can be set against it."""

    MAX_SPANS = 200

    def __init__(self, sim):
        self.sim = sim
        self.per = {}  # key -> dict
        self.steps_in_contact = 0
        self.events = 0
        self.deepest = 0.0
        self._touching = set()
        self.min_clearance = {}  # key -> m
        self.arm_geoms = sorted(sim.arm_geom_link)
        self.clock = None  # () -> s on the wall clock, or None

    def observe_clearance(self):
        m, d, sim = self.sim.model, self.sim.data, self.sim
        for k, key in enumerate(sim.slot_key):
            if key is None:
                continue
            _, gs, gc = sim.slots[k]
            g = gc if m.geom_conaffinity[gc] else gs
            c = min(mujoco.mj_geomDistance(m, d, a, g, CLEARANCE_CAP, None) for a in self.arm_geoms)
            if c < self.min_clearance.get(key, math.inf):
                self.min_clearance[key] = c

    def observe(self, t):
        m, d, sim = self.sim.model, self.sim.data, self.sim
        self.observe_clearance()
        now = {}
        for i in range(d.ncon):
            c = d.contact[i]
            if c.dist >= 0.0:
                continue
            g1, g2 = int(c.geom1), int(c.geom2)
            if g1 in sim.geom_slot:
                g1, g2 = g2, g1
            slot = sim.geom_slot.get(g2)
            link = sim.arm_geom_link.get(g1)
            if slot is None or link is None:
                continue
            key = sim.slot_key[slot]
            if key is None:
                continue
            depth, links = now.get(key, (0.0, set()))
            links.add(link)
            now[key] = (max(depth, -c.dist), links)
        if now:
            self.steps_in_contact += 1
        wall = self.clock() if (now and self.clock is not None) else None
        for key, (depth, links) in now.items():
            rec = self.per.setdefault(key, {"events": 0, "steps": 0, "deepest_m": 0.0,
                                            "first_s": t, "last_s": t, "links": set(),
                                            "spans_s": [], "spans_wall": []})
            if key not in self._touching:
                rec["events"] += 1
                self.events += 1
                if len(rec["spans_s"]) < self.MAX_SPANS:
                    rec["spans_s"].append([t, t])
                    if wall is not None:
                        rec["spans_wall"].append([wall, wall])
            if rec["events"] <= self.MAX_SPANS:
                rec["spans_s"][-1][1] = t
                if wall is not None:
                    rec["spans_wall"][-1][1] = wall
            rec["steps"] += 1
            rec["deepest_m"] = max(rec["deepest_m"], depth)
            rec["last_s"] = t
            rec["links"] |= links
            self.deepest = max(self.deepest, depth)
        self._touching = set(now)

    def summary(self):
        return {
            "min_clearance_m": {f"{k[0]}/{k[1]}": v for k, v in sorted(self.min_clearance.items())},
            "events": self.events,
            "steps_in_contact": self.steps_in_contact,
            "time_in_contact_s": self.steps_in_contact * self.sim.model.opt.timestep,
            "deepest_penetration_m": self.deepest,
            "per_obstacle": {
                f"{k[0]}/{k[1]}": dict(v, links=sorted(v["links"])) for k, v in sorted(self.per.items())
            },
        }


@dataclass
class Peaks:
    """Per-joint extremes over every physics step."""

    accel: np.ndarray = field(default=None)  # rad/s², from consecutive qvel
    effort: np.ndarray = field(default=None)  # N·m, actuator torque
    saturated_steps: np.ndarray = field(default=None)  # steps at the effort limit
    clamped_commands: int = 0  # commands beyond a velocity limit (clamped)
    # rad/s²: (q̇(t) − q̇(t − W)) / W, W = SimConfig.accel_window: what a user sees
    # differencing joint_states at about the command rate, without the velocity loop's
    # response to each command step inside one command period.
    accel_window: np.ndarray = field(default=None)
    # rad/s²: the largest acceleration the URDF's efforts permit at the pose and velocity of
    # each step, per joint (see Sim.effort_accel_bound), over the run.
    effort_accel_bound: np.ndarray = field(default=None)
    # max over steps and joints of |q̈| / that step's bound: ≤ 1 for a torque-limited arm.
    effort_accel_ratio: float = 0.0


class Sim:
    def __init__(self, model, data, joints, config):
        self.model, self.data, self.joints, self.config = model, data, joints, config
        n = len(joints)
        self.qpos_adr = np.array([model.jnt_qposadr[model.joint(j.name).id] for j in joints])
        self.dof_adr = np.array([model.jnt_dofadr[model.joint(j.name).id] for j in joints])
        self.act_ids = np.array([model.actuator(f"vel_{j.name}").id for j in joints])
        self.vmax = np.array([j.velocity if j.velocity > 0 else np.inf for j in joints])
        self.effort = np.array([j.effort if j.effort > 0 else np.inf for j in joints])
        self.tool_site = model.site("tool").id
        self.goal_mocap = model.body_mocapid[model.body("goal_marker").id]
        self.slots = []  # per slot: (mocap id, sphere geom, cylinder geom)
        for k in range(config.max_obstacles):
            b = model.body(f"obstacle{k}")
            self.slots.append((model.body_mocapid[b.id], model.geom(f"obstacle{k}_sphere").id,
                               model.geom(f"obstacle{k}_cylinder").id))
        self.geom_slot = {g: k for k, (_, gs, gc) in enumerate(self.slots) for g in (gs, gc)}
        self.slot_key = [None] * config.max_obstacles
        self.slot_shape = [None] * config.max_obstacles  # (x, y, radius, kind)
        self.arm_geom_link = {g: model.body(int(model.geom_bodyid[g])).name
                              for g in range(model.ngeom) if model.geom_contype[g] & ARM}
        self.judge = ContactJudge(self)
        self.peaks = Peaks(np.zeros(n), np.zeros(n), np.zeros(n, dtype=int),
                           accel_window=np.zeros(n), effort_accel_bound=np.zeros(n))
        self.steps = 0
        w = max(1, round(config.accel_window / model.opt.timestep))
        self._qvel_ring = np.zeros((w, n))  # q̇ of the last w steps, oldest at _ring_at
        self._ring_at = 0
        self._M = np.zeros((model.nv, model.nv))
        d0 = mujoco.MjData(model)  # stretched out: the tool's distance is the reach
        mujoco.mj_forward(model, d0)
        self.reach = float(np.linalg.norm(d0.site_xpos[self.tool_site][:2]))
        for k in range(config.max_obstacles):
            self._park(k)

    # -- building -------------------------------------------------------------------
    @classmethod
    def load(cls, urdf_path, config=None, initial_positions=None):
        config = config or SimConfig()
        joints = urdf_joints(urdf_path)
        spec = mujoco.MjSpec.from_file(str(urdf_path))
        spec.option.timestep = config.timestep
        # The URDF reader discards geoms that collide with nothing; ours (floor, markers, parked
        # obstacles) start that way.
        spec.compiler.discardvisual = False
        # implicitfast treats the velocity actuators' damping implicitly: stable for any kv.
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        tool = tool_offset(urdf_path)
        bodies = {b.name: b for b in spec.bodies}
        if tool and tool[0] in bodies:
            bodies[tool[0]].add_site(name="tool", pos=tool[1])
        else:  # no tool frame: the last link's origin
            bodies[f"link{len(joints)}"].add_site(name="tool", pos=[0, 0, 0])
        for g in spec.geoms:  # the URDF's collision boxes
            g.contype, g.conaffinity = ARM, 0
        for sj in spec.joints:
            uj = next(j for j in joints if j.name == sj.name)
            if config.damping is not None:
                sj.damping = config.damping
            sj.armature = config.armature
            a = spec.add_actuator(name=f"vel_{sj.name}", target=sj.name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            a.set_to_velocity(kv=1.0)  # the real gain is set after compiling (gains())
            if uj.effort > 0:
                a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
                a.forcerange = [-uj.effort, uj.effort]
            if uj.velocity > 0:
                a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
                a.ctrlrange = [-uj.velocity, uj.velocity]
        reach = 8.0
        world = spec.worldbody
        world.add_light(pos=[0, 0, 30], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                        diffuse=[0.8, 0.8, 0.8], castshadow=0)
        world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3 * reach, 3 * reach, 0.1],
                       pos=[0, 0, -0.3], rgba=[0.93, 0.93, 0.9, 1], contype=0, conaffinity=0)
        gm = world.add_body(name="goal_marker", mocap=True, pos=[0, 0, PARK_Z])
        gm.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.08, 0, 0], rgba=[0.1, 0.8, 0.2, 1],
                    contype=0, conaffinity=0)
        for k in range(config.max_obstacles):
            b = world.add_body(name=f"obstacle{k}", mocap=True, pos=[0, 0, PARK_Z])
            # Compiled colliding, so that the body's broadphase masks (body_conaffinity)
            # admit them; set_obstacle() switches the unused shape of the pair off.
            common = dict(contype=0, conaffinity=ARM, rgba=[0.2, 0.3, 0.9, 0.6])
            b.add_geom(name=f"obstacle{k}_sphere", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.1, 0, 0], **common)
            b.add_geom(name=f"obstacle{k}_cylinder", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                       size=[0.1, CYL_HALF_HEIGHT, 0], **common)
        model = spec.compile()
        data = mujoco.MjData(model)
        sim = cls(model, data, joints, config)
        if initial_positions is not None:
            if len(initial_positions) != len(joints):
                raise ValueError(f"initial positions: {len(initial_positions)} values for {len(joints)} joints")
            data.qpos[sim.qpos_adr] = initial_positions
        sim.set_gains(sim.gains())
        mujoco.mj_forward(model, data)
        return sim

    def inertia_diagonal(self, q=None):
        """M_jj at q (default: the current pose), including armature [kg·m²]."""
        d = mujoco.MjData(self.model)
        d.qpos[:] = self.data.qpos if q is None else 0.0
        if q is not None:
            d.qpos[self.qpos_adr] = q
        mujoco.mj_forward(self.model, d)
        M = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, d, M)
        return np.diag(M)[self.dof_adr]

    def gains(self):
        """kv per joint: the configured one, or M_jj(stretched) / tau, so that at its largest
        inertia (the arm stretched out) each joint follows a velocity step with time
        constant tau until its torque limit saturates; smaller inertias follow faster."""
        if self.config.kv is not None:
            return np.full(len(self.joints), float(self.config.kv))
        return self.inertia_diagonal(np.zeros(len(self.joints))) / self.config.tau

    def set_gains(self, kv):
        m = self.model
        for a, k in zip(self.act_ids, kv):
            # A velocity actuator is gain kv on ctrl and bias −kv on the joint velocity.
            m.actuator_gainprm[a, 0] = k
            m.actuator_biasprm[a, 2] = -k
        self.kv = np.array(kv, dtype=float)

    # -- running --------------------------------------------------------------------
    @property
    def time(self):
        return self.data.time

    def command(self, velocities):
        """Sets the velocity targets (URDF joint order); clamps beyond the velocity limits."""
        v = np.asarray(velocities, dtype=float)
        clamped = np.clip(v, -self.vmax, self.vmax)
        if np.any(clamped != v):
            self.peaks.clamped_commands += 1
        self.data.ctrl[self.act_ids] = clamped

    def effort_accel_bound(self):
        """Per joint, the largest |q̈_j| any torques within the URDF's efforts can give at the
        state of the step just taken (mj_step leaves M and the bias forces of the state it
        integrated from): Σ_k |M⁻¹_jk|·effort_k + |M⁻¹(passive − bias)|_j. With no contact
        and no joint at a stop, every step's |q̈| is within it (implicit integration of the
        actuators' damping only lowers it)."""
        m, d = self.model, self.data
        mujoco.mj_fullM(m, d, self._M)
        minv = np.linalg.inv(self._M)[np.ix_(self.dof_adr, self.dof_adr)]
        free = np.linalg.solve(self._M, d.qfrc_passive - d.qfrc_bias)[self.dof_adr]
        eff = np.where(np.isfinite(self.effort), self.effort, 0.0)
        return np.abs(minv) @ eff + np.abs(free)

    def step(self, n=1):
        d, p = self.data, self.peaks
        dt = self.model.opt.timestep
        ring = self._qvel_ring
        for _ in range(n):
            before = d.qvel[self.dof_adr].copy()
            mujoco.mj_step(self.model, d)
            self.steps += 1
            qvel = d.qvel[self.dof_adr]
            acc = np.abs(qvel - before) / dt
            np.maximum(p.accel, acc, out=p.accel)
            bound = self.effort_accel_bound()
            np.maximum(p.effort_accel_bound, bound, out=p.effort_accel_bound)
            p.effort_accel_ratio = max(p.effort_accel_ratio, float(np.max(acc / np.maximum(bound, 1e-12))))
            if self.steps >= len(ring):  # the ring is full: its oldest entry is W ago
                np.maximum(p.accel_window, np.abs(qvel - ring[self._ring_at]) / (len(ring) * dt),
                           out=p.accel_window)
            ring[self._ring_at] = qvel
            self._ring_at = (self._ring_at + 1) % len(ring)
            f = np.abs(d.actuator_force[self.act_ids])
            np.maximum(p.effort, f, out=p.effort)
            p.saturated_steps += f >= 0.999 * self.effort
            self.judge.observe(d.time)

    def positions(self):
        return self.data.qpos[self.qpos_adr].copy()

    def velocities(self):
        return self.data.qvel[self.dof_adr].copy()

    def efforts(self):
        return self.data.actuator_force[self.act_ids].copy()

    def tool_xy(self):
        p = self.data.site_xpos[self.tool_site]
        return float(p[0]), float(p[1])

    # -- obstacles ------------------------------------------------------------------
    def set_obstacle(self, key, x, y, radius, cylinder):
        """Adds or moves obstacle `key` ((ns, id)). Returns False when the pool is full."""
        if key in self.slot_key:
            k = self.slot_key.index(key)
        elif None in self.slot_key:
            k = self.slot_key.index(None)
            self.slot_key[k] = key
        else:
            return False
        m = self.model
        mocap, gs, gc = self.slots[k]
        r = max(float(radius), POINT_RADIUS)
        as_cyl = cylinder or self.config.spheres_as_discs
        on, off = (gc, gs) if as_cyl else (gs, gc)
        m.geom_size[gs] = [r, 0, 0]
        m.geom_size[gc] = [r, CYL_HALF_HEIGHT, 0]
        # The broadphase reads the bounding sphere and box, not the size: keep them in step.
        m.geom_rbound[gs] = r
        m.geom_rbound[gc] = math.hypot(r, CYL_HALF_HEIGHT)
        m.geom_aabb[gs] = [0, 0, 0, r, r, r]
        m.geom_aabb[gc] = [0, 0, 0, r, r, CYL_HALF_HEIGHT]
        # So does the mid-phase, from the body's bounding-volume tree (it has two geoms),
        # compiled for the template's 0.1 m: left so, a link inside a larger disc was
        # seen in contact only within 0.1 m of its centre. Every node gets the box of both.
        b = m.geom_bodyid[gs]
        a = m.body_bvhadr[b]
        m.bvh_aabb[a:a + m.body_bvhnum[b]] = [0, 0, 0, r, r, max(r, CYL_HALF_HEIGHT)]
        m.geom_conaffinity[on], m.geom_conaffinity[off] = ARM, 0
        m.geom_rgba[on, 3], m.geom_rgba[off, 3] = 0.6, 0.0
        self.data.mocap_pos[mocap] = [x, y, 0.0]
        self.slot_shape[k] = (float(x), float(y), float(radius), "cylinder" if cylinder else "sphere")
        return True

    def remove_obstacles(self, pred):
        """Removes every obstacle whose key satisfies pred(key); returns how many."""
        n = 0
        for k, key in enumerate(self.slot_key):
            if key is not None and pred(key):
                self._park(k)
                n += 1
        return n

    def _park(self, k):
        mocap, gs, gc = self.slots[k]
        self.slot_key[k] = self.slot_shape[k] = None
        # Far below the arm nothing touches it; invisible in pictures.
        self.data.mocap_pos[mocap] = [0.0, 0.0, PARK_Z]
        self.model.geom_rgba[gs, 3] = self.model.geom_rgba[gc, 3] = 0.0

    def obstacles(self):
        """{key: (x, y, radius, kind)} of the obstacles present."""
        return {key: self.slot_shape[k] for k, key in enumerate(self.slot_key) if key is not None}

    def set_goal_marker(self, xy):
        self.data.mocap_pos[self.goal_mocap] = [xy[0], xy[1], 0.0] if xy else [0, 0, PARK_Z]
