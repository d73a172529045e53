"""Your own arrays -> W-DMD -> ASTKF -> a plot.

The workbench's estimator takes plain numpy arrays: y (N, 16) noisy measurements of the 16
states and u (N, 2) the inputs (wave elevation, hub-height wind), sample by sample, as a digital
twin would receive them. Here the arrays come from the built-in simulator (any source works:
replace ``arrays()`` with your own loading code); the sensor noise is the paper's (sigma = 0.5
of each channel's standard deviation).

Run:  python examples/own_arrays.py [--seconds 60] [--out own_arrays.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from workbench.data import STATES, load_sample, state_matrix
from workbench.data.schema import input_matrix
from workbench.live import Estimator


def arrays(seconds: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(truth (N, 16), measurements y (N, 16), inputs u (N, 2)) of sample S5, physical units."""
    ds = load_sample("S5", span="record")
    t = ds["time"].values
    keep = (t >= 1685.0 - seconds) & (t < 1685.0)  # the seconds before the paper's S5 segment
    ds = ds.isel(time=keep)
    return state_matrix(ds, "truth"), state_matrix(ds, "measurement"), input_matrix(ds)


def main(argv: list[str] | None = None) -> int:
    """Estimate the states of the arrays sample by sample and plot heave, surge and pitch."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="length of the stream, s")
    ap.add_argument("--out", type=Path, default=Path("own_arrays.png"), help="the PNG written")
    args = ap.parse_args(argv)

    x, y, u = arrays(args.seconds)  # (N, 16), (N, 16), (N, 2): samples first
    est = Estimator(noise_std=0.5 * np.nanstd(x, axis=0))  # the filter's R, physical units
    x_hat = np.array([est.step(y_k, u_k)[0] for y_k, u_k in zip(y, u, strict=True)])

    ready = np.isfinite(x_hat).all(axis=1)  # NaN until the first W-DMD window (L = 100) is full
    rmse = lambda a: np.sqrt(np.mean((a[ready] - x[ready]) ** 2, axis=0))  # noqa: E731
    ratio = rmse(x_hat) / rmse(y)
    for name in ("PtfmHeave", "PtfmSurge", "PtfmPitch"):
        i = STATES.index(name)
        print(f"{name:10s} estimate/measurement RMSE {ratio[i]:.3f}")
    _plot(x, y, x_hat, args.out)
    print(f"figure: {args.out}")
    return 0


def _plot(x: np.ndarray, y: np.ndarray, x_hat: np.ndarray, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.arange(x.shape[0]) * 0.025
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True, layout="constrained")
    for a, name in zip(axes, ("PtfmHeave", "PtfmSurge", "PtfmPitch"), strict=True):
        i = STATES.index(name)
        a.plot(t, y[:, i], color="0.7", lw=0.5, label="measurement")
        a.plot(t, x[:, i], color="k", lw=1.2, label="truth")
        a.plot(t, x_hat[:, i], color="tab:red", lw=0.9, label="W-DMD + ASTKF")
        a.set_ylabel(name)
        a.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8, ncols=3)
    axes[-1].set_xlabel("time in the stream (s)")
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    raise SystemExit(main())
