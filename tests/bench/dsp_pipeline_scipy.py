#!/usr/bin/python3
"""The `bcg process` pipeline written with numpy/scipy, for comparing numbers
and speed with the C++ program on the same CSV (columns t_s, acc_y_m_s2, pulse_V).

    /usr/bin/python3 tests/bench/dsp_pipeline_scipy.py night.csv template_scipy.csv
    time build/bin/bcg process night.csv --out run
    time /usr/bin/python3 tests/bench/dsp_pipeline_scipy.py night.csv template_scipy.csv

A CSV of that layout from a float WAV of `bcg synth` (acc_y in V at 1000 mV/g,
less its median, in m/s^2; the pulse in V):

    build/bin/bcg synth --out ten.wav --minutes 10 --seed 3
    /usr/bin/python3 tests/bench/dsp_pipeline_scipy.py --csv-from ten.wav ten.csv

Defaults as bcg's: butter(4, [0.7, 15]) + sosfiltfilt; pulse peaks on a
0.5-8 Hz (order 2) copy, distance 0.35 s, prominence 0.5 x 2 sqrt 2 x 1.4826 MAD,
wlen 4 s; beats 0.4-1.5 s; RMS rule k = 5; resample to the median length then
800; zero mean; align to the sample-wise median (max normalised xcorr,
>= 0.4, |lag| <= 0.4 s); mean template.
"""
import sys

import numpy as np
from scipy import signal


def main(path, out):
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    t, acc, pulse = data[:, 0], data[:, 1], data[:, 2]
    fs = 1.0 / np.median(np.diff(t))
    acc = signal.sosfiltfilt(signal.butter(4, [0.7, 15.0], "bandpass", fs=fs, output="sos"), acc)
    smooth = signal.sosfiltfilt(signal.butter(2, [0.5, 8.0], "bandpass", fs=fs, output="sos"), pulse)
    mad = np.median(np.abs(smooth - np.median(smooth)))
    peaks, _ = signal.find_peaks(smooth, distance=int(np.ceil(0.35 * fs)),
                                 prominence=0.5 * 2 * np.sqrt(2) * 1.4826 * mad, wlen=int(4 * fs) | 1)
    starts, ends = peaks[:-1], peaks[1:]
    lengths = (ends - starts) / fs
    ok = (lengths >= 0.4) & (lengths <= 1.5)
    rms = np.array([np.sqrt(np.mean(acc[s:e] ** 2)) for s, e in zip(starts, ends)])
    centre = np.median(rms[ok])
    spread = 1.4826 * np.median(np.abs(rms[ok] - centre))
    ok &= np.abs(rms - centre) <= 5 * spread
    median_length = int(round(np.median(ends[ok] - starts[ok])))
    waves = []
    for s, e in zip(starts[ok], ends[ok]):
        w = signal.resample(signal.resample(acc[s:e], median_length), 800)
        waves.append(w - w.mean())
    waves = np.array(waves)
    reference = np.median(waves, axis=0)
    lags = signal.correlation_lags(800, 800)
    kept = []
    for w in waves:
        c = signal.correlate(w, reference, method="fft") / np.sqrt(np.sum(w * w) * np.sum(reference * reference))
        k = np.argmax(c)
        if c[k] >= 0.4 and abs(lags[k]) <= 400:
            kept.append(np.roll(w, -lags[k]))
    template = np.mean(kept, axis=0)
    np.savetxt(out, np.column_stack([np.arange(800) / 1000.0, template]), delimiter=",",
               header="t_s,acc_m_s2", comments="", fmt="%.17g")
    print("beats %d, kept %d" % (len(starts), len(kept)))


def csv_from_wav(path, out):
    raw = open(path, "rb").read()
    position, channels, data = 12, None, None
    while position < len(raw):
        name, size = raw[position:position + 4], int.from_bytes(raw[position + 4:position + 8], "little")
        body = raw[position + 8:position + 8 + size]
        if name == b"fmt ":
            channels = int.from_bytes(body[2:4], "little")
        if name == b"data":
            data = body
        position += 8 + size + (size & 1)
    x = np.frombuffer(data, dtype="<f4").reshape(-1, channels).astype(float)
    acc = (x[:, 1] - np.median(x[:, 1])) * 9.80665
    t = np.arange(len(x)) / 1000.0
    np.savetxt(out, np.column_stack([t, acc, x[:, 3]]), delimiter=",", header="t_s,acc_y_m_s2,pulse_V",
               comments="", fmt=["%.3f", "%.9g", "%.9g"])


if __name__ == "__main__":
    if sys.argv[1] == "--csv-from":
        csv_from_wav(sys.argv[2], sys.argv[3])
    else:
        main(sys.argv[1], sys.argv[2])
