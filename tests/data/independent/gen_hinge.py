#!/usr/bin/env python3
"""A hinged-bob rig made independently of springid: a bob hung on a hook at
the spring's end, swinging about it (MODEL.md "Hinged bob"), tracked by camera.

The equations are not springid's. Every body is a point of the Lagrangian's
kinetic energy, T = 1/2 m |C'|^2 + 1/2 (m_s/3) |H'|^2 + 1/2 I_h phi'^2 (the
spring's (m_s/6)(r'^2 + L^2 theta'^2) is a third of its mass at the hinge H),
so Lagrange's equations take the projected form

    sum_i m_i J_i^T (J_i q'' + a_i) + I_h e_phi e_phi^T q'' = -dV/dq + Q

with J_i = dP_i/dq the Jacobian of each point's position and a_i its
acceleration at q'' = 0; the 3x3 system is solved by numpy.linalg.solve at
every step, and solve_ivp (DOP853, rtol 1e-11) integrates it. The potential
V = 1/2 k r^2 + Ft r + m g C_y + (m_s/2) g H_y (y up), the losses c_r r' on r,
the hook's -c_h (phi' - theta') on phi and +c_h (phi' - theta') on theta, and
air drag -c_d |C'| C' on the bob's centre projected by J_C^T.

Run: python3 tests/data/independent/gen_hinge.py (numpy, scipy). It writes
tests/data/independent/hinged-rig; the same script gives the same bytes.
"""

import math

import numpy as np
from scipy.integrate import solve_ivp

from gen import CAMERA_DECIMALS, CAMERA_SD_M, HERE, PULL_EXTENSION_SD_M, PULL_FORCE_SD_N, pull_test

FOLDER = "hinged-rig"
MODEL = "design+spring-mass+radial-damping+air-drag+hinged-bob"
EFFECTS = ["spring-mass", "radial-damping", "air-drag", "hinged-bob"]
RIG = {"m": 0.5, "m_s": 0.04, "l": 0.30, "g": 9.81}
# A tin of 8 cm hung by its wire handle: the centre 4.5 cm below the hook,
# radius of gyration 3 cm about it; a little hook friction and air drag.
TRUTH = {"k": 30.0, "Ft": 1.0, "c_r": 0.003, "c_d": 0.0015,
         "c_h": 2e-4, "d_h": 0.045, "I_h": 4.5e-4}
BOB_SIZE_M = 0.08
MARKER_M = 0.05
RUNS = {
    "video-1": {"state0": (0.16, 0.35, 0.0, 0.0, 0.35, 0.0), "seed": 61, "role": "estimate"},
    "video-2": {"state0": (0.12, -0.30, 0.0, 0.0, -0.15, 0.0), "seed": 62, "role": "validate"},
}
DURATION_S = 25.0
RATE_HZ = 30.0
PULL_FORCES = [0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]
PULL_SEED = 63


def points(p, q, qd):
    """Hinge H and centre C: positions, Jacobians (2x3) and accelerations at q'' = 0."""
    r, th, ph = q
    rd, thd, phd = qd
    big_l = p["l"] + r
    e_r = np.array([math.sin(th), -math.cos(th)])
    e_t = np.array([math.cos(th), math.sin(th)])
    u = np.array([math.sin(ph), -math.cos(ph)])  # along the bob
    n = np.array([math.cos(ph), math.sin(ph)])  # du/dphi
    j_h = np.column_stack([e_r, big_l * e_t, np.zeros(2)])
    a_h = 2.0 * rd * thd * e_t - big_l * thd ** 2 * e_r
    j_c = j_h + np.column_stack([np.zeros(2), np.zeros(2), p["d_h"] * n])
    a_c = a_h - p["d_h"] * phd ** 2 * u
    return (big_l * e_r, j_h, a_h), (big_l * e_r + p["d_h"] * u, j_c, a_c)


FREE = np.eye(3)


def rhs_factory(p, s=FREE):
    """q'' of the hinged system (s = FREE), or of a constrained reduction q = s q_reduced
    (gen_hook.py's locked hook: S^T M S q'' = S^T (Q - b))."""
    m, ms, g = p["m"], p["m_s"], p["g"]
    n = s.shape[1]

    def rhs(_t, x):
        q, qd = s @ x[0:n], s @ x[n:2 * n]
        (_, j_h, a_h), (_, j_c, a_c) = points(p, q, qd)
        mass = m * j_c.T @ j_c + (ms / 3.0) * j_h.T @ j_h
        mass[2, 2] += p["I_h"]
        bias = m * j_c.T @ a_c + (ms / 3.0) * j_h.T @ a_h
        y_up = np.array([0.0, 1.0])
        force = -(m * g * j_c.T @ y_up + (ms / 2.0) * g * j_h.T @ y_up)
        force[0] -= p["k"] * q[0] + p["Ft"] + p["c_r"] * qd[0]
        slip = qd[2] - qd[1]
        force[1] += p["c_h"] * slip
        force[2] -= p["c_h"] * slip
        w = j_c @ qd
        force -= p["c_d"] * np.linalg.norm(w) * (j_c.T @ w)
        qdd = np.linalg.solve(s.T @ mass @ s, s.T @ (force - bias))
        return np.concatenate([x[n:2 * n], qdd])

    return rhs


def energy(p, x):
    """Kinetic plus potential energy (the no-loss test below)."""
    q, qd = x[0:3], x[3:6]
    (h, j_h, _), (c, j_c, _) = points(p, q, qd)
    vc, vh = j_c @ qd, j_h @ qd
    kinetic = 0.5 * p["m"] * vc @ vc + 0.5 * p["m_s"] / 3.0 * vh @ vh + 0.5 * p["I_h"] * qd[2] ** 2
    potential = 0.5 * p["k"] * q[0] ** 2 + p["Ft"] * q[0] + p["g"] * (p["m"] * c[1] + p["m_s"] / 2.0 * h[1])
    return kinetic + potential


def simulate(p, state0, t):
    # State order (r, theta, phi, r', theta', phi') here; springid's is
    # (r, theta, r', theta', phi, phi').
    r, th, rd, thd, ph, phd = state0
    sol = solve_ivp(rhs_factory(p), (0.0, t[-1]), [r, th, ph, rd, thd, phd],
                    method="DOP853", t_eval=t, rtol=1e-11, atol=1e-13)
    assert sol.success, sol.message
    return sol.y


def check_energy():
    """Without losses the energy is conserved to the integrator's tolerance."""
    p = dict(RIG, **TRUTH)
    p.update(c_r=0.0, c_d=0.0, c_h=0.0)
    t = np.linspace(0.0, 10.0, 101)
    y = simulate(p, RUNS["video-2"]["state0"], t)
    e = [energy(p, y[:, i]) for i in range(t.size)]
    drift = max(abs(v - e[0]) for v in e)
    assert drift < 1e-8, drift


def modes(p):
    """Linearised swing and bob modes about the hanging equilibrium [rad/s]."""
    rs = ((p["m"] + p["m_s"] / 2.0) * p["g"] - p["Ft"]) / p["k"]
    big_l = p["l"] + rs
    big_m = p["m"] + p["m_s"] / 3.0
    mass = np.array([[big_m * big_l ** 2, p["m"] * p["d_h"] * big_l],
                     [p["m"] * p["d_h"] * big_l, p["m"] * p["d_h"] ** 2 + p["I_h"]]])
    stiff = np.diag([(p["m"] + p["m_s"] / 2.0) * p["g"] * big_l, p["m"] * p["g"] * p["d_h"]])
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(mass, stiff)).real)
    return rs, math.sqrt(w2[0]), math.sqrt(w2[1]), math.sqrt(p["k"] / big_m)


def main():
    check_energy()
    root = HERE / FOLDER
    (root / "runs").mkdir(parents=True, exist_ok=True)
    p = dict(RIG, **TRUTH)
    (root / "rig.toml").write_text("\n".join([
        f'name = "{FOLDER}"',
        'description = "a camera-tracked 0.5 kg tin of 8 cm hung by its handle on a hook at the end of a 30 N/m spring, '
        'swinging about the hook: hinged bob, air drag, radial damping, spring mass (made by '
        'tests/data/independent/gen_hinge.py: SciPy solve_ivp of the MODEL.md Lagrangian, numpy mass-matrix solves)"',
        "", "[rig]",
        f"mass_kg = {RIG['m']}", f"spring_mass_kg = {RIG['m_s']}",
        f"unstretched_length_m = {RIG['l']}", f"gravity_m_s2 = {RIG['g']}",
        "", "[camera]", f"marker_m = {MARKER_M}", "pivot_x_m = 0.0", "pivot_y_m = 0.0",
        "", "[bob]", f"size_m = {BOB_SIZE_M}", 'mount = "hook"',
    ]) + "\n")
    rs, w_swing, w_bob, w_r = modes(p)
    truth = [
        "# The values gen_hinge.py simulated with; springid never reads this file.",
        f'model = "{MODEL}"',
        f"effects = [{', '.join(chr(34) + e + chr(34) for e in EFFECTS)}]",
        f"noise_camera_m = {CAMERA_SD_M}", f"marker_m = {MARKER_M}",
        "", "[parameters]",
    ] + [f"{k} = {v}" for k, v in TRUTH.items()]
    truth += ["", "[rig]"] + [f"{k} = {v}" for k, v in RIG.items()]
    truth += ["", "[derived]", f"static_stretch_m = {rs}", f"omega_r_rad_s = {w_r}",
              f"omega_swing_rad_s = {w_swing}", f"omega_bob_rad_s = {w_bob}"]
    t = np.arange(int(round(DURATION_S * RATE_HZ)) + 1) / RATE_HZ
    for name, run in RUNS.items():
        s0 = run["state0"]
        r, th, ph, _, _, _ = simulate(p, s0, t)
        rng = np.random.default_rng(run["seed"])
        big_l = RIG["l"] + r
        x = big_l * np.sin(th) + MARKER_M * np.sin(ph) + rng.normal(0.0, CAMERA_SD_M, t.size)
        y = -big_l * np.cos(th) - MARKER_M * np.cos(ph) + rng.normal(0.0, CAMERA_SD_M, t.size)
        with open(root / "runs" / f"{name}.csv", "w") as f:
            f.write(f"# {FOLDER}/{name}: released at rest from r = {s0[0]} m, theta = {s0[1]} rad, "
                    f"phi = {s0[4]} rad; marker on the bob {MARKER_M} m from the hook, tracked at "
                    f"{RATE_HZ} frames/s with Gaussian noise {CAMERA_SD_M} m per axis, NumPy seed {run['seed']}\n")
            f.write("time_s,x_m,y_m\n")
            for row in zip(t, x, y):
                f.write("%.6f,%.*f,%.*f\n" % (row[0], CAMERA_DECIMALS, row[1], CAMERA_DECIMALS, row[2]))
        (root / "runs" / f"{name}.toml").write_text("\n".join([
            'kind = "free"', f'role = "{run["role"]}"',
            f'description = "released at rest from r = {s0[0]} m, theta = {s0[1]} rad, phi = {s0[4]} rad; '
            f'{DURATION_S} s at {RATE_HZ} frames/s"',
            "", "[initial]", "r_dot = 0.0", "theta_dot = 0.0", "phi_dot = 0.0",
        ]) + "\n")
        truth += ["", f"[runs.{name}]", f'role = "{run["role"]}"',
                  f"r0_m = {s0[0]}", f"theta0_rad = {s0[1]}", f"phi0_rad = {s0[4]}",
                  f"duration_s = {DURATION_S}", f"rate_hz = {RATE_HZ}", f"seed = {run['seed']}"]
    pull_test(root, TRUTH["k"], TRUTH["Ft"], PULL_FORCES, PULL_SEED)
    truth += ["", "[pull_test]", f"force_noise_sd_N = {PULL_FORCE_SD_N}",
              f"extension_noise_sd_m = {PULL_EXTENSION_SD_M}", f"seed = {PULL_SEED}"]
    (root / "TRUTH.toml").write_text("\n".join(truth) + "\n")


if __name__ == "__main__":
    main()
