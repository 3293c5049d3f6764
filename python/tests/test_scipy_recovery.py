"""Recovery of parameters from runs made by an independent implementation:
SciPy's solve_ivp (DOP853) of the equations written out in MODEL.md, with
noise of the size the shipped rig's sensors have. The fitter never sees this
code; agreement means the Rust model, integrator and fitter agree with the
documents' equations as written here.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import springid

RIG = {"mass_kg": 1.815, "spring_mass_kg": 0.1445, "unstretched_length_m": 0.333, "gravity_m_s2": 9.81}


def truth_rhs(k, ft, c_r, c_theta, m, m_s, l, g):
    """MODEL.md truth model without Coulomb friction (m_s = c_r = c_theta = 0: the design model).

    M r'' - M L theta'^2 + k r + Ft - mu g cos(theta) + c_r r' = 0
    M L^2 theta'' + 2 M L r' theta' + mu g L sin(theta) + c_theta theta' = 0
    with L = l + r, M = m + m_s/3, mu = m + m_s/2.
    """
    big_m = m + m_s / 3.0
    mu = m + m_s / 2.0

    def rhs(_t, x):
        r, th, rd, thd = x
        length = l + r
        rdd = (big_m * length * thd**2 - k * r - ft + mu * g * math.cos(th) - c_r * rd) / big_m
        thdd = -(2.0 * big_m * length * rd * thd + mu * g * length * math.sin(th) + c_theta * thd) / (
            big_m * length**2
        )
        return [rd, thd, rdd, thdd]

    return rhs


def make_run(rhs, r0, theta0, duration=60.0, rate=100.0, sigma_r=3e-4, sigma_theta=2e-3, seed=1):
    t = np.arange(0.0, duration + 0.5 / rate, 1.0 / rate)
    sol = solve_ivp(rhs, (0.0, t[-1]), [r0, theta0, 0.0, 0.0], method="DOP853", t_eval=t, rtol=1e-11, atol=1e-13)
    assert sol.success, sol.message
    rng = np.random.default_rng(seed)
    r = sol.y[0] + rng.normal(0.0, sigma_r, t.size)
    theta = sol.y[1] + rng.normal(0.0, sigma_theta, t.size)
    return t, r, theta


def test_design_model_run_recovers_k_within_0_2_percent():
    k_true, ft_true = 172.8, 5.71
    rhs = truth_rhs(k_true, ft_true, 0.0, 0.0, RIG["mass_kg"], 0.0, RIG["unstretched_length_m"], RIG["gravity_m_s2"])
    t, r, theta = make_run(rhs, r0=0.115, theta0=0.021)
    result = springid.fit(
        {"time_s": t, "stretch_m": r, "angle_rad": theta},
        model="design",
        rig=RIG,
        initial={"r_dot": 0.0, "theta_dot": 0.0},
    )
    assert result.converged, result.termination
    k = result.params["k"]
    assert abs(k.value - k_true) / k_true < 0.002, k
    # The interval is honest: the truth lies within 4 standard errors.
    assert abs(k.value - k_true) < 4 * k.std_err, k
    ft = result.params["Ft"]
    assert abs(ft.value - ft_true) < 4 * ft.std_err, ft
    # The noise was white with known sigma: chi-square per sample near 1.
    assert 0.9 < result.reduced_chi_square < 1.1
    residual = result.residuals("stretch_m")
    assert abs(np.std(residual) - 3e-4) < 0.2 * 3e-4


def test_dissipative_truth_run_recovers_k_and_damping():
    """Spring mass, radial and pivot viscous damping on; the second
    experiment of the documents (theta0 = -0.274 rad, r0 = 0.046 m)."""
    truth = {"k": 171.4, "Ft": 5.83, "c_r": 0.138, "c_theta": 0.01}
    rhs = truth_rhs(
        truth["k"], truth["Ft"], truth["c_r"], truth["c_theta"],
        RIG["mass_kg"], RIG["spring_mass_kg"], RIG["unstretched_length_m"], RIG["gravity_m_s2"],
    )
    t, r, theta = make_run(rhs, r0=0.046, theta0=-0.274, seed=2)
    import pandas as pd

    frame = pd.DataFrame({"time_s": t, "stretch_m": r, "angle_rad": theta})
    result = springid.fit(
        frame,
        model="design+spring-mass+radial-damping+pivot-viscous",
        rig=RIG,
        initial={"r_dot": 0.0, "theta_dot": 0.0},
    )
    assert result.converged, result.termination
    assert abs(result["k"].value - truth["k"]) / truth["k"] < 0.002, result["k"]
    for name, value in truth.items():
        p = result[name]
        assert p.free
        assert abs(p.value - value) < 4 * p.std_err, (name, p)


def test_simulate_agrees_with_scipy():
    """springid.simulate and solve_ivp integrate the same equations: they agree
    to far below the sensors' noise (1e-7 m, 1e-7 rad) over 20 s."""
    params = {"k": 171.4, "Ft": 5.83, "c_r": 0.138, "c_theta": 0.01, "tau_c": 0.0}
    t = np.linspace(0.0, 20.0, 2001)
    sim = springid.simulate(RIG, "truth", params, {"r": 0.046, "theta": -0.274}, t, rtol=1e-11)
    rhs = truth_rhs(171.4, 5.83, 0.138, 0.01, RIG["mass_kg"], RIG["spring_mass_kg"], RIG["unstretched_length_m"], RIG["gravity_m_s2"])
    sol = solve_ivp(rhs, (0.0, 20.0), [0.046, -0.274, 0.0, 0.0], method="DOP853", t_eval=t, rtol=1e-12, atol=1e-14)
    assert np.max(np.abs(sim.stretch_m - sol.y[0])) < 1e-7
    assert np.max(np.abs(sim.angle_rad - sol.y[1])) < 1e-7
    assert sim.states.shape == (t.size, 4)
    np.testing.assert_array_equal(sim.states[:, 2], sim.stretch_rate_m_s)


def test_simulate_rest_at_static_stretch_stays_there():
    """Default initial state: r at the static stretch (mu g - Ft)/k, at rest: nothing moves."""
    t = np.linspace(0.0, 5.0, 51)
    sim = springid.simulate(RIG, "design", {"k": 172.8, "Ft": 5.71}, None, t)
    rs = (RIG["mass_kg"] * RIG["gravity_m_s2"] - 5.71) / 172.8
    assert np.max(np.abs(sim.stretch_m - rs)) < 1e-12
    assert np.max(np.abs(sim.angle_rad)) == 0.0
