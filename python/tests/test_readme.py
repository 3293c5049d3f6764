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
    assert "pip install ./python" in section
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    (tmp_path / "datasets").symlink_to(repo / "datasets")
    env = {**os.environ, "MPLBACKEND": "Agg"}
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "[[Parameters]]" in out.stdout
    assert re.search(r"k = \d+\.\d{3} ± \d+\.\d{3} N/m, converged: True", out.stdout), out.stdout
    png = tmp_path / "residuals.png"
    assert png.stat().st_size > 10_000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
