"""Command-line behaviour: the default job, exit code 2 on bad input, config composition.

The commands run as commands, except where what they print is the point and not the process:
those run as ``main()`` in this process (tests/inprocess.py).
"""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from inprocess import run_main

from workbench.data.schema import DISPLACEMENTS

REPO = Path(__file__).resolve().parents[1]


def run(args, tmp_path, module="workbench"):
    env = dict(os.environ, WORKBENCH_EXPERIMENTS_DIR=str(tmp_path / "exp"))
    return subprocess.run(
        [sys.executable, "-m", module, *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=600,
    )


def run_here(args, tmp_path, monkeypatch, capfd, module="workbench"):
    """``run`` as ``main()`` in this process."""
    import importlib

    main = importlib.import_module(f"{module}.__main__").main
    env = {"WORKBENCH_EXPERIMENTS_DIR": str(tmp_path / "exp")}
    return run_main(main, module, args, tmp_path, monkeypatch, capfd, **env)


def test_default_job_prints_the_table_4_comparison_and_saves_the_result(tmp_path):
    p = run([], tmp_path)
    assert p.returncode == 0, p.stderr
    for text in (
        "S5 (DLC2)",
        "measurement protocol, rank 6, L = 100, astkf",
        "PtfmHeave",
        "TTDspFA",
        "Overall (8)",
        "Overall (16)",
        "Kalman/Measure",
        "paper S5 Measure",  # the same sample's paper numbers: its Table 3 row
        "0.4540",
        "0.0762",
        "paper: Table 3, row S5 (overall only)",
    ):
        assert text in p.stdout, text
    assert "paper S6" not in p.stdout and "0.0808" not in p.stdout  # Table 4 is S6's
    saved = list((tmp_path / "exp").rglob("result.nc"))
    assert len(saved) == 1 and (saved[0].parent / "run.json").exists()
    import xarray as xr

    ds = xr.load_dataset(saved[0])
    assert ds.attrs["protocol"] == "measurement" and "provenance_config_yaml" in ds.attrs
    assert set(ds["estimator"].values) >= {"measure", "dmd_prior", "kf", "astkf", "rts"}


def test_truth_protocol_is_labelled_optimistic(tmp_path, monkeypatch, capfd):
    args = ["protocol=truth", "save=false", "case.segment_s=10"]
    p = run_here(args, tmp_path, monkeypatch, capfd)
    assert p.returncode == 0, p.stderr
    assert "optimistic" in p.stdout and "truth protocol" in p.stdout


@pytest.mark.parametrize(
    "args,msg",
    [
        (["case.samples=S99"], "unknown sample 'S99'"),
        (["data=openfast"], "data=openfast needs data.dir"),
        (["data=openfast", "data.dir=/nonexistent/folder"], "does not exist"),
        (["sensors.noise=-1"], "sensor noise must be a non-negative number"),
        (["sensors.layout=[PtfmHeve]"], "unknown state 'PtfmHeve'"),
        (["model.rank=six"], "model.rank must be an integer, got 'six'."),
        (["+baseline.oracel=true"], "unknown setting baseline.oracel (did you mean 'oracle'?)"),
        (["protocol.identify_on=???"], "protocol.identify_on has no value (???)"),
        # Hydra's internals reject these with a plain ValueError / TypeError
        (["model.input_lags.x=1"], "cannot apply the overrides 'model.input_lags.x=1'"),
        (["sensors=5"], "cannot apply the overrides 'sensors=5': Config group override"),
    ],
)
def test_bad_input_exits_2_with_one_sentence(tmp_path, args, msg, monkeypatch, capfd):
    # main() in this process; the next test runs one of them as the command
    p = run_here(args, tmp_path, monkeypatch, capfd)
    assert_one_line_error(p, msg)


def test_bad_input_exits_2_with_one_sentence_from_the_command(tmp_path):
    assert_one_line_error(run(["case.samples=S99"], tmp_path), "unknown sample 'S99'")


def assert_one_line_error(p, msg):
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = [ln for ln in p.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and msg in lines[0], p.stderr
    assert "Traceback" not in p.stderr


def test_data_cli_bad_openfast_dir_exits_2(tmp_path):
    p = run(
        ["stats", "--dlc", "DLC1", "--openfast-dir", str(tmp_path / "none")],
        tmp_path,
        module="workbench.data",
    )
    assert p.returncode == 2 and "does not exist" in p.stderr and "Traceback" not in p.stderr


@pytest.mark.shared
def test_stats_command_prints_both_comparisons(tmp_path, shared_openfast):
    p = run(["stats", "--openfast-dir", str(shared_openfast)], tmp_path, module="workbench.data")
    assert p.returncode == 0, p.stderr
    assert p.stdout.count("paper's Table 2") == 2 and p.stdout.count("OpenFAST v5") == 2
    for ch in DISPLACEMENTS:
        assert p.stdout.count(ch) >= 4, ch


def test_periods_command(tmp_path, monkeypatch, capfd):
    p = run_here(["periods"], tmp_path, monkeypatch, capfd, module="workbench.data")
    assert p.returncode == 0 and p.stdout.count("yes") == 7, p.stdout


@pytest.mark.slow
def test_wheel_packages_the_configs(tmp_path):
    p = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path), str(REPO)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    wheel = next(tmp_path.glob("workbench-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert "workbench/conf/config.yaml" in names
    assert "workbench/conf/data/builtin.yaml" in names
    assert "workbench/data/simulate/iea15_volturnus_tables.nc" in names
    assert "workbench/data/dlc_matrix.csv" in names
    assert "workbench/reference/paper.json" in names


def test_blas_threads_are_held_for_the_job_and_a_bad_setting_is_one_sentence(tmp_path):
    from threadpoolctl import threadpool_info

    from workbench.cli import hold_blas_threads

    assert hold_blas_threads() == 1  # the default (the conftest already holds it)
    assert all(p["num_threads"] == 1 for p in threadpool_info() if p["user_api"] == "blas")
    env = dict(os.environ, WORKBENCH_BLAS_THREADS="two", WORKBENCH_EXPERIMENTS_DIR=str(tmp_path))
    p = subprocess.run(
        [sys.executable, "-m", "workbench", "save=false"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=600,
    )
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert "WORKBENCH_BLAS_THREADS must be a whole number of threads, got 'two'." in p.stderr


def test_the_offline_protocol_runs_from_the_command_line_with_a_partial_layout(
    tmp_path, monkeypatch, capfd
):
    layout = "sensors.layout=[PtfmSurge,PtfmSway,PtfmHeave,PtfmRoll,PtfmPitch,PtfmYaw,RotSpeed]"
    args = ["protocol=offline", layout, "case.segment_s=10", "save=false"]
    p = run_here(args, tmp_path, monkeypatch, capfd)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "offline protocol" in p.stdout and "TTDspFA" in p.stdout


@pytest.mark.parametrize(
    ("module", "text"),
    [
        ("workbench", "one state-estimation experiment"),
        ("workbench.tune", "an Optuna study of the filter settings"),
        ("workbench.report", "--out"),
        ("workbench.runs", "list,show,compare,collect"),
        ("workbench.live", "--sample"),
        ("workbench.data", "stats,generate,periods"),
    ],
)
def test_every_command_describes_itself_in_its_help(module, text, tmp_path):
    p = run(["--help"], tmp_path, module=module)
    assert p.returncode == 0, p.stderr
    assert text in p.stdout and "powered by Hydra" not in p.stdout


def test_the_experiment_block_sets_the_estimation_fields_by_their_names(tmp_path):
    from hydra import compose, initialize_config_dir

    from workbench.config import estimation_config_from_cfg

    with initialize_config_dir(str(REPO / "conf"), version_base=None):
        cfg = compose(
            "config",
            overrides=[
                "experiment.horizons_s=[1,2]",
                "experiment.diagnostics=false",
                "experiment.q0_noise_correction=false",
                "experiment.forecast_stride_s=0.5",
            ],
        )
        bad = compose("config", overrides=["experiment.horizons_s=soon"])
    est = estimation_config_from_cfg(cfg)
    assert est.horizons_s == (1.0, 2.0) and est.forecast_stride_s == 0.5
    assert est.diagnostics is False and est.q0_noise_correction is False
    from workbench.errors import ConfigError

    with pytest.raises(ConfigError, match="experiment.horizons_s must be a list of numbers"):
        estimation_config_from_cfg(bad)
