"""The Hydra workbench: config groups, sweeps, job files, collect, resume, launchers, registry.

Sweeps run as ``main()`` in this process (tests/inprocess.py) unless processes are the point:
a sweep killed mid-way, the joblib and submitit launchers, two sweeps started together.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from hydra import compose, initialize_config_dir
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser
from inprocess import run_main, run_main_once

from workbench.__main__ import _conf_dir, estimation_config_from_cfg, samples_from_cfg
from workbench.results import combine, job_dirs

CONF = Path(_conf_dir())
GROUPS = {
    g: sorted(f.stem for f in (CONF / g).glob("*.yaml"))
    for g in ("data", "case", "sensors", "model", "filter", "protocol")
}
# tiny jobs: one sample, a 10 s analysis segment
TINY = ["case.segment_s=10"]
# where the launching and resuming are the point, not the estimators: the data-driven filters
# only (no physics-model or naive baselines beside them)
LEAN = [*TINY, "baseline.physics=false", "baseline.naive=false"]


def wb(args, exp, *, module="workbench", cwd=None, timeout=600, popen=False):
    env = dict(os.environ, WORKBENCH_EXPERIMENTS_DIR=str(exp))
    cmd = [sys.executable, "-m", module, *args]
    if popen:
        return subprocess.Popen(
            cmd,
            env=env,
            cwd=cwd or exp.parent,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
    return subprocess.run(
        cmd, capture_output=True, text=True, env=env, cwd=cwd or exp.parent, timeout=timeout
    )


def wb_here(args, exp, monkeypatch=None, capfd=None, *, module="workbench"):
    """``python -m workbench ARGS`` (or ``module``) as ``main()`` in this process.

    With the test's ``monkeypatch`` and ``capfd`` (fd-level output), without them in a module
    fixture (Python-level output).
    """
    import importlib

    main = importlib.import_module(f"{module}.__main__" if module == "workbench" else module).main
    env = {"WORKBENCH_EXPERIMENTS_DIR": str(exp)}
    if monkeypatch is None:
        return run_main_once(main, module, args, exp.parent, **env)
    return run_main(main, module, args, exp.parent, monkeypatch, capfd, **env)


def composed(overrides, hydra=False):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(config_name="config", overrides=overrides, return_hydra_config=hydra)


@pytest.mark.parametrize("group,option", [(g, o) for g, opts in GROUPS.items() for o in opts])
def test_every_config_in_every_group_composes_and_builds(group, option):
    overrides = [f"{group}={option}"]
    if group == "data" and option == "openfast":
        overrides.append("data.dir=/nowhere")
    cfg = composed(overrides)
    assert cfg[group] is not None
    samples = samples_from_cfg(cfg)
    est = estimation_config_from_cfg(cfg, samples)  # every setting converts and validates
    assert est.model.rank >= 1 and samples


@pytest.mark.parametrize("option", sorted(f.stem for f in (CONF / "point").glob("*.yaml")))
def test_every_paper_point_composes_and_builds(option):
    cfg = composed([f"+point={option}"])
    assert estimation_config_from_cfg(cfg, samples_from_cfg(cfg)).model.rank >= 1


@pytest.mark.parametrize("launcher", ["joblib", "local2", "slurm", "basic"])
def test_launcher_configs_compose(launcher):
    cfg = composed([f"hydra/launcher={launcher}"], hydra=True)
    assert cfg.hydra.launcher._target_


def expand(sweep, extra=()):
    """The job list a sweep file (plus command-line overrides) expands to."""
    cfg = composed([f"+sweep={sweep}"], hydra=True)
    assert cfg.hydra.mode.name == "MULTIRUN" and cfg.sweep_name == sweep
    params = [f"{k}={v}" for k, v in cfg.hydra.sweeper.params.items()]
    keys = {o.split("=")[0] for o in extra}
    params = [p for p in params if p.split("=")[0] not in keys] + list(extra)
    parsed = OverridesParser.create().parse_overrides(params)
    batches = BasicSweeper.split_arguments(parsed, None)
    return [sorted(job) for batch in batches for job in batch]


DLCS = [f"DLC{i}" for i in range(1, 9)]
SWEEPS = {
    "rank": [[f"model.rank={r}"] for r in (3, 4, 6, 8)],
    "window": [[f"model.window={w}"] for w in (50, 100, 200, 400)],
    "alpha": [[f"filter.alpha={a}"] for a in (0.02, 0.04, 0.06, 0.08, 0.1)],
    "threshold": [[f"filter.threshold_k={k}"] for k in (1, 2, 3, 4, 6)],
    "matrix": [[f"case.samples={d}"] for d in DLCS],
    "ablation": [
        sorted([f"protocol={p}", f"case.samples={d}"])
        for p in ("measurement", "truth", "offline")
        for d in DLCS
    ],
}


@pytest.mark.parametrize("sweep", sorted(SWEEPS))
def test_each_sweep_expands_to_the_expected_jobs(sweep):
    assert sorted(expand(sweep)) == sorted(SWEEPS[sweep])


def test_paper_sweep_points_and_command_line_combination():
    jobs = expand("paper")
    points = [j[0].split("=")[1] for j in jobs]
    assert len(points) == 18 and {"rank3", "rank4", "rank6", "rank8", "truth"} <= set(points)
    assert "figures" in points  # the paper analyses (analysis.nc)
    assert set(points) == {f.stem for f in (CONF / "point").glob("*.yaml")}
    combo = expand("rank", ["model.window=50,100,200"])
    assert len(combo) == 12 and ["model.rank=3", "model.window=50"] in combo
    cfg = composed(["+sweep=threshold"])
    assert cfg.model.refresh == "threshold"


def test_sample_selection_of_the_case_group():
    assert samples_from_cfg(composed([])) == ["S5"]
    assert samples_from_cfg(composed(["case=dlc", "case.samples=DLC5"])) == [
        "S17",
        "S18",
        "S19",
        "S20",
    ]
    assert len(samples_from_cfg(composed(["case=matrix"]))) == 32
    assert samples_from_cfg(composed(["case=list", "case.samples=[S6,DLC1]"]))[:2] == ["S1", "S2"]


@pytest.fixture(scope="module")
def tiny_sweep(tmp_path_factory):
    exp = tmp_path_factory.mktemp("tiny") / "exp"
    p = wb_here(["+sweep=rank", "model.rank=3,6", *TINY], exp)
    assert p.returncode == 0, p.stderr
    (sweep_dir,) = (exp / "sweeps" / "rank").iterdir()
    return exp, sweep_dir, p


def test_tiny_sweep_end_to_end(tiny_sweep):
    exp, sweep_dir, p = tiny_sweep
    ds = xr.load_dataset(sweep_dir / "results.nc")
    assert ds.sizes["model_rank"] == 2 and list(ds["model_rank"].values) == [3, 6]
    assert ds.sizes["case_segment_s"] == 1 and ds.sizes["step"] == 400  # 10 s at 40 Hz
    assert list(ds["run_status"].values.ravel()) == ["ok", "ok"]
    assert ds.attrs["jobs"] == 2 and ds.attrs["jobs_failed"] == 0
    # the combined values are the job files' values, which are the library's
    for d in job_dirs(sweep_dir):
        run = json.loads((d / "run.json").read_text())
        job = xr.load_dataset(d / "result.nc")
        rank = run["swept"]["model_rank"]
        a = ds["rmse_overall"].sel(model_rank=rank).squeeze(drop=True)
        b = job["rmse_overall"].squeeze(drop=True)
        np.testing.assert_array_equal(a.values, b.values)
        assert run["status"] == "ok" and run["summary"]["samples"] == 1
        for key in (
            "config_yaml",
            "overrides",
            "git_commit",
            "git_dirty",
            "packages",
            "host",
            "seeds",
            "started",
            "ended",
            "wall_s",
            "job_hash",
        ):
            assert key in run, key
        assert f"rank: {rank}" in run["config_yaml"]
        assert job.attrs["provenance_status"] == "ok"
        assert job["model_rank"].attrs["long_name"].startswith("swept parameter")
    from workbench.estimate import estimate

    cfg = composed(["model.rank=6", *TINY])
    direct = estimate("S5", estimation_config_from_cfg(cfg, ["S5"]))
    np.testing.assert_allclose(
        ds["rmse_overall"].sel(model_rank=6).squeeze(drop=True).values,
        direct["rmse_overall"].squeeze(drop=True).values,
        rtol=1e-12,
    )
    assert "model_rank=6" in p.stderr + p.stdout  # one-line summary per job
    names = sorted(d.name for d in job_dirs(sweep_dir))
    assert names == ["0_case.segment_s=10,model.rank=3", "1_case.segment_s=10,model.rank=6"]
    assert not list(sweep_dir.rglob("*.pkl")) and not list(sweep_dir.rglob("*.pickle"))


def test_registry_cli(tiny_sweep, monkeypatch, capfd):
    # main() in this process (tests/inprocess.py); tests/test_reliability.py runs the command
    from workbench.runs import main

    exp, sweep_dir, _ = tiny_sweep

    def runs(args):
        env = {"WORKBENCH_EXPERIMENTS_DIR": str(exp)}
        return run_main(main, "workbench.runs", args, exp.parent, monkeypatch, capfd, **env)

    p = runs(["list"])
    assert p.returncode == 0, p.stderr
    launch = sweep_dir.name.rsplit("_", 1)[1]
    assert f"{launch}/0" in p.stdout and f"{launch}/1" in p.stdout and "rank=6" in p.stdout
    p = runs(["show", f"{launch}/1"])
    assert p.returncode == 0 and "Overall (8)" in p.stdout and "git_commit" in p.stdout
    p = runs(["compare", f"{launch}/0", f"{launch}/1"])
    assert p.returncode == 0 and "astkf" in p.stdout and "rank" in p.stdout
    (sweep_dir / "results.nc").unlink()
    p = runs(["collect", str(sweep_dir)])
    assert p.returncode == 0 and (sweep_dir / "results.nc").exists()
    p = runs(["show", "nonexistent"])
    assert p.returncode == 2 and p.stderr.startswith("error: no run matches")


@pytest.mark.slow
def test_a_sweep_killed_mid_way_resumes_to_identical_results(tmp_path, monkeypatch, capfd):
    # the killed sweep is a process (its group is killed); the resumed and the fresh sweep
    # run in this process
    exp = tmp_path / "exp"
    args = ["-m", "model.rank=3,6,8", *LEAN]
    proc = wb([*args, "hydra.sweep.dir=" + str(tmp_path / "killed")], exp, popen=True)
    deadline = time.time() + 300
    while time.time() < deadline:
        done = [d for d in job_dirs(tmp_path / "killed") if (d / "result.nc").exists()]
        if len(done) >= 1 or proc.poll() is not None:
            break
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    n_done = len([d for d in job_dirs(tmp_path / "killed") if (d / "result.nc").exists()])
    assert 1 <= n_done < 3, "the sweep must be killed mid-way"
    assert not (tmp_path / "killed" / "results.nc").exists()
    rerun = wb_here([*args, "hydra.sweep.dir=" + str(tmp_path / "rerun")], exp, monkeypatch, capfd)
    assert rerun.returncode == 0, rerun.stderr
    fresh_args = [*args, "resume=false", "hydra.sweep.dir=" + str(tmp_path / "fresh")]
    fresh = wb_here(fresh_args, exp, monkeypatch, capfd)
    assert fresh.returncode == 0, fresh.stderr
    a = xr.load_dataset(tmp_path / "rerun" / "results.nc")
    b = xr.load_dataset(tmp_path / "fresh" / "results.nc")
    science = [v for v in a.data_vars if not v.startswith("run_")]
    xr.testing.assert_equal(a[science], b[science])
    skip = ("combined_at", "sweep_dir")
    assert {k: v for k, v in a.attrs.items() if k not in skip} == {
        k: v for k, v in b.attrs.items() if k not in skip
    }
    served = [s for s in a["run_served_from"].values.ravel() if s]
    assert len(served) >= n_done and all(str(tmp_path / "killed") in s for s in served)
    assert list(b["run_served_from"].values.ravel()) == [""] * 3


def test_failed_jobs_are_recorded_not_missing(tmp_path, monkeypatch, capfd):
    exp = tmp_path / "exp"
    p = wb_here(["-m", "model.window=5,100", "model.rank=6", *TINY], exp, monkeypatch, capfd)
    assert p.returncode == 2  # a job failed on bad input
    assert "must be an integer larger than the rank" in p.stdout + p.stderr
    (sweep_dir,) = (exp / "sweeps" / "adhoc").iterdir()
    ds = xr.load_dataset(sweep_dir / "results.nc")
    st = dict(zip(ds["model_window"].values, ds["run_status"].values.ravel(), strict=True))
    assert st == {5: "failed", 100: "ok"}
    err = ds["run_error"].sel(model_window=5).item()
    assert "larger than the rank" in err
    assert np.isnan(ds["rmse_overall"].sel(model_window=5)).all()
    assert np.isfinite(ds["rmse_overall"].sel(model_window=100)).all()
    assert ds.attrs["jobs_failed"] == 1


@pytest.mark.parametrize("bad", ["+seriess=all", "job=figures"])
def test_a_bad_top_level_setting_fails_every_job_of_a_sweep_on_record(
    bad, tmp_path, monkeypatch, capfd
):
    """Refused inside each job: recorded as failed jobs (exit 2), not a sweep with no jobs."""
    exp = tmp_path / "exp"
    p = wb_here(["-m", bad, "model.rank=3,4", *TINY], exp, monkeypatch, capfd)
    assert p.returncode == 2, (p.stdout, p.stderr)
    (sweep_dir,) = (exp / "sweeps" / "adhoc").iterdir()
    ds = xr.load_dataset(sweep_dir / "results.nc")
    assert list(ds["run_status"].values.ravel()) == ["failed", "failed"]
    assert all(("seriess" in e or "job must be" in e) for e in ds["run_error"].values.ravel())


def test_matrix_style_jobs_combine_along_sample(tmp_path, monkeypatch, capfd):
    exp = tmp_path / "exp"
    p = wb_here(["-m", "case.samples=S1,S5", "series=none", *TINY], exp, monkeypatch, capfd)
    assert p.returncode == 0, p.stderr
    (sweep_dir,) = (exp / "sweeps" / "adhoc").iterdir()
    ds = xr.load_dataset(sweep_dir / "results.nc")
    assert list(ds["sample"].values) == ["S1", "S5"] and "case_samples" not in ds.dims
    assert list(ds["run_status"].values.ravel()) == ["ok", "ok"]
    assert "estimate" not in ds  # series=none


@pytest.mark.slow
def test_joblib_launcher_runs_two_workers(tmp_path):
    exp = tmp_path / "exp"
    p = wb(["+sweep=rank", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", *LEAN], exp)
    assert p.returncode == 0, p.stderr
    (sweep_dir,) = (exp / "sweeps" / "rank").iterdir()
    runs = [json.loads((d / "run.json").read_text()) for d in job_dirs(sweep_dir)]
    assert len(runs) == 4 and all(r["status"] == "ok" for r in runs)
    assert len({r["pid"] for r in runs}) == 2  # two worker processes
    ds = xr.load_dataset(sweep_dir / "results.nc")
    assert list(ds["model_rank"].values) == [3, 4, 6, 8]


@pytest.mark.slow
def test_submitit_launcher_path_runs_locally(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    exp = tmp_path / "exp"
    p = wb(["-m", "model.rank=3,6", "hydra/launcher=submitit_local", *LEAN], exp)
    assert p.returncode == 0, p.stderr
    (sweep_dir,) = (exp / "sweeps" / "adhoc").iterdir()
    assert xr.load_dataset(sweep_dir / "results.nc").sizes["model_rank"] == 2


def test_two_sweeps_started_in_the_same_second_do_not_collide(tmp_path):
    exp = tmp_path / "exp"
    procs = [wb(["-m", "model.rank=6", *LEAN], exp, popen=True) for _ in range(2)]
    for pr in procs:
        pr.wait(timeout=600)
        assert pr.returncode == 0, pr.stderr.read()
    dirs = list((exp / "sweeps" / "adhoc").iterdir())
    assert len(dirs) == 2
    for d in dirs:
        assert len(job_dirs(d)) == 1 and (d / "results.nc").exists()


@pytest.mark.parametrize(
    "args,msg",
    [
        (["model=nosuch"], "unknown model option 'nosuch'"),
        (["+sweep=nosuch"], "unknown sweep option 'nosuch'"),
        (["model.rank=0"], "the W-DMD rank must be an integer >= 1, got 0"),
        (["model.rank=abc"], "model.rank must be an integer, got 'abc'"),
        (["filter.alpha=2"], "alpha must be in (0, 1), got 2.0"),
        (["model.rnk=3"], "unknown setting 'model.rnk'"),
        (["model.rank=["], "cannot parse the override"),
        (["case.samples=DLC9"], "unknown DLC 'DLC9'"),
        (["case.segment_s=2"], "segment_s must be longer than the longest forecast horizon"),
    ],
)
def test_bad_override_exits_2_with_one_sentence(tmp_path, args, msg, monkeypatch, capfd):
    # main() in this process (tests/inprocess.py); tests/test_cli.py runs the same as a command
    from workbench.__main__ import main

    exp = str(tmp_path / "exp")
    p = run_main(
        main, "workbench", args, tmp_path, monkeypatch, capfd, WORKBENCH_EXPERIMENTS_DIR=exp
    )
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = [ln for ln in p.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and msg in lines[0], p.stderr
    assert "Traceback" not in p.stderr


def test_combine_needs_job_files(tmp_path):
    from workbench.errors import DataError

    with pytest.raises(DataError, match="no job results"):
        combine(tmp_path)


@pytest.mark.slow
def test_analysis_jobs_are_written_beside_the_combined_results(tmp_path, monkeypatch, capfd):
    exp = tmp_path / "exp"
    short = ["analysis.rank_window=DLC2@1600-1606", "analysis.rank_seeds=1"]
    args = ["-m", "job=analysis,estimate", "filter=kf,sage_husa", "series=none", *TINY, *short]
    p = wb_here(args, exp, monkeypatch, capfd)
    assert p.returncode == 0, p.stderr
    (sweep_dir,) = (exp / "sweeps" / "adhoc").iterdir()
    ds = xr.load_dataset(sweep_dir / "results.nc")
    # string coordinates of different widths survive the netCDF round trip (no truncation)
    assert list(ds["filter"].values) == ["kf", "sage_husa"]
    assert list(ds["job"].values) == ["estimate"]  # the analyses are not combined
    names = sorted(f.name for f in sweep_dir.glob("analysis_*.nc"))
    assert len(names) == 2
    an = xr.load_dataset(sweep_dir / names[0]).squeeze(drop=True)  # length-1 swept dims
    assert an.attrs["result_kind"] == "paper_analysis"
    assert an.attrs["provenance_status"] == "ok"
    assert list(an["dlc"].values) == ["DLC1", "DLC2"]
    assert abs(float(an["dmd_freq_heave"].sel(dlc="DLC1")) / 0.6283 - 1) < 0.003  # C2
    # the rank study on the Figs. 18-19 window: ranks 3/4/6, the window's steps, the filter
    assert list(an["rw_rank"].values) == [3, 4, 6] and an.sizes["t_rw"] == 240
    assert an.attrs["rw_sample"] == "DLC2@1600-1606" and an.attrs["rw_primary"] == "kf"
    assert (an["rw_rmse"].sel(rw_estimator="kf") < an["rw_rmse"].sel(rw_estimator="measure")).all()
    job = next(d for d in job_dirs(sweep_dir) if "job=analysis" in d.name)
    shown = wb_here(["show", str(job)], exp, monkeypatch, capfd, module="workbench.runs")
    assert shown.returncode == 0 and "paper analyses (DLC1, DLC2)" in shown.stdout, shown.stderr


def test_the_adaptive_filter_is_set_from_conf():
    cfg = estimation_config_from_cfg(composed(["filter=adaptive", "filter.scale_prior=0.5"]))
    assert cfg.primary == "adaptive" and [f.name for f in cfg.filters] == ["kf", "adaptive"]
    ad = cfg.filters[1]
    assert ad.noise_scales and not (ad.fading or ad.adapt_q or ad.adapt_r)
    assert (ad.scale_prior, ad.scale_min, ad.scale_alpha, ad.scale_r) == (0.5, 1.0, 0.0025, True)
