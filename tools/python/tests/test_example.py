"""The example script runs on the bundled sample and draws its figure."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "sample_walkthrough.py"


def test_the_example_runs(sample, tmp_path):
    pytest.importorskip("matplotlib")
    figure = tmp_path / "sample.png"
    done = subprocess.run([sys.executable, str(EXAMPLE), sample, "--out", str(figure)], capture_output=True, text=True,
                          env={**os.environ, "MPLBACKEND": "Agg"}, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "correlation f_A" in done.stdout
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
