#!/usr/bin/env python3
"""The climb judged over many independent realisations of rigs of drawn sizes
(issue 24's first bar): each realisation is a new rig whose mass, spring,
length, damping, releases and noise seeds are drawn at random, simulated by
gen.py's SciPy integration of the MODEL.md equations (no springid code), then
taken through `springid investigate`. The study counts

- how often `investigate` ends adequate (exit 0) at a model that contains every
  effect simulated (the bar: at least 95 %),
- how often each true value lies inside the reported 95 % interval of the
  chosen model's estimate (`ci95`, and `ci95_profile` where the fit has one;
  a damping term the truth lacks has the true value 0; the bar: 90 %),
- how often a fitted candidate ends more than 6 AIC units above its parent.

Families: `point-mass` (every truth-model switch, no air drag, 60 s sensor
runs at 100 Hz, one held out), `massless` (a weighed massless spring, radial
and pivot viscous damping, 0.15-0.35 rad swings, 40 s runs) and `camera` (a
tracked ball with spring mass, pivot damping, extended bob and air drag, two
25 s tracks at 30 frames/s). Sizes are drawn, not fixed, so the study is not
a tuning set.

    python3 tests/data/independent/study.py --n 10 --springid target/release/springid \
        --out /tmp/study [--families point-mass,massless] [--seed 1]

Prints one line per realisation and the totals, and writes
`<out>/study.json`. Minutes per realisation; run it in the background.
"""

import argparse
import json
import math
import pathlib
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import gen  # noqa: E402

G = 9.81


def static_stretch(m, m_s, k, ft):
    return ((m + m_s / 2.0) * G - ft) / k


def stiffness_for_ratio(m, m_s, l, ft, ratio):
    """k whose linearised bounce/swing ratio is `ratio` (fixed point: the
    swing frequency depends on the static stretch, which depends on k)."""
    k = 4.0 * ratio ** 2 * (m + m_s / 3.0) * G / l
    for _ in range(200):
        rs = static_stretch(m, m_s, k, ft)
        big_l = l + rs
        j = m * big_l ** 2 + m_s / 3.0 * big_l ** 2
        arm = m * big_l + m_s / 2.0 * big_l
        omega_th2 = G * arm / j
        k = ratio ** 2 * omega_th2 * (m + m_s / 3.0)
    return k


def draw_rig(family, rng):
    """One rig of the family, with its runs; returns gen.write_rig's spec."""
    massless = family == "massless"
    m = rng.uniform(0.2, 0.7) if massless else rng.uniform(0.5, 2.0)
    m_s = 0.0 if massless else m * rng.uniform(0.04, 0.1)
    l = rng.uniform(0.15, 0.40)
    ft = m * G * rng.uniform(0.05, 0.35)
    # Near the 2:1 resonance for the point-mass family (exchange), away from
    # it for the massless one, as the two rigs were.
    ratio = rng.uniform(1.3, 1.75) if massless else rng.uniform(1.75, 2.3)
    k = stiffness_for_ratio(m, m_s, l, ft, ratio)
    rs = static_stretch(m, m_s, k, ft)
    big_l = l + rs
    j = (m + m_s / 3.0) * big_l ** 2
    swing_stiffness = G * (m + m_s / 2.0) * big_l
    c_r = 2.0 * rng.uniform(0.0015, 0.006) * math.sqrt(k * (m + m_s / 3.0))
    c_theta = 2.0 * rng.uniform(0.0015, 0.006) * math.sqrt(j * swing_stiffness)
    truth = {"k": round(k, 4), "Ft": round(ft, 4), "c_r": float("%.4g" % c_r),
             "c_theta": float("%.4g" % c_theta)}
    effects = ["radial-damping", "pivot-viscous"]
    model = "design+radial-damping+pivot-viscous"
    if not massless:
        truth["tau_c"] = float("%.4g" % (swing_stiffness * rng.uniform(1e-4, 4e-4)))
        effects = ["spring-mass", "radial-damping", "pivot-viscous", "pivot-coulomb"]
        model = "truth"
    duration = 40.0 if massless else 60.0
    sign = rng.choice([-1.0, 1.0])
    # Releases: the bounce a fraction of the static stretch (never slack), the
    # swing 0.15-0.35 rad; the held-out run released moving.
    r1 = rs * rng.uniform(0.5, 1.2)
    r2 = rs * rng.uniform(0.3, 0.8)
    runs = {
        "swing-1": {"state0": (round(r1, 4), round(sign * rng.uniform(0.15, 0.35), 3), 0.0, 0.0),
                    "duration_s": duration, "rate_hz": 100.0,
                    "seed": int(rng.integers(1, 2 ** 31)), "role": "estimate"},
        "swing-2": {"state0": (round(r2, 4), round(-sign * rng.uniform(0.15, 0.35), 3),
                               round(rng.uniform(-0.5, 0.5) * rs, 4), round(rng.uniform(-0.3, 0.3), 3)),
                    "duration_s": duration, "rate_hz": 100.0,
                    "seed": int(rng.integers(1, 2 ** 31)), "role": "validate"},
    }
    top = 1.3 * (m + m_s / 2.0) * G
    forces = [round(f, 3) for f in np.linspace(0.3 * ft, top, 10)]
    return {
        "description": f"study rig ({family}): {m:.3f} kg on a {k:.2f} N/m spring, bounce/swing {ratio:.2f}",
        "rig": {"m": round(m, 4), "m_s": round(m_s, 4), "l": round(l, 4), "g": G},
        "truth": truth, "model": model, "effects": effects,
        "noise": (3e-4, 1.5e-3), "runs": runs,
        "pull_forces": forces, "pull_seed": int(rng.integers(1, 2 ** 31)),
    }


def draw_camera_rig(rng):
    """A camera-tracked ball hooked at its top (MODEL.md "Real rigs"): spring
    mass, pivot viscous damping, extended bob, air drag; the marker on the
    ball, two 25 s tracks at 30 frames/s (one held out), released at rest."""
    radius = rng.uniform(0.03, 0.07)
    m = rng.uniform(0.3, 1.0)
    m_s = m * rng.uniform(0.04, 0.1)
    l = rng.uniform(0.2, 0.4)
    ft = m * G * rng.uniform(0.05, 0.3)
    k = stiffness_for_ratio(m, m_s, l + radius, ft, rng.uniform(1.5, 1.9))
    rs = static_stretch(m, m_s, k, ft)
    rho = l + rs + radius
    c_theta = 2.0 * rng.uniform(0.001, 0.004) * math.sqrt(m * rho ** 2 * G * m * rho)
    truth = {"k": round(k, 4), "Ft": round(ft, 4), "c_theta": float("%.4g" % c_theta),
             "c_d": round(0.5 * 1.2 * 0.47 * math.pi * radius ** 2, 7),
             "d_cm": round(radius, 4), "I_cm": float("%.4g" % (0.4 * m * radius ** 2))}
    sign = rng.choice([-1.0, 1.0])
    runs = {
        name: {"state0": (round(rs * rng.uniform(0.5, 1.5), 4),
                          round(s * rng.uniform(0.25, 0.45), 3), 0.0, 0.0),
               "duration_s": 25.0, "rate_hz": 30.0,
               "seed": int(rng.integers(1, 2 ** 31)), "role": role}
        for name, s, role in (("video-1", sign, "estimate"), ("video-2", -sign, "validate"))
    }
    top = 1.3 * (m + m_s / 2.0) * G
    return {
        "description": f"study rig (camera): a {m:.3f} kg ball of radius {radius:.3f} m on a {k:.2f} N/m spring",
        "rig": {"m": round(m, 4), "m_s": round(m_s, 4), "l": round(l, 4), "g": G},
        "truth": truth, "model": "design+spring-mass+pivot-viscous+extended-bob+air-drag",
        "effects": ["spring-mass", "pivot-viscous", "extended-bob", "air-drag"],
        "camera": {"marker_m": round(radius * rng.uniform(0.5, 1.5), 4)},
        "bob_size_m": round(2.0 * radius, 4), "runs": runs,
        "pull_forces": [round(f, 3) for f in np.linspace(0.3 * ft, top, 10)],
        "pull_seed": int(rng.integers(1, 2 ** 31)),
    }


def effects_of(model):
    out = set()
    for token in model.split("+"):
        if token == "truth":
            out |= {"spring-mass", "radial-damping", "pivot-viscous", "pivot-coulomb"}
        elif token != "design" and not token.endswith("-held"):
            out.add(token)
    return out


def step_effects(step):
    """A step's effects, with the latency its spec adds to the model name."""
    out = effects_of(step["fit"]["model"])
    if step.get("spec", {}).get("stretch_latency"):
        out.add("stretch-latency")
    return out


def chosen_fit(inv):
    final = inv.get("final_fit")
    if isinstance(final, dict):
        # The whole-recording refit after a split: its fit summary.
        return final.get("fit", final)
    chosen = effects_of(inv["chosen"])
    for step in reversed(inv["steps"]):
        if step_effects(step) == chosen:
            return step["fit"]
    return None


def inside(interval, value):
    return (isinstance(interval, list) and len(interval) == 2 and None not in interval
            and interval[0] <= value <= interval[1])


ABSENT_IS_ZERO = ("c_r", "c_theta", "tau_c", "c_d", "k3", "d_cm", "I_cm")


def judge(inv, code, spec):
    """One realisation's figures."""
    out = {"exit": code, "chosen": inv.get("chosen"), "covered": [], "missed": [],
           "above_parent": 0, "worse_not_nested": 0}
    for step in inv.get("steps", []):
        for c in step.get("candidates") or []:
            d = c.get("delta_aic")
            if c.get("fitted") and (d is None or d > 6.0):
                # A nested candidate cannot end above its parent; one that is
                # not nested (the weighed spring mass, the hinge) may.
                out["above_parent" if c.get("nested", True) else "worse_not_nested"] += 1
    if not inv.get("chosen"):
        out["ok"] = False
        return out
    out["ok"] = code == 0 and set(spec["effects"]) <= effects_of(inv["chosen"])
    fit = chosen_fit(inv)
    estimates = list((fit or {}).get("parameters", {}).items())
    estimates += [(f"latency of {ch}", dict(p, free=True))
                  for ch, p in ((fit or {}).get("latency") or {}).items()]
    for name, p in estimates:
        if not p.get("free"):
            continue
        # A term the rig does not have (damping, stiffening, bob size, a
        # latency) has the true value 0.
        absent = 0.0 if name in ABSENT_IS_ZERO or name.startswith("latency") else None
        truth = spec["truth"].get(name, absent)
        if truth is None:
            continue
        interval = p.get("ci95_profile") or p.get("ci95")
        hit = inside(interval, truth)
        (out["covered"] if hit else out["missed"]).append(
            f"{name} {p.get('value'):.5g} {interval} truth {truth}")
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=5, help="realisations per family")
    ap.add_argument("--springid", default="target/release/springid")
    ap.add_argument("--out", required=True)
    ap.add_argument("--families", default="point-mass,massless")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rejudge", action="store_true",
                    help="judge the investigations already in --out again (no new runs)")
    args = ap.parse_args()
    out = pathlib.Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    springid = str(pathlib.Path(args.springid).resolve())
    results = []
    for index, family in enumerate(args.families.split(",")):
        rng = np.random.default_rng([args.seed, index])
        for i in range(args.n):
            spec = draw_camera_rig(rng) if family == "camera" else draw_rig(family, rng)
            name = f"{family}-{args.seed}-{i}"
            folder = out / "datasets" / name
            path = out / "fits" / name / "investigation.json"
            start = time.monotonic()
            if args.rejudge:
                if not path.exists():
                    continue
                exit_file = out / "exits" / f"{name}.json"
                # (a study run before exits were kept: a chosen model stands for exit 0)
                code = (json.loads(exit_file.read_text())["exit"] if exit_file.exists()
                        else 0 if json.loads(path.read_text()).get("chosen") else 1)
                stderr = ""
            else:
                gen.write_rig(folder, spec)
                (folder / "TRUTH.toml").rename(out / "datasets" / f"{name}.TRUTH.toml")
                run = subprocess.run(
                    [springid, "investigate", str(folder), "--fits-dir", str(out / "fits"),
                     "--reports-dir", str(out / "reports"), "--quiet", "--force"],
                    capture_output=True, text=True)
                code, stderr = run.returncode, run.stderr
                (out / "exits").mkdir(exist_ok=True)
                (out / "exits" / f"{name}.json").write_text(json.dumps({"exit": code}))
            seconds = time.monotonic() - start
            inv = json.loads(path.read_text()) if path.exists() else {}
            r = judge(inv, code, spec)
            r.update({"name": name, "family": family, "seconds": round(seconds, 1),
                      "truth": spec["truth"], "rig": spec["rig"]})
            if not inv:
                r["error"] = stderr[-2000:]
            results.append(r)
            print(f"{name}: exit {r['exit']} chosen {r['chosen']} ok {r['ok']} "
                  f"covered {len(r['covered'])}/{len(r['covered']) + len(r['missed'])} "
                  f"above-parent {r['above_parent']} (not nested: {r['worse_not_nested']}) {seconds:.0f} s", flush=True)
            for miss in r["missed"]:
                print(f"    missed: {miss}", flush=True)
    n_ok = sum(r["ok"] for r in results)
    n_cov = sum(len(r["covered"]) for r in results)
    n_par = n_cov + sum(len(r["missed"]) for r in results)
    summary = {"realisations": len(results), "adequate_with_every_true_effect": n_ok,
               "parameters": n_par, "covered": n_cov,
               "candidates_above_parent": sum(r["above_parent"] for r in results),
               "not_nested_worse": sum(r["worse_not_nested"] for r in results),
               "results": results}
    (out / "study.json").write_text(json.dumps(summary, indent=1))
    print(f"adequate with every true effect: {n_ok}/{len(results)}; "
          f"true value inside the reported 95 % interval: {n_cov}/{n_par}; "
          f"nested candidates > 6 AIC above their parent: {summary['candidates_above_parent']} "
          f"(not nested and worse: {summary['not_nested_worse']})")


if __name__ == "__main__":
    main()
