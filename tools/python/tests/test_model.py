"""bcg.simulate, compare, sensitivity and fit against the commands' files."""

import numpy as np
import pytest

import bcg
from conftest import assert_columns_equal, read_csv, read_json, run_cli


@pytest.mark.parametrize("cli_args, keywords", [
    ([], {}),
    (["--preset", "hfpef:30", "--set", "qL=3.77", "--cycles", "5"], {"preset": "hfpef:30", "qL": 3.77, "cycles": 5}),
    (["--steady"], {"steady": True}),
])
def test_simulate_gives_metrics_json_and_simulation_csv(tmp_path, cli_args, keywords):
    out = tmp_path / "sim"
    run_cli("simulate", *cli_args, "--out", out)
    sim = bcg.simulate(**keywords)
    assert sim.metrics == read_json(out / "metrics.json")
    assert_columns_equal(sim.series, read_csv(out / "simulation.csv"))


def test_parameters_from_a_file_and_a_dict(tmp_path):
    out = tmp_path / "sim"
    run_cli("simulate", "--set", "ELD=0.06", "--out", out)
    assert bcg.simulate(parameters=out / "parameters.toml").metrics == read_json(out / "metrics.json")
    assert bcg.simulate(parameters={"ELD": 0.06}).metrics == read_json(out / "metrics.json")
    listed = {p["name"]: p for p in bcg.parameters(ELD=0.06)}
    assert listed["ELD"]["value"] == 0.06 and listed["qL"]["unit"]


def test_compare_a_template_with_a_simulation_folder(sample_cli, tmp_path):
    sim_dir, out = tmp_path / "sim", tmp_path / "cmp"
    run_cli("simulate", "--out", sim_dir)
    run_cli("compare", "--template", sample_cli / "template.csv", "--simulation", sim_dir, "--mass-kg", 78,
            "--out", out)
    comparison = bcg.compare(sample_cli / "template.csv", sim_dir, mass_kg=78)
    assert comparison == read_json(out / "comparison.json")
    assert_columns_equal(comparison.cycles, read_csv(out / "comparison_cycles.csv"))
    assert bcg.compare(sample_cli, sim_dir, mass_kg=78) == comparison  # the folder holding template.csv


def test_compare_a_result_with_a_simulation(sample, sample_cli, tmp_path):
    out = tmp_path / "cmp"
    run_cli("compare", "--template", sample_cli / "template.csv", "--mass-kg", 78, "--set", "qL=4", "--out", out)
    expected = read_json(out / "comparison.json")
    result = bcg.process(sample)  # the sidecar's mass is 78 kg
    comparison = bcg.compare(result, bcg.simulate(qL=4))
    # The template in memory against the one read back from its CSV: the
    # same numbers up to the time step taken from the CSV's time column.
    assert comparison["shift_ms"] == pytest.approx(expected["shift_ms"], rel=1e-12)
    for signal in ("fA", "fV", "fD"):
        for key, value in expected[signal].items():
            assert comparison[signal][key] == pytest.approx(value, rel=1e-9, abs=1e-9)
    assert bcg.compare(result, qL=4)["fA"] == comparison["fA"]


def test_compare_needs_a_mass_for_a_template(sample_cli):
    with pytest.raises(bcg.Error) as raised:
        bcg.compare(sample_cli / "template.csv")
    assert raised.value.where == "mass_kg"


def test_sensitivity_gives_indices_json(tmp_path):
    out = tmp_path / "study"
    args = ["--method", "morris", "--params", "qL,ELD", "--trajectories", "3", "--cycles", "3", "--seed", "4"]
    run_cli("sensitivity", *args, "--threads", 2, "--out", out)
    study = bcg.sensitivity(method="morris", params=["qL", "ELD"], trajectories=3, cycles=3, seed=4, threads=2)
    assert study == read_json(out / "indices.json")
    runs = read_csv(out / "runs.csv")
    order = np.argsort(runs["run"])  # appended as runs finish
    assert study.runs["run"].tolist() == runs["run"][order].tolist()
    assert study.runs["status"].tolist() == runs["status"][order].tolist()
    for name in ("qL", "ELD", "LV_SV_ml", "LV_EF_percent"):
        assert np.array_equal(study.runs[name], runs[name][order], equal_nan=True), name


def test_fit_gives_fit_json(synth, tmp_path):
    out = tmp_path / "fit"
    run_cli("fit", synth["flac"], "--params", "qL", "--starts", 2, "--threads", 2, "--out", out)
    result = bcg.process(synth["flac"], waveforms=True)
    fitted = bcg.fit(result, params=["qL"], starts=2, threads=2)
    assert fitted == read_json(out / "fit.json")
    assert fitted.simulation.metrics == read_json(out / "metrics.json")


def test_fit_of_a_template_file_gives_the_command_s_fit_json(synth, tmp_path):
    processed, out = tmp_path / "processed", tmp_path / "fit"
    run_cli("process", synth["flac"], "--out", processed)
    template = processed / "template.csv"
    run_cli("fit", "--template", template, "--mass-kg", 78, "--params", "qL", "--starts", 2, "--threads", 2, "--out", out)
    fitted = bcg.fit(template, params=["qL"], mass_kg=78, starts=2, threads=2)
    assert fitted == read_json(out / "fit.json")
    assert fitted.simulation.metrics == read_json(out / "metrics.json")
    with pytest.raises(bcg.Error) as refused:
        bcg.fit(template, params=["qL"], starts=2)  # m/s^2 without a mass
    assert refused.value.where == "--mass-kg"
