#!/usr/bin/env python3
"""Tracker exports of hand-released spring pendulums, made independently of
springid (issue 26): SciPy's solve_ivp (DOP853, rtol 1e-10, atol 1e-12) of the
MODEL.md equations written out in gen.py (spring mass, extended bob, air drag,
pivot damping), filmed at 30 frames/s and written as Tracker writes a data
export: a track-name line, tab-separated `t x y`, times rounded to the
millisecond, positions in the calibration's units in a frame whose origin is
not at the pivot.

Before the release the bob is in the experimenter's hand for a few frames:
held nearly still and drifting slowly (the 700 g rig), or pushed along its
swing to the release speed (the 500 g rig). One frame of the 700 g export has a
tracker jump (the autotracker caught the wrong blob for one frame).

Run from the repository root (needs numpy and scipy):

    python tests/data/independent/gen_release.py

It rewrites release-700g/ and release-500g/ beside this script: the export
(`tracker-export.txt`), the rig.toml a user would write (mass, the spring's
natural length, g; the spring unweighed, the marker not measured), a bench
pull test and TRUTH.toml (springid never reads it).
"""

import math
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from gen import fmt, pull_test, simulate  # noqa: E402

HERE = pathlib.Path(__file__).resolve().parent
FRAME_RATE = 30.0
TRACK_SD_M = 1.5e-3  # autotracker noise per axis


def rig_file(root, name, description, rig):
    lines = [
        f'name = "{name}"',
        f'description = "{description} (made by tests/data/independent/gen_release.py)"',
        "",
        "[rig]",
        f"mass_kg = {rig['m']}",
        f"unstretched_length_m = {rig['l']}",
        f"gravity_m_s2 = {rig['g']}",
    ]
    (root / "rig.toml").write_text("\n".join(lines) + "\n")


def hand_path(release_pos, release_vel, n_hand, hand, rng):
    """Positions of the frames before the release, oldest first.

    `still`: the bob held, drifting slowly (2 cm/s towards the release point)
    with 0.4 mm of hand tremor. `push`: held still, then pushed with a constant
    acceleration for the last `n_hand` frames so that it leaves the hand at
    `release_vel` (velocity continuous at the release)."""
    dt = 1.0 / FRAME_RATE
    out = []
    for j in range(n_hand, 0, -1):  # j frames before the release
        tau = j * dt
        if hand == "still":
            drift = np.array([0.02, -0.012]) * tau
            pos = release_pos - drift + rng.normal(0.0, 4e-4, 2)
        else:
            push_s = n_hand * dt * 0.75
            if tau >= push_s:
                pos = release_pos - release_vel * push_s / 2.0
            else:
                # x(tau) = x_rel - v tau + v tau^2 / (2 T): rest at tau = T.
                pos = release_pos - release_vel * tau + release_vel * tau * tau / (2.0 * push_s)
        out.append(pos)
    return out


def make(spec):
    root = HERE / spec["folder"]
    root.mkdir(parents=True, exist_ok=True)
    rig, truth = spec["rig"], spec["truth"]
    p = {name: 0.0 for name in ("k", "Ft", "c_r", "c_theta", "tau_c", "c_d", "d_cm", "I_cm")}
    p.update(rig)
    p.update(truth)
    marker = spec["marker_m"]
    n_hand = spec["hand_frames"]
    dt = 1.0 / FRAME_RATE
    n_free = int(round(spec["duration_s"] * FRAME_RATE)) + 1 - n_hand
    t_free = np.arange(n_free) * dt
    state0 = spec["release"]
    r, th, rd, thd = simulate(p, state0, t_free)
    reach = rig["l"] + r + marker
    x = reach * np.sin(th)
    y = -reach * np.cos(th)
    # The marker's velocity at the release (marker on the spring's axis).
    reach0 = rig["l"] + state0[0] + marker
    vel0 = np.array([
        state0[2] * math.sin(state0[1]) + reach0 * state0[3] * math.cos(state0[1]),
        -state0[2] * math.cos(state0[1]) + reach0 * state0[3] * math.sin(state0[1]),
    ])
    rng = np.random.default_rng(spec["seed"])
    hand = hand_path(np.array([x[0], y[0]]), vel0, n_hand, spec["hand"], rng)
    xs = np.concatenate([[h[0] for h in hand], x])
    ys = np.concatenate([[h[1] for h in hand], y])
    xs = xs + rng.normal(0.0, TRACK_SD_M, xs.size)
    ys = ys + rng.normal(0.0, TRACK_SD_M, ys.size)
    jump = spec.get("jump")
    if jump is not None:
        xs[jump[0]] += jump[1]
        ys[jump[0]] += jump[2]
    # Tracker's frame: origin at `origin` (the pivot sits at `pivot` in it),
    # y up, in the calibration's unit; times frame * dt rounded to 1 ms.
    px, py = spec["pivot"]
    scale = spec["unit_scale"]
    t = np.arange(xs.size) * dt
    lines = [spec["track"], "t\tx\ty"]
    for ti, xi, yi in zip(t, xs, ys):
        lines.append("%.3f\t%.*f\t%.*f" % (ti, spec["decimals"], xi * scale + px,
                                           spec["decimals"], yi * scale + py))
    (root / "tracker-export.txt").write_text("\n".join(lines) + "\n")
    rig_file(root, spec["folder"], spec["description"], rig)
    pull_test(root, truth["k"], truth["Ft"], spec["pull_forces"], spec["pull_seed"])

    m_r = rig["m"] + rig["m_s"] / 3.0
    rs = ((rig["m"] + rig["m_s"] / 2.0) * rig["g"] - truth["Ft"]) / truth["k"]
    big_l = rig["l"] + rs
    rho = big_l + truth["d_cm"]
    j = rig["m"] * rho ** 2 + truth["I_cm"] + rig["m_s"] / 3.0 * big_l ** 2
    arm = rig["m"] * rho + rig["m_s"] / 2.0 * big_l
    first = n_hand  # index of the first free frame
    truth_lines = [
        "# The values gen_release.py simulated with; springid never reads this file.",
        f'model = "{spec["model"]}"',
        f"noise_camera_m = {TRACK_SD_M}",
        f"marker_m = {marker}",
        f'unit = "{spec["unit"]}"',
        f"pivot_in_export = [{fmt(px)}, {fmt(py)}]",
        f"frame_rate_hz = {FRAME_RATE}",
        f"hand_frames = {n_hand}",
        f'hand = "{spec["hand"]}"',
        f"release_frame = {first}",
        f"release_time_s = {fmt(first * dt)}",
        f"tracker_jump_frame = {jump[0] if jump else -1}",
        f"seed = {spec['seed']}",
        "",
        "[release]",
        f"r0_m = {state0[0]}",
        f"theta0_rad = {state0[1]}",
        f"r_dot0_m_s = {state0[2]}",
        f"theta_dot0_rad_s = {state0[3]}",
        "",
        "[parameters]",
    ] + [f"{name} = {value}" for name, value in truth.items()]
    truth_lines += ["", "[rig]"] + [f"{name} = {value}" for name, value in rig.items()]
    truth_lines += [
        "", "[derived]",
        f"static_stretch_m = {rs}",
        f"omega_r_rad_s = {math.sqrt(truth['k'] / m_r)}",
        f"omega_theta_rad_s = {math.sqrt(rig['g'] * arm / j)}",
        "", "[pull_test]", f"seed = {spec['pull_seed']}",
    ]
    (root / "TRUTH.toml").write_text("\n".join(truth_lines) + "\n")


def main():
    # The rig: a 700 g slotted-mass stack on a soft spring of natural
    # length 7.5 cm, held by hand for 6 frames, released at rest from 25 degrees
    # with a 26 cm stretch; 17 s at 30 frames/s; positions in m, Tracker's
    # origin 0.42 m left of and 1.05 m below the pivot.
    m = 0.7
    make({
        "folder": "release-700g",
        "description": "a 700 g bob on a 31 N/m spring filmed at 30 frames/s, held by hand for 6 frames, released from 25 degrees",
        "track": "mass A",
        "rig": {"m": m, "m_s": 0.045, "l": 0.075, "g": 9.81},
        "truth": {"k": 31.0, "Ft": 0.35, "c_theta": 4e-4, "c_d": 2.5e-3,
                  "d_cm": 0.035, "I_cm": 4.4e-4},  # a 6 cm x 7 cm cylinder
        "model": "design+spring-mass+pivot-viscous+extended-bob+air-drag",
        "marker_m": 0.035,
        "hand_frames": 6,
        "hand": "still",
        "release": (0.26, math.radians(25.0), 0.0, 0.0),
        "duration_s": 17.0,
        "jump": (283, 0.018, -0.011),
        "pivot": (0.42, 1.05),
        "unit": "m",
        "unit_scale": 1.0,
        "decimals": 4,
        "seed": 2601,
        "pull_forces": [0.2, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0],
        "pull_seed": 2602,
    })
    # Another size: a 500 g ball on a stiffer, longer spring, swung from 40
    # degrees and pushed by hand to a release speed of 1.2 m/s along the swing;
    # positions in cm (the calibration stick in cm), origin at the lower left.
    m = 0.5
    radius = 0.04
    theta0 = math.radians(40.0)
    r0 = 0.20
    reach0 = 0.15 + r0 + radius
    make({
        "folder": "release-500g",
        "description": "a 500 g ball on a 24 N/m spring filmed at 30 frames/s, pushed by hand to 1.2 m/s from 40 degrees",
        "track": "ball",
        "rig": {"m": m, "m_s": 0.03, "l": 0.15, "g": 9.81},
        "truth": {"k": 24.0, "Ft": 0.6, "c_theta": 2e-4,
                  "c_d": round(0.5 * 1.2 * 0.47 * math.pi * radius ** 2, 6),
                  "d_cm": radius, "I_cm": round(0.4 * m * radius ** 2, 8)},
        "model": "design+spring-mass+pivot-viscous+extended-bob+air-drag",
        "marker_m": radius,
        "hand_frames": 8,
        "hand": "push",
        # 1.2 m/s of the marker along the swing, towards the vertical.
        "release": (r0, theta0, 0.0, -1.2 / reach0),
        "duration_s": 15.0,
        "jump": None,
        "pivot": (61.0, 118.5),
        "unit": "cm",
        "unit_scale": 100.0,
        "decimals": 2,
        "seed": 2611,
        "pull_forces": [0.3, 0.8, 1.5, 2.5, 3.5, 4.5, 5.5, 6.5, 7.5, 8.5],
        "pull_seed": 2612,
    })


if __name__ == "__main__":
    main()
