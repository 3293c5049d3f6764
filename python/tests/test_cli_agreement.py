"""Each result's to_dict() is the document the command line writes for the
same input and options (the binding adds nothing and loses nothing)."""

import json
import pathlib
import subprocess

import pytest

import springid

DATASET = "datasets/craig-2017"


ENVELOPE = ("schema_version", "kind", "made_from")


def without_envelope(doc):
    """The result a document carries: the envelope describes the file the
    command wrote (format version, kind, a fingerprint of the command line)."""
    return {k: v for k, v in doc.items() if k not in ENVELOPE}


def cli_json(cli, repo, tmp_path, *args):
    out = subprocess.run(
        [cli, *args, "--json", "--fits-dir", str(tmp_path / "fits")]
        + (["--reports-dir", str(tmp_path / "reports")] if args[0] in ("decay", "calibrate") else []),
        cwd=repo,
        capture_output=True,
        text=True,
    )
    # A fit of a model that does not explain the data exits 1 with its
    # document printed; anything else must succeed.
    allowed = (0, 1) if args[0] == "fit" else (0,)
    assert out.returncode in allowed, out.stderr
    return without_envelope(json.loads(out.stdout))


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
    doc = json.loads(out.stdout)
    assert (doc["schema_version"], doc["kind"]) == (1, "check")
    monkeypatch.chdir(repo)
    assert springid.load_dataset(DATASET).to_dict() == without_envelope(doc)


def test_calibrate_matches_cli(cli, repo, tmp_path, monkeypatch):
    for extra, kwargs in [([], {}), (["--robust"], {"robust": True})]:
        expected = cli_json(cli, repo, tmp_path, "calibrate", DATASET, *extra, "--force")
        monkeypatch.chdir(repo)
        cal = springid.calibrate(DATASET, **kwargs)
        assert cal.to_dict() == expected
        assert cal.k.value == expected["pull_test"]["k"]["value"] == expected["estimates"]["k"]["value"]


def test_calibrate_arrays_equal_dataset(repo):
    """The pull test given as arrays gives the dataset's fit; only the points'
    positions differ (rows of the arrays, lines of the file)."""
    ds = springid.load_dataset(repo / DATASET)
    pull = ds.pull_test
    from_arrays = springid.calibrate(pull["force_N"], pull["extension_m"], direction=pull["direction"], mass_kg=1.815, spring_mass_kg=0.1445).fit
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


def test_investigate_matches_cli(cli, repo, tmp_path, monkeypatch):
    """The investigation's documents and the files Investigation.write puts
    down are those `springid investigate` writes, byte for byte (envelope,
    fingerprint and the report's resonance section included); only the
    manifest differs, as it lists where the files were written."""
    cli_out = tmp_path / "cli"
    subprocess.run(
        [cli, "investigate", DATASET, "--fits-dir", str(cli_out / "fits"), "--reports-dir", str(cli_out / "reports")],
        cwd=repo, check=True, capture_output=True,
    )
    monkeypatch.chdir(repo)
    inv = springid.investigate(DATASET)
    expected = cli_out / "fits" / "craig-2017"
    assert inv.to_dict() == without_envelope(json.loads((expected / "investigation.json").read_text()))
    for label, fit in inv.fits.items():
        assert fit.to_dict() == without_envelope(json.loads((expected / f"{label}.json").read_text())), label
    assert "resonance" in (cli_out / "reports" / "craig-2017" / "summary.md").read_text().lower()
    assert inv.chosen in inv.fits
    assert inv.adequate[inv.chosen]
    assert inv.conclusion in repr(inv)
    # One judge: `springid.judge` (verdict-check's judge) reaches the climb's
    # verdict on the first model and on the chosen one, each fitted from the
    # climb's own estimates of it.
    steps = inv.to_dict()["steps"]
    for step in (steps[0], steps[-1]):
        spec = step["spec"]
        start = {n: p["value"] for n, p in step["fit"]["parameters"].items() if p["free"]}
        verdict = springid.judge(
            DATASET,
            spec["model"],
            start=start,
            held=dict(spec.get("held", [])),
            stretch_latency=spec["stretch_latency"],
        )
        assert verdict["adequate"] == step["adequate"], (spec, verdict["reasons"])

    py_out = tmp_path / "py"
    written = inv.write(py_out / "fits", py_out / "reports")
    manifests = [pathlib.Path(d) / "craig-2017" / ".springid-manifest-investigate.json" for d in ("fits", "reports")]
    cli_files = sorted(p.relative_to(cli_out) for p in cli_out.rglob("*") if p.is_file())
    assert all(m in cli_files for m in manifests)
    assert sorted(pathlib.Path(p).relative_to(py_out) for p in written) == [f for f in cli_files if f not in manifests]
    for rel in cli_files:
        if rel in manifests:
            name = lambda root, f: pathlib.Path(f).relative_to(root.resolve()) if pathlib.Path(f).is_absolute() else pathlib.Path(f)
            listed = lambda root: sorted(name(root, f) for f in json.loads((root / rel).read_text())["files"])
            assert listed(py_out) == listed(cli_out)
            continue
        assert (py_out / rel).read_bytes() == (cli_out / rel).read_bytes(), rel
    # Rewriting the same results is a no-op; results from other inputs are
    # never replaced without force, and then nothing at all is written.
    inv.write(py_out / "fits", py_out / "reports")
    summary = py_out / "reports" / "craig-2017" / "summary.md"
    summary.write_text("edited")
    first_fit = pathlib.Path(written[0])
    first_fit.unlink()
    with pytest.raises(springid.InputError, match="summary.md"):
        inv.write(py_out / "fits", py_out / "reports")
    assert not first_fit.exists()
    inv.write(py_out / "fits", py_out / "reports", force=True)
    assert summary.read_bytes() == (cli_out / "reports" / "craig-2017" / "summary.md").read_bytes()
