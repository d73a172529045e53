"""The estimation experiment (workbench.estimate) and the metrics."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from workbench.data import SensorModel
from workbench.errors import ConfigError
from workbench.estimate import BaselineSettings, EstimationConfig, estimate
from workbench.filters import PRESETS
from workbench.metrics import error_share, overall_rmse, rmse
from workbench.models.windowed import WindowConfig


@pytest.fixture(scope="module")
def s5():
    return estimate("S5")


def test_result_dataset_structure(s5):
    assert list(s5["estimator"].values) == [
        "measure",
        "dmd_prior",
        "kf",
        "stf",
        "sage_husa",
        "astkf",
        "kf_prior",
        "stf_prior",
        "sage_husa_prior",
        "astkf_prior",
        "rts",
        "physics_kf",
        "kinematic_kf",
        "random_walk_kf",
        "lowpass",
    ]
    # every variant has its own prior; dmd_prior is the primary's
    np.testing.assert_array_equal(
        s5["estimate"].sel(estimator="dmd_prior"), s5["estimate"].sel(estimator="astkf_prior")
    )
    assert not np.allclose(
        s5["estimate"].sel(estimator="kf_prior"), s5["estimate"].sel(estimator="astkf_prior")
    )
    assert s5.sizes["variable"] == 16 and s5.sizes["step"] == 1600 and s5.sizes["horizon"] == 5
    assert s5["estimate"].dims == ("sample", "estimator", "step", "variable")
    for v in (
        "rmse",
        "rmse_physical",
        "rmse_overall",
        "error_share",
        "ratio_to_measure",
        "forecast_error",
        "lambda_mean",
        "refresh_count",
        "freq_dmd",
    ):
        assert v in s5 and s5[v].attrs.get("long_name"), v
    assert s5.attrs["protocol"] == "measurement" and "causal" in s5.attrs["protocol_note"]
    assert '"rank": 6' in s5.attrs["settings"] and s5.attrs["primary_filter"] == "astkf"


def test_measure_column_reproduces_the_papers_0447(s5):
    over = float(s5["rmse_overall"].sel(sample="S5", estimator="measure", group="displacements"))
    assert abs(over - 0.447) < 0.01
    assert float(s5["ratio_to_measure"].sel(sample="S5", estimator="measure")) == 1.0


def test_filters_beat_the_measurement_and_the_smoother_beats_the_filter(s5):
    r = s5["ratio_to_measure"].sel(sample="S5")
    for m in ("kf", "stf", "sage_husa", "astkf", "rts"):
        assert float(r.sel(estimator=m)) < 0.8, m
    assert float(r.sel(estimator="rts")) < float(r.sel(estimator="astkf"))  # the primary
    # physical RMSE is the scaled one times the channel's scale
    np.testing.assert_allclose(s5["rmse_physical"], s5["rmse"] * s5["scale_std"], rtol=1e-12)
    share = s5["error_share"].sel(sample="S5", estimator="astkf").values[:8]
    assert abs(share.sum() - 1) < 1e-12


def test_the_smoother_smooths_the_primary_and_the_variants_are_what_runs(s5):
    cfg = EstimationConfig(
        primary="kf", filters=(PRESETS["kf"],), segment_s=10.0, baseline=BaselineSettings.none()
    )
    ds = estimate("S5", cfg)
    assert list(ds["estimator"].values) == ["measure", "dmd_prior", "kf", "kf_prior", "rts"]
    # the KF (and its prior) do not depend on which other variants run beside it
    both = estimate("S5", dataclasses.replace(cfg, filters=both_filters()))
    for e in ("kf", "kf_prior", "rts"):
        np.testing.assert_allclose(
            both["rmse"].sel(estimator=e), ds["rmse"].sel(estimator=e), rtol=1e-12
        )
    # with the ASTKF primary, RTS smooths the ASTKF run: another estimate
    astkf = estimate("S5", dataclasses.replace(cfg, primary="astkf", filters=both_filters()))
    assert not np.allclose(astkf["rmse"].sel(estimator="rts"), ds["rmse"].sel(estimator="rts"))


def both_filters():
    return (PRESETS["kf"], PRESETS["astkf"])


def test_batched_samples_equal_single_runs(s5):
    both = estimate(["S6", "S5"])
    np.testing.assert_allclose(
        both["rmse"].sel(sample="S5"), s5["rmse"].sel(sample="S5"), rtol=1e-10
    )


def test_protocols_are_recorded_and_truth_is_labelled_optimistic():
    # the data-driven filters only: the physics-model and naive baselines do not use the protocol
    cfg = EstimationConfig(protocol="truth", keep_series=False, baseline=BaselineSettings.none())
    ds = estimate("S6", cfg)
    assert ds.attrs["protocol"] == "truth" and "optimistic" in ds.attrs["protocol_note"]
    assert "estimate" not in ds and "rmse" in ds
    est = estimate("S6", dataclasses.replace(cfg, protocol="estimate"))
    assert est.attrs["protocol"] == "estimate" and np.all(np.isfinite(est["rmse"].values[:, 2:]))


def test_threshold_refresh_refreshes_less_than_every_step():
    window = WindowConfig(refresh="threshold")
    cfg = EstimationConfig(model=window, keep_series=False, baseline=BaselineSettings.none())
    ds = estimate("S5", cfg)
    n = ds["refresh_count"].sel(sample="S5", estimator="astkf").item()
    assert 0 < n < 1600


def test_partial_sensor_layout_estimates_unmeasured_states():
    layout = (
        "PtfmSurge",
        "PtfmHeave",
        "PtfmPitch",
        "TTDspFA",
        "RotSpeed",
        "PtfmSway",
        "PtfmRoll",
        "PtfmYaw",
    )  # displacements only; rates unmeasured
    cfg = EstimationConfig(protocol="truth", keep_series=False, baseline=BaselineSettings.none())
    ds = estimate("S26", cfg, sensors=SensorModel(layout=layout))
    r = ds["rmse"].sel(sample="S26", estimator="kf")
    rates = [v for v in ds["variable"].values if v.endswith("_dot")]
    assert np.all(np.isnan(ds["rmse"].sel(sample="S26", estimator="measure", variable=rates)))
    assert np.all(r.sel(variable=rates).values < 1.0)  # the filter estimates unmeasured rates


@pytest.mark.parametrize(
    "kwargs,msg",
    [
        (dict(protocol="oracle"), "unknown protocol"),
        (dict(primary="ekf"), "is not among the variants"),
        (dict(history_s=1.0), "must cover one window"),
    ],
)
def test_bad_configuration(kwargs, msg):
    with pytest.raises(ConfigError, match=msg):
        EstimationConfig(**kwargs)


def test_measurement_protocol_needs_every_state_measured():
    with pytest.raises(ConfigError, match="needs every state measured"):
        estimate("S1", sensors=SensorModel(layout=("PtfmHeave",)))


def test_metrics_on_known_arrays():
    truth = np.zeros((10, 3))
    est = np.tile([1.0, 2.0, 0.0], (10, 1))
    np.testing.assert_allclose(rmse(est, truth), [1.0, 2.0, 0.0])
    assert overall_rmse(est, truth, slice(None)) == pytest.approx(np.sqrt(5 / 3))
    np.testing.assert_allclose(error_share(est, truth, slice(None)), [0.2, 0.8, 0.0])


@pytest.mark.parametrize(
    "refresh,protocol",
    [
        ("every", "measurement"),
        ("every_n", "measurement"),
        ("never", "measurement"),
        ("threshold", "measurement"),
        ("every_n", "estimate"),
    ],
)
def test_reduced_coordinates_at_full_rank_equal_full_coordinates(refresh, protocol):
    # an orthogonal change of coordinates (U^ square) must not change any estimate: checks the
    # carry-over z <- T z, P <- T P T^T, Q <- T Q T^T at every refresh, the RTS pass and, for
    # the threshold policy, that the forecast monitor sees each forecast through the H_k of
    # its own basis (with the first basis' H the reduced runs refreshed once where the full
    # ones did 150-426 times over 40 s); 15 s segments: 600 steps are enough to show it
    window = WindowConfig(rank=16, refresh=refresh, every_n=40)
    cfg = EstimationConfig(
        protocol=protocol,
        model=window,
        keep_series=False,
        baseline=BaselineSettings.none(),
        segment_s=15.0,
    )
    full = estimate("S13", cfg)
    red = estimate("S13", dataclasses.replace(cfg, coordinates="reduced"))
    if refresh == "threshold":
        counts = full["refresh_count"].sel(estimator=["kf", "stf", "sage_husa", "astkf"])
        assert (counts > 10).all()  # the threshold rule does fire here
    np.testing.assert_array_equal(red["refresh_count"].values, full["refresh_count"].values)
    # the estimate protocol feeds rounding differences back through the identification: 1e-5
    tol = 1e-8 if protocol == "measurement" else 1e-5
    np.testing.assert_allclose(red["rmse"].values, full["rmse"].values, rtol=tol, atol=1e-10)


def test_reduced_coordinates_at_rank_6_run_and_stay_in_the_subspace():
    ds = estimate("S5", EstimationConfig(coordinates="reduced", baseline=BaselineSettings.none()))
    assert np.all(np.isfinite(ds["rmse"].values[:, 1:]))
    assert '"coordinates": "reduced"' in ds.attrs["settings"]


def test_fixed_model_never_refreshes_and_fails_under_stochastic_conditions(s5):
    window = WindowConfig(window=600, refresh="never")
    cfg = EstimationConfig(
        model=window, history_s=20.0, keep_series=False, baseline=BaselineSettings.none()
    )
    ds = estimate("S5", cfg)
    assert (ds["refresh_count"].sel(sample="S5").sel(estimator=["kf", "astkf"]) == 0).all()
    # the paper's claim C7: one (A, B) cannot follow turbulent wind and irregular waves
    fixed = float(ds["rmse_overall"].sel(sample="S5", estimator="dmd_prior", group="all"))
    windowed = float(s5["rmse_overall"].sel(sample="S5", estimator="dmd_prior", group="all"))
    assert fixed > 2 * windowed


def test_plain_dmd_withholds_the_inputs():
    from workbench.data.prepared import prepare
    from workbench.models.source import RefreshPolicy
    from workbench.models.windowed_source import WindowedSource

    cfg = EstimationConfig(
        model=WindowConfig(control=False), keep_series=False, baseline=BaselineSettings.none()
    )
    prep = prepare("S5", history_s=20.0)
    src = WindowedSource(
        prep.ys[None],
        np.zeros_like(prep.us)[None],  # what estimate() gives the source for control=False
        cfg.model,
        RefreshPolicy(),
        rows=np.zeros(4, int),
        start=100,
        dt=0.025,
    )
    step = src.model(100, np.ones(4, bool), np.zeros((4, 16)))
    assert np.all(step.B == 0) and np.abs(step.A).max() > 0 and step.refreshed.all()
    ds = estimate("S5", cfg)
    assert float(ds["ratio_to_measure"].sel(sample="S5", estimator="astkf")) < 0.6


def test_delay_embedding_estimates_the_current_block():
    emb = EstimationConfig(
        model=WindowConfig(rank=8, delays=2),
        keep_series=False,
        baseline=BaselineSettings(physics=False),
    )
    b = estimate("S5", emb)
    assert b.sizes["variable"] == 16
    r = float(b["ratio_to_measure"].sel(sample="S5", estimator="astkf"))
    assert 0 < r < 0.6 and np.isfinite(b["forecast_error"]).all()
    with pytest.raises(ConfigError, match="delay embedding"):
        EstimationConfig(model=WindowConfig(method="iv", rank=16, window=2000, delays=2))
    # the result records its delay embedding (the settings are the config's, not the default's)
    assert json.loads(b.attrs["settings"])["model"]["delays"] == 2
    assert json.loads(b.attrs["settings"]) == json.loads(json.dumps(emb.to_dict(), default=str))


def test_uncertainty_is_stored_and_the_measurement_band_covers_95_percent(s5):
    cov = s5["coverage_2sigma_overall"].sel(sample="S5", group="all")
    assert abs(float(cov.sel(estimator="measure")) - 0.954) < 0.02  # the known sensor noise
    for name in ("kf", "astkf", "kinematic_kf", "random_walk_kf"):
        assert 0 < float(cov.sel(estimator=name)) <= 1, name
    assert np.isnan(cov.sel(estimator=["rts", "physics_kf", "lowpass", "dmd_prior"])).all()
    sd = s5["estimate_std"].sel(sample="S5", estimator="astkf")
    assert sd.attrs["units"] == "see variable_units" and (sd > 0).all()
    # physical units: the scaled posterior std times the channel's scale
    assert float(sd.sel(variable="PtfmSurge").mean()) > float(sd.sel(variable="PtfmPitch").mean())
    nees = s5["nees_mean"].sel(sample="S5")
    assert np.isfinite(nees.sel(estimator=["kf", "stf", "sage_husa", "astkf"])).all()
    lo, hi = s5["nees_mean"].attrs["chi2_band_95"]
    assert lo < 1 < hi
    # the per-step series behind the means
    for name in ("nis", "nees"):
        series = s5[name].sel(sample="S5")
        assert series.dims == ("estimator", "step") and series.sizes["step"] == 1600
        np.testing.assert_allclose(
            float(series.sel(estimator="astkf").mean()),
            float(s5[f"{name}_mean"].sel(sample="S5", estimator="astkf")),
            rtol=1e-5,
        )
        assert np.isnan(series.sel(estimator="kinematic_kf")).all()


@pytest.mark.parametrize(("method", "kinematic"), [("bcls", False), ("iv", True)])
def test_the_offline_protocol_takes_the_noise_robust_and_kinematic_methods(method, kinematic):
    """Clean training data: bcls sees zero noise; the kinematic rows take the channel scales."""
    window = WindowConfig(method=method, kinematic=kinematic, rank=16)
    cfg = EstimationConfig(
        model=window,
        protocol="offline",
        keep_series=False,
        baseline=BaselineSettings(physics=False),
        segment_s=10.0,
    )
    ds = estimate("S5", cfg)
    ratio = float(ds["ratio_to_measure"].sel(sample="S5", estimator="astkf"))
    assert np.isfinite(ds["rmse"].sel(sample="S5", estimator=["kf", "astkf"])).all()
    assert ratio < 1.0


def test_the_offline_protocol_trains_before_the_stretch_and_runs_with_few_sensors():
    from workbench.data import load_sample
    from workbench.data.prepared import prepare
    from workbench.errors import DataError
    from workbench.estimate.core import _training_stretch

    layout = ("PtfmSurge", "PtfmHeave", "PtfmPitch", "PtfmSway", "PtfmRoll", "PtfmYaw", "RotSpeed")
    cfg = EstimationConfig(
        protocol="offline", keep_series=False, baseline=BaselineSettings.none(), segment_s=10.0
    )
    ds = estimate("S5", cfg, sensors=SensorModel(layout=layout))
    assert ds.attrs["protocol"] == "offline" and "commissioning" in ds.attrs["protocol_note"]
    assert (ds["refresh_count"].sel(sample="S5", estimator=["kf", "astkf"]) == 0).all()
    rmse = ds["rmse"].sel(sample="S5", estimator="kf")
    # every state estimated; the unmeasured tower-top displacement better than its mean
    assert np.all(np.isfinite(rmse.values)) and float(rmse.sel(variable="TTDspFA")) < 1.0
    assert np.isfinite(ds["ratio_to_measure"].sel(sample="S5", estimator="kf"))
    # the training stretch is the record just before the filtered stretch, nothing after it
    full = load_sample("S5", span="record")
    p = prepare("S5", history_s=cfg.history_s, segment_s=10.0, record=full)
    x, u = _training_stretch(full, p, cfg)
    assert x.shape == (24_000, 16) and u.shape[0] == 24_000
    t0 = float(p.ds["time"].values[0])
    i_s = int(np.searchsorted(full["time"].values, t0 - 0.5 * 0.025))
    np.testing.assert_allclose(x[-1], p.scaler.transform(full_state(full)[i_s - 1]), rtol=1e-12)
    with pytest.raises(DataError, match="needs 1700 s of record before the stretch"):
        estimate("S5", dataclasses.replace(cfg, offline_train_s=1700.0))


def full_state(ds):
    from workbench.data.schema import state_matrix

    return state_matrix(ds, "truth")
