"""Optuna studies (python -m workbench.tune): resume, export, workers, bad search spaces.

The studies run as ``main()`` in this process (tests/inprocess.py) where the process boundary is
not the point; the two workers on one journal are processes, and
tests/test_reliability_tune.py runs the command (kills, faults, races).
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import optuna
import pytest
import xarray as xr
from hydra import compose, initialize_config_dir
from inprocess import run_main, run_main_once

from workbench.config import conf_dir
from workbench.errors import ConfigError
from workbench.tune import parse_space, suggest

TINY = ["case.segment_s=10", "study.train=[S1,S5]", "study.test=[S2,S6]", "study.chunk=1"]
#: One training and one test sample, where the scores themselves are not what is checked.
ONE = ["case.segment_s=10", "study.train=[S1]", "study.test=[S2]", "study.chunk=1"]


def tune(args, exp, timeout=600):
    """``python -m workbench.tune ARGS`` as a command."""
    env = dict(os.environ, WORKBENCH_EXPERIMENTS_DIR=str(exp))
    return subprocess.run(
        [sys.executable, "-m", "workbench.tune", *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=exp.parent,
        timeout=timeout,
    )


def tune_here(args, exp):
    """``python -m workbench.tune ARGS`` as ``main()`` in this process."""
    from workbench.tune.__main__ import main

    exp.mkdir(parents=True, exist_ok=True)
    env = {"WORKBENCH_EXPERIMENTS_DIR": str(exp)}
    return run_main_once(main, "workbench.tune", args, exp.parent, **env)


def composed(overrides=(), name="tune"):
    with initialize_config_dir(config_dir=conf_dir(), version_base="1.3"):
        return compose(config_name=name, overrides=list(overrides))


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    exp = tmp_path_factory.mktemp("tune") / "exp"
    first = tune_here(["study.name=s", "study.n_trials=5", *TINY, "study.plots=false"], exp)
    assert first.returncode == 0, first.stderr
    ds5 = xr.load_dataset(exp / "studies" / "s" / "trials.nc")
    second = tune_here(["study.name=s", "study.n_trials=8", *TINY], exp)
    assert second.returncode == 0, second.stderr
    return exp, first, second, ds5


def test_a_study_runs_and_a_restart_continues_its_trial_count(study):
    exp, first, second, ds5 = study
    assert ds5.sizes["trial"] == 5
    assert "5 of 8 trials finished" in second.stdout + second.stderr
    ds = xr.load_dataset(exp / "studies" / "s" / "trials.nc")
    assert ds.sizes["trial"] == 8 and list(ds["trial"].values) == list(range(8))
    # the restart proposes new settings, not a replay: every trial has its own seed, a
    # function of the study seed, the worker and the trial's position only
    assert len({round(float(a), 12) for a in ds["param_alpha"].values}) == 8
    assert len(set(ds["sampler_seed"].values)) == 8
    assert list(ds["ordinal"].values) == list(range(8))
    np.testing.assert_array_equal(ds5["sampler_seed"], ds["sampler_seed"][:5])
    # trial 0 is the paper's defaults
    assert bool(ds["defaults"][0]) and not ds["defaults"][1:].any()
    assert ds["overrides"].values[0].startswith("filter.alpha=0.05 filter.rho=0.95 ")


def test_export_has_the_trials_metrics_and_held_out_numbers(study, monkeypatch, capfd):
    exp, first, second, _ = study
    folder = exp / "studies" / "s"
    ds = xr.load_dataset(folder / "trials.nc")
    for v in (
        "state",
        "objective_rmse",
        "overrides",
        "worker",
        "sampler_seed",
        "wall_s",
        "refreshes",
        "rmse_train_sample",
        "intermediate",
        "heldout_rmse",
        "heldout_rmse_test_sample",
        "param_alpha",
        "param_rho",
        "param_beta",
        "param_q0_scale",
        "param_r0_scale",
        "param_threshold_k",
        "param_window",
        "param_rank",
        "param_refresh",
    ):
        assert v in ds, v
    assert list(ds["train_sample"].values) == ["S1", "S5"]
    assert list(ds["test_sample"].values) == ["S2", "S6"]
    done = ds["state"] == "COMPLETE"
    np.testing.assert_allclose(
        ds["objective_rmse"].where(done, drop=True),
        ds["rmse_train_sample"].where(done, drop=True).mean("train_sample"),
        rtol=1e-12,
    )
    h = ds["heldout_rmse"]
    assert np.isfinite(h).all() and set(h["setting"].values) == {"default", "tuned"}
    best = int(np.nanargmin(ds["objective_rmse"].values))
    assert float(h.sel(setting="tuned", split="train")) == pytest.approx(
        float(ds["objective_rmse"][best])
    )
    # the defaults' training score is their trial's (trial 0), and the export beats it
    assert float(h.sel(setting="default", split="train")) == float(ds["objective_rmse"][0])
    assert best != 0 and float(ds["objective_rmse"][best]) < float(ds["objective_rmse"][0])
    for text in ("defaults (paper)", "best trial", "held-out (2 samples)"):
        assert text in second.stdout, text
    # the tuned groups and the study's own overrides of the experiment (its 10 s segments)
    assert "run them: python -m workbench filter=tuned_s model=tuned_s case.segment_s=10\n" in (
        second.stdout
    )
    overrides = (folder / "best_overrides.txt").read_text().split()
    assert overrides and all("=" in o for o in overrides)
    assert ds["overrides"].values[best] == " ".join(overrides)
    for name in ("history", "importances", "parallel", "contour", "intermediate"):
        png = folder / "plots" / f"{name}.png"
        assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    tuned = exp / "studies" / "conf"
    assert (tuned / "filter" / "tuned_s.yaml").exists()
    from workbench.__main__ import main

    argv = ["filter=tuned_s", "model=tuned_s", "--cfg", "job"]
    env = {"WORKBENCH_EXPERIMENTS_DIR": str(exp)}
    p = run_main(main, "workbench", argv, exp.parent, monkeypatch, capfd, **env)
    assert p.returncode == 0, p.stderr
    for o in overrides:
        key, val = o.split("=")
        assert f"{key.split('.')[1]}: {val}" in p.stdout or key.endswith("refresh"), o


def test_sqlite_storage_is_a_file_and_loads(study):
    exp = study[0]
    db = exp / "studies" / "s" / "study.db"
    assert db.exists()
    s = optuna.load_study(study_name="s", storage=f"sqlite:///{db}")
    assert len(s.trials) == 8 and all("overrides" in t.user_attrs for t in s.trials)


def test_a_study_resumed_on_other_data_or_seed_is_refused(study, monkeypatch, capfd):
    # main() in this process (tests/inprocess.py); tests/test_reliability_tune.py runs the
    # command on refused studies
    from workbench.tune.__main__ import main

    exp = study[0]
    for change, what in (("sensors.noise=0.3", "base"), ("study.seed=1", "seed")):
        argv = ["study.name=s", "study.n_trials=9", *TINY, change]
        env = {"WORKBENCH_EXPERIMENTS_DIR": str(exp)}
        p = run_main(main, "workbench.tune", argv, exp.parent, monkeypatch, capfd, **env)
        assert p.returncode == 2, p.stderr[-2000:]
        assert f"exists with different settings ({what})" in p.stderr
    s = optuna.load_study(study_name="s", storage=f"sqlite:///{exp / 'studies/s/study.db'}")
    assert len(s.trials) == 8  # nothing was added to it


@pytest.mark.slow
def test_two_workers_on_one_journal_produce_distinct_trials(tmp_path):
    # two worker processes (the joblib launcher) on one journal: the command, one training
    # sample (what is checked is which worker made which trial, not the scores)
    exp = tmp_path / "exp"
    p = tune(
        [
            "-m",
            "worker=0,1",
            "hydra/launcher=joblib",
            "study.storage=journal",
            "study.name=j",
            "study.n_trials=4",
            *ONE,
            "study.plots=false",
        ],
        exp,
    )
    assert p.returncode == 0, p.stderr
    assert (exp / "studies" / "j" / "study.journal").exists()
    ds = xr.load_dataset(exp / "studies" / "j" / "trials.nc")
    assert ds.sizes["trial"] >= 4 and set(ds["worker"].values) == {0, 1}
    keys = {str(o) for o in ds["overrides"].values}
    assert len(keys) == ds.sizes["trial"]  # no two trials alike


def test_two_objectives_export_the_pareto_front(tmp_path):
    exp = tmp_path / "exp"
    args = ["study=pareto", "study.name=p", "study.n_trials=4", *TINY, "study.test=[S2]"]
    p = tune_here(args, exp)
    assert p.returncode == 0, p.stderr
    ds = xr.load_dataset(exp / "studies" / "p" / "trials.nc")
    assert {"objective_rmse", "objective_refreshes", "pareto"} <= set(ds.data_vars)
    assert ds["pareto"].any()
    assert (exp / "studies" / "p" / "plots" / "pareto.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    "args,msg",
    [
        (["study.space.alpha.low=0.5"], "low (0.5) must be below high (0.1)"),
        (["study.space.alpha.key=filter.alfa"], "key 'filter.alfa' is not a setting"),
        (["study.space.alpha.type=floaty"], "type must be one of float, int, categorical"),
        (["study.space.window.log=true", "study.space.window.low=0"], "needs low > 0"),
        (["+study.space.bad=3"], "must be a mapping with key and type"),
        (["study.sampler=grid"], "study.sampler must be one of tpe, cmaes, random"),
        (["study.train=[S1]", "study.test=[S1]"], "share samples"),
        (["study=nosuch"], "unknown study option 'nosuch'"),
    ],
)
def test_malformed_study_exits_2_with_one_sentence(tmp_path, args, msg, monkeypatch, capfd):
    # main() in this process (tests/inprocess.py); the refused resumption below and
    # tests/test_reliability_tune.py run the command
    from workbench.tune.__main__ import main

    argv = ["study.name=bad", *args]
    exp = str(tmp_path / "exp")
    p = run_main(
        main, "workbench.tune", argv, tmp_path, monkeypatch, capfd, WORKBENCH_EXPERIMENTS_DIR=exp
    )
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = [ln for ln in p.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and msg in lines[0], p.stderr
    assert not list((tmp_path / "exp").rglob("study.db"))  # no study was created


def test_default_space_has_the_paper_defaults():
    cfg = composed()
    params = {p.name: p for p in parse_space(dict(cfg.study.space), cfg)}
    assert set(params) >= {
        "alpha",
        "rho",
        "beta",
        "q0_scale",
        "r0_scale",
        "threshold_k",
        "window",
        "rank",
    }
    assert params["alpha"].low == 0.02 and params["alpha"].high == 0.1
    assert params["alpha"].default == 0.05 and params["window"].default == 100
    assert params["rank"].default == 6
    assert cfg.study.sampler == "tpe" and cfg.study.train == "segments:AB"
    assert composed(["study=cmaes"]).study.sampler == "cmaes"


def test_conditional_parameters_follow_their_condition():
    cfg = composed()
    params = parse_space(dict(cfg.study.space), cfg)
    base = {
        "alpha": 0.05,
        "rho": 0.95,
        "beta": 1.0,
        "q0_scale": 1.0,
        "r0_scale": 1.0,
        "window": 100,
        "rank": 6,
    }
    every = suggest(optuna.trial.FixedTrial({**base, "refresh": "every"}), params, cfg)
    assert "filter.threshold_k" not in every
    thr = suggest(
        optuna.trial.FixedTrial({**base, "refresh": "threshold", "threshold_k": 2.0}), params, cfg
    )
    assert thr["filter.threshold_k"] == 2.0 and thr["model.refresh"] == "threshold"
    with pytest.raises(ConfigError, match="needs a non-empty choices"):
        parse_space({"r": {"key": "model.rank", "type": "categorical", "choices": []}}, cfg)


def test_a_report_builds_from_a_study_alone(study, monkeypatch, capfd):
    # main() in this process (tests/inprocess.py); tests/test_report.py runs the command
    from workbench.report.__main__ import main

    exp = study[0]
    out = exp.parent / "study_report"
    argv = [exp / "studies" / "s", "--out", out]
    p = run_main(main, "workbench.report", argv, exp.parent, monkeypatch, capfd)
    assert p.returncode == 0, p.stderr
    import json

    meta = json.loads((out / "report.json").read_text())
    skipped = {s["item"]: s["reason"] for s in meta["skipped"]}
    assert "estimation results" in skipped["Table 3"] and "Optuna study" not in skipped
    assert "## 3. Optuna study" in (out / "index.md").read_text()


def test_the_tuned_command_carries_the_searched_keys_the_tuned_configs_cannot():
    from workbench.tune.export import tuned_command

    best = {"filter.alpha": 0.05, "model.rank": 8}
    assert tuned_command("tuned_x", best) == "filter=tuned_x model=tuned_x"
    best |= {"protocol.identify_on": "truth", "experiment.q0_noise_correction": False}
    assert tuned_command("tuned_x", best) == (
        "filter=tuned_x model=tuned_x protocol.identify_on=truth "
        "experiment.q0_noise_correction=False"
    )
    given = ["data=openfast", "data.dir=/my runs", "study.name=x", "worker=1", "model.rank=4"]
    given += ["hydra/launcher=joblib", "protocol.identify_on=estimate", "+filter.variants=[kf]"]
    assert tuned_command("tuned_x", best, given) == (
        "filter=tuned_x model=tuned_x data=openfast 'data.dir=/my runs' "
        "protocol.identify_on=truth experiment.q0_noise_correction=False"
    )
