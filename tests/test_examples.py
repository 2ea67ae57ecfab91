"""The numbered example scripts run (their docstrings are their documentation)."""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("[0-9][0-9]_*.py"))


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.name)
def test_example_runs(script, tmp_path):
    args = {"01_animal.py": ["cat", str(tmp_path)], "02_walk_and_check.py": ["dog", "0.2"],
            "03_export.py": ["wolf", str(tmp_path)], "04_morphology.py": [str(tmp_path)], "05_batch.py": ["60", "0.15"]}[script.name]
    p = subprocess.run([sys.executable, str(script), *args], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    assert p.stdout.strip()
