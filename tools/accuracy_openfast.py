"""Accuracy and filter diagnosis on the 32 OpenFAST samples: every estimator, both protocols.

Runs the default experiment (W-DMD rank 6, L = 100, the four filter variants, RTS, the physics
and naive baselines) on all 32 samples of the OpenFAST records under the causal measurement
protocol and the paper's truth protocol, then the paper's ASTKF with one constant changed at a
time (rho, beta, lambda_max, alpha). Writes a markdown report (default
``docs/results/accuracy_openfast.md``) with:

* the mean Kalman/Measure ratio of each estimator (8 displacement channels), how many samples
  beat the paper's ratio and the kinematic KF, and how many are more than 2 % worse than the
  plain KF on the same model;
* the filter diagnostics per variant: fading factor, its cap, the PSD safeguards, NIS and NEES
  per degree of freedom, the +-2 sigma coverage;
* the per-sample ratios;
* the effect of each ASTKF constant.

    python tools/accuracy_openfast.py [--dir DIR] [--out FILE] [--samples S1,S5,...]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from pathlib import Path

import numpy as np

from workbench.data import OpenFASTSource, sample_ids, shared_records
from workbench.estimate import EstimationConfig, estimate
from workbench.filters.settings import preset
from workbench.reference import paper

ESTIMATORS = ("adaptive", "astkf", "sage_husa", "stf", "kf", "rts", "physics_kf")
ESTIMATORS += ("kinematic_kf", "random_walk_kf", "lowpass")
VARIANTS = ("kf", "stf", "sage_husa", "astkf", "adaptive")
#: One ASTKF constant changed at a time (the paper's: rho 0.95, beta 1, lambda_max 10, a 0.05).
CHANGES = {
    "rho": (0.8, 0.99),
    "beta": (2.0, 4.0),
    "lambda_max": (2.0, 100.0),
    "alpha": (0.01, 0.2),
}


def _run(ids, cfg, source) -> object:
    t0 = time.perf_counter()
    with shared_records(ids, source):
        ds = estimate(ids, cfg, source=source)
    print(f"  {cfg.protocol}, {len(cfg.filters)} variant(s): {time.perf_counter() - t0:.0f} s")
    return ds


def _summary(ds, ids, protocol: str) -> list[str]:
    t3 = paper()["table3"]["rows"]
    paper_ratio = np.array([t3[s]["kalman"] / t3[s]["measure"] for s in ids])
    r = ds["ratio_to_measure"]
    kin, kf = r.sel(estimator="kinematic_kf").values, r.sel(estimator="kf").values
    lines = [
        f"### {protocol} protocol",
        "",
        "| estimator | mean | min | max | beats the paper | beats the kinematic KF | "
        "> 2 % worse than KF | worst / KF |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for e in ESTIMATORS:
        v = r.sel(estimator=e).values
        worse = (
            "| |"
            if e not in VARIANTS
            else (f"{int(np.sum(v > 1.02 * kf))}/{len(ids)} | {np.max(v / kf):.3f} |")
        )
        lines.append(
            f"| {e} | {np.nanmean(v):.3f} | {np.nanmin(v):.3f} | {np.nanmax(v):.3f} | "
            f"{int(np.sum(v < paper_ratio))}/{len(ids)} | {int(np.sum(v < kin))}/{len(ids)} | "
            f"{worse}"
        )
    lines.append(f"| paper (Table 3) | {paper_ratio.mean():.3f} | | | | | | |")
    return [*lines, ""]


def _diagnosis(ds, protocol: str) -> list[str]:
    lines = [
        f"### Filter diagnostics, {protocol} protocol (means over the samples)",
        "",
        "| variant | ratio | lambda mean | lambda max | steps at the cap | PSD floor Q | "
        "PSD floor R | NIS/dof | NEES/dof | 2 sigma coverage | s_q | s_r |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for e in VARIANTS:
        sel = {"estimator": e}

        def m(name, sel=sel):
            return float(ds[name].sel(sel).mean())

        cov = float(ds["coverage_2sigma_overall"].sel(estimator=e, group="all").mean())
        lines.append(
            f"| {e} | {m('ratio_to_measure'):.3f} | {m('lambda_mean'):.2f} | "
            f"{m('lambda_max'):.1f} | {m('lambda_capped_count'):.0f} | {m('psd_q_count'):.0f} | "
            f"{m('psd_r_count'):.0f} | {m('nis_mean'):.2f} | {m('nees_mean'):.1f} | {cov:.3f} | "
            f"{m('q_scale_mean'):.2f} | {m('r_scale_mean'):.2f} |"
        )
    lo, hi = ds["nees_mean"].attrs.get("chi2_band_95", (np.nan, np.nan))
    lines += [
        "",
        f"A consistent filter has NIS/dof and NEES/dof near 1 (95 % band of the segment mean "
        f"for independent steps: {lo:.3f}-{hi:.3f}) and covers 0.954 of the true values "
        "with +-2 sigma.",
        "",
    ]
    return lines


def _adaptive_by_dlc(results, ids) -> list[str]:
    """The adaptive filter over the plain KF on the same model, per DLC and protocol."""
    lines = [
        "### The adaptive filter over the plain KF, per DLC (mean and worst of the samples)",
        "",
        "| DLC | measurement: mean | worst | truth: mean | worst |",
        "|---|---|---|---|---|",
    ]
    dlc = np.array([str(v) for v in results["measurement"]["dlc"].sel(sample=ids).values])
    ratio = {}
    for protocol, ds in results.items():
        r = ds["ratio_to_measure"].sel(sample=ids)
        ratio[protocol] = r.sel(estimator="adaptive").values / r.sel(estimator="kf").values
    for d in dict.fromkeys(dlc):
        m, t = ratio["measurement"][dlc == d], ratio["truth"][dlc == d]
        lines.append(f"| {d} | {m.mean():.3f} | {m.max():.3f} | {t.mean():.3f} | {t.max():.3f} |")
    return [*lines, ""]


def _per_sample(ds, ids) -> list[str]:
    t3 = paper()["table3"]["rows"]
    cols = ("adaptive", "astkf", "kf", "rts", "physics_kf", "kinematic_kf")
    lines = [
        "### Per sample, measurement protocol (Kalman/Measure)",
        "",
        "| sample | DLC | paper | " + " | ".join(cols) + " |",
        "|---|---|---|" + "---|" * len(cols),
    ]
    r = ds["ratio_to_measure"]
    for s in ids:
        pr = t3[s]["kalman"] / t3[s]["measure"]
        vals = " | ".join(f"{float(r.sel(sample=s, estimator=c)):.3f}" for c in cols)
        lines.append(f"| {s} | {str(ds['dlc'].sel(sample=s).values)} | {pr:.3f} | {vals} |")
    return [*lines, ""]


def _changes(ids, base: EstimationConfig, source, protocol: str) -> list[str]:
    variants = [preset("astkf"), preset("kf")]
    for k, values in CHANGES.items():
        variants += [
            dataclasses.replace(preset("astkf", **{k: v}), name=f"astkf_{k}_{v:g}") for v in values
        ]
    cfg = dataclasses.replace(
        base,
        protocol=protocol,
        filters=tuple(variants),
        primary="astkf",
        smoother=False,
        baseline=dataclasses.replace(base.baseline, physics=False, naive=False),
    )
    ds = _run(ids, cfg, source)
    r = ds["ratio_to_measure"]
    kf = r.sel(estimator="kf").values
    lines = [
        f"### The paper's ASTKF with one constant changed ({protocol} protocol)",
        "",
        "| variant | mean ratio | > 2 % worse than KF | steps at the cap | NEES/dof |",
        "|---|---|---|---|---|",
    ]
    for v in [f.name for f in variants]:
        sel = {"estimator": v}
        rv = r.sel(sel).values
        lines.append(
            f"| {v} | {np.nanmean(rv):.3f} | {int(np.sum(rv > 1.02 * kf))}/{len(ids)} | "
            f"{float(ds['lambda_capped_count'].sel(sel).mean()):.0f} | "
            f"{float(ds['nees_mean'].sel(sel).mean()):.1f} |"
        )
    return [*lines, ""]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    default = os.environ.get("WORKBENCH_OPENFAST_DIR", "../shared/data/openfast-iea15")
    ap.add_argument("--dir", default=default, help="OpenFAST records DLC1..DLC8")
    ap.add_argument("--out", default="docs/results/accuracy_openfast.md")
    ap.add_argument("--samples", default="", help="comma-separated ids (default: all 32)")
    args = ap.parse_args()
    source = OpenFASTSource(Path(args.dir))
    ids = args.samples.split(",") if args.samples else sample_ids()
    base = EstimationConfig(keep_series=False)
    base = dataclasses.replace(base, filters=(*base.filters, preset("adaptive")))
    lines = [
        "# Accuracy and filter diagnosis on the OpenFAST records",
        "",
        f"Written by `python tools/accuracy_openfast.py` ({len(ids)} samples of {args.dir}; "
        "default settings: W-DMD rank 6, L = 100, sigma = 0.5 sensor noise on all 16 states). "
        "Kalman/Measure = overall RMSE of the 8 displacement channels over the raw "
        "measurement's.",
        "",
    ]
    results = {}
    for protocol in ("measurement", "truth"):
        results[protocol] = _run(ids, dataclasses.replace(base, protocol=protocol), source)
        lines += _summary(results[protocol], ids, protocol)
    lines += _adaptive_by_dlc(results, ids)
    for protocol in ("measurement", "truth"):
        lines += _diagnosis(results[protocol], protocol)
    lines += _per_sample(results["measurement"], ids)
    for protocol in ("measurement", "truth"):
        lines += _changes(ids, base, source, protocol)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
