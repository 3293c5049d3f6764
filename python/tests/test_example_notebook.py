"""The example notebook (examples/fit_in_a_notebook.ipynb) runs from a clean
kernel, writes only into the folder it names, and says what it should: the
linear spring on the stiffening one converges and is not adequate, the
investigation's choice is adequate and its 95 % interval of k holds the true
value of TRUTH.toml (read here, not from the notebook's own words)."""

import re
import tomllib

import nbformat
from nbclient import NotebookClient

NOTEBOOK = "examples/fit_in_a_notebook.ipynb"


def stream_text(cell):
    return "".join(o.get("text", "") for o in cell.outputs if o.output_type == "stream")


def test_example_notebook_runs_and_its_outputs_hold(repo, tmp_path):
    nb = nbformat.read(repo / NOTEBOOK, as_version=4)
    # A scratch folder that sees the repository's datasets, as test_readme does.
    (tmp_path / "datasets").symlink_to(repo / "datasets")
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    code = [c for c in nb.cells if c.cell_type == "code"]
    for c in code:
        assert not [o for o in c.outputs if o.output_type == "error"], c.source

    wrong = stream_text(code[1])
    assert "converged: True" in wrong, wrong
    assert "adequate: False: this model does not explain the data" in wrong, wrong

    chosen = stream_text(code[2])
    assert "adequate: True" in chosen, chosen
    truth = tomllib.loads((repo / "datasets" / "craig-2017" / "TRUTH.toml").read_text())["parameters"]
    for name, key in [("k", "k_N_per_m"), ("k3", "k3_N_per_m3")]:
        m = re.search(rf"^{name} = \S+ \S+, 95 % interval \[([^,]+), ([^\]]+)\]", chosen, re.M)
        assert m, chosen
        lo, hi = float(m.group(1)), float(m.group(2))
        assert lo <= truth[key] <= hi, (name, lo, hi, truth[key])
    # An interval that says something: k to within 0.2 % of its value.
    m = re.search(r"^k = \S+ N/m, 95 % interval \[([^,]+), ([^\]]+)\]", chosen, re.M)
    assert float(m.group(2)) - float(m.group(1)) < 0.002 * truth["k_N_per_m"]

    # The parameter table displays as HTML with the stiffness in it.
    shown = [o for o in code[3].outputs if o.output_type == "execute_result"]
    assert shown and "<table" in shown[0]["data"]["text/html"]
    assert ">k<" in shown[0]["data"]["text/html"]

    # The figure is written into the folder the notebook names, not the root.
    png = tmp_path / "springid-notebook" / "free-1.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (tmp_path / "free-1.png").exists()
