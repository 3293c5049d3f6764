"""A fit result in a notebook: its own verdict on the runs it fitted, the
text report (as lmfit's fit_report), the rich display, DataFrames and a plot.
The verdict is the command line's (test_cli_agreement compares the whole
document); here its meaning is checked on the shipped stiffening spring."""

import numpy as np
import pytest

import springid

DATASET = "datasets/craig-2017"


@pytest.fixture(scope="module")
def linear_on_stiffening(repo):
    # The truth model has a linear spring; the rig's spring stiffens.
    return springid.fit(str(repo / DATASET), model="truth", runs=["free-1"])


@pytest.fixture(scope="module")
def chosen(repo):
    # The investigation's choice with its options: the cubic spring, the
    # ultrasonic sensor's latency, a robust loss against its drop-outs.
    return springid.fit(str(repo / DATASET), model="truth+spring-cubic", latency=["stretch_m"], robust="huber")


def test_a_wrong_model_says_it_does_not_explain_the_data(linear_on_stiffening):
    r = linear_on_stiffening
    assert r.converged  # converged is not right:
    assert r.adequate is False
    assert "does not explain the data" in r.verdict
    assert "springid investigate" in r.verdict
    # Its tight intervals hold only if the model were right.
    assert r["k"].std_err is not None
    assert r.adequacy["intervals_conditional_on_model"] is True
    assert "conditional on the model" in r.verdict
    failed = [c for c in r.adequacy["channels"] if not c["assessment"]["verdict"]["adequate"]]
    assert failed and r.adequacy["reasons"]


def test_the_chosen_model_is_adequate(chosen):
    assert chosen.adequate is True
    assert chosen.adequacy["verdict"] == "adequate"
    assert not chosen.adequacy["reasons"]
    assert {c["run"] for c in chosen.adequacy["channels"]} == set(chosen.runs)
    # The judged chi-square of each channel is at the noise floor.
    for c in chosen.adequacy["channels"]:
        assert 0.8 < c["assessment"]["statistics"]["chi_square"]["reduced"] < 1.2


def test_fit_report_is_the_text_and_ends_with_the_verdict(linear_on_stiffening):
    r = linear_on_stiffening
    text = r.fit_report()
    assert text == repr(r)
    assert text.index("[[Parameters]]") < text.index("[[Adequacy]] NOT ADEQUATE")
    assert text.rstrip().endswith(r.verdict)


def test_html_shows_the_parameters_and_the_verdict(linear_on_stiffening, chosen):
    html = linear_on_stiffening._repr_html_()
    assert "<table" in html and "Not adequate" in html
    for name in linear_on_stiffening.params:
        assert f"<td>{name}</td>" in html
    assert "Adequate." in chosen._repr_html_()


def test_dataframes_hold_the_results_numbers(linear_on_stiffening):
    pytest.importorskip("pandas")
    r = linear_on_stiffening
    params = r.to_dataframe()
    assert list(params.index) == list(r.params)
    for name, p in r.params.items():
        assert params.loc[name, "value"] == p.value
    res = r.to_dataframe("residuals")
    assert set(res["channel"]) == {"stretch_m", "angle_rad"}
    for channel, rows in res.groupby("channel"):
        np.testing.assert_array_equal(rows["residual"].to_numpy(), r.residuals(channel))
        np.testing.assert_array_equal(rows["time_s"].to_numpy(), r.time())
        sigma = r.to_dict()["noise_per_run"]["free-1"][channel]
        np.testing.assert_allclose(rows["residual_sigma"].to_numpy() * sigma, rows["residual"].to_numpy(), rtol=1e-12)
    with pytest.raises(ValueError):
        r.to_dataframe("bogus")


def test_plot_draws_measured_predicted_and_residuals(linear_on_stiffening, chosen, tmp_path):
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    fig = linear_on_stiffening.plot()
    assert len(fig.axes) == 4  # two channels, data above residuals
    assert "not adequate" in fig._suptitle.get_text()
    path = tmp_path / "fit.png"
    fig.savefig(path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # A fit of two runs needs the run named.
    with pytest.raises(ValueError):
        chosen.plot()
    assert len(chosen.plot("free-2").axes) == 4
