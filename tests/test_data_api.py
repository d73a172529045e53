"""The data API: load_sample, the sensor model, the cache, the DLC matrix, bad input."""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest
import xarray as xr

from workbench.data import (
    STATES,
    BuiltinSource,
    Scaler,
    SensorModel,
    get_case,
    load_sample,
    sample_ids,
    select_samples,
    shared_records,
    state_matrix,
)
from workbench.data.cases import LoadCase
from workbench.data.schema import INPUTS, make_record, validate_record
from workbench.errors import ConfigError, DataError


@pytest.fixture(scope="module")
def s5():
    return load_sample("S5")


def test_matrix_has_32_samples_in_8_dlcs():
    ids = sample_ids()
    assert ids == [f"S{i}" for i in range(1, 33)]
    assert len(select_samples("DLC3")) == 4
    assert [s.segment for s in select_samples("segments:AB")][:2] == ["A", "B"]
    assert len(select_samples(["S1", "DLC2", "S1"])) == 5


def test_sample_dataset_has_schema_and_cf_attributes(s5):
    for name in STATES + INPUTS:
        assert name in s5, name
        assert f"{name}_meas" in s5 or name in INPUTS
    for name, var in s5.data_vars.items():
        assert var.attrs.get("units"), name
        assert var.attrs.get("long_name"), name
    for key in (
        "sample",
        "dlc",
        "segment",
        "noise_seed",
        "wave_seed",
        "wind_seed",
        "source",
        "generator_version",
    ):
        assert key in s5.attrs, key
    assert s5.attrs["sample"] == "S5" and s5.attrs["dlc"] == "DLC2" and s5.attrs["segment"] == "A"
    assert int(s5["in_segment"].sum()) == 1600  # 40 s at 40 Hz
    assert s5.sizes["time"] == 1600 + 20 * 40  # plus the default 20 s of history
    t = s5["time"].values
    assert t[s5["in_segment"].values == 1][0] == pytest.approx(1685.0)
    np.testing.assert_allclose(np.diff(t), 0.025, atol=1e-9)


def test_record_span_reaches_the_whole_simulation():
    full = load_sample("S5", span="record")
    assert full.sizes["time"] == 72000
    seg = load_sample("S5", history_s=5.0)
    # the same noise realisation in both views
    a = full["PtfmHeave_meas"].sel(time=slice(1685, 1690)).values
    b = seg["PtfmHeave_meas"].sel(time=slice(1685, 1690)).values
    np.testing.assert_array_equal(a, b)


class _Counting:
    """A source that counts the records it reads."""

    def __init__(self):
        self.inner, self.reads = BuiltinSource(), []

    def record(self, case):
        self.reads.append(case.dlc)
        return self.inner.record(case)


def test_shared_records_reads_each_record_once_and_changes_no_sample():
    src = _Counting()
    ids = ["S1", "S2", "S3", "S4", "S5"]
    alone = [load_sample(s, source=src, span="record") for s in ids[:2]]
    alone += [load_sample(s, source=src) for s in ids[2:]]
    assert src.reads == ["DLC1"] * 4 + ["DLC2"]
    src.reads.clear()
    with shared_records(ids, src):
        shared = [load_sample(s, source=src, span="record") for s in ids[:2]]
        shared += [load_sample(s, source=src) for s in ids[2:]]  # a segment span shares too
        assert src.reads == ["DLC1", "DLC2"]
        extra = load_sample("S1", source=src)  # beyond the plan: read as usual
        assert src.reads == ["DLC1", "DLC2", "DLC1"]
        assert extra["PtfmSurge"].values.flags.writeable
        other = _Counting()
        load_sample("S2", source=other)  # another source object: its own read
        assert other.reads == ["DLC1"]
    for a, b in zip(alone, shared, strict=True):
        xr.testing.assert_identical(a, b)
    with pytest.raises(ValueError, match="read-only"):  # shared: no write reaches the next
        shared[0]["PtfmSurge"].values[0] = 0.0
    assert shared[0]["PtfmSurge_meas"].values.flags.writeable  # new arrays stay writable
    src.reads.clear()
    load_sample("S1", source=src)  # after the block: no plan
    assert src.reads == ["DLC1"]


def test_normalized_noise_gives_the_papers_measure_rmse(s5):
    seg = s5.isel(time=s5["in_segment"].values == 1)
    x = state_matrix(seg, "truth")
    y = state_matrix(seg, "measurement")
    sc = Scaler.fit(y)
    rmse = np.sqrt(np.mean((sc.transform(y) - sc.transform(x)) ** 2, axis=0))
    # 0.5 / sqrt(1.25) = 0.447 (method.md section 1), per channel within sampling error
    assert np.all(np.abs(rmse - 0.447) < 0.03), rmse
    assert abs(rmse.mean() - 0.447) < 0.01


def test_sensor_layout_dropouts_and_outliers():
    layout = ("PtfmHeave", "PtfmPitch", "RotSpeed")
    ds = load_sample(
        "S1",
        sensors=SensorModel(
            layout=layout, dropout_rate=0.05, dropout_mean_s=0.5, outlier_rate=0.01, seed=3
        ),
    )
    meas = [v for v in ds.data_vars if v.endswith("_meas")]
    assert sorted(meas) == sorted(f"{s}_meas" for s in layout)
    y = state_matrix(ds, "measurement")
    assert np.isnan(y[:, STATES.index("PtfmSurge")]).all()  # unmeasured
    frac = np.isnan(ds["PtfmHeave_meas"].values).mean()
    assert 0.01 < frac < 0.12
    z = ds["PtfmPitch_meas"] - ds["PtfmPitch"]
    big = np.abs(z.values) > 6 * ds["PtfmPitch_meas"].attrs["noise_std"]
    assert big.sum() > 0
    again = load_sample(
        "S1",
        sensors=SensorModel(
            layout=layout, dropout_rate=0.05, dropout_mean_s=0.5, outlier_rate=0.01, seed=3
        ),
    )
    np.testing.assert_array_equal(ds["PtfmHeave_meas"].values, again["PtfmHeave_meas"].values)


def test_physical_units_noise():
    ds = load_sample("S2", sensors=SensorModel(units="physical", physical_sigma={"PtfmSurge": 0.1}))
    assert [v for v in ds.data_vars if v.endswith("_meas")] == [f"{s}_meas" for s in STATES]
    e = (ds["PtfmSurge_meas"] - ds["PtfmSurge"]).values
    assert abs(e.std() - 0.1) < 0.01
    assert np.all(ds["PtfmHeave_meas"].values == ds["PtfmHeave"].values)


def test_cache_serves_a_record_once_built_and_a_changed_parameter_is_not_stale(
    tmp_path, monkeypatch
):
    import workbench.data.simulate as sim

    monkeypatch.setenv("WORKBENCH_CACHE_DIR", str(tmp_path))
    calls = []
    real = sim.simulate_record
    monkeypatch.setattr(sim, "simulate_record", lambda *a, **k: calls.append(1) or real(*a, **k))
    case = dataclasses.replace(get_case("DLC7"), duration=60.0)
    src = BuiltinSource()
    assert not src.is_cached(case)
    a = src.record(case)
    assert calls == [1] and src.is_cached(case)
    a2 = src.record(case)
    assert calls == [1]  # served from the cache, not simulated again
    np.testing.assert_array_equal(a["PtfmHeave"].values, a2["PtfmHeave"].values)
    other = BuiltinSource(current=1.0)  # a changed parameter: new key, new simulation
    assert other.key(case) != src.key(case) and not other.is_cached(case)
    b = other.record(case)
    assert calls == [1, 1]
    assert float(b["PtfmSurge"].mean()) > float(a["PtfmSurge"].mean()) + 0.5  # current drag
    longer = dataclasses.replace(case, duration=61.0)
    assert not src.is_cached(longer)


@pytest.mark.parametrize("bad", ["S0", "S33", "x", "DLC9"])
def test_unknown_sample_is_one_clear_sentence(bad):
    with pytest.raises(DataError, match="unknown (sample|DLC)") as info:
        if bad.startswith("DLC"):
            get_case(bad)
        else:
            load_sample(bad)
    assert str(info.value).count(".") >= 1 and "\n" not in str(info.value)


@pytest.mark.parametrize(
    "field,value,msg",
    [
        ("hs", 0.0, "Hs must be positive"),
        ("hs", -2.0, "Hs must be positive"),
        ("tp", 0.0, "Tp must be positive"),
        ("duration", -1.0, "duration must be positive"),
    ],
)
def test_non_positive_sea_state_is_rejected(field, value, msg):
    kw = dict(dlc="X", description="", wave="jonswap", hs=3.0, tp=6.0, wind="steady")
    kw[field] = value
    with pytest.raises(ConfigError, match=msg):
        LoadCase(**kw)


def _tiny_record(n=200):
    t = np.arange(n) * 0.025
    ch = {s: np.sin(t + i) for i, s in enumerate(STATES)}
    ch.update({i: np.cos(t) for i in INPUTS})
    return t, ch


def test_nan_in_a_record_names_channel_and_time():
    t, ch = _tiny_record()
    ch["PtfmPitch"][50] = np.nan
    with pytest.raises(DataError, match=r"non-finite value\(s\) in 'PtfmPitch'.*t = 1.250 s"):
        make_record(t, ch, {})


def test_inconsistent_time_vectors_are_rejected():
    t, ch = _tiny_record()
    t2 = t.copy()
    t2[10] = t2[9]
    with pytest.raises(DataError, match="not increasing"):
        make_record(t2, ch, {})
    with pytest.raises(DataError, match="uniform 0.025 s"):
        make_record(t * 2, ch, {})


def test_missing_channel_lists_close_matches():
    t, ch = _tiny_record()
    ds = make_record(t, ch, {}).rename({"PtfmHeave": "PtfmHeav"})
    with pytest.raises(DataError, match="no channel 'PtfmHeave'.*did you mean 'PtfmHeav'"):
        validate_record(ds)


def test_bad_sensor_settings():
    with pytest.raises(ConfigError, match="unknown state 'PtfmHeve'"):
        SensorModel(layout=["PtfmHeve"])
    with pytest.raises(ConfigError, match="non-negative"):
        SensorModel(noise=-1)
    with pytest.raises(ConfigError, match="dropout_rate"):
        SensorModel(dropout_rate=1.5)


def test_two_processes_needing_one_cache_entry_build_it_once(tmp_path):
    # the second process waits on the entry's lock and then reads what the first built
    import subprocess
    import sys

    script = (
        "import sys, time, xarray as xr\n"
        "from workbench.data.cache import cached_dataset\n"
        "def build():\n"
        "    open(sys.argv[1] + '/builds', 'a').write('x')\n"
        "    time.sleep(1.0)\n"
        "    return xr.Dataset({'v': ('t', [1.0, 2.0])})\n"
        "ds, hit = cached_dataset('probe', {'k': 1}, build)\n"
        "print(int(hit), float(ds['v'].sum()))\n"
    )
    env = dict(os.environ, WORKBENCH_CACHE_DIR=str(tmp_path / "cache"))
    cmd = [sys.executable, "-c", script, str(tmp_path)]
    procs = [subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, text=True) for _ in range(2)]
    outs = sorted(p.communicate(timeout=120)[0].split() for p in procs)
    assert all(p.returncode == 0 for p in procs)
    assert (tmp_path / "builds").read_text() == "x"  # built once
    assert outs == [["0", "3.0"], ["1", "3.0"]]  # one built it, the other was served
