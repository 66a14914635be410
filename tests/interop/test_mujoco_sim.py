"""The MuJoCo arm without ROS: the contact judge, velocity tracking, torque and velocity
limits, the derived gains."""

import math

import numpy as np
import pytest
from conftest import REPO

mujoco_sim = pytest.importorskip("arm8r_tools.mujoco_sim")
Sim, SimConfig = mujoco_sim.Sim, mujoco_sim.SimConfig

URDF = REPO / "urdf" / "arm8r.urdf"
Q0 = np.radians([90, 90, -90, 90, -90, 90, -90, 0])  # link 2 runs from (0, 1) to (-1, 1)


def test_contact_judge_sees_an_obstacle_on_link2_and_nothing_else():
    sim = Sim.load(URDF, SimConfig(), Q0)
    sim.set_obstacle(("t", 1), -0.5, 1.05, 0.1, cylinder=True)  # overlaps link 2 by 75 mm
    sim.set_obstacle(("t", 2), 5.0, 5.0, 0.1, cylinder=False)  # far away
    sim.step(1)
    s = sim.judge.summary()
    assert s["events"] == 1 and list(s["per_obstacle"]) == ["t/1"], s
    rec = s["per_obstacle"]["t/1"]
    assert rec["links"] == ["link2"]
    # Disc radius 0.1 centred 0.05 from the box axis, box half-width 0.025.
    assert rec["deepest_m"] == pytest.approx(0.1 + 0.025 - 0.05, abs=2e-3)
    # A rigid obstacle pushes the arm away: the contact ends by itself.
    sim.step(500)
    assert sim.judge.summary()["events"] == 1
    assert sim.judge.summary()["per_obstacle"]["t/1"]["last_s"] < 0.4
    assert np.max(np.abs(sim.positions() - Q0)) > 0.01


def test_contact_spans_are_kept_per_event_in_sim_time_and_on_the_given_clock():
    sim = Sim.load(URDF, SimConfig(), Q0)
    ticks = iter(range(100, 100000))
    sim.judge.clock = lambda: float(next(ticks))  # one "second" per physics step in contact
    sim.set_obstacle(("t", 1), -0.5, 1.05, 0.1, cylinder=True)  # overlaps link 2
    sim.step(500)  # pushed away: one spell of contact
    first = sim.judge.summary()["per_obstacle"]["t/1"]
    sim.set_obstacle(("t", 1), 0.03, 0.3, 0.1, cylinder=True)  # now on link 1, by 95 mm
    sim.step(500)
    rec = sim.judge.summary()["per_obstacle"]["t/1"]
    assert rec["events"] == 2 and len(rec["spans_s"]) == len(rec["spans_wall"]) == 2, rec
    (a1, b1), (a2, b2) = rec["spans_s"]
    assert a1 == rec["first_s"] and b1 == first["last_s"] and b1 < 0.5 <= a2 <= b2 == rec["last_s"]
    # The clock is read once per physics step in contact: the wall spans cover them all.
    (w1, v1), (w2, v2) = rec["spans_wall"]
    assert w1 == 100.0 and (v1 - w1 + 1) + (v2 - w2 + 1) == rec["steps"] and w2 == v1 + 1


@pytest.mark.parametrize("cylinder", [True, False], ids=["cylinder", "sphere"])
@pytest.mark.parametrize("depth", [0.02, 0.1, 0.19])
def test_judge_sees_a_large_obstacle_overlapping_a_link_far_from_its_centre(cylinder, depth):
    # r 0.3 m above link 2 (y = 1), its centre 0.325 - depth from the axis: beyond the
    # obstacle template's 0.1 m, which the mid-phase once kept.
    sim = Sim.load(URDF, SimConfig(), Q0)
    r = 0.3
    sim.set_obstacle(("t", 1), -0.5, 1.0 + r + 0.025 - depth, r, cylinder=cylinder)
    sim.step(1)
    s = sim.judge.summary()
    assert s["min_clearance_m"]["t/1"] == pytest.approx(-depth, abs=2e-3)
    assert s["events"] == 1 and s["steps_in_contact"] == 1, s
    assert s["deepest_penetration_m"] == pytest.approx(depth, abs=5e-3)


def test_judge_measures_the_clearance_to_the_nearest_link():
    sim = Sim.load(URDF, SimConfig(), Q0)
    sim.set_obstacle(("t", 1), -0.5, 1.3, 0.1, cylinder=True)  # above link 2 (y = 1)
    sim.set_obstacle(("t", 2), 7.0, -7.0, 0.1, cylinder=False)  # beyond the measured range
    sim.step(1)
    c = sim.judge.summary()["min_clearance_m"]
    # Centre 0.3 from the box axis, box half-width 0.025, disc radius 0.1.
    assert c["t/1"] == pytest.approx(0.3 - 0.025 - 0.1, abs=1e-6)
    assert c["t/2"] == mujoco_sim.CLEARANCE_CAP
    assert sim.judge.summary()["events"] == 0


def test_removed_obstacle_no_longer_touches():
    sim = Sim.load(URDF, SimConfig(), Q0)
    sim.set_obstacle(("a", 1), -0.5, 1.0, 0.2, cylinder=False)
    assert sim.remove_obstacles(lambda k: k[0] == "a") == 1
    sim.step(10)
    assert sim.judge.summary()["events"] == 0 and sim.obstacles() == {}


def test_velocity_tracking_follows_a_first_order_lag_of_tau():
    tau = 0.02
    sim = Sim.load(URDF, SimConfig(tau=tau), np.zeros(8))  # stretched: kv = M88 / tau exactly
    target = np.zeros(8)
    target[7] = 0.5  # the last joint: its torque limit allows the step
    sim.command(target)
    sim.step(round(tau / sim.model.opt.timestep))
    v_tau = sim.velocities()[7] / 0.5
    # Time constant tau against M88; the other joints give a little (their loops are stiff,
    # not rigid), so the last joint sees less inertia and is somewhat faster, never slower.
    assert 1 - math.exp(-1) - 0.02 <= v_tau <= 1 - math.exp(-2.5), v_tau
    # The reaction on the inner joints (torque-limited against the URDF's heavy links)
    # leaves the last joint a few per cent short for a while.
    sim.step(round(7 * tau / sim.model.opt.timestep))
    assert sim.velocities()[7] == pytest.approx(0.5, rel=0.05)


def test_torque_never_exceeds_the_urdf_effort_and_commands_are_clamped():
    sim = Sim.load(URDF, SimConfig(kv=1e5), Q0)
    sim.command([5.0] * 8)  # beyond the 1.5 rad/s limit
    assert sim.peaks.clamped_commands == 1
    assert np.allclose(sim.data.ctrl[sim.act_ids], 1.5)
    sim.step(200)
    assert np.all(sim.peaks.effort <= sim.effort + 1e-9), sim.peaks.effort
    assert np.all(sim.peaks.saturated_steps > 0)
    assert np.all(np.abs(sim.velocities()) <= 1.5 + 1e-6)


def test_derived_gains_are_the_stretched_inertia_over_tau():
    sim = Sim.load(URDF, SimConfig(tau=0.05), Q0)
    m_stretched = sim.inertia_diagonal(np.zeros(8))
    assert np.allclose(sim.kv, m_stretched / 0.05)
    assert np.all(np.diff(m_stretched) < 0), "inner joints carry more of the arm"
    assert sim.reach == pytest.approx(sum(1.0 for _ in range(8)), rel=1e-9)


def test_bad_initial_positions_are_refused():
    with pytest.raises(ValueError, match="initial positions: 3 values for 8 joints"):
        Sim.load(URDF, SimConfig(), [0.0, 0.0, 0.0])


def test_a_command_ramp_at_the_declared_limits_reads_as_them_over_the_window():
    # The node's commands at 100 Hz ramping every joint at its declared acceleration limit
    # (config/joint_limits.yaml) up and back down, from the folded start pose: the arm
    # follows without saturating (the efforts are sized for it), and the 100 ms window
    # reads the ramp's slope, up to the coupling between the joints: when every joint
    # reverses at once, the reaction of the inner links' reversal on the light outer joints
    # is rejected by their velocity loops within tau (20 ms), which reads 1.22 × the limit
    # on joint 7 over the window.
    import yaml

    limits = yaml.safe_load((REPO / "config" / "joint_limits.yaml").read_text())["/**"]["ros__parameters"]
    sim = Sim.load(URDF, SimConfig(), Q0)
    a = np.array([limits["joint_limits"][j.name]["max_acceleration"] for j in sim.joints])
    period, ticks = 0.01, 60  # 0.6 s up, 0.6 s down
    for k in list(range(1, ticks + 1)) + list(range(ticks - 1, -1, -1)):
        sim.command(a * period * k)
        sim.step(round(period / sim.model.opt.timestep))
    sim.step(200)
    p = sim.peaks
    assert sim.config.accel_window == 0.1
    assert np.all(p.accel_window <= 1.25 * a), p.accel_window / a
    assert np.all(p.accel_window[:6] <= 1.05 * a[:6]), p.accel_window / a
    assert np.all(p.accel_window >= 0.95 * a), p.accel_window / a
    # Per physics step, each command step shows: the loop answers it with Δv/tau at first.
    assert np.all(p.accel > p.accel_window), (p.accel, p.accel_window)
    assert np.all(p.saturated_steps == 0), p.saturated_steps
    assert np.max(np.abs(sim.velocities())) < 0.05 * np.max(a)
    assert p.effort_accel_ratio <= 1.0
