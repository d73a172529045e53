"""Stuck and flat sensors are refused with one sentence, and healthy real data never are."""

from __future__ import annotations

import numpy as np
import pytest
from faults import assert_one_sentence, run_cli

from workbench.data import (
    STATES,
    OpenFASTSource,
    Scaler,
    SensorModel,
    load_sample,
    select_samples,
)
from workbench.data.checks import FROZEN_MIN_S, check_frozen, flat_channels, frozen_runs
from workbench.data.openfast import read_openfast
from workbench.data.schema import DT, INPUTS, make_record, units
from workbench.errors import DataError
from workbench.estimate import EstimationConfig, estimate

T0, T1 = 1600.0, 1730.0  # covers sample S5 (DLC2, 1685-1725 s) and 20 s of its history


def write_out_text(path, time_s, channels):
    """A small OpenFAST text output file: header, name and unit lines, tab-separated columns."""
    head = ["", "Predictions were generated using OpenFAST", "", "Description: test", ""]
    head += [
        "\t".join(["Time", *channels]),
        "\t".join(["(s)", *(f"({u})" for u, _ in channels.values())]),
    ]
    rows = np.column_stack([time_s, *(v for _, v in channels.values())])
    body = [f"{r[0]:10.4f}\t" + "\t".join(f"{v:15.8E}" for v in r[1:]) for r in rows]
    path.write_text("\n".join(head + body) + "\n", encoding="utf-8")
    return path


def _moving(t: np.ndarray, j: int) -> np.ndarray:
    """A healthy synthetic channel: an offset, a wave-frequency and a slow motion."""
    return 0.1 * (j + 1) + np.sin(2 * np.pi * t / (8 + j)) + 0.3 * np.sin(2 * np.pi * t / 97)


def _synthetic_record(freeze: dict[str, tuple[float, float]] | None = None):
    """A DLC2 record over T0..T1 with healthy channels; ``freeze`` sticks channels over spans."""
    t = T0 + DT * np.arange(int(round((T1 - T0) / DT)) + 1)
    chans = {n: _moving(t, j) for j, n in enumerate(STATES + INPUTS)}
    for name, (a, b) in (freeze or {}).items():
        m = (t >= a - 1e-9) & (t < b - 1e-9)
        chans[name][m] = chans[name][np.argmax(m)]
    return make_record(t, chans, {"source": "synthetic", "dlc": "DLC2"})


class _Fixed:
    """A data source serving one prepared record for every load case."""

    def __init__(self, record):
        self.rec = record

    def record(self, case):  # noqa: ARG002 - the source interface
        return self.rec


def test_scaler_refuses_a_channel_stuck_at_a_non_representable_constant():
    y = np.random.default_rng(0).standard_normal((1000, 16))
    y[:, STATES.index("PtfmPitch")] = 0.1
    assert np.std(y[:, STATES.index("PtfmPitch")]) > 0  # ~1e-17: "std <= 0" misses it
    with pytest.raises(DataError, match="cannot scale channel 'PtfmPitch': it is constant at 0.1"):
        Scaler.fit(y)


def test_flat_channels_is_relative_to_the_magnitude():
    mean = np.array([0.1, 0.0, 20.0, 20.0, np.nan])
    std = np.array([1.4e-17, 0.0, 2e-6, 1e-14, np.nan])
    assert flat_channels(mean, std).tolist() == [True, True, False, True, True]


def test_a_channel_frozen_half_way_stops_the_estimation():
    rec = _synthetic_record({"PtfmPitch": (1700.0, 1715.0)})
    with pytest.raises(DataError) as e:
        estimate("S5", EstimationConfig(), source=_Fixed(rec))
    msg = str(e.value)
    assert msg.startswith("channel 'PtfmPitch' is frozen at ")
    assert "from 1700.0 s to 1715.0 s (600 samples) in sample S5 (DLC2)" in msg
    assert msg.endswith("a stuck sensor cannot be used as the truth.")


def test_a_channel_constant_at_a_non_representable_value_stops_the_estimation():
    rec = _synthetic_record()
    rec["PtfmYaw"].values[:] = 0.1
    with pytest.raises(DataError, match=r"'PtfmYaw' is constant at 0.1 over all of sample S5 "):
        estimate("S5", EstimationConfig(), source=_Fixed(rec))


def test_a_frozen_stretch_before_the_used_window_is_not_judged():
    rec = _synthetic_record({"PtfmPitch": (1600.0, 1660.0)})  # ends before 1665 s
    check_frozen(load_sample("S5", source=_Fixed(rec)))


def test_sensor_dropouts_are_missing_data_not_frozen_data():
    ds = load_sample(
        "S5",
        source=_Fixed(_synthetic_record()),
        sensors=SensorModel(dropout_rate=0.5, dropout_mean_s=20.0, seed=1),
    )
    y = ds["PtfmHeave_meas"].values
    assert frozen_runs(np.isnan(y)[:, None].astype(float))[1][0] >= FROZEN_MIN_S / DT
    check_frozen(ds)  # long NaN runs in the measurements, no repeated values


def test_a_frozen_measurement_without_noise_is_named():
    ds = load_sample(
        "S5",
        source=_Fixed(_synthetic_record()),
        sensors=SensorModel(units="physical", physical_sigma={"PtfmSurge": 0.1}),
    )
    ds["RotSpeed_meas"].values[1000:1500] = 7.0  # a user-edited, noise-free measurement
    with pytest.raises(
        DataError, match="'RotSpeed_meas' is frozen at 7 .* measurements cannot be filtered"
    ):
        check_frozen(ds)


def test_frozen_channel_in_a_100hz_file_survives_polyphase_resampling(tmp_path):
    t = np.arange(0, 40.0 + 1e-9, 0.01)
    units_of = {n: units(n) for n in STATES[:8] + INPUTS}  # the required file channels
    chans = {n: (u, _moving(t, j)) for j, (n, u) in enumerate(units_of.items())}
    chans["PtfmYaw"][1][(t >= 10) & (t < 30)] = 0.4321
    rec = read_openfast(write_out_text(tmp_path / "f.out", t, chans))
    assert rec.attrs["resample_period"] == 2  # 0.01 s -> 0.025 s: up = 2, down = 5
    with pytest.raises(DataError, match=r"'PtfmYaw' is frozen at 0.4321 from 10.\d+ s to 29.\d+ s"):
        check_frozen(rec, where="the file")


def test_cli_refuses_an_openfast_file_with_a_stuck_channel(tmp_path):
    rec = _synthetic_record({"PtfmHeave": (1690.0, 1720.0)})
    chans = {n: (units(n), rec[n].values) for n in STATES[:8] + INPUTS}
    (tmp_path / "of").mkdir()
    write_out_text(tmp_path / "of" / "DLC2.out", rec["time"].values, chans)
    p = run_cli(
        "workbench",
        ["data=openfast", f"data.dir={tmp_path / 'of'}", "data.pattern='{dlc}.out'"]
        + ["case.samples=S5", "save=false"],
        tmp_path,
        timeout=120,
    )
    line = assert_one_sentence(p, 2, "channel 'PtfmHeave' is frozen at ")
    assert "from 1690.0 s to 1720.0 s (1200 samples) in sample S5 (DLC2)" in line
    (tmp_path / "of" / "DLC1.out").symlink_to(tmp_path / "of" / "DLC2.out")  # held-out S1
    p = run_cli(  # a study on such data: every trial fails, so the study says so (exit 2)
        "workbench.tune",
        ["data=openfast", f"data.dir={tmp_path / 'of'}", "data.pattern='{dlc}.out'"]
        + ["study.name=stuck", "study.n_trials=2", "study.train=[S5]", "study.test=[S1]"]
        + ["study.plots=false"],
        tmp_path,
        timeout=120,
    )
    line = assert_one_sentence(p, 2, "every trial failed, the default settings too: channel")


@pytest.mark.shared
def test_a_real_record_with_a_stuck_channel_is_refused(shared_openfast):
    rec = read_openfast(shared_openfast / "DLC2.outb", dlc="DLC2")
    v = rec["PtfmPitch"].values
    i0 = int(round((1700.0 - float(rec.time[0])) / DT))
    v[i0 : i0 + 1200] = v[i0]
    with pytest.raises(DataError) as e:
        estimate("S5", EstimationConfig(), source=_Fixed(rec))
    assert f"'PtfmPitch' is frozen at {v[i0]:.6g} from 1700.0 s to 1725.0 s (1000 samples)" in str(
        e.value
    )  # the freeze runs on after the segment's end, the check stops there


@pytest.mark.shared
def test_healthy_real_records_are_never_refused(shared_openfast):
    src, longest = OpenFASTSource(shared_openfast), 0
    for dlc in [f"DLC{i}" for i in range(1, 9)]:  # truth and measurements of all 16 states
        smp = select_samples(dlc)
        full = load_sample(smp[0], source=src, span="record")
        t = full["time"].values
        # one stretch holding the 4 analysis windows with the longest history of the configs
        use = (t >= min(s.t_start for s in smp) - 630.0) & (t < max(s.t_end for s in smp))
        check_frozen(full.isel(time=use), where=dlc)
        x = np.column_stack([full[n].values[use] for n in STATES])
        longest = max(longest, int(frozen_runs(x)[1].max()))
    assert longest <= FROZEN_MIN_S / DT / 8  # 43 samples measured: a margin of 9 over 400
