#!/usr/bin/env python3
"""From a recording to the model, in Python: read the bundled sample, make its
BCG template, simulate the paper's closed-loop model at the measured heart
rate, compare the two, and draw them.

    PYTHONPATH=build/python python3 tools/python/examples/sample_walkthrough.py --out sample.png
"""

import argparse
from pathlib import Path

import matplotlib

import bcg

SAMPLE = Path(__file__).resolve().parents[3] / "samples" / "synthetic-10min.flac"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("recording", nargs="?", default=str(SAMPLE), help="a recording (default: the bundled sample)")
    parser.add_argument("--out", help="write the figure to this file instead of showing it")
    args = parser.parse_args()
    if args.out:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    recording = bcg.read(args.recording)
    print(recording)
    result = bcg.process(recording, waveforms=True)
    beats = result.summary["beats"]
    print(f"{beats['kept']} of {beats['detected']} beats kept, {result.heart_rate_bpm:.1f} bpm; "
          f"dropped: {', '.join(f'{k} {n}' for k, n in beats['dropped'].items() if n)}")

    # The model at the subject's heart period (Tc = the median beat).
    simulation = bcg.simulate(Tc=result.summary["median_beat_s"])
    lv = simulation.metrics["LV"]
    print(f"model: LV EF {lv['EF']:.1f} %, SV {lv['SV']:.1f} ml, CO {lv['CO']:.2f} l/min")
    comparison = bcg.compare(result, simulation)  # the mass from the recording's sidecar
    print(f"shift {comparison['shift_ms']:.0f} ms; correlation f_A {comparison['fA']['correlation']:.3f}, "
          f"f_V {comparison['fV']['correlation']:.3f}, f_D {comparison['fD']['correlation']:.3f}")

    t = result.template["t_s"]
    acc, sd = result.template["acc_m_s2"], result.template["acc_sd_m_s2"]
    figure, (beats_axis, template_axis, force_axis) = plt.subplots(3, 1, figsize=(8, 10))
    status = result.beats["status"]
    for fate in sorted(set(status.tolist())):
        chosen = status == fate
        beats_axis.plot(result.beats["start_s"][chosen], result.beats["length_s"][chosen], ".", label=fate)
    beats_axis.set(xlabel="time (s)", ylabel="beat length (s)", title="Beats and their fate")
    beats_axis.legend(loc="upper right", fontsize="small")
    template_axis.plot(t, result.waveforms.T, color="0.88", linewidth=0.3)  # every kept beat
    template_axis.plot(t, acc, color="C0", label=f"template ({result.summary['template']['waveforms']} beats)")
    template_axis.plot(t, acc + sd, "--", color="C1", linewidth=1, label="+-SD")
    template_axis.plot(t, acc - sd, "--", color="C1", linewidth=1)
    template_axis.set(xlabel="time from the pulse peak (s)", ylabel="acceleration (m/s$^2$)", title="BCG template")
    template_axis.set_ylim(1.5 * (acc - sd).min(), 1.5 * (acc + sd).max())
    template_axis.legend(loc="upper right", fontsize="small")
    cycles = comparison.cycles
    force_axis.plot(cycles["t_s"], cycles["fA_measured_dyne"], label="measured (M x template)")
    force_axis.plot(cycles["t_s"], cycles["fA_simulated_dyne"], label="model (band-passed)")
    force_axis.set(xlabel="time in the cycle (s)", ylabel="f$_A$ (dyne)", title="Measured and simulated f$_A$")
    force_axis.legend(loc="upper right", fontsize="small")
    figure.tight_layout()
    if args.out:
        figure.savefig(args.out, dpi=100)
        print(f"figure: {args.out}")
    else:
        plt.show()


if __name__ == "__main__":
    main()
