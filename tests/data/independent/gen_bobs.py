#!/usr/bin/env python3
"""One spring, three bobs (issue 26): recordings made independently of
springid by SciPy's solve_ivp (DOP853, rtol 1e-10, atol 1e-12) of the
MODEL.md equations written out in gen.py (`rhs_factory`), with seeded
Gaussian tracking noise from NumPy.

The lab practice it mimics: the same spring (k about 31 N/m, a light spring
of 30 g, closed-coil length 7.5 cm) loaded in turn with a 0.5, 0.7 and
1.0 kg slotted-mass stack fixed rigidly to its end, each stack an extended
body of its own size (its own d_cm and I_cm), filmed at 30 frames/s and
tracked as x_m, y_m with 1 mm noise per axis. Each video was calibrated on
its own with a stick read to a few mm, so each run's lengths carry their own
scale error of 1-2 % (x_obs = s x_true, about the pivot at the origin). A
bench pull test as in gen.py.

Run from the repository root (needs numpy and scipy):

    python3 tests/data/independent/gen_bobs.py

It rewrites tests/data/independent/three-bobs/ (byte for byte the same on
the same NumPy/SciPy versions); TRUTH.toml there holds what was simulated and
springid never reads it.
"""

import math

import numpy as np

from gen import CAMERA_DECIMALS, CAMERA_SD_M, COULOMB_EPS_RAD_S, HERE, pull_test, simulate

FOLDER = "three-bobs"
RATE_HZ = 30.0
SPRING = {"k": 31.0, "Ft": 0.6, "c_r": 0.01, "c_theta": 0.0003}
RIG = {"m_s": 0.03, "l": 0.075, "g": 9.81}
MODEL = "design+spring-mass+radial-damping+pivot-viscous+extended-bob"
EFFECTS = ["spring-mass", "radial-damping", "pivot-viscous", "extended-bob"]


def stack(mass, radius, height, marker_below_centre):
    """A solid cylinder of slotted masses hung rigidly by its top face at the
    spring's end: its centre half its height below, I_cm about a diameter
    m (3 R^2 + h^2) / 12; the tracker's dot `marker_below_centre` below it."""
    d_cm = height / 2.0
    return {
        "m": mass,
        "d_cm": d_cm,
        "I_cm": round(mass * (3.0 * radius ** 2 + height ** 2) / 12.0, 8),
        "size_m": round(height + 0.01, 3),
        "marker_m": round(d_cm + marker_below_centre, 4),
    }


BOBS = {
    "500g": stack(0.5, 0.025, 0.06, 0.0),
    "700g": stack(0.7, 0.025, 0.08, 0.01),
    "1000g": stack(1.0, 0.028, 0.10, -0.01),
}

# (bob, role, r0 beyond the static stretch [m], theta0 [rad], duration [s], scale, seed)
RUNS = {
    "bob500-1": ("500g", "estimate", 0.05, 0.44, 20.0, 1.015, 61),
    "bob500-2": ("500g", "validate", 0.03, -0.35, 17.0, 0.988, 62),
    "bob700-1": ("700g", "estimate", 0.06, 0.45, 20.0, 0.982, 63),
    "bob700-2": ("700g", "validate", 0.04, -0.30, 17.0, 1.012, 64),
    "bob1000-1": ("1000g", "estimate", 0.06, 0.40, 20.0, 1.020, 65),
    "bob1000-2": ("1000g", "validate", 0.04, -0.33, 17.0, 0.990, 66),
}


def static_stretch(m):
    return ((m + RIG["m_s"] / 2.0) * RIG["g"] - SPRING["Ft"]) / SPRING["k"]


def write_rig(root):
    lines = [
        f'name = "{FOLDER}"',
        'description = "one 31 N/m spring filmed with three bobs in turn (0.5, 0.7, 1.0 kg slotted-mass stacks '
        'fixed to its end), 30 frames/s, each video with its own 1-2 % length-calibration error '
        '(made by tests/data/independent/gen_bobs.py: SciPy solve_ivp of the MODEL.md equations)"',
        "",
        "[rig]",
        "# the 0.7 kg bob; each run's [bob] says which bob it carried",
        "mass_kg = 0.7",
        f"unstretched_length_m = {RIG['l']}",
        f"gravity_m_s2 = {RIG['g']}",
        "",
        "[camera]",
        "pivot_x_m = 0.0",
        "pivot_y_m = 0.0",
        "# each video's length calibration: a 1 m stick read to 1-2 cm",
        "scale_sd = 0.02",
    ]
    (root / "rig.toml").write_text("\n".join(lines) + "\n")


def write_run(root, name, run, truth_lines):
    bob_name, role, dr0, theta0, duration, scale, seed = run
    bob = BOBS[bob_name]
    p = {"tau_c": 0.0, "c_d": 0.0}
    p.update(SPRING)
    p.update(RIG)
    p.update(bob)
    state0 = (static_stretch(bob["m"]) + dr0, theta0, 0.0, 0.0)
    t = np.arange(int(round(duration * RATE_HZ)) + 1) / RATE_HZ
    r, th, _, _ = simulate(p, state0, t)
    rng = np.random.default_rng(seed)
    reach = RIG["l"] + r + bob["marker_m"]
    # The tracker's lengths are the true ones times the run's calibration scale.
    x = scale * reach * np.sin(th) + rng.normal(0.0, CAMERA_SD_M, t.size)
    y = -scale * reach * np.cos(th) + rng.normal(0.0, CAMERA_SD_M, t.size)
    with open(root / "runs" / f"{name}.csv", "w") as f:
        f.write(f"# {FOLDER}/{name}: the {bob_name} bob released at rest from r = {state0[0]:.6f} m, "
                f"theta = {theta0} rad; marker {bob['marker_m']} m beyond the spring's end, lengths scaled by "
                f"{scale} (calibration error), {RATE_HZ} frames/s, noise {CAMERA_SD_M} m per axis, NumPy seed {seed}\n")
        f.write("time_s,x_m,y_m\n")
        for row in zip(t, x, y):
            f.write("%.6f,%.*f,%.*f\n" % (row[0], CAMERA_DECIMALS, row[1], CAMERA_DECIMALS, row[2]))
    toml = [
        'kind = "free"',
        f'role = "{role}"',
        f'description = "the {bob_name} bob released at rest; {duration} s at {RATE_HZ} frames/s"',
        "",
        "[bob]",
        f'name = "{bob_name}"',
        f"mass_kg = {bob['m']}",
        f"size_m = {bob['size_m']}",
        "",
        "[initial]",
        "r_dot = 0.0",
        "theta_dot = 0.0",
    ]
    (root / "runs" / f"{name}.toml").write_text("\n".join(toml) + "\n")
    truth_lines += [
        "", f"[runs.{name}]", f'bob = "{bob_name}"', f'role = "{role}"',
        f"r0_m = {state0[0]}", f"theta0_rad = {theta0}", f"camera_scale = {scale}",
        f"duration_s = {duration}", f"rate_hz = {RATE_HZ}", f"seed = {seed}",
    ]


def main():
    root = HERE / FOLDER
    (root / "runs").mkdir(parents=True, exist_ok=True)
    write_rig(root)
    truth_lines = [
        "# The values gen_bobs.py simulated with; springid never reads this file.",
        f'model = "{MODEL}"',
        f"effects = [{', '.join(chr(34) + e + chr(34) for e in EFFECTS)}]",
        f"noise_camera_m = {CAMERA_SD_M}",
        f"coulomb_smoothing_rad_s = {COULOMB_EPS_RAD_S}",
        "",
        "[parameters]",
    ] + [f"{n} = {v}" for n, v in SPRING.items()]
    truth_lines += ["", "[rig]"] + [f"{n} = {v}" for n, v in RIG.items()]
    for bob_name, bob in BOBS.items():
        rs = static_stretch(bob["m"])
        big_l = RIG["l"] + rs
        rho = big_l + bob["d_cm"]
        j = bob["m"] * rho ** 2 + bob["I_cm"] + RIG["m_s"] / 3.0 * big_l ** 2
        arm = bob["m"] * rho + RIG["m_s"] / 2.0 * big_l
        omega_r = math.sqrt(SPRING["k"] / (bob["m"] + RIG["m_s"] / 3.0))
        omega_th = math.sqrt(RIG["g"] * arm / j)
        truth_lines += ["", f'[bobs."{bob_name}"]'] + [f"{n} = {v}" for n, v in bob.items()]
        truth_lines += [
            f"static_stretch_m = {rs}",
            f"omega_r_rad_s = {omega_r}",
            f"omega_theta_rad_s = {omega_th}",
            f"frequency_ratio = {omega_r / omega_th}",
        ]
    for name, run in RUNS.items():
        write_run(root, name, run, truth_lines)
    forces = [0.3, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0]
    pull_test(root, SPRING["k"], SPRING["Ft"], forces, 67)
    truth_lines += ["", "[pull_test]", "force_noise_sd_N = 0.005", "extension_noise_sd_m = 0.0003", "seed = 67"]
    (root / "TRUTH.toml").write_text("\n".join(truth_lines) + "\n")


if __name__ == "__main__":
    main()
