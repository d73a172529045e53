"""Nothing lost, nothing silently wrong: runs, sweeps and the run registry under faults.

Each test injects a real fault (tests/faults.py: a full disk, a read-only folder, SIGKILL,
Ctrl-C, a damaged file) into the unchanged code and checks the promise: one sentence on stderr
and exit code 2 (130 for Ctrl-C), no traceback, nothing already stored lost or changed, no
half-written file under its final name, and no number printed that is not a result. The faults
happen in commands (processes); the runs before or after them, and the checks of what is
printed, run as ``main()`` in this process (``run_here``).
"""

from __future__ import annotations

import json
import os
import re

import numpy as np
import pytest
import xarray as xr
from faults import assert_one_sentence, leftovers, run_cli, run_here, snapshot

from workbench.data.cache import cached_dataset, file_digest
from workbench.errors import ConfigError, StorageError
from workbench.fsio import atomic_write, safe_name, write_json_atomic
from workbench.results import combine, config_hash, execute, store_path

TINY = ["case.segment_s=10"]
# where the writes are the point, not the estimators: no physics-model or naive baselines
LEAN = [*TINY, "baseline.physics=false", "baseline.naive=false"]


def _readable(exp) -> None:
    """Every result file under ``exp`` opens and every record parses (nothing half-written)."""
    for nc in exp.rglob("*.nc"):
        xr.load_dataset(nc).close()
    for rj in exp.rglob("run.json"):
        assert isinstance(json.loads(rj.read_text()), dict)


# ------------------------------------------------------------------ wrong numbers, no warning
def test_openfast_inputs_are_keyed_by_content(tmp_path, monkeypatch):
    monkeypatch.setenv("WORKBENCH_CACHE_DIR", str(tmp_path / "cache"))
    run = tmp_path / "runs" / "DLC1.outb"
    run.parent.mkdir()
    run.write_bytes(b"A" * 4096)
    science = {"data": {"source": "openfast", "dir": str(run.parent)}}
    before = config_hash(science)
    st = run.stat()
    other = run.with_name("new.tmp")  # another run of the same size, swapped in the same second
    other.write_bytes(b"B" * 4096)
    os.utime(other, ns=(st.st_atime_ns, st.st_mtime_ns))
    os.replace(other, run)
    assert run.stat().st_size == st.st_size and int(run.stat().st_mtime) == int(st.st_mtime)
    assert config_hash(science) != before
    # unchanged files are not hashed again: the digest is remembered per file state
    assert (tmp_path / "cache" / "digests.json").exists()
    assert file_digest(run) == file_digest(run)


def test_noise_free_sensors_run_with_ratios_not_available(tmp_path, monkeypatch, capfd):
    args = ["sensors.noise=0", "save=false", *TINY]
    p = run_here("workbench", args, tmp_path, monkeypatch, capfd)
    assert p.returncode == 0, p.stderr[-3000:]
    assert "Traceback" not in p.stderr
    overall = next(ln for ln in p.stdout.splitlines() if "Overall (8)" in ln)
    assert "n/a" in overall  # Kalman/Measure of an exact measurement: not a number
    assert "noise-free sensors" in p.stdout


def test_partial_sensing_prints_no_absurd_number(tmp_path, monkeypatch, capfd):
    args = ["sensors.layout=[PtfmHeave,PtfmPitch]", "protocol=truth", "save=false", *TINY]
    p = run_here("workbench", args, tmp_path, monkeypatch, capfd)
    assert p.returncode == 0, p.stderr[-3000:]
    out = p.stdout
    assert not re.search(r"\binf\b|\bnan\b|\d{8,}", out), out
    surge = next(ln for ln in out.splitlines() if ln.strip("│ ").startswith("PtfmSurge"))
    assert surge.split("│")[2].strip() == "n/a"  # not measured: no measurement RMSE
    assert "only PtfmHeave, PtfmPitch measured" in out
    assert "no better than the constant segment mean" in out  # the diverged prior is named


# ------------------------------------------------------------------ storage faults
def test_a_run_on_a_full_disk_says_so_and_keeps_what_was_there(tmp_path, monkeypatch, capfd):
    exp = tmp_path / "exp"
    assert run_here("workbench", LEAN, tmp_path, monkeypatch, capfd).returncode == 0
    before = snapshot(exp)
    p = run_cli("workbench", [*LEAN, "resume=false"], tmp_path, fault="enospc_on:*/.result.nc.*")
    assert_one_sentence(p, match="the disk is full")
    assert "result.nc" in p.stderr
    after = snapshot(exp)
    assert {k: after[k] for k in before} == before  # the earlier run and the store untouched
    assert leftovers(exp) == []
    _readable(exp)


def test_a_read_only_experiments_folder_gives_one_sentence(tmp_path):
    exp = tmp_path / "exp"
    exp.mkdir()
    p = run_cli("workbench", TINY, tmp_path, fault=f"readonly:{exp}")
    assert_one_sentence(p, match="permission denied")
    assert list(exp.iterdir()) == []


def test_a_sweep_that_fills_the_disk_stops_and_resumes(tmp_path, monkeypatch, capfd):
    exp = tmp_path / "exp"
    args = ["-m", "model.rank=3,4", *LEAN]
    p = run_cli("workbench", args, tmp_path, fault="enospc_on:*/1_*/.result.nc.*")
    assert_one_sentence(p, match="the disk is full")
    (sweep,) = (exp / "sweeps" / "adhoc").iterdir()
    first = next(sweep.glob("0_*"))
    assert json.loads((first / "run.json").read_text())["status"] == "ok"
    assert leftovers(exp) == []
    _readable(exp)
    p = run_here("workbench", args, tmp_path, monkeypatch, capfd)  # space again: not redone
    assert p.returncode == 0, p.stderr[-3000:]
    assert "2 ok (1 from the store)" in p.stdout


def test_writes_leave_no_temporary_file_and_name_the_destination(tmp_path, monkeypatch):
    import errno

    target = tmp_path / "out" / "x.json"
    write_json_atomic({"a": 1}, target)

    def full(_tmp):
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(StorageError, match=r"cannot write '.*x\.json': the disk is full"):
        atomic_write(target, full)
    assert json.loads(target.read_text()) == {"a": 1}
    assert sorted(p.name for p in target.parent.iterdir()) == ["x.json"]

    def hdf(_tmp):
        raise RuntimeError("NetCDF: HDF error")

    with pytest.raises(StorageError, match="netCDF library failed"):
        atomic_write(tmp_path / "out" / "y.nc", hdf)
    assert sorted(p.name for p in target.parent.iterdir()) == ["x.json"]


# ------------------------------------------------------------------ kill and Ctrl-C
@pytest.mark.slow
def test_a_run_killed_at_any_write_leaves_only_whole_files(tmp_path, monkeypatch, capfd):
    exp = tmp_path / "exp"
    for where in ("to_netcdf:1", "replaced:1", "replaced:2"):  # in, after result.nc, store
        p = run_cli("workbench", LEAN, tmp_path, fault=f"kill:{where}")
        assert p.returncode == -9, p.stderr[-2000:]
        _readable(exp)
    assert not list(exp.rglob("run.json"))  # no job was recorded as done
    p = run_here("workbench", LEAN, tmp_path, monkeypatch, capfd)
    assert p.returncode == 0, p.stderr[-3000:]
    assert len(list(exp.rglob("run.json"))) == 1


def test_ctrl_c_exits_130_without_a_traceback(tmp_path):
    p = run_cli("workbench", TINY, tmp_path, fault="interrupt:workbench.estimate.estimate:1")
    assert p.returncode == 130, p.stderr[-3000:]
    assert "Traceback" not in p.stderr and "interrupted" in p.stderr
    stop = "interrupt:workbench.results.combining.job_records:1"
    p = run_cli("workbench.runs", ["list"], tmp_path, fault=stop)
    assert p.returncode == 130 and "Traceback" not in p.stderr


# ------------------------------------------------------------------ names that become paths
def test_names_cannot_place_files_outside_the_experiments_folder(tmp_path, monkeypatch, capfd):
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    p = run_here("workbench", ["-m", "sweep_name=../../x", *TINY], work, monkeypatch, capfd)
    assert_one_sentence(p, match="sweep_name must be a plain name")
    p = run_here("workbench", ["-m", "model.name=../../../x", *TINY], work, monkeypatch, capfd)
    assert p.returncode == 0, p.stderr[-3000:]
    inside = work / "exp" / "sweeps" / "adhoc"
    (job,) = [d.name for d in next(inside.iterdir()).iterdir() if d.is_dir()]
    assert job.startswith("0_case.segment_s=10,model.name=") and ".." not in job
    assert sorted(q.name for q in tmp_path.iterdir()) == ["a"]
    with pytest.raises(ConfigError, match="study.name"):
        safe_name("../x", "study.name")
    assert safe_name("rank-sweep_2", "sweep_name") == "rank-sweep_2"


# ------------------------------------------------------------------ damaged files
def _fake_job(folder, status="ok"):
    folder.mkdir(parents=True)
    (folder / "run.json").write_text(json.dumps({"status": status, "swept": {}, "summary": {}}))
    return folder


def test_a_damaged_run_record_is_named_not_hidden(tmp_path, capsys):
    from workbench.runs import main

    exp = tmp_path / "exp"
    bad = exp / "runs" / "2026-01-01" / "10-00-00_abc123"
    bad.mkdir(parents=True)
    (bad / "run.json").write_text('{"status": "ok", "swe')
    assert main(["--dir", str(exp), "list"]) == 0
    out = capsys.readouterr().out
    assert "damaged" in out and "abc123" in out
    with pytest.raises(SystemExit) as exit_info:
        main(["--dir", str(exp), "show", "abc123"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "damaged" in err and "run.json" in err and "no run matches" not in err


def test_a_damaged_job_in_a_sweep_is_a_failed_job(tmp_path):
    sweep = tmp_path / "sweep"
    bad = sweep / "0_model.rank=3"
    (bad / ".hydra").mkdir(parents=True)
    (bad / ".hydra" / "overrides.yaml").write_text("- model.rank=3\n")
    (bad / "run.json").write_bytes(b"\x00\x01garbage")
    ds = combine(sweep)
    failed = json.loads(ds.attrs["failed_jobs"])
    assert ds.attrs["jobs_failed"] == 1 and "damaged" in failed[0]["error"]
    assert failed[0]["swept"] == {"model_rank": 3}


def test_damaged_cache_and_store_entries_are_recomputed(tmp_path, monkeypatch):
    monkeypatch.setenv("WORKBENCH_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("WORKBENCH_EXPERIMENTS_DIR", str(tmp_path / "exp"))
    ds = xr.Dataset({"a": ("x", np.arange(3.0))})
    cached_dataset("t", {"k": 1}, lambda: ds)
    (entry,) = (tmp_path / "cache").glob("t-*.nc")
    entry.write_bytes(entry.read_bytes()[:40])  # truncated
    got, hit = cached_dataset("t", {"k": 1}, lambda: ds)
    assert not hit and np.array_equal(got["a"], ds["a"])
    science = {"x": 1}
    calls = []

    def compute():
        calls.append(1)
        return xr.Dataset(
            {"rmse_overall": (("estimator", "group"), np.ones((3, 1)))},
            coords={"estimator": ["measure", "dmd_prior", "kf"], "group": ["displacements"]},
            attrs={"primary_filter": "kf"},
        )

    kw = {"science": science, "config_yaml": "", "overrides": [], "swept": {}}
    execute(compute, job_dir=tmp_path / "j1", **kw)
    store = store_path(config_hash(science))
    store.unlink()
    store.write_bytes(b"not netcdf")  # damaged (a new file: the job's hard link is intact)
    out = execute(compute, job_dir=tmp_path / "j2", **kw)
    assert not out.served and len(calls) == 2
    xr.load_dataset(store).close()  # repaired


def test_a_cache_that_cannot_be_written_warns_in_runs_and_fails_generate(tmp_path, monkeypatch):
    import workbench.data.cache as cache
    from workbench.data.cache import CacheNotWritten

    monkeypatch.setenv("WORKBENCH_CACHE_DIR", str(tmp_path / "cache"))

    def full(*_a, **_k):
        raise StorageError("cannot write 'x.nc': the disk is full (no space left on the device).")

    monkeypatch.setattr(cache, "write_netcdf_atomic", full)
    ds = xr.Dataset({"a": ("x", np.arange(3.0))})
    with pytest.warns(CacheNotWritten, match="the disk is full"):
        got, hit = cached_dataset("t", {"k": 2}, lambda: ds)
    assert not hit and got is ds  # the record is right; it was only not kept
    ro = tmp_path / "ro-cache"
    ro.mkdir()  # an existing cache folder that cannot be written: the record is not kept
    p = run_cli(
        "workbench.data",
        ["generate", "--dlc", "DLC1"],
        tmp_path,
        fault=f"readonly:{ro}",
        WORKBENCH_CACHE_DIR=str(ro),
    )
    line = assert_one_sentence(p, match="the data cache was not updated")
    assert "permission denied" in line and "ro-cache" in line


def test_the_registry_and_data_commands_keep_the_promise(tmp_path, capsys):
    from workbench.runs import main

    exp = tmp_path / "exp"
    job = _fake_job(exp / "sweeps" / "adhoc" / "2026-01-01_10-00-00_abc123" / "0_model.rank=3")
    (job / "result.nc").write_bytes(b"CDF\x01 truncated")
    with pytest.raises(SystemExit) as exit_info:
        main(["--dir", str(exp), "show", "abc123/0"])
    assert exit_info.value.code == 2
    assert "the job result" in capsys.readouterr().err  # damaged result.nc named, not a trace
    sweep = job.parent
    p = run_cli("workbench.runs", ["collect", sweep], tmp_path, fault=f"readonly:{sweep}")
    assert_one_sentence(p, match="permission denied")
    assert not (sweep / "results.nc").exists()
    stop = "interrupt:workbench.data.sources.simulator_model:1"
    p = run_cli("workbench.data", ["periods"], tmp_path, fault=stop)
    assert p.returncode == 130 and "Traceback" not in p.stderr and "interrupted" in p.stderr


def _job_result(rank: int) -> xr.Dataset:
    return xr.Dataset(
        {"rmse_overall": (("sample", "estimator"), np.full((1, 2), float(rank)))},
        coords={"sample": ["S5"], "estimator": ["measure", "kf"]},
        attrs={"primary_filter": "kf"},
    )


def test_a_damaged_job_keeps_its_place_beside_finished_ones(tmp_path):
    from workbench.results import save_job

    sweep = tmp_path / "sweep"
    for i, rank in enumerate((3, 4)):
        job = sweep / f"{i}_model.rank={rank}"
        (job / ".hydra").mkdir(parents=True)
        (job / ".hydra" / "overrides.yaml").write_text(f"- model.rank={rank}\n")
        prov = {"status": "ok", "swept": {"model_rank": rank}, "job_hash": f"h{rank}"}
        save_job(_job_result(rank).expand_dims(model_rank=[rank]), prov, job)
    (sweep / "0_model.rank=3" / "run.json").write_text("{")
    ds = combine(sweep)
    assert list(ds["model_rank"].values) == [3, 4]
    assert list(ds["run_status"].values.ravel()) == ["damaged", "ok"]
    assert np.isnan(ds["rmse_overall"].sel(model_rank=3)).all()


def test_notes_name_an_estimate_that_turned_nan_and_skip_analyses():
    from workbench.estimate import diverged_estimates
    from workbench.summary import notes

    truth = np.ones((1, 50, 16))
    overall = np.array([[[0.4, 0.4, 0.4], [0.2, 0.2, 0.2], [np.nan, np.nan, np.nan]]])
    found = diverged_estimates(overall, truth, ["measure", "kf", "astkf"], ["S5"])
    assert {d["estimator"] for d in found} == {"astkf"}  # NaN is named, kf is fine
    ds = xr.Dataset(attrs={"diverged": json.dumps(found), "result_kind": "paper_analysis"})
    assert notes(ds) == []  # a paper analysis has no estimation table to annotate


def test_a_file_is_hashed_once_per_state(tmp_path, monkeypatch):
    import workbench.data.cache as cache

    monkeypatch.setenv("WORKBENCH_CACHE_DIR", str(tmp_path / "cache"))
    calls = []
    real = cache._sha256
    monkeypatch.setattr(cache, "_sha256", lambda p: calls.append(p) or real(p))
    f = tmp_path / "DLC1.outb"
    f.write_bytes(b"x" * 100)
    first = cache.file_digest(f)
    cache._DIGESTS.clear()  # a new process: the digest comes from digests.json
    assert cache.file_digest(f) == first and len(calls) == 1
    st = f.stat()
    f.write_bytes(b"y" * 100)  # rewritten in place: same inode and size, a new mtime_ns
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns + 1))
    assert cache.file_digest(f) != first and len(calls) == 2


def test_a_store_entry_that_is_not_the_jobs_result_is_not_served(tmp_path, monkeypatch):
    from workbench.results import from_store

    monkeypatch.setenv("WORKBENCH_EXPERIMENTS_DIR", str(tmp_path / "exp"))
    path = store_path("abc")
    path.parent.mkdir(parents=True)
    xr.Dataset(attrs={"provenance_job_hash": "other"}).to_netcdf(path)
    assert from_store("abc") is None


def test_a_sample_without_a_number_makes_the_mean_not_available():
    from workbench.results import summarize

    o = np.array([[[0.45, 0.45, 0.45], [0.2, 0.2, 0.2], [0.1, 0.1, 0.1]]] * 2)
    o[1, 2] = np.nan  # the primary filter of the second sample diverged to NaN
    ds = xr.Dataset(
        {"rmse_overall": (("sample", "estimator", "group"), o)},
        coords={
            "sample": ["S1", "S2"],
            "estimator": ["measure", "dmd_prior", "kf"],
            "group": ["displacements", "all", "measured"],
        },
        attrs={"primary_filter": "kf"},
    )
    sm = summarize(ds)
    assert sm["kalman"] is None and sm["ratio"] is None  # not the mean of S1 alone
    assert sm["measure"] == pytest.approx(0.45)
