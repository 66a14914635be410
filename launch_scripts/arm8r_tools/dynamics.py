"""What torque each joint of a planar chain needs for a given joint acceleration at full
reach (the arm stretched out: every joint's largest inertia), for sizing a URDF's masses,
inertias and ``effort`` limits (docs/mujoco.md).

    python -m arm8r_tools.dynamics                      # today's URDF and a lightweight proposal
    python -m arm8r_tools.dynamics --accel 5 --density 0.3 --modules 1.2 1 .8 .6 .5 .4 .3 --tool 0.2

Model: link i a uniform bar of mass density·L_i (its URDF box, width w); a joint module
(motor + gear) of mass m_k as a point at joint k, carried by the link before it (joint 1's
sits on the base and moves nothing); a tool mass at the tip. Gravity is along the joint
axes and does no work. Two figures per joint j:

- M_jj: the inertia about joint j with the joints beyond it locked; τ = a·M_jj accelerates
  joint j alone at a;
- Σ_k |M_jk|: the worst case with every joint accelerating at a at once (τ = M q̈).
"""

import argparse
import math

import numpy as np


def mass_matrix_stretched(lengths, link_masses, module_masses, tool_mass, width=0.05):
    """The joint-space inertia matrix of the planar chain at q = 0 (stretched out)."""
    n = len(lengths)
    joints = np.concatenate([[0.0], np.cumsum(lengths)])  # x of joint 1..n and the tip
    M = np.zeros((n, n))
    # Each body: (mass, x of its centre, its own inertia about z). A point at x moves at
    # ẋ_y = Σ_{j: joint_j < x} (x − joint_j) q̇_j when stretched along x.
    bodies = [(m, joints[i] + lengths[i] / 2, m * (lengths[i] ** 2 + width ** 2) / 12)
              for i, m in enumerate(link_masses)]
    bodies += [(m, joints[k + 1], 0.0) for k, m in enumerate(module_masses)]  # modules at joints 2..n
    bodies.append((tool_mass, joints[n], 0.0))
    for m, x, icm in bodies:
        arms = np.array([x - joints[j] if joints[j] < x else 0.0 for j in range(n)])
        moves = arms > 0
        M += m * np.outer(arms, arms)
        M += icm * np.outer(moves, moves)  # a body turns with every joint inboard of it
    return M


def table(lengths, link_masses, module_masses, tool_mass, accel, efforts=None):
    M = mass_matrix_stretched(lengths, link_masses, module_masses, tool_mass)
    rows = []
    for j in range(len(lengths)):
        row = {"joint": j + 1, "inertia_kgm2": M[j, j], "row_sum_kgm2": float(np.abs(M[j]).sum()),
               "torque_alone_nm": accel * M[j, j], "torque_all_nm": accel * float(np.abs(M[j]).sum())}
        if efforts is not None:
            row["effort_nm"] = efforts[j]
            row["accel_alone_rad_s2"] = efforts[j] / M[j, j]
        rows.append(row)
    return rows


def print_table(title, rows, mass):
    print(f"\n{title} (total moving mass {mass:.2f} kg)")
    have_effort = "effort_nm" in rows[0]
    head = "joint  M_jj kg·m²  Σ|M_jk|  τ alone N·m  τ all N·m" + ("  effort N·m  a at effort" if have_effort else "")
    print(head)
    for r in rows:
        line = (f"{r['joint']:5d}  {r['inertia_kgm2']:10.3f}  {r['row_sum_kgm2']:7.2f}  "
                f"{r['torque_alone_nm']:11.1f}  {r['torque_all_nm']:9.1f}")
        if have_effort:
            line += f"  {r['effort_nm']:10.1f}  {r['accel_alone_rad_s2']:8.3f} rad/s²"
        print(line)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--accel", type=float, default=10.0, help="joint acceleration [rad/s²] (default 10)")
    ap.add_argument("--lengths", type=float, nargs="+", default=[1.0] * 8, help="link lengths [m]")
    ap.add_argument("--density", type=float, default=0.4, help="proposal: link mass per metre [kg/m]")
    ap.add_argument("--modules", type=float, nargs="+", default=[1.2, 1.0, 0.8, 0.6, 0.5, 0.4, 0.3],
                    help="proposal: joint module masses at joints 2..n [kg]")
    ap.add_argument("--tool", type=float, default=0.2, help="proposal: tool mass at the tip [kg]")
    a = ap.parse_args(argv)
    n = len(a.lengths)
    if len(a.modules) != n - 1:
        raise SystemExit(f"--modules: {len(a.modules)} masses for joints 2..{n} (want {n - 1})")
    today = [1.0 * L for L in a.lengths]
    print_table(f"today's URDF: 1 kg/m links, no modules, effort 10 N·m; torque for {a.accel:g} rad/s²",
                table(a.lengths, today, [0.0] * (n - 1), 0.0, a.accel, [10.0] * n), sum(today))
    links = [a.density * L for L in a.lengths]
    rows = table(a.lengths, links, a.modules, a.tool, a.accel)
    print_table(f"proposal: {a.density:g} kg/m links, modules {a.modules} kg, tool {a.tool:g} kg; "
                f"torque for {a.accel:g} rad/s²", rows, sum(links) + sum(a.modules) + a.tool)
    print("\nURDF <inertial> per link of the proposal (centre at L/2; module at the link's far end "
          "folded in):")
    for i, L in enumerate(a.lengths):
        m_link = links[i]
        m_mod = a.modules[i] if i < n - 1 else a.tool
        m = m_link + m_mod
        cx = (m_link * L / 2 + m_mod * L) / m
        izz = m_link * (L ** 2 + 0.05 ** 2) / 12 + m_link * (L / 2 - cx) ** 2 + m_mod * (L - cx) ** 2
        print(f"  link{i + 1}: mass {m:.3f} kg, com x {cx:.4f} m, izz {izz:.5f} kg·m², "
              f"effort ≥ {math.ceil(rows[i]['torque_alone_nm']):d} N·m (joint alone), "
              f"{math.ceil(rows[i]['torque_all_nm']):d} N·m (all joints at once)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
