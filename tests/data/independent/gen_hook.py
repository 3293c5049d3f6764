#!/usr/bin/env python3
"""One hook rig three ways, made independently of springid (issue 27's bars):
a bottle hung by an eye-bolt on a hook at the end of a spring.

- `hook-camera`: the bottle swings about the hook (MODEL.md "Hinged bob"),
  tracked by camera at 30 frames/s with the marker at the bottle's base;
- `hook-sensors`: the same rig and releases read by the spring's own sensors
  at 100 Hz (an ultrasonic stretch and a potentiometer angle: r and theta of
  the spring, not of the bottle);
- `hook-locked`: the same rig with the hook locked (the bottle wired to the
  spring's end), so it is an extended bob (d_cm = d_h, I_cm = I_h), tracked
  by camera. Its rig.toml still says the bob hangs on a hook: the climb must
  find from the data that it does not swing there.

The equations are gen_hinge.py's (every body a point of the kinetic energy,
Lagrange's equations in the projected form, numpy solves, solve_ivp DOP853 at
rtol 1e-11). The locked rig is the same system under the constraint
phi = theta: with q = S q_locked, S = [[1, 0], [0, 1], [0, 1]], the mass
matrix and the generalised forces are projected by S (S^T M S q'' =
S^T (Q - b)), the textbook reduction of a holonomic constraint; the hook's
friction does no work there (phi' - theta' = 0).

Run: python3 tests/data/independent/gen_hook.py (numpy, scipy). It writes the
three folders beside it; the same script gives the same bytes.
"""

import numpy as np
from scipy.integrate import solve_ivp

from gen import (CAMERA_DECIMALS, CAMERA_SD_M, HERE, PULL_EXTENSION_SD_M, PULL_FORCE_SD_N,
                 SIGMA_R_M, SIGMA_THETA_RAD, pull_test)
from gen_hinge import FREE, energy, rhs_factory

# A 0.35 kg bottle, 7 cm across and 14 cm tall, its centre 7 cm below the
# hook's eye; I_h = m (R^2/4 + h^2/12) about its centre. A 22 N/m spring.
RIG = {"m": 0.35, "m_s": 0.025, "l": 0.25, "g": 9.81}
TRUTH = {"k": 22.0, "Ft": 0.5, "c_r": 0.002, "c_d": 0.002,
         "c_h": 3e-4, "d_h": 0.07, "I_h": 0.35 * (0.035 ** 2 / 4.0 + 0.14 ** 2 / 12.0)}
BOB_SIZE_M = 0.14
MARKER_M = 0.14  # a sticker on the bottle's base, 14 cm from the hook
RUNS = {  # (r, theta, r', theta', phi, phi') at release, springid's order
    "release-1": {"state0": (0.18, 0.30, 0.0, 0.0, 0.45, 0.0), "seed": 71, "role": "estimate"},
    "release-2": {"state0": (0.12, -0.25, 0.0, 0.0, -0.10, 0.0), "seed": 72, "role": "validate"},
}
DURATION_S = 25.0
PULL_FORCES = [0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0]
PULL_SEED = 73
HINGED_EFFECTS = ["spring-mass", "radial-damping", "air-drag", "hinged-bob"]
LOCKED_EFFECTS = ["spring-mass", "radial-damping", "air-drag", "extended-bob"]
LOCKED = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 1.0]])


def simulate(p, state0, t, s):
    """(r, theta, phi) at the times t; a locked release starts with phi = theta."""
    r, th, rd, thd, ph, phd = state0
    x0 = [r, th, ph, rd, thd, phd] if s is FREE else [r, th, rd, thd]
    sol = solve_ivp(rhs_factory(p, s), (0.0, t[-1]), x0, method="DOP853",
                    t_eval=t, rtol=1e-11, atol=1e-13)
    assert sol.success, sol.message
    n = s.shape[1]
    return s @ sol.y[0:n]


def check_energy(s):
    """Without losses the energy is conserved to the integrator's tolerance."""
    p = dict(RIG, **TRUTH)
    p.update(c_r=0.0, c_d=0.0, c_h=0.0)
    t = np.linspace(0.0, 10.0, 101)
    n = s.shape[1]
    r, th, rd, thd, ph, phd = RUNS["release-1"]["state0"]
    x0 = [r, th, ph, rd, thd, phd] if s is FREE else [r, th, rd, thd]
    sol = solve_ivp(rhs_factory(p, s), (0.0, t[-1]), x0, method="DOP853",
                    t_eval=t, rtol=1e-11, atol=1e-13)
    e = [energy(p, np.concatenate([s @ sol.y[0:n, i], s @ sol.y[n:, i]])) for i in range(t.size)]
    drift = max(abs(v - e[0]) for v in e)
    assert drift < 1e-8, drift


def write_rig_toml(root, description, camera):
    lines = [
        f'name = "{root.name}"',
        f'description = "{description} (made by tests/data/independent/gen_hook.py: SciPy solve_ivp of the '
        f'MODEL.md Lagrangian, numpy mass-matrix solves)"',
        "", "[rig]",
        f"mass_kg = {RIG['m']}", f"spring_mass_kg = {RIG['m_s']}",
        f"unstretched_length_m = {RIG['l']}", f"gravity_m_s2 = {RIG['g']}",
    ]
    if camera:
        lines += ["", "[camera]", f"marker_m = {MARKER_M}", "pivot_x_m = 0.0", "pivot_y_m = 0.0"]
    lines += ["", "[bob]", f"size_m = {BOB_SIZE_M}", 'mount = "hook"']
    (root / "rig.toml").write_text("\n".join(lines) + "\n")


def write_run(root, name, run, t, q, camera, rate_hz, hinged):
    r, th, ph = q
    s0 = run["state0"]
    rng = np.random.default_rng(run["seed"])
    released = f"released at rest from r = {s0[0]} m, theta = {s0[1]} rad, phi = {s0[4]} rad"
    with open(root / "runs" / f"{name}.csv", "w") as f:
        if camera:
            big_l = RIG["l"] + r
            x = big_l * np.sin(th) + MARKER_M * np.sin(ph) + rng.normal(0.0, CAMERA_SD_M, t.size)
            y = -big_l * np.cos(th) - MARKER_M * np.cos(ph) + rng.normal(0.0, CAMERA_SD_M, t.size)
            f.write(f"# {root.name}/{name}: {released}; marker {MARKER_M} m from the hook along the bob, "
                    f"tracked at {rate_hz} frames/s with Gaussian noise {CAMERA_SD_M} m per axis, "
                    f"NumPy seed {run['seed']}\n")
            f.write("time_s,x_m,y_m\n")
            for row in zip(t, x, y):
                f.write("%.6f,%.*f,%.*f\n" % (row[0], CAMERA_DECIMALS, row[1], CAMERA_DECIMALS, row[2]))
        else:
            stretch = r + rng.normal(0.0, SIGMA_R_M, t.size)
            angle = th + rng.normal(0.0, SIGMA_THETA_RAD, t.size)
            f.write(f"# {root.name}/{name}: {released}; the spring's stretch and angle at {rate_hz} Hz "
                    f"with Gaussian noise {SIGMA_R_M} m and {SIGMA_THETA_RAD} rad, NumPy seed {run['seed']}\n")
            f.write("time_s,stretch_m,angle_rad\n")
            for row in zip(t, stretch, angle):
                f.write("%.2f,%.9f,%.9f\n" % row)
    initial = ["r_dot = 0.0", "theta_dot = 0.0"] + (["phi_dot = 0.0"] if hinged else [])
    (root / "runs" / f"{name}.toml").write_text("\n".join([
        'kind = "free"', f'role = "{run["role"]}"',
        f'description = "{released}; {DURATION_S} s at {rate_hz} Hz"',
        "", "[initial]", *initial,
    ]) + "\n")


def write_folder(folder, description, s, camera, rate_hz):
    root = HERE / folder
    (root / "runs").mkdir(parents=True, exist_ok=True)
    write_rig_toml(root, description, camera)
    p = dict(RIG, **TRUTH)
    locked = s is LOCKED
    params = dict(TRUTH)
    if locked:
        params = {k: v for k, v in TRUTH.items() if k not in ("c_h", "d_h", "I_h")}
        params.update(d_cm=TRUTH["d_h"], I_cm=TRUTH["I_h"])
    model = "design+" + "+".join(LOCKED_EFFECTS if locked else HINGED_EFFECTS)
    truth = [
        "# The values gen_hook.py simulated with; springid never reads this file.",
        f'model = "{model}"',
        f"effects = [{', '.join(chr(34) + e + chr(34) for e in (LOCKED_EFFECTS if locked else HINGED_EFFECTS))}]",
    ]
    truth += ([f"noise_camera_m = {CAMERA_SD_M}", f"marker_m = {MARKER_M}"] if camera
              else [f"noise_stretch_m = {SIGMA_R_M}", f"noise_angle_rad = {SIGMA_THETA_RAD}"])
    truth += ["", "[parameters]"] + [f"{k} = {v}" for k, v in params.items()]
    truth += ["", "[rig]"] + [f"{k} = {v}" for k, v in RIG.items()]
    t = np.arange(int(round(DURATION_S * rate_hz)) + 1) / rate_hz
    for name, run in RUNS.items():
        s0 = run["state0"]
        if locked:
            s0 = (s0[0], s0[1], s0[2], s0[3], s0[1], s0[3])
        q = simulate(p, s0, t, s)
        write_run(root, name, dict(run, state0=s0), t, q, camera, rate_hz, not locked)
        truth += ["", f"[runs.{name}]", f'role = "{run["role"]}"',
                  f"r0_m = {s0[0]}", f"theta0_rad = {s0[1]}", f"phi0_rad = {s0[4]}",
                  f"duration_s = {DURATION_S}", f"rate_hz = {rate_hz}", f"seed = {run['seed']}"]
    pull_test(root, TRUTH["k"], TRUTH["Ft"], PULL_FORCES, PULL_SEED)
    truth += ["", "[pull_test]", f"force_noise_sd_N = {PULL_FORCE_SD_N}",
              f"extension_noise_sd_m = {PULL_EXTENSION_SD_M}", f"seed = {PULL_SEED}"]
    (root / "TRUTH.toml").write_text("\n".join(truth) + "\n")


def main():
    check_energy(FREE)
    check_energy(LOCKED)
    bottle = "a 0.35 kg bottle of 14 cm on an eye-bolt, hung on a hook at the end of a 22 N/m spring"
    write_folder("hook-camera", f"{bottle}, swinging about the hook, filmed at 30 frames/s with a sticker "
                 "on its base: hinged bob, air drag, radial damping, spring mass", FREE, True, 30.0)
    write_folder("hook-sensors", f"{bottle}, swinging about the hook, read by the spring's stretch and "
                 "angle sensors at 100 Hz: hinged bob, air drag, radial damping, spring mass", FREE, False, 100.0)
    write_folder("hook-locked", f"{bottle}, the hook wired shut (the bottle fixed to the spring's end: an "
                 "extended bob), filmed at 30 frames/s: air drag, radial damping, spring mass", LOCKED, True, 30.0)


if __name__ == "__main__":
    main()
