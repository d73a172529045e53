"""Window samples (GROUP@T0-T1) and the rank study on the paper's Figs. 18-19 window."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from omegaconf import OmegaConf

from workbench.config import science_of
from workbench.data import get_sample
from workbench.errors import ConfigError, DataError
from workbench.estimate import BaselineSettings, EstimationConfig, estimate
from workbench.filters import PRESETS
from workbench.rank_window import rank_window


def test_a_window_sample_names_any_span_of_a_record():
    s = get_sample("dlc2@1600-1700")
    assert (s.sample, s.dlc, s.case, s.segment) == ("DLC2@1600-1700", "DLC2", "C2", "window")
    assert (s.t_start, s.t_end) == (1600.0, 1700.0)
    assert s.index != get_sample("DLC2@1601-1700").index  # its own noise seed


@pytest.mark.parametrize(
    ("key", "msg"),
    [
        ("DLC2@1700-1600", "start must be before its end"),
        ("DLC9@1600-1700", "unknown DLC 'DLC9'"),
        ("DLC2@1600", "expected GROUP@T0-T1"),
    ],
)
def test_a_bad_window_sample_is_one_sentence(key, msg):
    with pytest.raises(DataError, match=msg):
        get_sample(key)


def test_a_segment_longer_than_the_sample_is_refused():
    cfg = EstimationConfig(segment_s=60.0, baseline=BaselineSettings.none())
    with pytest.raises(ConfigError, match="longer than the sample's window"):
        estimate("S1", cfg)


def test_a_window_sample_runs_over_its_whole_span():
    cfg = EstimationConfig(
        segment_s=12.0,
        baseline=BaselineSettings.none(),
        smoother=False,
        filters=(PRESETS["astkf"],),
    )
    ds = estimate("DLC1@1600-1612", cfg)
    t = ds["time"].values[0]
    assert t[0] == pytest.approx(1600.0) and ds.sizes["step"] == 480


def test_the_rank_study_varies_only_rank_and_seed():
    cfg = EstimationConfig(filters=(PRESETS["kf"], PRESETS["astkf"]))
    rw = rank_window(cfg, window="DLC2@1600-1606", ranks=(3, 6), seeds=2)
    assert list(rw["rw_rank"].values) == [3, 6] and list(rw["rw_seed"].values) == [12600, 12601]
    assert list(rw["rw_estimator"].values) == ["measure", "dmd_prior", "astkf"]
    m = rw["rw_rmse"].sel(rw_estimator="measure").values
    assert np.allclose(m[0], m[1]) and not np.isclose(m[0, 0], m[0, 1])  # same noise per seed
    # the first seed's rank-6 series is the estimation experiment's own (nothing re-derived)
    one = estimate(
        "DLC2@1600-1606",
        dataclasses.replace(
            cfg,
            filters=(PRESETS["astkf"],),
            segment_s=6.0,
            baseline=BaselineSettings.none(),
            smoother=False,
            diagnostics=False,
        ),
    )
    ours = float(one["rmse_overall"].sel(estimator="astkf", group="displacements").squeeze())
    assert rw["rw_rmse"].sel(rw_rank=6, rw_estimator="astkf").values[0] == pytest.approx(ours)
    with pytest.raises(ConfigError, match="positive integer"):
        rank_window(cfg, seeds=0)


def test_analysis_settings_do_not_change_an_estimation_jobs_hash():
    est = OmegaConf.create({"job": "estimate", "analysis": {"rank_seeds": 5}, "model": {"rank": 6}})
    other = OmegaConf.merge(est, {"analysis": {"rank_seeds": 1}})
    assert science_of(est) == science_of(other)
    an = OmegaConf.merge(est, {"job": "analysis"})
    assert science_of(an) != science_of(OmegaConf.merge(an, {"analysis": {"rank_seeds": 1}}))


def test_a_window_sample_is_selectable_beside_matrix_samples():
    from workbench.data.cases import select_samples

    got = [s.sample for s in select_samples(["S1", "dlc2@1600-1700"])]
    assert got == ["S1", "DLC2@1600-1700"]
