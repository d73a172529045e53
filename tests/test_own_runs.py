"""Your own OpenFAST runs: any file names, lengths and output steps, with or without a case file.

Real files only: pCrunch's test runs (IEA-15MW on a semi, 600 s at 40 Hz; the NREL 5MW on the
OC3 spar, whose channel set lacks the tower-top displacement), and a 10 Hz, 200 s cut of the
shared DLC1 run written as an OpenFAST text file.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_openfast import PCRUNCH, SHARED, needs_pcrunch, write_out_text

from workbench.data import open_runs, sample_ids
from workbench.data.cases import activate, active_catalogue, get_sample, select_samples
from workbench.data.catalogue import folder_catalogue
from workbench.data.openfast import read_openfast_channels, split_channel
from workbench.errors import DataError
from workbench.estimate import BaselineSettings, EstimationConfig, estimate

pytestmark = needs_pcrunch
QUICK = EstimationConfig(
    segment_s=10.0, keep_series=False, diagnostics=False, baseline=BaselineSettings(naive=True)
)


@pytest.fixture(autouse=True)
def paper_afterwards():
    """Each test leaves the paper's matrix active (the catalogue is per process)."""
    yield
    activate(None)


def _ten_hz_cut(path: Path) -> Path:
    """200 s of the shared DLC1 run at 10 Hz, as an OpenFAST text file with another name."""
    df = read_openfast_channels(SHARED / "DLC1.outb")
    t = df.iloc[:, 0].to_numpy()
    keep = (t <= 200.0 + 1e-9) & (np.round(t / 0.1, 6) % 1 == 0)
    chans = {}
    for col in df.columns[1:]:
        name, unit = split_channel(col)
        chans[name] = (unit, df[col].to_numpy()[keep])
    return write_out_text(path, t[keep], chans)


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> Path:
    """A folder of arbitrarily named runs: two pCrunch copies and (with ../shared) a 10 Hz cut."""
    d = tmp_path_factory.mktemp("own")
    shutil.copy(PCRUNCH / "Test1.outb", d / "case_017.outb")
    shutil.copy(PCRUNCH / "Test2.outb", d / "semi run-2.outb")
    if (SHARED / "DLC1.outb").is_file():
        _ten_hz_cut(d / "dlc1_10Hz.out")
    return d


def test_zero_config_one_sample_per_file_the_last_40_s(runs):
    source = open_runs(runs)
    ids = sample_ids()
    assert {"case_017", "semi_run-2"} <= set(ids) and "S5" not in ids
    smp = get_sample("case_017")
    assert (smp.t_start, smp.t_end) == pytest.approx((620.025, 660.025))
    assert smp.dlc == "case_017" and select_samples("all")[0].sample == ids[0]
    ds = estimate(ids, QUICK, source=source)
    r = ds["ratio_to_measure"]
    assert list(ds["dlc"].values) == [get_sample(s).dlc for s in ids]
    assert np.all(r.sel(estimator="kf").values < 1.0)  # better than the sensors
    assert np.all(np.isfinite(r.sel(estimator="kinematic_kf").values))
    assert "physics_kf" not in ds["estimator"].values  # the paper's turbine model: not here
    if (runs / "dlc1_10Hz.out").is_file():  # resampled 10 Hz -> 40 Hz, 160-200 s
        cut = get_sample("dlc1_10Hz")
        assert (cut.t_start, cut.t_end) == pytest.approx((160.025, 200.025))
        assert float(r.sel(sample="dlc1_10Hz", estimator="kf")) < 1.0


@pytest.mark.slow
def test_a_case_file_names_samples_and_groups(runs, tmp_path):
    for f in runs.iterdir():
        (tmp_path / f.name).symlink_to(f)
    (tmp_path / "cases.yaml").write_text(
        "samples:\n"
        "  - {file: case_017.outb, t0: 300, t1: 340, label: early, hs: 2.0, wind_mean: 11.4}\n"
        "  - {file: case_017.outb, t0: 600, t1: 640, label: late, description: rated wind}\n"
        "  - {file: semi run-2.outb, t0: 200, t1: 260, label: other, group: semi}\n"
    )
    cat = folder_catalogue(tmp_path)
    assert list(cat.samples) == ["early", "late", "other"]
    assert [s.dlc for s in cat.samples.values()] == ["case_017", "case_017", "semi"]
    assert cat.cases["case_017"].hs == 2.0 and cat.cases["case_017"].wind_mean == 11.4
    activate(cat)
    assert [s.sample for s in select_samples("case_017")] == ["early", "late"]
    # the same from a CSV given on the command line, end to end
    (tmp_path / "mine.csv").write_text(
        "file,t0,t1,label\ncase_017.outb,300,340,early\nsemi run-2.outb,200,240,other\n"
    )
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "workbench",
            "data=openfast",
            f"data.dir={tmp_path}",
            "data.cases=mine.csv",
            "case.samples=all",
            "case.segment_s=10",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "WORKBENCH_EXPERIMENTS_DIR": str(tmp_path / "exp")},
    )
    assert p.returncode == 0, p.stderr
    assert "early" in p.stdout and "other" in p.stdout
    # a report from those results, in a process that knows nothing of the folder
    (result,) = (tmp_path / "exp").rglob("result.nc")
    out = tmp_path / "report"
    r = subprocess.run(
        [sys.executable, "-m", "workbench.report", str(result), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    md = (out / "index.md").read_text()
    assert "| early | case_017 | your own run |" in md and "Table 4" in md  # listed as absent


@pytest.mark.parametrize(
    "text,match",
    [
        ("- {file: nope.outb, t0: 1, t1: 2, label: a}", "names the file 'nope.outb'"),
        ("- {file: case_017.outb, t0: 300, t1: 300, label: a}", "needs t0 < t1"),
        ("- {file: case_017.outb, t0: 600, t1: 700, label: a}", "covers 60-660.025 s"),
        ("- {file: case_017.outb, t0: 100, t1: 140, label: S3}", "one of the paper's names"),
        ("- {file: case_017.outb, t0: 100, t1: 140}", "lacks label"),
        ("- {file: case_017.outb, t0: 100, t1: 140, label: a, hz: 4}", "unknown field"),
        ("- {file: case_017.outb, t0: x, t1: 140, label: a}", "not a number of seconds"),
        (
            "- {file: case_017.outb, t0: 100, t1: 140, label: a}\n"
            "- {file: case_017.outb, t0: 200, t1: 240, label: A}",
            "repeats the label",
        ),
        ("samples: 3", "must be a list of samples"),
        ("- [oops", "not valid YAML"),
    ],
)
def test_every_case_file_problem_is_one_sentence(runs, tmp_path, text, match):
    (tmp_path / "case_017.outb").symlink_to(runs / "case_017.outb")
    (tmp_path / "cases.yaml").write_text(text + "\n")
    with pytest.raises(DataError, match=match):
        folder_catalogue(tmp_path)


def test_too_short_files_and_other_turbines_say_what_is_missing(tmp_path):
    shutil.copy(PCRUNCH / "DLC2.3_1.out", tmp_path / "short.out")  # 30-90 s
    with pytest.raises(DataError, match="too short for a 40 s segment after the 60 s warm-up"):
        folder_catalogue(tmp_path)
    assert len(folder_catalogue(tmp_path, warmup_s=10.0).samples) == 1
    spar = tmp_path / "spar"
    spar.mkdir()
    shutil.copy(PCRUNCH / "DLC1p1" / "DLC1.1_0_NREL5MW_OC3_spar_0.outb", spar / "oc3.outb")
    p = subprocess.run(
        [sys.executable, "-m", "workbench", "data=openfast", f"data.dir={spar}", "data.warmup_s=0"]
        + ["data.segment_s=5"]
        + ["case.samples=all", "save=false"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert "lacks 1 required channel(s): no channel for 'TTDspFA'" in p.stderr


def test_the_paper_folder_stays_the_paper_matrix(tmp_path):
    for d in ("DLC1", "DLC2"):
        (tmp_path / f"{d}.outb").symlink_to(PCRUNCH / "Test1.outb")
    assert folder_catalogue(tmp_path).is_paper
    open_runs(tmp_path)
    assert active_catalogue().is_paper and len(sample_ids()) == 32
    with pytest.raises(DataError, match="unknown sample 'case_9'; expected one of S1..S32"):
        get_sample("case_9")


def test_a_pattern_names_the_files_of_a_paper_folder(tmp_path):
    """``data.pattern`` decides whether a folder is the paper's matrix, not only the stems."""
    flat, nested, mixed = (tmp_path / n for n in ("flat", "nested", "mixed"))
    for d in ("DLC1", "DLC2"):
        for folder, rel in ((flat, f"run_{d}.outb"), (nested, f"{d}/run.outb")):
            (folder / rel).parent.mkdir(parents=True, exist_ok=True)
            (folder / rel).symlink_to(PCRUNCH / "Test1.outb")
    shutil.copytree(flat, mixed, symlinks=True)
    (mixed / "other run.outb").symlink_to(PCRUNCH / "Test1.outb")
    assert folder_catalogue(flat, pattern="run_{dlc}.outb").is_paper
    assert folder_catalogue(nested, pattern="{dlc}/run.outb").is_paper
    assert not folder_catalogue(flat).is_paper  # the default {dlc}.outb: your own runs
    assert not folder_catalogue(mixed, pattern="run_{dlc}.outb").is_paper  # a file beside them


def test_the_case_file_is_part_of_the_job_key(tmp_path):
    """Editing the case file (the samples' windows) changes the key results are stored under."""
    from workbench.results.store import config_hash

    (tmp_path / "case_017.outb").symlink_to(PCRUNCH / "Test1.outb")
    science = {"data": {"source": "openfast", "dir": str(tmp_path)}}
    keys = [config_hash(science)]
    for t0 in (100, 200):
        (tmp_path / "cases.yaml").write_text(
            f"- {{file: case_017.outb, t0: {t0}, t1: {t0 + 40}, label: w1}}\n"
        )
        keys.append(config_hash(science))
    assert len(set(keys)) == 3


def test_the_files_a_case_file_names_elsewhere_are_keyed_and_a_missing_one_is_no_crash(tmp_path):
    from workbench.results.store import config_hash, data_fingerprint

    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "run.outb").symlink_to(PCRUNCH / "Test1.outb")
    (tmp_path / "cases.yaml").write_text("- {file: sub/run.outb, t0: 100, t1: 140, label: w1}\n")
    science = {"data": {"source": "openfast", "dir": str(tmp_path)}}
    names = [name for name, _ in data_fingerprint(science)]
    assert names == ["case file cases.yaml", str(tmp_path / "sub" / "run.outb")]
    before = config_hash(science)
    (tmp_path / "sub" / "run.outb").unlink()
    (tmp_path / "sub" / "run.outb").symlink_to(PCRUNCH / "Test2.outb")
    assert config_hash(science) != before  # the run it names changed
    missing = {"data": {**science["data"], "cases": "nope.yaml"}}
    assert config_hash(missing) != before  # the job says the file is missing, on record


def test_the_command_line_reads_a_case_file_beside_dlc_files_and_any_pattern(tmp_path):
    from omegaconf import OmegaConf

    from workbench.config import activate_catalogue

    (tmp_path / "DLC1.outb").symlink_to(PCRUNCH / "Test1.outb")
    (tmp_path / "cases.yaml").write_text("- {file: DLC1.outb, t0: 100, t1: 140, label: w1}\n")
    data = {"source": "openfast", "dir": str(tmp_path), "pattern": "run.outb"}
    activate_catalogue(OmegaConf.create(data))  # a pattern without {dlc}: no paper folder
    assert not active_catalogue().is_paper and sample_ids() == ["w1"]


def test_a_zero_segment_is_refused_not_read_as_the_default(tmp_path):
    from omegaconf import OmegaConf

    from workbench.config import activate_catalogue

    (tmp_path / "case_017.outb").symlink_to(PCRUNCH / "Test1.outb")
    data = {"source": "openfast", "dir": str(tmp_path), "segment_s": 0}
    with pytest.raises(DataError, match="segment_s positive"):
        activate_catalogue(OmegaConf.create(data))
