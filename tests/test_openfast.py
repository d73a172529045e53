"""Tests of workbench.data.openfast on real OpenFAST output files.

The ingestion tests read real files: the test data shipped in the pCrunch wheel (IEA-15MW
floater ``step_0.outb``, OC3 spar ``Test1.outb`` at 10 Hz, FAST v6 text ``DLC2.3_1.out``, NREL
5MW OC3 spar ``DLC1.1_0_NREL5MW_OC3_spar_0.outb`` at 80 Hz) and the shared IEA-15 /
VolturnUS-S runs ``../shared/data/openfast-iea15/DLC{1,2}.outb``. The small text files written
for the error and unit tests are cut from ``step_0.outb``'s real samples.
"""

from __future__ import annotations

import importlib.util
import inspect
import json
import math
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from omegaconf import OmegaConf
from openfast_io.FAST_output_reader import FASTOutputFile

from workbench.data import schema
from workbench.data.openfast import (
    DEFAULT_ALIASES,
    ChannelMap,
    openfast_folder_record,
    read_openfast,
    read_openfast_channels,
    split_channel,
    unit_factor,
)
from workbench.errors import ConfigError, DataError


def _pcrunch_data() -> Path | None:
    spec = importlib.util.find_spec("pCrunch")
    if spec is None or spec.origin is None:
        return None
    d = Path(spec.origin).parent / "test" / "data"
    return d if (d / "step_0.outb").is_file() else None


PCRUNCH = _pcrunch_data()
SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "openfast-iea15"

needs_pcrunch = pytest.mark.skipif(
    PCRUNCH is None,
    reason="pCrunch (dev extra) is not installed: its test data (pCrunch/test/data/*.outb) "
    "provides the real OpenFAST files of these tests",
)
needs_shared = pytest.mark.skipif(
    not (SHARED / "DLC1.outb").is_file(),
    reason=f"the shared OpenFAST reference runs are not at {SHARED} (only in the workbench "
    "checkout next to ../shared)",
)


def pc(name: str) -> Path:
    assert PCRUNCH is not None
    return PCRUNCH / name


# ---------------------------------------------------------------------------------------------
# fixtures: each real file is read once per module
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def step0() -> xr.Dataset:
    return read_openfast(pc("step_0.outb"))


@pytest.fixture(scope="module")
def step0_raw():
    return read_openfast_channels(pc("step_0.outb"))


@pytest.fixture(scope="module")
def test1() -> xr.Dataset:
    return read_openfast(pc("Test1.outb"))


@pytest.fixture(scope="module")
def dlc1() -> xr.Dataset:
    return read_openfast(SHARED / "DLC1.outb", dlc="DLC1")


@pytest.fixture(scope="module")
def dlc2() -> xr.Dataset:
    return openfast_folder_record(SHARED, "dlc2")


def write_out_text(path: Path, time_s, channels: dict[str, tuple[str, np.ndarray]]) -> Path:
    """Write an OpenFAST text output file (header as OpenFAST v3+ writes it, tab-separated)."""
    names = ["Time"] + list(channels)
    units = ["(s)"] + [f"({u})" for u, _ in channels.values()]
    cols = [np.asarray(time_s, float)] + [np.asarray(v, float) for _, v in channels.values()]
    lines = [
        "",
        "Predictions were generated on 21-Dec-2020 at 14:26:37 using OpenFAST, compiled as a "
        "64-bit application using single precision at commit -128-NOTFOUND",
        " linked with  NWTC Subroutine Library; ElastoDyn; InflowWind; AeroDyn; ServoDyn",
        "",
        "Description from the FAST input file: cut from pCrunch step_0.outb",
        "",
        "\t".join(f"{n:<10}" for n in names),
        "\t".join(f"{u:<10}" for u in units),
    ]
    for row in zip(*cols, strict=True):
        lines.append(f"{row[0]:10.4f}\t" + "\t".join(f"{v:15.8E}" for v in row[1:]))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


REQUIRED_COLUMNS = [
    "PtfmSurge_[m]",
    "PtfmSway_[m]",
    "PtfmHeave_[m]",
    "PtfmRoll_[deg]",
    "PtfmPitch_[deg]",
    "PtfmYaw_[deg]",
    "TTDspFA_[m]",
    "RotSpeed_[rpm]",
    "Wave1Elev_[m]",
    "Wind1VelX_[m/s]",
]


def step0_cut(raw, n: int = 81) -> tuple[np.ndarray, dict[str, tuple[str, np.ndarray]]]:
    """The first n samples of step_0.outb's required channels, in the file's units."""
    t = raw["Time_[s]"].to_numpy()[:n]
    chans = {}
    for col in REQUIRED_COLUMNS:
        name, unit = split_channel(col)
        chans[name] = (unit, raw[col].to_numpy()[:n].copy())
    return t, chans


# ---------------------------------------------------------------------------------------------
# small pieces
# ---------------------------------------------------------------------------------------------


def test_split_channel_forms():
    assert split_channel("PtfmSurge_[m]") == ("PtfmSurge", "m")
    assert split_channel("PtfmRoll_(deg)") == ("PtfmRoll", "deg")
    assert split_channel("GenTq_[kN·m]") == ("GenTq", "kN·m")
    assert split_channel("RotSpeed") == ("RotSpeed", "")


def test_unit_factors():
    assert unit_factor("rad", "deg") == pytest.approx(180 / math.pi)
    assert unit_factor("rad/s", "deg/s") == pytest.approx(180 / math.pi)
    assert unit_factor("rad/s", "rpm") == pytest.approx(60 / (2 * math.pi))
    assert unit_factor("deg/s", "rpm") == pytest.approx(1 / 6)
    for spelling in ("kN-m", "kN·m", "kNm", "kN m", "kN*m", "KN-M", "kNM"):
        assert unit_factor(spelling, "kN m") == 1.0, spelling
    assert unit_factor("N-m", "kN m") == pytest.approx(1e-3)
    assert unit_factor("W", "kW") == pytest.approx(1e-3)
    assert unit_factor("MW", "kW") == pytest.approx(1e3)
    assert unit_factor("m/sec", "m/s") == 1.0
    assert unit_factor("(m/sec^2)", "m/s^2") == 1.0
    with pytest.raises(DataError, match="unknown unit 'furlong'"):
        unit_factor("furlong", "m")
    with pytest.raises(DataError, match="cannot be converted"):
        unit_factor("deg", "m")


def test_channel_map_overrides_and_validation():
    cm = ChannelMap.from_overrides({"PtfmHeave": "MyHeave_[m]", "Wind1VelX": ["A", "B"]})
    assert cm.candidates("PtfmHeave") == ("MyHeave",)
    assert cm.candidates("Wind1VelX") == ("A", "B")
    assert cm.candidates("PtfmSurge") == DEFAULT_ALIASES["PtfmSurge"]
    assert cm.candidates("Wind1VelX") != DEFAULT_ALIASES["Wind1VelX"]
    assert "PtfmHeave" in cm.overridden
    assert ChannelMap.from_overrides(None) == ChannelMap()
    assert hash(cm)  # frozen and hashable
    assert DEFAULT_ALIASES["Wind1VelX"] == ("Wind1VelX", "WindVxi", "RtVAvgxh")
    assert DEFAULT_ALIASES["PtfmRoll_dot"] == ("PtfmRVxi",)
    with pytest.raises(ConfigError, match="unknown target 'PtfmSurg'.*PtfmSurge"):
        ChannelMap.from_overrides({"PtfmSurg": "PtfmSurge"})
    with pytest.raises(ConfigError, match="PtfmSurge"):
        ChannelMap.from_overrides({"PtfmSurge": []})
    with pytest.raises(ConfigError, match="expected a file channel name"):
        ChannelMap.from_overrides({"PtfmSurge": 3})


# ---------------------------------------------------------------------------------------------
# pCrunch files
# ---------------------------------------------------------------------------------------------


@needs_pcrunch
def test_step0_iea15_floater_40hz(step0, step0_raw):
    ds = step0
    assert ds.sizes["time"] == 4001
    assert float(ds.time[0]) == 0.0 and float(ds.time[-1]) == 100.0
    assert np.all(np.diff(ds.time.values) == pytest.approx(schema.DT, abs=1e-12))
    # the file's step has float noise (0.024999999999991473): time snapped, not resampled
    assert ds.attrs["resampled"] == 0
    assert "snapped" in ds.attrs["resample_method"]
    assert ds.attrs["file_dt"] == 0.025
    for state in schema.STATES + schema.INPUTS:
        assert state in ds
    for aux in ("BldPitch1", "GenTq", "RotThrust", "GenPwr", "RtVAvgxh"):
        assert aux in ds and ds[aux].attrs["role"] == "auxiliary"
    # values are the file's
    np.testing.assert_array_equal(ds["PtfmPitch"].values, step0_raw["PtfmPitch_[deg]"].values)
    np.testing.assert_array_equal(ds["GenTq"].values, step0_raw["GenTq_[kN-m]"].values)
    # no platform velocity channels: every derivative from the differentiator
    for disp in schema.DISPLACEMENTS:
        m = ds[f"{disp}_dot"].attrs["derivative_method"]
        assert m.startswith("central difference (numpy.gradient, edge_order=2) of " + disp)
        np.testing.assert_allclose(
            ds[f"{disp}_dot"].values, np.gradient(ds[disp].values, schema.DT, edge_order=2)
        )
    src = json.loads(ds.attrs["channel_sources"])
    assert src["Wind1VelX"] == "Wind1VelX" and src["PtfmSurge_dot"] == "d/dt PtfmSurge"


@pytest.mark.parametrize(
    "header, generator",
    [
        (
            "Predictions were generated on 10-Mar-2020 at 10:09:15 using OpenFAST, compiled as a "
            "64-bit application using double precision at commit v1.0",
            "OpenFAST (commit v1.0)",
        ),
        (
            "These predictions were generated by FAST (v7.02.00a-bjj, 28-Aug-2012) with OC3 Hywind "
            "Modifications on 28-Sep-2012",
            "FAST (v7.02.00a-bjj, 28-Aug-2012)",
        ),
        (
            "Predictions were generated using FAST.Farm, compiled at commit v3.5.0.",
            "FAST.Farm (commit v3.5.0)",
        ),
        (
            "a header that names no program",
            "OpenFAST or FAST (the file header does not name the program)",
        ),
    ],
)
def test_the_generator_is_the_program_the_header_names(header, generator):
    from workbench.data.openfast.record import file_generator

    assert file_generator(header) == generator


@needs_pcrunch
def test_record_attributes(step0):
    ds = step0
    a = ds.attrs
    assert a["source"] == "openfast"
    assert Path(a["file"]).is_absolute() and Path(a["file"]).name == "step_0.outb"
    assert len(a["file_sha256"]) == 64
    assert a["generator"] == "OpenFAST"  # the header's "at commit -128-NOTFOUND" is no commit
    assert a["openfast_io_version"] == metadata.version("openfast_io")
    assert a["t_file_start"] == 0.0
    assert "dlc" not in a
    for name, var in ds.variables.items():
        assert "units" in var.attrs and "long_name" in var.attrs, name
    for name in ds.data_vars:
        assert ds[name].attrs["units"] == schema.units(name)
        assert "file_channel" in ds[name].attrs


@needs_pcrunch
def test_record_writes_to_netcdf(step0, tmp_path):
    path = tmp_path / "step0.nc"
    step0.to_netcdf(path)
    back = xr.load_dataset(path)
    assert back.attrs["resample_method"] == step0.attrs["resample_method"]
    np.testing.assert_array_equal(back["PtfmSurge"].values, step0["PtfmSurge"].values)


@needs_pcrunch
def test_test1_oc3_10hz_resampled_with_aliases(test1):
    ds = test1
    raw = read_openfast_channels(pc("Test1.outb"))
    t_raw = raw["Time_[s]"].to_numpy()
    # FAST v7 writes the 0.1 s step as float32 (0.10000000149): nominal 0.1 recovered
    assert ds.attrs["file_dt"] == 0.1
    assert ds.attrs["file_dt_raw"] == pytest.approx(0.1, rel=1e-7)
    assert ds.attrs["resampled"] == 1
    assert "CubicSpline" in ds.attrs["resample_method"]
    assert ds.sizes["time"] == 4 * (len(t_raw) - 1) + 1 == 24001
    assert float(ds.time[0]) == 60.0 and float(ds.time[-1]) == 660.0
    np.testing.assert_allclose(np.diff(ds.time.values), schema.DT, atol=1e-10)
    src = json.loads(ds.attrs["channel_sources"])
    assert src["Wave1Elev"] == "WaveElev" and src["Wind1VelX"] == "WindVxi"
    assert ds["Wind1VelX"].attrs["file_channel"] == "WindVxi_[m/s]"
    # the spline passes through the file's samples at the coincident times (every 4th)
    for target, col in [
        ("PtfmSurge", "PtfmSurge_[m]"),
        ("PtfmPitch", "PtfmPitch_[deg]"),
        ("Wave1Elev", "WaveElev_[m]"),
        ("Wind1VelX", "WindVxi_[m/s]"),
        ("RotSpeed", "RotSpeed_[rpm]"),
        ("GenTq", "GenTq_[kN·m]"),
    ]:
        np.testing.assert_allclose(
            ds[target].values[::4],
            raw[col].to_numpy(),
            rtol=0,
            atol=1e-9 * (1 + np.abs(raw[col].to_numpy()).max()),
        )
    assert ds["RotSpeed_dot"].attrs["derivative_method"].startswith("central difference")


@needs_pcrunch
def test_dlc23_text_file_with_latin1_header():
    path = pc("DLC2.3_1.out")
    # openfast_io's own reader fails on this real file: the byte 0xb7 of 'kN·m' raises
    # UnicodeDecodeError, it falls back to binary parsing and ends in MemoryError after ~20 s
    # (not re-run here: it tries to allocate gigabytes)
    ds = read_openfast(path)
    assert "latin-1" in ds.attrs["reader"]
    assert ds.attrs["file_dt"] == 0.05 and ds.attrs["resampled"] == 1
    assert ds.sizes["time"] == 2401
    assert float(ds.time[0]) == 30.0 and float(ds.time[-1]) == 90.0
    assert ds["GenTq"].attrs["file_channel"] == "GenTq_[kN·m]"
    assert ds["GenTq"].attrs["units"] == "kN m"
    raw = read_openfast_channels(path)
    assert list(raw.columns[:3]) == ["Time_[s]", "WindVxi_[m/s]", "WindVyi_[m/s]"]  # sec -> s
    np.testing.assert_allclose(ds["PtfmSurge"].values[::2], raw["PtfmSurge_[m]"], atol=1e-9)
    np.testing.assert_allclose(ds["GenTq"].values[::2], raw["GenTq_[kN·m]"], atol=1e-9)


@needs_pcrunch
def test_text_reader_matches_openfast_io_and_binary():
    """On a file openfast_io can read, our text parser gives its exact columns and values."""
    ours = read_openfast_channels(pc("AOC_WSt.out"))
    ref = FASTOutputFile(str(pc("AOC_WSt.out"))).toDataFrame()
    assert list(ours.columns) == list(ref.columns)
    np.testing.assert_array_equal(ours.to_numpy(), ref.to_numpy())
    # and the .outb twin agrees to the text file's 4 significant digits
    binary = read_openfast_channels(pc("AOC_WSt.outb"))
    assert list(binary.columns) == list(ours.columns)
    np.testing.assert_allclose(binary["RotSpeed_[rpm]"], ours["RotSpeed_[rpm]"], rtol=1e-3)


def _outb_with_time(path: Path) -> Path:
    """A small format-1 .outb (packed int32 time, packed int16 channels), as FAST v7 wrote."""
    import struct

    rng = np.random.default_rng(3)
    n_chan, n_t = 3, 50
    slope = np.array([120.5, 3.25, 1000.0], dtype="<f4")
    offset = np.array([-7.0, 0.5, 12.0], dtype="<f4")
    desc = b"  cut by hand: format 1 (with time)  "
    names = [b"Time", b"PtfmSurge", b"RotSpeed", b"GenPwr"]
    units = [b"(s)", b"(m)", b"(rpm)", b"(kW)"]
    packed_time = np.arange(n_t, dtype="<i4") * 125 + 3
    packed = rng.integers(-32768, 32767, (n_t, n_chan)).astype("<i2")
    raw = struct.pack("<hii", 1, n_chan, n_t) + struct.pack("<dd", 2500.0, -3.0)
    raw += slope.tobytes() + offset.tobytes() + struct.pack("<i", len(desc)) + desc
    raw += b"".join(n.ljust(10) for n in names) + b"".join(u.ljust(10) for u in units)
    path.write_bytes(raw + packed_time.tobytes() + packed.tobytes())
    return path


def test_outb_decoder_matches_openfast_io_on_every_format(tmp_path):
    """Our .outb decoder gives openfast_io's columns, values (to the bit) and description."""
    files = [_outb_with_time(tmp_path / "v7.outb")]  # format 1
    if PCRUNCH is not None:  # formats 3 (AOC_WSt), 2 (Test1) and 4 (step_0, the 80 Hz spar)
        files += [pc(n) for n in ("AOC_WSt.outb", "Test1.outb", "step_0.outb")]
        files.append(pc("DLC1p1/DLC1.1_0_NREL5MW_OC3_spar_0.outb"))
    if (SHARED / "DLC1.outb").is_file():
        files.append(SHARED / "DLC1.outb")
    for path in files:
        ref = FASTOutputFile(str(path))
        ours = read_openfast_channels(path)
        expected = ref.toDataFrame()
        assert list(ours.columns) == list(expected.columns), path.name
        assert ours.to_numpy().dtype == expected.to_numpy().dtype == np.float64
        np.testing.assert_array_equal(ours.to_numpy(), expected.to_numpy(), err_msg=path.name)
        assert ours.attrs["description"] == ref.info["description"], path.name


@needs_pcrunch
def test_80hz_file_downsampled_by_polyphase_filter():
    # this OC3-spar file has no tower-top deflection; stand TipDxc1 in for the test
    path = pc("DLC1p1/DLC1.1_0_NREL5MW_OC3_spar_0.outb")
    ds = read_openfast(path, channel_map={"TTDspFA": "TipDxc1"})
    raw = read_openfast_channels(path)
    assert ds.attrs["file_dt"] == 0.0125 and ds.attrs["resampled"] == 1
    assert "resample_poly" in ds.attrs["resample_method"]
    assert ds.sizes["time"] == 401 and float(ds.time[-1]) == 10.0
    inner = slice(20, -20)  # away from the filter's edge transients
    for target, col in [
        ("PtfmSurge", "PtfmSurge_[m]"),
        ("PtfmPitch", "PtfmPitch_[deg]"),
        ("RotSpeed", "RotSpeed_[rpm]"),
    ]:
        err = np.abs(ds[target].values - raw[col].to_numpy()[::2])[inner]
        assert err.max() < 1e-3 * raw[col].std(), target


@needs_pcrunch
def test_rad_channels_converted_to_deg_and_rpm(tmp_path, step0, step0_raw):
    t, chans = step0_cut(step0_raw, n=201)
    for ang in ("PtfmRoll", "PtfmPitch", "PtfmYaw"):
        chans[ang] = ("rad", np.deg2rad(chans[ang][1]))
    chans["RotSpeed"] = ("rad/s", chans["RotSpeed"][1] * 2 * np.pi / 60)
    ds = read_openfast(write_out_text(tmp_path / "rad.out", t, chans))
    for ang in ("PtfmRoll", "PtfmPitch", "PtfmYaw", "RotSpeed"):
        assert ds[ang].attrs["units"] in ("deg", "rpm")
        assert "unit_conversion" in ds[ang].attrs
        np.testing.assert_allclose(ds[ang].values, step0[ang].values[:201], rtol=1e-7, atol=1e-9)
    assert ds["PtfmPitch"].attrs["file_units"] == "rad"


@needs_pcrunch
def test_aux_units_rotor_relative_wind_fallback_and_skipped_aux(tmp_path, step0, step0_raw):
    t, chans = step0_cut(step0_raw, n=201)
    del chans["Wind1VelX"]  # only the rotor-relative wind is left for the hub wind
    chans["RtVAvgxh"] = ("m/s", step0_raw["RtVAvgxh_[m/s]"].to_numpy()[:201])
    chans["GenPwr"] = ("W", step0_raw["GenPwr_[kW]"].to_numpy()[:201] * 1e3)
    chans["GenTq"] = ("kN·m", step0_raw["GenTq_[kN-m]"].to_numpy()[:201])
    thrust = step0_raw["RotThrust_[kN]"].to_numpy()[:201].copy()
    thrust[5] = np.inf
    chans["RotThrust"] = ("kN", thrust)
    ds = read_openfast(write_out_text(tmp_path / "aux.out", t, chans))
    assert json.loads(ds.attrs["channel_sources"])["Wind1VelX"] == "RtVAvgxh"
    assert "not the free hub-height wind" in ds.attrs["wind_note"]
    assert "note" in ds["Wind1VelX"].attrs
    np.testing.assert_allclose(ds["Wind1VelX"].values, step0["RtVAvgxh"].values[:201], rtol=1e-7)
    np.testing.assert_allclose(ds["GenPwr"].values, step0["GenPwr"].values[:201], rtol=1e-7)
    np.testing.assert_allclose(ds["GenTq"].values, step0["GenTq"].values[:201], rtol=1e-7)
    assert ds["GenPwr"].attrs["units"] == "kW" and ds["GenPwr"].attrs["file_units"] == "W"
    # an auxiliary channel with a non-finite value is left out and the reason recorded
    assert "RotThrust" not in ds
    assert "non-finite" in json.loads(ds.attrs["skipped_channels"])["RotThrust"]


# ---------------------------------------------------------------------------------------------
# shared IEA-15 / VolturnUS-S runs
# ---------------------------------------------------------------------------------------------


@pytest.mark.shared
@needs_shared
def test_dlc1_shape_and_values(dlc1):
    ds = dlc1
    assert ds.sizes["time"] == 72001
    assert float(ds.time[0]) == 0.0 and float(ds.time[-1]) == 1800.0
    assert ds.attrs["dlc"] == "DLC1" and ds.attrs["resampled"] == 0
    late = ds.sel(time=slice(200.000001, None))
    stats = json.loads((SHARED / "DLC1.stats.json").read_text())["stats"]
    # README: PtfmSurge 20.08 m, PtfmHeave -0.4443 m over t > 200 s
    assert float(late["PtfmSurge"].mean()) == pytest.approx(20.08, abs=0.005)
    assert float(late["PtfmHeave"].mean()) == pytest.approx(-0.4443, abs=5e-4)
    for target, col in [
        ("PtfmSurge", "PtfmSurge_[m]"),
        ("PtfmPitch", "PtfmPitch_[deg]"),
        ("TTDspFA", "TTDspFA_[m]"),
        ("RotSpeed", "RotSpeed_[rpm]"),
        ("Wave1Elev", "Wave1Elev_[m]"),
        ("GenTq", "GenTq_[kN-m]"),
    ]:
        assert float(late[target].mean()) == pytest.approx(stats[col]["mean"], rel=1e-9, abs=1e-9)
        assert float(late[target].std()) == pytest.approx(stats[col]["std"], rel=1e-6, abs=1e-9)


@pytest.mark.shared
@needs_shared
def test_dlc_velocity_channels_agree_with_central_difference(dlc1, dlc2):
    for ds in (dlc1, dlc2):
        late = ds.time.values > 200
        for disp, vel in [
            ("PtfmSurge", "PtfmTVxi"),
            ("PtfmSway", "PtfmTVyi"),
            ("PtfmHeave", "PtfmTVzi"),
            ("PtfmRoll", "PtfmRVxi"),
            ("PtfmPitch", "PtfmRVyi"),
            ("PtfmYaw", "PtfmRVzi"),
        ]:
            dot = ds[f"{disp}_dot"]
            assert vel in dot.attrs["derivative_method"]
            assert dot.attrs["derivative_method"].startswith("file channel")
            cd = np.gradient(ds[disp].values, schema.DT, edge_order=2)[late]
            v = dot.values[late]
            corr = np.corrcoef(cd, v)[0, 1]
            rel = np.sqrt(np.mean((cd - v) ** 2)) / np.std(cd)
            assert corr > 0.999 and rel < 0.05, (ds.attrs["dlc"], disp, corr, rel)
            assert dot.attrs["check_corr_central_difference"] > 0.999
        for disp in ("TTDspFA", "RotSpeed"):
            assert ds[f"{disp}_dot"].attrs["derivative_method"].startswith("central difference")


@pytest.mark.shared
@needs_shared
def test_inertial_angular_rates_option_and_its_error():
    """Raw PtfmRVxi/zi are not the roll/yaw rates in DLC1 (tiny roll and yaw, 4 deg pitch)."""
    ds = read_openfast(
        SHARED / "DLC1.outb",
        angular_rates="inertial",
        channel_map={"PtfmSurge_dot": [], "PtfmHeave_dot": []},
    )
    raw = read_openfast_channels(SHARED / "DLC1.outb")
    np.testing.assert_array_equal(ds["PtfmRoll_dot"].values, raw["PtfmRVxi_[deg/s]"].values)
    assert "first order" in ds["PtfmRoll_dot"].attrs["derivative_method"]
    assert ds["PtfmRoll_dot"].attrs["check_corr_central_difference"] < 0.95
    assert ds["PtfmPitch_dot"].attrs["check_corr_central_difference"] > 0.9999
    # an empty channel_map entry forces the differentiator
    assert ds["PtfmSurge_dot"].attrs["derivative_method"].startswith("central difference")
    with pytest.raises(ConfigError, match="angular_rates"):
        read_openfast(SHARED / "DLC1.outb", angular_rates="body")
    # the data source of a DLC folder (``data=openfast data.angular_rates=inertial``) passes
    # the choice on to the reader
    from workbench.data.cases import get_case
    from workbench.data.sources import OpenFASTSource

    src = OpenFASTSource(dir=SHARED, angular_rates="inertial")
    rec = src.record(get_case("DLC1"))
    np.testing.assert_array_equal(rec["PtfmRoll_dot"].values, ds["PtfmRoll_dot"].values)
    assert src.key(get_case("DLC1")) != OpenFASTSource(dir=SHARED).key(get_case("DLC1"))


@pytest.mark.shared
@needs_shared
def test_folder_record_dlc2(dlc2):
    ds = dlc2
    assert ds.attrs["dlc"] == "DLC2" and Path(ds.attrs["file"]).name == "DLC2.outb"
    assert ds.sizes["time"] == 72001
    late = ds.sel(time=slice(200.000001, None))
    assert float(late["PtfmSurge"].mean()) == pytest.approx(20.46, abs=0.005)
    assert float(late["Wind1VelX"].std()) == pytest.approx(0.7072, abs=5e-4)
    src = json.loads(ds.attrs["channel_sources"])
    assert src["Wind1VelX"] == "Wind1VelX" and src["PtfmSurge_dot"] == "PtfmTVxi"
    # no extension in the pattern: .outb is tried first
    ds1 = openfast_folder_record(SHARED, "DLC1", pattern="{dlc}")
    assert Path(ds1.attrs["file"]).name == "DLC1.outb"


@pytest.mark.shared
@needs_shared
def test_folder_record_errors(tmp_path):
    for name in ("DLC1.outb", "DLC2.outb"):  # a folder with two of the eight runs
        (tmp_path / name).symlink_to(SHARED / name)
    with pytest.raises(DataError, match="no file for DLC3.*DLC1.outb, DLC2.outb"):
        openfast_folder_record(tmp_path, "DLC3")
    with pytest.raises(DataError, match="unknown DLC 'DLC9'"):
        openfast_folder_record(SHARED, "DLC9")
    with pytest.raises(ConfigError, match="placeholder"):
        openfast_folder_record(SHARED, "DLC1", pattern="run.outb")


def test_config_file_matches_the_folder_reader():
    cfg = OmegaConf.load(Path(__file__).resolve().parents[1] / "conf" / "data" / "openfast.yaml")
    assert cfg.source == "openfast" and OmegaConf.is_missing(cfg, "dir")
    params = inspect.signature(openfast_folder_record).parameters
    assert cfg.pattern == params["pattern"].default
    assert {"pattern", "channel_map", "angular_rates"} <= set(params)
    # null, so that data.channel_map={...} sets a whole mapping (a {} node would refuse new keys)
    assert cfg.channel_map is None and params["channel_map"].default is None
    assert cfg.angular_rates == params["angular_rates"].default


@pytest.mark.shared
@needs_shared
def test_config_file_reads_the_shared_folder():
    cfg = OmegaConf.load(Path(__file__).resolve().parents[1] / "conf" / "data" / "openfast.yaml")
    cfg.dir = str(SHARED)
    cfg.channel_map = {"Wind1VelX": ["Wind1VelX"], "PtfmSurge_dot": []}
    ds = openfast_folder_record(cfg.dir, "DLC1", pattern=cfg.pattern, channel_map=cfg.channel_map)
    assert ds.attrs["dlc"] == "DLC1"
    assert ds["PtfmSurge_dot"].attrs["derivative_method"].startswith("central difference")


def test_folder_record_missing_folder(tmp_path):
    with pytest.raises(DataError, match="does not exist"):
        openfast_folder_record(tmp_path / "nope", "DLC1")


# ---------------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------------


def test_missing_file(tmp_path):
    with pytest.raises(DataError, match="does not exist"):
        read_openfast(tmp_path / "DLC1.outb")


def test_wrong_extension(tmp_path):
    p = tmp_path / "run.csv"
    p.write_text("Time,PtfmSurge\n")
    with pytest.raises(DataError, match="extension '.csv'"):
        read_openfast(p)


@pytest.mark.parametrize("name", ["empty.outb", "empty.out"])
def test_zero_byte_file(tmp_path, name):
    p = tmp_path / name
    p.write_bytes(b"")
    with pytest.raises(DataError, match="could not read OpenFAST file .*empty"):
        read_openfast(p)


@needs_pcrunch
def test_truncated_outb(tmp_path):
    data = pc("step_0.outb").read_bytes()
    p = tmp_path / "half.outb"
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(DataError, match="could not read OpenFAST file .*truncated or corrupt"):
        read_openfast(p)
    q = tmp_path / "header.outb"
    q.write_bytes(data[:7])
    with pytest.raises(DataError, match="truncated or corrupt .*header ends"):
        read_openfast(q)


@needs_pcrunch
def test_truncated_text_file(tmp_path):
    data = pc("DLC2.3_1.out").read_bytes()
    p = tmp_path / "half.out"
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(DataError, match="truncated or corrupt .*values, expected 133"):
        read_openfast(p)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("ext", [".outb", ".out"])
def test_random_bytes(tmp_path, seed, ext):
    p = tmp_path / f"noise{ext}"
    p.write_bytes(np.random.default_rng(seed).bytes(4096))
    with pytest.raises(DataError, match="could not read OpenFAST file"):
        read_openfast(p)


def test_garbage_text(tmp_path):
    p = tmp_path / "garbage.out"
    p.write_text("this is not\nan OpenFAST file\n1 2 3\n")
    with pytest.raises(DataError, match="could not read OpenFAST file .*not OpenFAST text"):
        read_openfast(p)


@needs_pcrunch
def test_missing_required_channel_lists_close_matches():
    with pytest.raises(DataError) as e:
        read_openfast(pc("step_0.outb"), channel_map={"PtfmHeave": "PtfmHeav"})
    msg = str(e.value)
    assert "no channel for 'PtfmHeave' (tried PtfmHeav)" in msg
    assert "did you mean 'PtfmHeave'" in msg


@needs_pcrunch
def test_real_file_lacking_a_required_channel():
    with pytest.raises(DataError, match=r"no channel for 'TTDspFA' \(tried TTDspFA, YawBrTDxt\)"):
        read_openfast(pc("DLC1p1/DLC1.1_0_NREL5MW_OC3_spar_0.outb"))


@needs_pcrunch
def test_user_mapped_derivative_must_exist(step0_raw):
    with pytest.raises(DataError, match="no channel for 'PtfmSurge_dot' .*PtfmTVxi"):
        read_openfast(pc("step_0.outb"), channel_map={"PtfmSurge_dot": "PtfmTVxi"})


@needs_pcrunch
def test_nan_in_required_channel(tmp_path, step0_raw):
    t, chans = step0_cut(step0_raw)
    chans["PtfmHeave"][1][40] = np.nan
    p = write_out_text(tmp_path / "nan.out", t, chans)
    with pytest.raises(
        DataError,
        match=r"non-finite value\(s\) in channel 'PtfmHeave_\[m\]'.*"
        r"t = 1\.000 s",
    ):
        read_openfast(p)


@needs_pcrunch
def test_unknown_unit_of_required_channel(tmp_path, step0_raw):
    t, chans = step0_cut(step0_raw)
    chans["PtfmPitch"] = ("furlong", chans["PtfmPitch"][1])
    p = write_out_text(tmp_path / "unit.out", t, chans)
    with pytest.raises(
        DataError,
        match=r"'PtfmPitch' in channel 'PtfmPitch_\[furlong\]' with an "
        "unknown unit",
    ):
        read_openfast(p)


@needs_pcrunch
def test_non_increasing_time(tmp_path, step0_raw):
    t, chans = step0_cut(step0_raw)
    t = t.copy()
    t[30], t[31] = t[31], t[30]
    p = write_out_text(tmp_path / "time.out", t, chans)
    with pytest.raises(DataError, match="not increasing at t = 0.75 s"):
        read_openfast(p)


@needs_pcrunch
def test_non_uniform_time(tmp_path, step0_raw):
    t, chans = step0_cut(step0_raw)
    keep = np.r_[0:30, 31 : len(t)]  # one sample missing
    p = write_out_text(
        tmp_path / "gap.out", t[keep], {k: (u, v[keep]) for k, (u, v) in chans.items()}
    )
    with pytest.raises(DataError, match="non-uniform time step"):
        read_openfast(p)


@needs_pcrunch
def test_bad_dlc_name():
    with pytest.raises(DataError, match="unknown DLC"):
        read_openfast(pc("step_0.outb"), dlc="DLC42")
