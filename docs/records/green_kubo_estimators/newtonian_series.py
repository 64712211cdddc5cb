"""Record the whole-box traceless stress P and its random part R of every
step of the paper fluid at equilibrium (6.4 x 6.4, 1024 particles) and
compare Green-Kubo estimators offline on the same trajectory.

    python newtonian_series.py record DT STEPS SEED OUT.npz
    python newtonian_series.py analyse OUT.npz [OUT2.npz ...]

``analyse`` prints, per file, eta_0 / eta_in (integral to t = 0.05, 16
blocks) by the plain autocorrelation and by the causal estimator, and over
all files (20 blocks each) the running integrals (lags >= one step) of the
four products <S(t) S(0)>, <S(t) R(0)>, <R(t) S(0)>, <R(t) R(0)> with S = P - R
at lags of 1, 2, 5, 10, 20, 50 and 100 steps. ``newtonian_series.txt``:
``record 5e-4 81000 511 run511.npz`` and ``... 512 run512.npz`` (40 time
units each after 1000 steps; 2026-12-25, engine of commit 76d2b21, about 6
min each on one core), then ``analyse run511.npz run512.npz``.
"""

from __future__ import annotations

import sys

import numpy as np

ETA, KT = 3.0, 1.0
LAGS = [1, 2, 5, 10, 20, 50, 100]


def record(dt: float, steps: int, seed: int, out: str) -> None:
    from vrheo.experiment import Experiment
    from vrheo.io.config import validate_experiment
    from vrheo.measure.green_kubo import (
        box_stress_from_virial,
        random_stress_from_virial,
        shear_channels_into,
    )

    d = {
        "fluid": {"rho0": 1.0, "c": 80.0, "eta": ETA, "kT": KT},
        "geometry": {"dim": 2, "l": 6.4, "dx": 0.2},
        "run": {"dt": dt, "seed": seed, "steps": steps},
        "measurement": {"equilibration": 1000, "sample_every": 100},
    }
    exp = Experiment(validate_experiment(d))
    n = steps - 1000
    P, R = np.zeros((n, 3)), np.zeros((n, 3))
    sig, rnd = np.zeros((3, 3)), np.zeros((3, 3))
    V = float(exp.sim.L[0] * exp.sim.L[1])

    class Recorder:
        category, period, pair_virial_parts = "sampler", 1, True
        k = 0

        def wants_pair_virial(self, step: int) -> bool:
            return step > 1000

        def __call__(self, sim) -> None:
            st = sim.state
            if st.step <= 1000 or self.k >= n:
                return
            box_stress_from_virial(sim.pair_virial, st.vel, st.mass, st.frozen, 2,
                                   V, sig)  # fmt: skip
            random_stress_from_virial(sim.pair_virial, V, rnd)
            shear_channels_into(sig, 2, P[self.k])
            shear_channels_into(rnd, 2, R[self.k])
            self.k += 1

    exp.sim.add(Recorder())
    exp.run_to()
    np.savez(out, P=P, R=R, V=V, dt=dt)


def corr(a: np.ndarray, b: np.ndarray, K: int) -> np.ndarray:
    """Mean of a(s + k) b(s) summed over channels, k = 0..K (FFT)."""
    n = len(a)
    f = 2 ** int(np.ceil(np.log2(2 * n)))
    c = np.fft.irfft(np.fft.rfft(a, f, axis=0) * np.conj(np.fft.rfft(b, f, axis=0)),
                     f, axis=0)[: K + 1]  # fmt: skip
    return c.sum(axis=1) / (n - np.arange(K + 1))


def analyse(files: list[str]) -> None:
    split: dict[str, list] = {k: [] for k in ("SS", "SR", "RS", "RR")}
    for fn in files:
        z = np.load(fn)
        P, R, V, dt = z["P"], z["R"], float(z["V"]), float(z["dt"])
        norm = V / (4 * KT) / ETA
        K = round(0.05 / dt)
        w = np.ones(K + 1)
        w[0] = w[-1] = 0.5
        est: dict[str, list] = {"plain": [], "causal": []}
        nb = 16
        L = len(P) // nb
        for b in range(nb):
            p, r = P[b * L : (b + 1) * L], R[b * L : (b + 1) * L]
            pp = corr(p, p, K)
            causal = corr(p - r, p, K)
            causal[0] = pp[0]
            est["plain"].append(norm * dt * (w * pp).sum())
            est["causal"].append(norm * dt * (w * causal).sum())
        for k, v in est.items():
            a = np.array(v)
            print(f"{fn} {k}: {a.mean():.4f} +- {a.std(ddof=1) / np.sqrt(nb):.4f}")
        nb = 20
        L = len(P) // nb
        for b in range(nb):
            p, r = P[b * L : (b + 1) * L], R[b * L : (b + 1) * L]
            s = p - r
            for name, (x, y) in {"SS": (s, s), "SR": (s, r), "RS": (r, s),
                                 "RR": (r, r)}.items():  # fmt: skip
                c = norm * dt * corr(x, y, max(LAGS))
                c[0] = 0.0
                run = np.cumsum(c) - 0.5 * c
                split[name].append([run[k] for k in LAGS])
    print("running integrals / eta_in at lags (steps)", LAGS)
    for k, v in split.items():
        a = np.array(v)
        m, e = a.mean(0), a.std(0, ddof=1) / np.sqrt(len(a))
        print(k, " ".join(f"{x:+.4f}({y:.4f})" for x, y in zip(m, e, strict=True)))


if __name__ == "__main__":
    if sys.argv[1] == "record":
        record(float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), sys.argv[5])
    else:
        analyse(sys.argv[2:])
