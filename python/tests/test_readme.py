"""The README's Python example runs as written (in a scratch folder that
sees the repository's datasets), and the install command it gives is the
one CI uses."""

import os
import re
import subprocess
import sys


def python_section(repo):
    text = (repo / "README.md").read_text()
    return text[text.index("\n## Python\n"):]


def test_readme_example_runs(repo, tmp_path):
    section = python_section(repo)
    install = 'pip install "./python[plot]"'
    assert install in section
    # The line CI installs with: the same requirement, whatever pip's output
    # options (.ci/run passes --quiet between "install" and the path).
    ci = (repo / ".ci" / "run").read_text()
    assert re.search(r'pip install (?:--?[\w-]+ )*"\./python\[plot\]"', ci), ci
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    (tmp_path / "datasets").symlink_to(repo / "datasets")
    env = {**os.environ, "MPLBACKEND": "Agg"}
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "[[Parameters]]" in out.stdout
    assert re.search(r"k = \d+\.\d{3} ± \d+\.\d{3} N/m, converged: True", out.stdout), out.stdout
    # Converged, and said not to be adequate (a linear spring on a stiffening one).
    assert "adequate: False: this model does not explain the data" in out.stdout, out.stdout
    assert "[[Adequacy]] NOT ADEQUATE" in out.stdout
    # Written into the folder it names, not the working folder's root.
    assert not (tmp_path / "residuals.png").exists()
    png = tmp_path / "springid-example" / "residuals.png"
    assert png.stat().st_size > 10_000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
