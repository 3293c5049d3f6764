#!/usr/bin/env python3
"""Recordings made by an implementation independent of springid's: SciPy's
solve_ivp (DOP853, rtol 1e-10, atol 1e-12) of the equations of motion written
out below from MODEL.md (Lagrangian form, "The truth-model hierarchy" and
"Real rigs"), with seeded Gaussian sensor noise from NumPy.

springid's model, integrator and fitter never run here: a wrong sign, inertia
or damping term in the Rust model would fit these data badly or recover wrong
values, which fitting springid's own simulations cannot reveal.

Run from the repository root (needs numpy and scipy, e.g. the CI venv):

    target/ci-venv/bin/python tests/data/independent/gen.py

It rewrites the dataset folders beside this script (the README's table),
byte for byte the same on the same NumPy/SciPy versions (the truth is in each
TRUTH.toml, which springid never reads).
"""

import math
import pathlib

import numpy as np
from scipy.integrate import solve_ivp

HERE = pathlib.Path(__file__).resolve().parent
RATE_HZ = 100.0
DURATION_S = 30.0
SIGMA_R_M = 3e-4  # ultrasonic stretch noise [m]
SIGMA_THETA_RAD = 2e-3  # potentiometer angle noise [rad]
# sgn(theta') regularised as tanh(theta'/eps); MODEL.md allows a band no wider
# than 1e-3 rad/s.
COULOMB_EPS_RAD_S = 2.5e-4


def rhs_factory(p):
    """x = (r, theta, r', theta'); p holds k, Ft, c_r, c_theta, tau_c, c_d,
    d_cm, I_cm, m, m_s, l, g (zeros switch a term off).

    L = l + r, rho = L + d_cm, M_r = m + m_s/3
    A = m rho + (m_s/3) L,  J = m rho^2 + I_cm + (m_s/3) L^2,  G = m rho + (m_s/2) L
    T = 1/2 M_r r'^2 + 1/2 J theta'^2,  V = 1/2 k r^2 + Ft r - g G cos(theta)
    d/dt dT/dr' - dT/dr + dV/dr = -Q_r:  M_r r'' - A theta'^2 + k r + Ft - (m + m_s/2) g cos(theta) = -Q_r
    d/dt dT/dtheta' + dV/dtheta = -Q_theta:  J theta'' + 2 A r' theta' + g G sin(theta) = -Q_theta
    Q_r = c_r r' + c_d |v| r',  Q_theta = c_theta theta' + tau_c sgn(theta') + c_d |v| rho^2 theta'
    with |v| = sqrt(r'^2 + rho^2 theta'^2) the speed of the bob's centre of mass.
    """
    k, ft, c_r, c_th, tau_c, c_d = p["k"], p["Ft"], p["c_r"], p["c_theta"], p["tau_c"], p["c_d"]
    d_cm, i_cm, m, m_s, l, g = p["d_cm"], p["I_cm"], p["m"], p["m_s"], p["l"], p["g"]
    m_r = m + m_s / 3.0

    def rhs(_t, x):
        r, th, rd, thd = x
        big_l = l + r
        rho = big_l + d_cm
        a = m * rho + m_s / 3.0 * big_l
        j = m * rho * rho + i_cm + m_s / 3.0 * big_l * big_l
        arm = m * rho + m_s / 2.0 * big_l
        speed = math.sqrt(rd * rd + rho * rho * thd * thd)
        q_r = c_r * rd + c_d * speed * rd
        q_th = c_th * thd + tau_c * math.tanh(thd / COULOMB_EPS_RAD_S) + c_d * speed * rho * rho * thd
        rdd = (a * thd * thd - k * r - ft + (m + m_s / 2.0) * g * math.cos(th) - q_r) / m_r
        thdd = (-2.0 * a * rd * thd - g * arm * math.sin(th) - q_th) / j
        return [rd, thd, rdd, thdd]

    return rhs


def record(p, r0, theta0, seed):
    t = np.arange(int(round(DURATION_S * RATE_HZ)) + 1) / RATE_HZ
    sol = solve_ivp(
        rhs_factory(p), (0.0, t[-1]), [r0, theta0, 0.0, 0.0],
        method="DOP853", t_eval=t, rtol=1e-10, atol=1e-12,
    )
    assert sol.success, sol.message
    rng = np.random.default_rng(seed)
    r = sol.y[0] + rng.normal(0.0, SIGMA_R_M, t.size)
    theta = sol.y[1] + rng.normal(0.0, SIGMA_THETA_RAD, t.size)
    return t, r, theta


def write_dataset(folder, description, rig, bob, truth, model, runs):
    root = HERE / folder
    (root / "runs").mkdir(parents=True, exist_ok=True)
    lines = [
        f'name = "{folder}"',
        f'description = "{description} (made by tests/data/independent/gen.py: SciPy solve_ivp of the MODEL.md equations)"',
        "",
        "[rig]",
        f"mass_kg = {rig['m']}",
        f"spring_mass_kg = {rig['m_s']}",
        f"unstretched_length_m = {rig['l']}",
        f"gravity_m_s2 = {rig['g']}",
    ]
    if bob is not None:
        lines += ["", "[bob]", f"size_m = {bob}"]
    (root / "rig.toml").write_text("\n".join(lines) + "\n")
    truth_lines = [
        "# The values gen.py simulated with; springid never reads this file.",
        f'model = "{model}"',
        f"noise_stretch_m = {SIGMA_R_M}",
        f"noise_angle_rad = {SIGMA_THETA_RAD}",
        "",
        "[parameters]",
    ] + [f"{name} = {value}" for name, value in truth.items()]
    (root / "TRUTH.toml").write_text("\n".join(truth_lines) + "\n")
    p = {name: 0.0 for name in ("k", "Ft", "c_r", "c_theta", "tau_c", "c_d", "d_cm", "I_cm")}
    p.update(rig)
    p.update(truth)
    for name, (r0, theta0, seed) in runs.items():
        t, r, theta = record(p, r0, theta0, seed)
        with open(root / "runs" / f"{name}.csv", "w") as f:
            f.write(f"# {folder}/{name}: released at rest from r = {r0} m, theta = {theta0} rad; "
                    f"Gaussian noise {SIGMA_R_M} m and {SIGMA_THETA_RAD} rad, NumPy seed {seed}\n")
            f.write("time_s,stretch_m,angle_rad\n")
            for row in zip(t, r, theta):
                f.write("%.2f,%.9f,%.9f\n" % row)
        (root / "runs" / f"{name}.toml").write_text('kind = "free"\nrole = "estimate"\n')


# ---------------------------------------------------------------------------
# Rigs of other sizes and geometries than the shipped ones (issue 24): a
# point-mass rig with Coulomb friction and 60 s runs, a massless spring with a
# light bob, and a camera-tracked extended bob with air drag. Each is a whole
# dataset folder: rig.toml, runs (one declared `role = "validate"`), a
# pull-test.csv and TRUTH.toml. The equations are rhs_factory's above; only the
# recording (rates, channels, releases, noise) and the lab's pull test differ.
# ---------------------------------------------------------------------------

# Pull test on a bench (the spring horizontal, so its own weight does not load
# it): the gauge reads the pull F, a rule the extension x beyond l. MODEL.md:
# above the pre-tension F = Ft + k x; at or below it x = 0.
PULL_FORCE_SD_N = 0.005  # force gauge
PULL_EXTENSION_SD_M = 3e-4  # reading the rule, written to 0.1 mm
CAMERA_SD_M = 1e-3  # tracker noise per axis
CAMERA_DECIMALS = 5


def simulate(p, state0, t):
    sol = solve_ivp(
        rhs_factory(p), (0.0, t[-1]), list(state0),
        method="DOP853", t_eval=t, rtol=1e-10, atol=1e-12,
    )
    assert sol.success, sol.message
    return sol.y


def fmt(value):
    return repr(float(value))


def pull_test(root, k, ft, forces, seed):
    """Load then unload through `forces` (the pulls the gauge is set to)."""
    rng = np.random.default_rng(seed)
    lines = [
        f"# bench pull test: true k = {k} N/m, Ft = {ft} N; force gauge noise {PULL_FORCE_SD_N} N, "
        f"extension read to 0.1 mm with noise {PULL_EXTENSION_SD_M} m, NumPy seed {seed}",
        "force_N,extension_m,direction",
    ]
    sweep = [(f, "load") for f in forces] + [(f, "unload") for f in reversed(forces)]
    for force, direction in sweep:
        x_true = max(force - ft, 0.0) / k
        f_read = force + rng.normal(0.0, PULL_FORCE_SD_N)
        x_read = x_true + rng.normal(0.0, PULL_EXTENSION_SD_M) if x_true > 0.0 else 0.0
        lines.append("%.3f,%.4f,%s" % (f_read, max(x_read, 0.0), direction))
    (root / "pull-test.csv").write_text("\n".join(lines) + "\n")


def write_rig(folder, spec):
    """A dataset of the general form; `spec` says everything that differs."""
    root = HERE / folder  # an absolute `folder` (study.py) stays itself
    (root / "runs").mkdir(parents=True, exist_ok=True)
    rig = spec["rig"]
    lines = [
        f'name = "{root.name}"',
        f'description = "{spec["description"]} (made by tests/data/independent/gen.py: SciPy solve_ivp of the MODEL.md equations)"',
        "",
        "[rig]",
        f"mass_kg = {rig['m']}",
        f"spring_mass_kg = {rig['m_s']}",
        f"unstretched_length_m = {rig['l']}",
        f"gravity_m_s2 = {rig['g']}",
    ]
    camera = spec.get("camera")
    if camera is not None:
        lines += ["", "[camera]", f"marker_m = {camera['marker_m']}", "pivot_x_m = 0.0", "pivot_y_m = 0.0"]
    if spec.get("bob_size_m") is not None:
        lines += ["", "[bob]", f"size_m = {spec['bob_size_m']}"]
    (root / "rig.toml").write_text("\n".join(lines) + "\n")

    truth = spec["truth"]
    truth_lines = [
        "# The values gen.py simulated with; springid never reads this file.",
        f'model = "{spec["model"]}"',
        f"effects = [{', '.join(repr(e).replace(chr(39), chr(34)) for e in spec['effects'])}]",
    ]
    if camera is None:
        truth_lines += [f"noise_stretch_m = {spec['noise'][0]}", f"noise_angle_rad = {spec['noise'][1]}"]
    else:
        truth_lines += [f"noise_camera_m = {CAMERA_SD_M}", f"marker_m = {camera['marker_m']}"]
    truth_lines += [f"coulomb_smoothing_rad_s = {COULOMB_EPS_RAD_S}", "", "[parameters]"]
    truth_lines += [f"{name} = {value}" for name, value in truth.items()]
    truth_lines += ["", "[rig]"] + [f"{name} = {value}" for name, value in rig.items()]
    p = {name: 0.0 for name in ("k", "Ft", "c_r", "c_theta", "tau_c", "c_d", "d_cm", "I_cm")}
    p.update(rig)
    p.update(truth)
    # Linearised about the static stretch (spring force Ft + k r balances (m + m_s/2) g).
    rs = ((rig["m"] + rig["m_s"] / 2.0) * rig["g"] - truth["Ft"]) / truth["k"]
    big_l = rig["l"] + rs
    rho = big_l + p["d_cm"]
    j = rig["m"] * rho ** 2 + p["I_cm"] + rig["m_s"] / 3.0 * big_l ** 2
    arm = rig["m"] * rho + rig["m_s"] / 2.0 * big_l
    omega_r = math.sqrt(truth["k"] / (rig["m"] + rig["m_s"] / 3.0))
    omega_th = math.sqrt(rig["g"] * arm / j)
    truth_lines += [
        "", "[derived]",
        f"static_stretch_m = {rs}",
        f"omega_r_rad_s = {omega_r}",
        f"omega_theta_rad_s = {omega_th}",
        f"frequency_ratio = {omega_r / omega_th}",
    ]

    for name, run in spec["runs"].items():
        rate = run["rate_hz"]
        t = np.arange(int(round(run["duration_s"] * rate)) + 1) / rate
        state0 = run["state0"]
        r, th, _, _ = simulate(p, state0, t)
        rng = np.random.default_rng(run["seed"])
        at_rest = state0[2] == 0.0 and state0[3] == 0.0
        how = "released at rest" if at_rest else "released moving"
        head = (f"# {folder}/{name}: {how} from r = {state0[0]} m, theta = {state0[1]} rad, "
                f"r' = {state0[2]} m/s, theta' = {state0[3]} rad/s; ")
        with open(root / "runs" / f"{name}.csv", "w") as f:
            if camera is None:
                sr, sth = spec["noise"]
                f.write(head + f"Gaussian noise {sr} m and {sth} rad, NumPy seed {run['seed']}\n")
                f.write("time_s,stretch_m,angle_rad\n")
                r_n = r + rng.normal(0.0, sr, t.size)
                th_n = th + rng.normal(0.0, sth, t.size)
                for row in zip(t, r_n, th_n):
                    f.write("%.2f,%.9f,%.9f\n" % row)
            else:
                # MODEL.md camera tracking: origin at the pivot, x right, y up.
                reach = rig["l"] + r + camera["marker_m"]
                x = reach * np.sin(th) + rng.normal(0.0, CAMERA_SD_M, t.size)
                y = -reach * np.cos(th) + rng.normal(0.0, CAMERA_SD_M, t.size)
                f.write(head + f"marker {camera['marker_m']} m beyond the spring's end, tracked at "
                        f"{rate} frames/s with Gaussian noise {CAMERA_SD_M} m per axis, NumPy seed {run['seed']}\n")
                f.write("time_s,x_m,y_m\n")
                for row in zip(t, x, y):
                    f.write("%.6f,%.*f,%.*f\n" % (row[0], CAMERA_DECIMALS, row[1], CAMERA_DECIMALS, row[2]))
        toml = ['kind = "free"', f'role = "{run["role"]}"',
                f'description = "{how} from r = {state0[0]} m, theta = {state0[1]} rad; '
                f'{run["duration_s"]} s at {rate} Hz"']
        if at_rest:
            toml += ["", "[initial]", "r_dot = 0.0", "theta_dot = 0.0"]
        (root / "runs" / f"{name}.toml").write_text("\n".join(toml) + "\n")
        truth_lines += [
            "", f"[runs.{name}]", f'role = "{run["role"]}"',
            f"r0_m = {state0[0]}", f"theta0_rad = {state0[1]}",
            f"r_dot0_m_s = {state0[2]}", f"theta_dot0_rad_s = {state0[3]}",
            f"duration_s = {run['duration_s']}", f"rate_hz = {rate}", f"seed = {run['seed']}",
        ]

    pull_test(root, truth["k"], truth["Ft"], spec["pull_forces"], spec["pull_seed"])
    truth_lines += [
        "", "[pull_test]",
        f"force_noise_sd_N = {PULL_FORCE_SD_N}",
        f"extension_noise_sd_m = {PULL_EXTENSION_SD_M}",
        f"seed = {spec['pull_seed']}",
    ]
    (root / "TRUTH.toml").write_text("\n".join(truth_lines) + "\n")


def other_rigs():
    # A point-mass rig (no bob geometry) of other dimensions than the documents':
    # every switch of the truth model on, no air drag; 60 s runs at 100 Hz.
    write_rig("point-mass-rig", {
        "description": "a 1.2 kg point mass on a 140 N/m spring: spring mass, radial and pivot viscous damping, pivot Coulomb friction, no air drag",
        "rig": {"m": 1.2, "m_s": 0.08, "l": 0.25, "g": 9.81},
        "truth": {"k": 140.0, "Ft": 3.0, "c_r": 0.08, "c_theta": 0.004, "tau_c": 0.0008},
        "model": "truth",
        "effects": ["spring-mass", "radial-damping", "pivot-viscous", "pivot-coulomb"],
        "noise": (3e-4, 1.5e-3),
        "runs": {
            "swing-1": {"state0": (0.10, 0.25, 0.0, 0.0), "duration_s": 60.0, "rate_hz": 100.0,
                        "seed": 31, "role": "estimate"},
            "swing-2": {"state0": (0.04, -0.22, 0.05, 0.3), "duration_s": 60.0, "rate_hz": 100.0,
                        "seed": 32, "role": "validate"},
        },
        "pull_forces": [1.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 18.0],
        "pull_seed": 33,
    })
    # A massless spring (weighed: spring_mass_kg = 0, so m_s is held at 0, not
    # fitted) with a light bob, far from the 2:1 resonance, 0.25 rad swings.
    write_rig("massless-spring-rig", {
        "description": "a 0.35 kg point mass on a massless 25 N/m spring, 0.25 rad swings: radial and pivot viscous damping",
        "rig": {"m": 0.35, "m_s": 0.0, "l": 0.20, "g": 9.81},
        "truth": {"k": 25.0, "Ft": 0.5, "c_r": 0.01, "c_theta": 0.0005},
        "model": "design+radial-damping+pivot-viscous",
        "effects": ["radial-damping", "pivot-viscous"],
        "noise": (3e-4, 1.5e-3),
        "runs": {
            "swing-1": {"state0": (0.15, 0.25, 0.0, 0.0), "duration_s": 40.0, "rate_hz": 100.0,
                        "seed": 41, "role": "estimate"},
            "swing-2": {"state0": (0.09, -0.25, 0.1, 0.0), "duration_s": 40.0, "rate_hz": 100.0,
                        "seed": 42, "role": "validate"},
        },
        "pull_forces": [0.2, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5],
        "pull_seed": 43,
    })
    # A camera-tracked rig: a 0.6 kg solid sphere of radius 6 cm hooked at its
    # top (d_cm = 6 cm, I_cm = 2/5 m R^2), a marker 9 cm beyond the spring's end
    # (3 cm below the centre), air drag 1/2 rho_air C_d A (C_d 0.47), a little
    # pivot viscous damping; 30 frames/s, 1 mm tracking noise.
    radius = 0.06
    m_bob = 0.6
    write_rig("camera-rig", {
        "description": "a camera-tracked 0.6 kg ball of 12 cm on a 35 N/m spring, 0.35 rad releases: extended bob, air drag, pivot viscous damping, spring mass",
        "rig": {"m": m_bob, "m_s": 0.04, "l": 0.30, "g": 9.81},
        "truth": {"k": 35.0, "Ft": 1.2, "c_theta": 0.0002,
                  "c_d": round(0.5 * 1.2 * 0.47 * math.pi * radius ** 2, 6),
                  "d_cm": radius, "I_cm": round(0.4 * m_bob * radius ** 2, 8)},
        "model": "design+spring-mass+pivot-viscous+extended-bob+air-drag",
        "effects": ["spring-mass", "pivot-viscous", "extended-bob", "air-drag"],
        "camera": {"marker_m": 0.09},
        "bob_size_m": 0.12,
        "runs": {
            "video-1": {"state0": (0.16, 0.35, 0.0, 0.0), "duration_s": 25.0, "rate_hz": 30.0,
                        "seed": 51, "role": "estimate"},
            "video-2": {"state0": (0.11, -0.35, 0.0, 0.0), "duration_s": 25.0, "rate_hz": 30.0,
                        "seed": 52, "role": "validate"},
        },
        "pull_forces": [0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
        "pull_seed": 53,
    })


def main():
    # MODEL.md's truth model on the documents' rig and both of its experiments.
    write_dataset(
        "truth-model",
        "the documents' rig, every MODEL.md switch on",
        {"m": 1.815, "m_s": 0.1445, "l": 0.333, "g": 9.81},
        None,
        {"k": 171.4, "Ft": 5.83, "c_r": 0.138, "c_theta": 0.010, "tau_c": 0.003},
        "truth",
        {"free-1": (0.115, 0.021, 11), "free-2": (0.046, -0.274, 12)},
    )
    # MODEL.md "Real rigs": a 0.5 kg ball of 10 cm on a soft spring, swinging
    # wide so that drag (amplitude-dependent) shows beside viscous damping.
    write_dataset(
        "real-rig",
        "a ball of 10 cm on a soft spring: extended bob and air drag",
        {"m": 0.5, "m_s": 0.03, "l": 0.30, "g": 9.81},
        0.1,
        {"k": 30.6, "Ft": 0.8, "c_r": 0.02, "c_theta": 0.0006, "c_d": 0.01, "d_cm": 0.05, "I_cm": 5e-4},
        "design+spring-mass+radial-damping+pivot-viscous+extended-bob+air-drag",
        {"swing-1": (0.20, 0.6, 21), "swing-2": (0.16, -0.35, 22)},
    )
    other_rigs()


if __name__ == "__main__":
    main()
