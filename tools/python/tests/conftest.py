"""What the tests share: the built command, the bundled sample, recordings
made by `bcg synth`, and the command's files read back at full precision."""

import csv
import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

SOURCE_DIR = Path(os.environ.get("BCG_SOURCE_DIR", Path(__file__).resolve().parents[3]))
EXECUTABLE = Path(os.environ.get("BCG_EXECUTABLE", SOURCE_DIR / "build" / "bin" / "bcg"))
SAMPLE = SOURCE_DIR / "samples" / "synthetic-10min.flac"


def pytest_configure(config):
    config.addinivalue_line("markers", "timing: measures wall time; run alone on the machine")


def run_cli(*args, check=True):
    """`bcg ARGS...`: the completed process (text output)."""
    done = subprocess.run([str(EXECUTABLE), *map(str, args)], capture_output=True, text=True)
    if check and done.returncode != 0:
        raise AssertionError(f"bcg {' '.join(map(str, args))} failed ({done.returncode}): {done.stderr}")
    return done


def cli_error(*args):
    """The command's one-line refusal without its `bcg: ` prefix, and its exit code."""
    done = run_cli(*args, check=False)
    assert done.returncode in (1, 2), done
    line = done.stderr.strip()
    assert line.startswith("bcg: ") and "\n" not in line, line
    return line[len("bcg: "):], done.returncode


def read_csv(path):
    """A CSV the command wrote: {column: array}; numbers parsed exactly
    (Python's float reads the shortest round-trip text back to the same
    double), empty cells as NaN, other text kept as str."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    columns = {}
    for k, name in enumerate(header):
        cells = [row[k] for row in body]
        try:
            columns[name] = np.array([float(c) if c != "" else math.nan for c in cells])
        except ValueError:
            columns[name] = np.array(cells, dtype=str)
    return columns


def read_json(path):
    with open(path) as f:
        return json.load(f)


def assert_columns_equal(actual, expected, rtol=0.0, atol=0.0):
    """Same columns in the same order; numbers equal (NaN where NaN), or within the tolerance."""
    assert list(actual) == list(expected)
    for name in expected:
        a, e = np.asarray(actual[name]), np.asarray(expected[name])
        assert a.shape == e.shape, name
        if e.dtype.kind in "US":
            assert a.tolist() == e.tolist(), name
        elif rtol == 0.0 and atol == 0.0:
            assert np.array_equal(a.astype(float), e, equal_nan=True), name
        else:
            np.testing.assert_allclose(a.astype(float), e, rtol=rtol, atol=atol, equal_nan=True, err_msg=name)


@pytest.fixture(scope="session")
def sample():
    if not SAMPLE.exists():
        pytest.skip(f"{SAMPLE} is missing")
    return str(SAMPLE)


@pytest.fixture(scope="session")
def synth(tmp_path_factory):
    """A 3-minute synthetic recording (FLAC with its sidecar) and the same as WAV (float32 volts)."""
    folder = tmp_path_factory.mktemp("synth")
    flac, wav = folder / "short.flac", folder / "short.wav"
    run_cli("synth", "--out", flac, "--minutes", 3, "--seed", 5)
    run_cli("synth", "--out", wav, "--minutes", 3, "--seed", 5)
    return {"flac": str(flac), "wav": str(wav)}


@pytest.fixture(scope="session")
def sample_cli(sample, tmp_path_factory):
    """`bcg process` of the sample, with epochs: the folder it wrote."""
    out = tmp_path_factory.mktemp("cli") / "sample"
    run_cli("process", sample, "--epoch-s", 120, "--out", out)
    return out
