"""The Python idiom: the same fit from a Dataset, a DataFrame, a dict of
arrays or a tuple; several runs at once; typed results."""

import numpy as np
import pytest

import springid

RIG = {"mass_kg": 1.815, "spring_mass_kg": 0.1445, "unstretched_length_m": 0.333, "gravity_m_s2": 9.81}


@pytest.fixture(scope="module")
def craig(repo):
    return springid.load_dataset(repo / "datasets" / "craig-2017")


@pytest.fixture(scope="module")
def design_fit(craig):
    return springid.fit(craig, model="design", runs=["free-1"])


def params(result):
    return {name: (p.value, p.std_err) for name, p in result.params.items()}


def test_dataframe_dict_and_tuple_give_the_dataset_fit(craig, design_fit):
    pd = pytest.importorskip("pandas")
    run = craig.run("free-1")
    rig = {**craig.rig}
    assert run.initial == {"r_dot": 0.0, "theta_dot": 0.0}  # released from rest, says its TOML
    frame = pd.DataFrame(run.to_dict())
    from_frame = springid.fit(frame, model="design", rig=rig, initial=run.initial)
    from_dict = springid.fit(run.to_dict(), model="design", rig=rig, initial=run.initial)
    from_tuple = springid.fit((run.time_s, run.stretch_m, run.angle_rad), model="design", rig=rig, initial=run.initial)
    expected = params(design_fit)
    assert params(from_frame) == expected
    assert params(from_dict) == expected
    assert params(from_tuple) == expected
    assert from_frame.initial_states["run"] == design_fit.initial_states["free-1"]


def test_several_runs_by_list_and_dict(craig):
    rig = craig.rig
    runs = [craig.run("free-1").to_dict(), craig.run("free-3").to_dict()]
    initial = {"r_dot": 0.0, "theta_dot": 0.0}
    joint = springid.fit(runs, model="design", rig=rig, initial=initial)
    assert joint.runs == ["run-1", "run-2"]
    named = springid.fit({"a": runs[0], "b": runs[1]}, model="design", rig=rig, initial=initial)
    assert named.runs == ["a", "b"]
    assert named["k"].value == joint["k"].value
    from_dataset = springid.fit(craig, model="design", runs=["free-1", "free-3"])
    assert from_dataset["k"].value == joint["k"].value
    with pytest.raises(springid.InputError, match="name one"):
        joint.residuals("stretch_m")
    assert joint.residuals("stretch_m", run="run-2").shape == (len(craig.run("free-3")),)


def test_fit_result_is_typed(design_fit):
    k = design_fit["k"]
    assert isinstance(k, springid.Parameter)
    assert k.free and k.unit == "N/m"
    lo, hi = k.ci95
    assert lo < k.value < hi
    assert float(k) == k.value
    assert not design_fit["m"].free and design_fit["m"].std_err is None
    assert list(design_fit.params) == design_fit.to_dict()["parameter_order"]
    c = design_fit.correlation
    assert c.shape == (len(design_fit.correlation_order),) * 2
    np.testing.assert_allclose(np.diag(c), 1.0)
    with pytest.raises(KeyError):
        design_fit["kk"]
    text = repr(design_fit)
    assert "[[Parameters]]" in text and "k " in text


def test_residuals_are_measured_minus_predicted(craig, design_fit):
    run = craig.run("free-1")
    np.testing.assert_array_equal(design_fit.time(), run.time_s)
    np.testing.assert_array_equal(design_fit.measured("stretch_m"), run.stretch_m)
    res = design_fit.residuals("stretch_m")
    np.testing.assert_allclose(res, run.stretch_m - design_fit.predicted("stretch_m"), rtol=0, atol=1e-15)
    # The weighted residuals reproduce the reported chi-square (least squares, no robust loss).
    sigma = design_fit.noise
    chi2 = sum(np.sum((design_fit.residuals(c) / sigma[c]) ** 2) for c in ("stretch_m", "angle_rad"))
    assert chi2 == pytest.approx(design_fit.chi_square, rel=1e-6)


def test_decay_of_arrays_and_of_the_dataset_run(craig):
    run = craig.run("swing-decay")
    bare = springid.decay(run.time_s, run.angle_rad, channel="angle", refine=False)
    assert bare.channel == "angle"
    assert bare.refinement_skipped == "--no-refine given"
    d = bare.to_dict()
    from_dataset = springid.decay(craig, run="swing-decay", refine=False).to_dict()
    # Same analysis of the same samples; only the names and input hashes differ.
    assert d["decay"]["methods"] == from_dataset["decay"]["methods"]
    assert d["decay"]["choice"] == from_dataset["decay"]["choice"]
    with pytest.raises(springid.InputError, match="channel="):
        springid.decay(run.time_s, run.angle_rad)
    assert "channel: angle" in repr(bare)


def test_simulation_round_trips_into_a_fit():
    t = np.arange(0.0, 30.0, 0.01)
    sim = springid.simulate(RIG, "design", {"k": 172.8, "Ft": 5.71}, {"r": 0.115, "theta": 0.021}, t)
    result = springid.fit(sim.to_dict(), model="design", rig=RIG, initial={"r_dot": 0.0, "theta_dot": 0.0},
                          noise={"stretch_m": 1e-4, "angle_rad": 1e-3})
    assert result["k"].value == pytest.approx(172.8, rel=1e-6)
    assert len(sim) == t.size
    assert "Simulation of design" in repr(sim)


def test_model_introspection():
    assert "spring-mass" in springid.model_switches()
    names = [name for name, _unit, _rig in springid.model_parameters("truth")]
    assert names[:5] == ["k", "Ft", "c_r", "c_theta", "tau_c"]


def test_dataset_accessors(craig):
    assert craig.name == "craig-2017"
    assert craig.rig["mass_kg"] == 1.815
    assert craig.run_names == [r.name for r in craig.runs]
    free1 = craig.run("free-1")
    assert free1.kind == "free" and free1.time_s.dtype == np.float64
    assert craig.run("swing-decay").stretch_m is None
    assert len(craig.pull_test["force_N"]) == len(craig.pull_test["direction"])
