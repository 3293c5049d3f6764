"""Bad input arrives as exceptions that say where and what, as the CLI does."""

import numpy as np
import pytest

import springid

RIG = {"mass_kg": 1.815, "spring_mass_kg": 0.1445, "unstretched_length_m": 0.333, "gravity_m_s2": 9.81}


def test_bad_csv_cell_names_file_line_and_column(dataset_copy):
    csv = dataset_copy / "runs" / "free-1.csv"
    lines = csv.read_text().splitlines(keepends=True)
    data_lines = [i for i, line in enumerate(lines) if line[:1].isdigit()]
    target = data_lines[10]
    cells = lines[target].rstrip("\n").split(",")
    cells[1] = "oops"
    lines[target] = ",".join(cells) + "\n"
    csv.write_text("".join(lines))
    with pytest.raises(springid.DataError) as info:
        springid.load_dataset(dataset_copy)
    err = info.value
    assert isinstance(err, ValueError)
    assert err.file == str(csv)
    assert err.line == target + 1
    assert err.column == "stretch_m"
    assert "oops" in err.message
    assert len(err.problems) == 1 and err.problems[0].line == target + 1
    assert f"{csv}:{target + 1}" in str(err)


def test_every_problem_is_reported_together(dataset_copy):
    (dataset_copy / "runs" / "free-2.toml").write_text('kind = "sideways"\n')
    (dataset_copy / "runs" / "orphan.toml").write_text('kind = "free"\n')
    with pytest.raises(springid.DataError) as info:
        springid.load_dataset(dataset_copy)
    files = sorted(p.file for p in info.value.problems)
    assert files == sorted([str(dataset_copy / "runs" / "free-2.toml"), str(dataset_copy / "runs" / "orphan.toml")])
    assert "2 problems found" in str(info.value)


def test_missing_dataset_is_a_data_error(tmp_path):
    with pytest.raises(springid.DataError) as info:
        springid.load_dataset(tmp_path / "nope")
    assert "not a dataset folder" in info.value.message


def test_array_problems_name_the_index_and_column():
    t = np.arange(100) * 0.01
    r = np.full(100, 0.1)
    r[7] = np.nan
    t[50] = t[49]
    with pytest.raises(springid.DataError) as info:
        springid.fit({"time_s": t, "stretch_m": r}, model="design", rig=RIG)
    messages = {p.column: p.message for p in info.value.problems}
    assert "stretch_m[7]" in messages["stretch_m"] and "not a finite number" in messages["stretch_m"]
    assert "duplicate time stamp time_s[50]" in messages["time_s"]
    assert info.value.file == "<arrays: run>"
    assert info.value.line is None


def test_short_and_mismatched_arrays_are_refused():
    with pytest.raises(springid.DataError, match="only 5 samples"):
        springid.fit((np.arange(5.0), np.zeros(5), None), rig=RIG)
    with pytest.raises(springid.DataError, match="99 samples but time_s has 100"):
        springid.fit((np.arange(100.0), np.zeros(99), None), rig=RIG)


def test_dataframe_with_unknown_column_is_refused_not_dropped():
    pd = pytest.importorskip("pandas")
    frame = pd.DataFrame({"time_s": np.arange(50) * 0.01, "stretch_m": np.zeros(50), "stretch_mm": np.zeros(50)})
    with pytest.raises(springid.InputError, match="stretch_mm"):
        springid.fit(frame, rig=RIG)


def test_arrays_need_a_rig():
    with pytest.raises(springid.InputError, match="rig="):
        springid.fit({"time_s": np.arange(50) * 0.01, "stretch_m": np.zeros(50)})
    with pytest.raises(springid.InputError, match="unknown key 'mass'"):
        springid.fit({"time_s": np.arange(50) * 0.01, "stretch_m": np.zeros(50)}, rig={"mass": 1.0})
    with pytest.raises(springid.DataError) as info:
        springid.fit({"time_s": np.arange(50) * 0.01, "stretch_m": np.zeros(50)}, rig={**RIG, "mass_kg": -1.0})
    assert info.value.column == "rig.mass_kg"


def test_unknown_model_and_parameter(repo):
    with pytest.raises(springid.ModelError, match=r"unknown model 'design\+wobble'"):
        springid.fit(repo / "datasets" / "craig-2017", model="design+wobble")
    with pytest.raises(springid.ModelError, match="kk"):
        springid.fit(repo / "datasets" / "craig-2017", model="design", free=["kk"])
    with pytest.raises(springid.ModelError):
        springid.simulate(repo / "datasets" / "craig-2017" / "rig.toml", "design", {"k": -5.0}, None, [0.0, 1.0])


def test_bad_options(repo):
    ds = springid.load_dataset(repo / "datasets" / "craig-2017")
    with pytest.raises(springid.InputError, match="expected huber or cauchy"):
        springid.fit(ds, robust="tukey")
    with pytest.raises(springid.InputError, match="no run 'free-9'"):
        springid.fit(ds, runs=["free-9"])
    with pytest.raises(springid.InputError, match="positive finite sd"):
        springid.fit(ds, priors={"k": (171.0, 0.0)})
    with pytest.raises(springid.InputError, match="strictly"):
        springid.simulate(ds, "design", None, None, [0.0, 1.0, 1.0])


def test_investigate_refusal_is_an_input_error(repo):
    with pytest.raises(springid.InputError, match="no free run with both channels"):
        springid.investigate(repo / "datasets" / "spring-load-test")


def test_pull_test_problems():
    with pytest.raises(springid.DataError, match="negative force"):
        springid.calibrate([1.0, -2.0, 3.0], [0.0, 0.01, 0.02])
    with pytest.raises(springid.InputError, match="'sideways'"):
        springid.calibrate([1.0, 2.0], [0.0, 0.01], direction=["load", "sideways"])


def test_degree_looking_angles_warn():
    t = np.arange(200) * 0.01
    frame = {"time_s": t, "angle_rad": 30.0 * np.cos(5.0 * t)}
    with pytest.warns(UserWarning, match="look like degrees"):
        with pytest.raises(springid.ModelError):
            springid.fit(frame, model="no-such-model", rig=RIG)


def _silent_frame():
    # The CLI test's silent run (tests/suite/cli_exit_codes.rs): a +-1 noise
    # pattern at the sensors' levels about the static stretch, no motion.
    i = np.arange(3001, dtype=np.uint64)
    e = ((i * np.uint64(2654435761)) % np.uint64(1000)).astype(float) / 500.0 - 1.0
    return {"time_s": i.astype(float) * 0.01, "stretch_m": 0.0696 + 3e-4 * e, "angle_rad": -2e-3 * e}


def test_no_motion_is_refused_as_the_cli_refuses_it(repo, tmp_path):
    # The refusal lives in springid::entry, shared with `springid fit` and
    # `investigate` (exit 1) and springid::identify: no result, so an
    # AnalysisError, not bad input.
    with pytest.raises(springid.AnalysisError, match="no motion above its noise"):
        springid.fit(_silent_frame(), model="design", rig=RIG)
    (tmp_path / "runs").mkdir()
    (tmp_path / "rig.toml").write_text((repo / "datasets" / "craig-2017" / "rig.toml").read_text())
    f = _silent_frame()
    rows = "".join(f"{t:.4f},{r:.6f},{a:.6f}\n" for t, r, a in zip(f["time_s"], f["stretch_m"], f["angle_rad"]))
    (tmp_path / "runs" / "quiet.csv").write_text("time_s,stretch_m,angle_rad\n" + rows)
    with pytest.raises(springid.AnalysisError, match="no motion above its noise"):
        springid.investigate(tmp_path)
