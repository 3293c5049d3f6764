"""Each result's to_dict() is the document the command line writes for the
same input and options (the binding adds nothing and loses nothing)."""

import json
import pathlib
import subprocess

import pytest

import springid

DATASET = "datasets/craig-2017"


def cli_json(cli, repo, tmp_path, *args):
    out = subprocess.run(
        [cli, *args, "--json", "--fits-dir", str(tmp_path / "fits")]
        + (["--reports-dir", str(tmp_path / "reports")] if args[0] in ("decay", "calibrate") else []),
        cwd=repo,
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(out.stdout)


def test_fit_matches_cli(cli, repo, tmp_path, monkeypatch):
    expected = cli_json(cli, repo, tmp_path, "fit", DATASET, "--model", "design", "--runs", "free-1")
    monkeypatch.chdir(repo)
    result = springid.fit(DATASET, model="design", runs=["free-1"])
    assert result.to_dict() == expected
    assert json.loads(result.to_json()) == expected


def test_fit_options_match_cli(cli, repo, tmp_path, monkeypatch):
    """--fix, --start, --robust and --prior in their Python spelling."""
    expected = cli_json(
        cli, repo, tmp_path, "fit", DATASET, "--model", "design+radial-damping", "--runs", "free-1",
        "--fix", "Ft=5.8", "--start", "k=171", "--robust", "huber:2.5", "--prior", "k=171.4+-0.5",
    )
    monkeypatch.chdir(repo)
    result = springid.fit(
        DATASET, model="design+radial-damping", runs="free-1", fix={"Ft": 5.8}, start={"k": 171.0},
        robust="huber:2.5", priors={"k": (171.4, 0.5)},
    )
    assert result.to_dict() == expected
    assert result["k"].free and not result["Ft"].free


def test_check_matches_cli(cli, repo, monkeypatch):
    out = subprocess.run([cli, "check", DATASET, "--json"], cwd=repo, check=True, capture_output=True, text=True)
    monkeypatch.chdir(repo)
    assert springid.load_dataset(DATASET).to_dict() == json.loads(out.stdout)


def test_calibrate_matches_cli(cli, repo, tmp_path, monkeypatch):
    for extra, kwargs in [([], {}), (["--robust"], {"robust": True})]:
        expected = cli_json(cli, repo, tmp_path, "calibrate", DATASET, *extra, "--force")
        monkeypatch.chdir(repo)
        cal = springid.calibrate(DATASET, **kwargs)
        assert cal.to_dict() == expected
        assert cal.k.value == expected["pull_test"]["k"]["value"]


def test_calibrate_arrays_equal_dataset(repo):
    """The pull test given as arrays gives the dataset's fit; only the points'
    positions differ (rows of the arrays, lines of the file)."""
    ds = springid.load_dataset(repo / DATASET)
    pull = ds.pull_test
    from_arrays = springid.calibrate(pull["force_N"], pull["extension_m"], direction=pull["direction"], mass_kg=1.815).fit
    from_dataset = springid.calibrate(ds).fit
    rows = [p.pop("line") for p in from_arrays["points"]]
    lines = [p.pop("line") for p in from_dataset["points"]]
    assert rows == list(range(1, len(rows) + 1))
    assert lines[0] > 1  # the file has a header (and comments) first
    assert from_arrays == from_dataset


def test_decay_matches_cli(cli, repo, tmp_path, monkeypatch):
    expected = cli_json(cli, repo, tmp_path, "decay", DATASET + "/runs/swing-decay", "--force")
    monkeypatch.chdir(repo)
    result = springid.decay(DATASET, run="swing-decay")
    assert result.to_dict() == expected
    assert result.channel == "angle"
    assert result.refinement_fit is not None
    assert result.prediction is not None and result.prediction.shape == result.time_s.shape


def test_investigate_matches_committed_cli_output(repo, tmp_path, monkeypatch):
    """fits/craig-2017/ and reports/craig-2017/ are the CLI's output, kept
    current by the Rust regeneration test (tests/investigate_craig.rs):
    the investigation's documents and the files it writes are the same."""
    monkeypatch.chdir(repo)
    inv = springid.investigate(DATASET)
    committed = repo / "fits" / "craig-2017"
    assert inv.to_dict() == json.loads((committed / "investigation.json").read_text())
    for label, fit in inv.fits.items():
        assert fit.to_dict() == json.loads((committed / f"{label}.json").read_text()), label
    assert inv.chosen in inv.fits
    assert inv.adequate[inv.chosen]
    assert inv.conclusion in repr(inv)

    written = inv.write(tmp_path / "fits", tmp_path / "reports")
    assert written
    for path in map(pathlib.Path, written):
        kind = path.parent.parent.name  # fits or reports
        committed_file = repo / kind / "craig-2017" / path.name
        assert path.read_bytes() == committed_file.read_bytes(), path.name
    names = {pathlib.Path(p).name for p in written}
    assert {"index.html", "summary.md", "investigation.json"} <= names
    # Rewriting the same results is a no-op; results from other inputs are
    # never replaced without force, and then nothing at all is written.
    inv.write(tmp_path / "fits", tmp_path / "reports")
    summary = tmp_path / "reports" / "craig-2017" / "summary.md"
    summary.write_text("edited")
    first_fit = pathlib.Path(written[0])
    first_fit.unlink()
    with pytest.raises(springid.InputError, match="summary.md"):
        inv.write(tmp_path / "fits", tmp_path / "reports")
    assert not first_fit.exists()
    inv.write(tmp_path / "fits", tmp_path / "reports", force=True)
    assert summary.read_bytes() == (repo / "reports" / "craig-2017" / "summary.md").read_bytes()
