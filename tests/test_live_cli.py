"""``python -m workbench.live``: a replay equals the batch path; errors, Ctrl-C, plain output."""

from __future__ import annotations

import functools
import io
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

from workbench.data import get_sample
from workbench.estimate import estimate
from workbench.filters.settings import preset
from workbench.live import Estimator, ResultRecorder, estimator_for, load_stretch, replay
from workbench.live.__main__ import INTERRUPTED_LIVE, main
from workbench.models.windowed import WindowConfig

SEG = get_sample("S5").t_start  # 1685 s
SHORT = ["--t0", str(SEG - 3), "--t1", str(SEG + 6)]  # 3 s of history, a 6 s segment


@functools.cache
def batch_and_replay(name: str, refresh: str, history_s: float):
    """The batch path's dataset and the replay's of the same stretch and settings."""
    window, settings = WindowConfig(refresh=refresh), preset(name)
    st = load_stretch("S5", window, settings, t0=SEG - history_s, t1=SEG + 6)
    est = estimator_for(st, window, settings)
    rec = ResultRecorder(st)
    stats = replay(st, est, recorder=rec)
    return estimate("S5", st.config), rec.dataset(est), stats


def assert_same_result(ours: xr.Dataset, ref: xr.Dataset) -> None:
    assert list(ours["estimator"].values) == list(ref["estimator"].values)
    for name, ref_var in ref.data_vars.items():
        a, b = ours[name].values, ref_var.values
        if b.dtype.kind == "f":
            np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-10, err_msg=name)
        else:
            np.testing.assert_array_equal(a, b, err_msg=name)


@pytest.mark.parametrize(
    "name,refresh,history_s",
    [("astkf", "every", 3.0), ("kf", "threshold", 15.0), ("adaptive", "every", 3.0)],
)
def test_a_replay_writes_the_batch_paths_result(name, refresh, history_s):
    ref, ours, stats = batch_and_replay(name, refresh, history_s)
    assert list(ref["estimator"].values) == ["measure", "dmd_prior", name, f"{name}_prior"]
    assert_same_result(ours, ref)
    # what the view shows is what the file says
    sel = {"sample": "S5", "estimator": name}
    assert stats.ratio() == pytest.approx(float(ref["ratio_to_measure"].sel(sel)), rel=1e-10)
    assert stats.refreshes == int(ref["refresh_count"].sel(sel))
    assert stats.lam_mean() == pytest.approx(float(ref["lambda_mean"].sel(sel)), rel=1e-10)
    np.testing.assert_allclose(stats.rmse()[0], ref["rmse_physical"].sel(sel).values, rtol=1e-9)


def test_the_cli_out_file_equals_the_batch_path_and_quiet_prints_plain_lines(tmp_path, capsys):
    out = tmp_path / "sub" / "replay.nc"
    assert main(["--quiet", *SHORT, "--out", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].startswith("S5 (DLC2), built-in simulator: W-DMD rank 6, L = 100")
    progress = [line for line in printed if line.startswith("t = ")]
    assert len(progress) == 2  # 360 samples: one line per 5 s (200 samples) and the last
    assert "Kalman/Measure" in progress[-1] and "[100.0%]" in progress[-1]
    assert any(
        line.startswith("Estimator.step latency over 260 filtered steps") for line in printed
    )
    assert printed[-1] == f"wrote {out}"
    ref, _, _ = batch_and_replay("astkf", "every", 3.0)
    with xr.open_dataset(out) as ds:
        for est in ("measure", "dmd_prior", "astkf", "astkf_prior"):
            np.testing.assert_allclose(
                ds["estimate"].sel(estimator=est).values,
                ref["estimate"].sel(estimator=est).values,
                rtol=1e-10,
                atol=1e-10,
            )
        assert "live_replay" in ds.attrs and ds.attrs["primary_filter"] == "astkf"
    assert [p.name for p in out.parent.iterdir()] == ["replay.nc"]  # no temporary left


@pytest.mark.parametrize(
    "args,words",
    [
        (["--sample", "S99"], "unknown sample 'S99'"),
        (["--openfast", "/nonexistent/openfast"], "does not exist"),
        (["--rank", "17"], "--rank must be between 1 and 16"),
        (["--t0", "-10"], "outside the record"),
        (["--t0", "1790", "--t1", "1900"], "within the record"),
        (["--t0", "1700", "--t1", "1690"], "leave no stretch"),
        (
            ["--t0", "1700", "--t1", "1710", "--out", "x.nc"],
            "a result file covers the analysis segment",
        ),
        (["--filter", "ukf"], "invalid choice: 'ukf'"),
    ],
)
def test_bad_input_is_one_sentence_and_exit_code_2(args, words, capsys):
    assert main(["--quiet", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and words in err, err
    assert "Traceback" not in err


def test_an_interrupted_replay_prints_its_summary_and_writes_nothing(tmp_path, capsys, monkeypatch):
    step = Estimator.step

    def interrupt_at_150(self, y, u):
        if self.k + 1 == 150:
            raise KeyboardInterrupt
        return step(self, y, u)

    monkeypatch.setattr(Estimator, "step", interrupt_at_150)
    out = tmp_path / "replay.nc"
    assert main([*SHORT, "--out", str(out)]) == 130  # not a terminal: the plain view
    cap = capsys.readouterr()
    assert cap.out.startswith("S5 (DLC2), built-in simulator")
    assert "interrupted after 150/360 samples" in cap.out
    assert "Estimator.step latency over 50 filtered steps" in cap.out
    assert cap.err.strip() == INTERRUPTED_LIVE
    assert not out.exists() and not list(tmp_path.iterdir())


class FakeClock:
    """A wall clock that advances by ``cost`` per reading and by what is slept."""

    def __init__(self, cost: float) -> None:
        self.t, self.cost, self.slept = 0.0, cost, 0.0

    def __call__(self) -> float:
        self.t += self.cost
        return self.t

    def sleep(self, s: float) -> None:
        self.t += s
        self.slept += s


@pytest.mark.parametrize("cost,overruns", [(0.005, 0), (0.02, 150)])
def test_realtime_pacing_sleeps_to_the_record_rate_and_counts_overruns(cost, overruns):
    window, settings = WindowConfig(window=20, rank=4), preset("kf")
    st = load_stretch("S5", window, settings, t0=1700.0, t1=1700.0 + 150 * 0.025)
    clock = FakeClock(cost)  # two readings per step: 2 cost per step against 25 ms
    stats = replay(
        st, estimator_for(st, window, settings), realtime=True, clock=clock, sleep=clock.sleep
    )
    assert stats.k == 149 and st.score_from == 20  # not a batch-path stretch: scored after L
    assert stats.overruns == overruns
    if overruns:  # 40 ms per step: never asleep, ever later
        assert clock.slept == 0 and stats.max_lag == pytest.approx(0.02 + 149 * 0.015)
    else:  # 10 ms per step: asleep the rest of each 25 ms, the record's pace
        assert stats.wall_s == pytest.approx(150 * 0.025, abs=0.02)


def test_the_command_stops_on_ctrl_c_with_exit_code_130():
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    cmd = [sys.executable, "-m", "workbench.live", "--quiet", "--realtime", "--t0", "1700"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    first = proc.stdout.readline()  # the title: the replay starts (25 s at the record's pace)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert first.startswith("S5 (DLC2)") and proc.returncode == 130
    assert "interrupted after" in out and err.strip() == INTERRUPTED_LIVE
    assert "Traceback" not in err


def test_a_bad_option_exits_2_from_the_command_line():
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    t = time.perf_counter()
    res = subprocess.run(
        [sys.executable, "-m", "workbench.live", "--sample", "S0"],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert res.returncode == 2 and res.stderr.startswith("error: unknown sample 'S0'")
    assert res.stderr.count("\n") == 1 and res.stdout == ""
    assert time.perf_counter() - t < 30


@pytest.mark.parametrize("name,refresh", [("astkf", "every"), ("sage_husa", "threshold")])
def test_the_batch_command_with_one_variant_runs_the_replays_settings(name, refresh):
    from hydra import compose, initialize_config_dir

    from workbench.config import conf_dir, estimation_config_from_cfg
    from workbench.live.replay import replay_config

    overrides = [
        f"filter={name}",
        f"filter.variants=[{name}]",
        "filter.smoother=false",
        f"model.refresh={refresh}",
        "case.history_s=3.0" if refresh == "every" else "case.history_s=15.0",
        "case.segment_s=6.0",
        "baseline.physics=false",
        "baseline.naive=false",
    ]
    with initialize_config_dir(config_dir=conf_dir(), version_base="1.3"):
        cfg = compose(config_name="config", overrides=overrides)
    batch = estimation_config_from_cfg(cfg, ["S5"])
    ours = replay_config(WindowConfig(refresh=refresh), preset(name), cfg.case.history_s, 6.0)
    assert batch == ours


def test_the_live_view_draws_the_channels_and_the_filter_statistics():
    from rich.console import Console

    from workbench.live.view import LiveView

    _, _, stats = batch_and_replay("astkf", "every", 3.0)
    console = Console(file=io.StringIO(), force_terminal=True, width=120)
    with LiveView("S5 replay", console=console) as view:
        view(stats, force=True)
    text = view.render(stats, wall=1.0).plain
    assert text.startswith("S5 replay\nt = 1690.975 s [") and "100.0%" in text
    assert "PtfmPitch_dot  deg/s" in text and "Kalman/Measure 0.3" in text
    assert "Estimator.step p50" in text and "overruns" not in text  # not paced
