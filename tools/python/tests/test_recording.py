"""bcg.read: the channels, rates, units and metadata `bcg info` reports,
the samples as views of the recording's memory."""

import json

import numpy as np
import pytest

import bcg
from conftest import run_cli


def test_read_gives_what_bcg_info_says(sample):
    info = json.loads(run_cli("info", sample, "--json").stdout)
    recording = bcg.read(sample)
    assert list(recording.channels) == [c["name"] for c in info["channels"]]
    for c in info["channels"]:
        samples = recording.channels[c["name"]]
        assert samples.dtype == np.float64 and samples.shape == (c["samples"],)
        assert recording.rates_hz[c["name"]] == c["rate_hz"]
        assert recording.units[c["name"]] == c["unit"]
        assert int(np.isnan(samples).sum()) == c["nan"]
    assert recording.duration_s == pytest.approx(info["duration_s"])
    assert recording.metadata["subject_mass_kg"] == 78.0  # the sidecar's mass_kg
    assert len(recording.sha256) == 64


def test_channels_are_read_only_views(sample):
    recording = bcg.read(sample, only=["acc_y", "pulse"])
    assert list(recording.channels) == ["acc_y", "pulse"]
    acc = recording.channel("acc_y")
    assert not acc.flags.owndata and not acc.flags.writeable
    with pytest.raises(ValueError):
        acc[0] = 1.0
    assert recording.channel("2") is recording.channels["pulse"]  # 1-based index among those read
    del recording
    assert np.isfinite(acc).all()  # the view keeps the recording's memory alive


def test_unnamed_channels_take_the_names_given(synth, tmp_path):
    # A WAV without its sidecar has no names: --channels gives them.
    bare = tmp_path / "bare.wav"
    bare.write_bytes(open(synth["wav"], "rb").read())
    recording = bcg.read(bare, channels="a,b,c,d")
    assert list(recording.channels) == ["a", "b", "c", "d"]
    assert list(bcg.read(bare, channels=["w", "x", "y", "z"]).channels) == ["w", "x", "y", "z"]


def test_frames_with_pandas(synth):
    pytest.importorskip("pandas")
    frame = bcg.read(synth["flac"]).to_pandas()
    assert frame.index.name == "t_s" and list(frame.columns) == ["acc_x", "acc_y", "acc_z", "pulse"]
    simulation = bcg.simulate(cycles=2)
    series = simulation.to_pandas()
    assert list(series.columns) == list(simulation.series) and len(series) == len(simulation.series["time_s"])
