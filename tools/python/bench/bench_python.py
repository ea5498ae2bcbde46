#!/usr/bin/env python3
"""What calling bcg from Python costs, against the same work in C++.

    PYTHONPATH=build/python python3 tools/python/bench/bench_python.py [--repeats 20]

For each call: the median wall time of the Python call, the median time the
C++ library call took inside it (acquisition::read and dsp::run, or
model::simulate, timed in C++ on the steady clock), and their difference, the
per-call overhead: argument conversion, summary.json's composition, the
result's numpy arrays and dicts, the package's Python code. Then `bcg process`
itself (the command, started afresh: its wall time, whose pipeline is the
same read and dsp::run) against bcg.process of the same recording's arrays.
"""

import argparse
import os
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import bcg

ROOT = Path(__file__).resolve().parents[3]
SAMPLE = ROOT / "samples" / "synthetic-10min.flac"
EXECUTABLE = Path(os.environ.get("BCG_EXECUTABLE", ROOT / "build" / "bin" / "bcg"))


def measure(call, repeats):
    """Median wall time of call() and of the C++ time it reports."""
    walls, engines = [], []
    call()  # warm-up
    for _ in range(repeats):
        start = time.perf_counter()
        handle = call()
        walls.append(time.perf_counter() - start)
        engines.append(handle._handle.engine_seconds if handle is not None else 0.0)
    return statistics.median(walls), statistics.median(engines)


def row(name, wall, engine):
    print(f"{name:<46} {1e3 * wall:9.3f} {1e3 * engine:9.3f} {1e3 * (wall - engine):9.3f}")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    n = args.repeats

    recording = bcg.read(SAMPLE)
    acc, ref = recording.channels["acc_y"], recording.channels["pulse"]
    print(f"{'call (median of ' + str(n) + ')':<46} {'wall ms':>9} {'C++ ms':>9} {'overhead':>9}")
    row("bcg.process(recording)  10 min, 1 kHz", *measure(lambda: bcg.process(recording), n))
    row("bcg.process(acc=, ref=, fs=) the same arrays", *measure(lambda: bcg.process(acc=acc, ref=ref, fs=1000.0,
                                                                                    unit="V"), n))
    acc32, ref32 = acc.astype("float32"), ref.astype("float32")
    row("bcg.process(acc=, ref=) float32: copied first", *measure(lambda: bcg.process(acc=acc32, ref=ref32, fs=1000.0,
                                                                                     unit="V"), n))
    row("bcg.process(path)  read + pipeline", *measure(lambda: bcg.process(str(SAMPLE)), n))
    row("bcg.simulate(cycles=1, dt=0.01)", *measure(lambda: bcg.simulate(cycles=1, dt=0.01), n))
    row("bcg.simulate()  8 cycles", *measure(lambda: bcg.simulate(), max(3, n // 4)))
    trivial = []
    for _ in range(1000):
        start = time.perf_counter()
        bcg.parameters()
        trivial.append(time.perf_counter() - start)
    print(f"{'bcg.parameters()  (no engine work)':<46} {1e3 * statistics.median(trivial):9.3f}")

    if EXECUTABLE.exists():
        walls = []
        with tempfile.TemporaryDirectory() as folder:
            for k in range(max(3, n // 4)):
                out = Path(folder) / f"run{k}"
                start = time.perf_counter()
                subprocess.run([str(EXECUTABLE), "process", str(SAMPLE), "--out", str(out)], check=True,
                               stdout=subprocess.DEVNULL)
                walls.append(time.perf_counter() - start)
        print(f"{'bcg process (the command, whole run)':<46} {1e3 * statistics.median(walls):9.3f}")


if __name__ == "__main__":
    main()
