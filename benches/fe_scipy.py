"""scipy reference for the FE eigen-solver benchmark (issue 3): reads K.mtx, M.mtx, A.mtx and
meta.txt written by `examples/fe_bench.rs`, runs scipy.sparse.linalg.eigsh in shift-invert
mode (same sigma, same number of modes) on K, M and scipy.linalg.eig on A, checks that the
frequencies agree with faer's (freq_faer.txt) and prints a table of times and faer/scipy
ratios. Single-threaded BLAS is forced by the caller (benches/fe_bench.sh)."""
import sys
import time
from pathlib import Path

import numpy as np
import scipy.io
import scipy.linalg
import scipy.sparse.linalg


def main() -> None:
    d = Path(sys.argv[1])
    meta = {}
    for line in (d / "meta.txt").read_text().splitlines():
        k, v = line.split()
        meta[k] = float(v)
    K = scipy.io.mmread(d / "K.mtx").tocsc()
    M = scipy.io.mmread(d / "M.mtx").tocsc()
    A = np.asarray(scipy.io.mmread(d / "A.mtx"))
    nev = int(meta["n_modes"])
    sigma = meta["sigma"]
    t = time.process_time()
    lu = scipy.sparse.linalg.splu((K - sigma * M).tocsc())
    t_factor = time.process_time() - t
    t = time.process_time()
    w2, _ = scipy.sparse.linalg.eigsh(K, k=nev, M=M, sigma=sigma, which="LM", tol=1e-10)
    t_modes = time.process_time() - t
    f_scipy = np.sort(np.sqrt(np.maximum(w2, 0.0)) / (2 * np.pi))
    f_faer = np.loadtxt(d / "freq_faer.txt")
    # Relative with a 1 Hz floor: the coupled model's zero-energy modes (wheelset rolling) sit
    # at round-off frequencies.
    rel = np.abs(f_scipy - f_faer) / np.maximum(f_faer, 1.0)
    dev = np.max(rel)
    iw = int(np.argmax(rel))
    above = f_faer >= 1.0
    dev_above = np.max(rel[above]) if above.any() else 0.0
    print(f"worst mode {iw}: faer {f_faer[iw]:.6e} Hz, scipy {f_scipy[iw]:.6e} Hz; "
          f"{int((~above).sum())} modes below 1 Hz; max relative difference above 1 Hz {dev_above:.1e}")
    # Eigenvalues and right eigenvectors, as faer's step computes both.
    t = time.process_time()
    ev, _vecs = scipy.linalg.eig(A)
    t_dense = time.process_time() - t
    print(f"model {int(meta['n_dof'])} DOF, {nev} modes below {meta['f_max_hz']} Hz; "
          f"max frequency difference faer vs scipy {dev:.1e} relative (1 Hz floor); A {A.shape[0]}x{A.shape[1]}")
    rows = [
        ("factorisation (faer LDLT / scipy splu)", meta["t_factor"], t_factor),
        ("symmetric modes (faer slicing / eigsh shift-invert)", meta["t_modes"], t_modes),
        ("dense complex step, values+vectors (faer / scipy eig)", meta["t_dense"], t_dense),
    ]
    print("CPU seconds (process time; the machine is shared, wall time is not comparable)")
    print(f"{'step':55s} {'faer s':>9s} {'scipy s':>9s} {'ratio':>7s}")
    for name, a, b in rows:
        print(f"{name:55s} {a:9.3f} {b:9.3f} {a / b:7.2f}")
    print(f"(faer only: assembly {meta['t_assembly']:.2f} s, symbolic {meta['t_symbolic']:.2f} s, "
          f"projection {meta['t_projection']:.2f} s; faer Krylov-Schur lowest "
          f"{int(meta['n_compare'])}: {meta['t_krylov_schur']:.2f} s vs slicing {meta['t_slicing_compare']:.2f} s)")
    del lu, ev


if __name__ == "__main__":
    main()
