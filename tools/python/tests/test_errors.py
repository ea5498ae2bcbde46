"""Every refusal is a bcg.Error with the command line's message (its stderr
line without `bcg: `), kind and fields."""

import pickle

import numpy as np
import pytest

import bcg
from conftest import cli_error


def assert_same_refusal(error, message, exit_code):
    assert str(error) == message
    assert error.exit_code == exit_code
    assert error.kind == ("usage" if exit_code == 2 else "bad_data")
    composed = (error.where + ": " if error.where else "") + "found " + error.found
    if error.expected:
        composed += "; expected " + error.expected
    assert composed == message


def test_a_missing_file(tmp_path):
    missing = str(tmp_path / "no-such-recording.flac")
    message, code = cli_error("process", missing, "--out", tmp_path / "out")
    with pytest.raises(bcg.Error) as raised:
        bcg.process(missing)
    assert_same_refusal(raised.value, message, code)
    with pytest.raises(bcg.Error) as raised:
        bcg.read(missing)
    assert str(raised.value) == message
    assert not (tmp_path / "out").exists()


def test_an_unknown_channel(sample, tmp_path):
    message, code = cli_error("process", sample, "--acc", "acc_w", "--out", tmp_path / "out")
    with pytest.raises(bcg.Error) as raised:
        bcg.process(sample, acc="acc_w")
    assert_same_refusal(raised.value, message, code)
    assert "acc_w" in raised.value.found and "acc_y" in raised.value.expected


def test_a_bad_pipeline_setting(sample, tmp_path):
    for cli_args, keyword in ((["--set", "dsp.low_hz=fast"], {"low_hz": "fast"}),
                              (["--set", "dsp.no_such_key=1"], {"no_such_key": 1}),
                              (["--set", "dsp.amplitude_rule=maybe"], {"amplitude_rule": "maybe"}),
                              (["--ref-kind", "ppg"], {"ref_kind": "ppg"})):
        message, code = cli_error("process", sample, *cli_args, "--out", tmp_path / "out")
        with pytest.raises(bcg.Error) as raised:
            bcg.process(sample, **keyword)
        assert_same_refusal(raised.value, message, code)


def test_a_bad_setting_value_the_pipeline_refuses(sample, tmp_path):
    message, code = cli_error("process", sample, "--set", "dsp.min_beat_s=2", "--out", tmp_path / "out")
    with pytest.raises(bcg.Error) as raised:
        bcg.process(sample, min_beat_s=2)
    assert_same_refusal(raised.value, message, code)


def test_a_bad_model_parameter(tmp_path):
    for cli_args, keywords in ((["--set", "qL=strong"], {"qL": "strong"}),
                               (["--set", "qX=1"], {"qX": 1}),
                               (["--set", "Tc=-1"], {"Tc": -1}),
                               (["--preset", "hfref:x"], {"preset": "hfref:x"})):
        message, code = cli_error("simulate", *cli_args, "--out", tmp_path / "out")
        with pytest.raises(bcg.Error) as raised:
            bcg.simulate(**keywords)
        assert_same_refusal(raised.value, message, code)


def test_arrays_that_cannot_be_processed():
    rng = np.random.default_rng(1)
    with pytest.raises(bcg.Error) as raised:
        bcg.process(acc=np.zeros((10, 2)), ref=np.zeros(10), fs=1000)
    assert raised.value.where == "acc" and raised.value.kind == "usage"
    with pytest.raises(bcg.Error) as raised:
        bcg.process(acc=rng.normal(size=1000), ref=rng.normal(size=1000))
    assert raised.value.where == "fs"
    with pytest.raises(bcg.Error) as raised:
        bcg.process(acc=np.ones(60_000), ref=rng.normal(size=60_000), fs=1000)
    assert raised.value.where == "channel 'acc'" and "flat" in raised.value.found
    with pytest.raises(bcg.Error) as raised:
        bcg.process(acc=rng.normal(size=60_000), ref=rng.normal(size=50_000), fs=1000)
    assert raised.value.where == "channel 'ref'" and raised.value.kind == "bad_data"


def test_reading_options_belong_to_read(synth):
    recording = bcg.read(synth["flac"])
    with pytest.raises(bcg.Error) as raised:
        bcg.process(recording, fs=500)
    assert raised.value.where == "fs" and raised.value.kind == "usage"


def test_the_error_survives_pickling():
    error = bcg.Error("x: found y; expected z", "usage", "x", "y", "z")
    again = pickle.loads(pickle.dumps(error))
    assert (str(again), again.kind, again.where, again.found, again.expected) == ("x: found y; expected z", "usage",
                                                                                   "x", "y", "z")
    assert isinstance(again, Exception)
