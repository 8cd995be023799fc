"""Times SciPy's signal.csd on a record for the benchmark in identify.rs.

Usage: python3 scipy_csd.py RECORD.csv N_INPUTS FS_HZ OVERLAP WINDOW_S...
Computes, for each window length, every spectrum the identification needs: input-input
(upper triangle), input-output, and output auto spectra, as separate csd calls (Hann
window, constant detrend, density scaling). Prints the best-of-5 wall time in seconds and
the versions used.
"""
import sys
import time

import numpy as np
import scipy
from scipy import signal

path, n_in, fs, overlap = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
windows = [float(w) for w in sys.argv[5:]]
data = np.loadtxt(path, delimiter=",")
chans = [data[:, j] for j in range(data.shape[1])]
c = len(chans)
pairs = [(i, j) for i in range(n_in) for j in range(i, c)] + [(j, j) for j in range(n_in, c)]


def run():
    for w in windows:
        nper = int(round(w * fs))
        nover = int(round(overlap * nper))
        for i, j in pairs:
            signal.csd(chans[i], chans[j], fs=fs, window="hann", nperseg=nper, noverlap=nover,
                       detrend="constant", scaling="density")


best = float("inf")
for _ in range(5):
    t0 = time.perf_counter()
    run()
    best = min(best, time.perf_counter() - t0)
print(f"{best:.6f} numpy {np.__version__} scipy {scipy.__version__} pairs {len(pairs)}")
