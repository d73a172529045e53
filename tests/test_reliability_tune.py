"""Reliability of ``python -m workbench.tune``: kills, Ctrl-C, full disk, damaged storage, races.

"Resumes as if uninterrupted" means: the trials that count (all but the abandoned ones, which
stay in the study as FAIL with the reason), taken in trial-number order, have the same states,
positions, sampler seeds, parameters, objective values, per-sample RMSE and intermediate
values, bit for bit, as those of the same study run without a fault. Trial numbers shift by
the abandoned trials; times and owners differ.

The command-line runs are the slow part: the module fixture ``runs`` starts them all, two at a
time (:data:`JOBS`), and the tests check their outcomes. The runs without a fault (the reference
study, the resumption after the last fault, the unbeaten study, the refused name) run as
``main()`` in this process (tests/inprocess.py, :data:`HERE`) before and after them.
"""

from __future__ import annotations

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import optuna
import pytest
import xarray as xr
from faults import assert_one_sentence, cli_env, run_cli
from inprocess import run_main_once

from workbench.errors import ConfigError, StorageError

# three trials: the defaults, one random, one modelled by TPE (so the history matters)
STUDY = ["study.name=s", "study.n_trials=3", "study.n_startup_trials=1", "case.segment_s=10"]
STUDY += ["study.train=[S1,S5]", "study.test=[S2]", "study.chunk=1", "study.plots=false"]
ONE = ["study.n_trials=1", "case.segment_s=10", "study.train=[S1]", "study.test=[S2]"]
ONE += ["study.chunk=1", "study.plots=false"]
COMPARED = ("state", "ordinal", "sampler_seed", "overrides", "objective_rmse")
COMPARED += ("rmse_train_sample", "intermediate", "defaults")
#: One study run again and again, each time stopped by another fault, then resumed (the
#: resumption, without a fault, in this process: :func:`_resumed`).
FAULTS = [
    "kill:optuna.study._optimize._run_trial:2",  # SIGKILL between trials 0 and 1
    "interrupt:workbench.tune.study.evaluate:1",  # Ctrl-C as trial 1 starts its evaluation
    "sqlite:full:12",  # SQLite finds the disk full while trial 1 records its parameters
    "kill:workbench.estimate.estimate:4",  # SIGKILL in trial 2, after its first sample
]
DAMAGED_DB = b"SQLite format 3\x00" + b"\x07" * 3000


def tune_here(args, tmp):
    """``run_cli("workbench.tune", args, tmp)`` without a fault, as ``main()`` here."""
    from workbench.tune.__main__ import main

    env = {"WORKBENCH_EXPERIMENTS_DIR": str(tmp / "exp")}
    return run_main_once(main, "workbench.tune", args, tmp, **env)


def _faults(tmp):
    return [run_cli("workbench.tune", STUDY, tmp, fault=f) for f in FAULTS]


def _resumed(tmp):
    return tune_here(STUDY, tmp)


def _reference(tmp):
    return tune_here(STUDY, tmp)


def _unbeaten(tmp):
    """A one-trial study (the defaults only), with stale tuned files of its name planted."""
    conf = tmp / "exp" / "studies" / "conf"
    (conf / "filter").mkdir(parents=True)
    (conf / "model").mkdir()
    (conf / "filter" / "tuned_d.yaml").write_text(
        "# Tuned by `python -m workbench.tune` (study d, trial 7, then).\n"
    )
    (conf / "model" / "tuned_d.yaml").write_text("# written by hand\nname: mine\n")
    return tune_here(["study.name=d", *ONE], tmp)


def _read_only_export(tmp):
    fault = f"readonly:{tmp / 'exp' / 'studies' / 'r' / 'trials.nc'}"
    return run_cli("workbench.tune", ["study.name=r", *ONE], tmp, fault=fault)


def _damaged_db(tmp):
    folder = tmp / "exp" / "studies" / "b"
    folder.mkdir(parents=True)
    (folder / "study.db").write_bytes(DAMAGED_DB)
    return run_cli("workbench.tune", ["study.name=b", *ONE], tmp)


def _path_like_name(tmp):
    return tune_here(["study.name=../../x", *ONE], tmp)


#: The command-line runs of this file, by name (each gets its own folder).
JOBS = {
    "faults": _faults,
    "read_only_export": _read_only_export,
    "damaged_db": _damaged_db,
}
#: The runs without a fault, in this process, one at a time.
HERE = {"reference": _reference, "unbeaten": _unbeaten, "path_like_name": _path_like_name}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Name -> (its folder, its outcome) of every job in :data:`JOBS` (two at a time) and
    :data:`HERE`; ``faults`` ends with the resumption after its last fault."""
    tmps = {name: tmp_path_factory.mktemp(name) for name in [*HERE, *JOBS]}
    out = {name: (tmps[name], job(tmps[name])) for name, job in HERE.items()}
    with ThreadPoolExecutor(2) as pool:
        futures = {name: pool.submit(job, tmps[name]) for name, job in JOBS.items()}
        out.update({name: (tmps[name], f.result()) for name, f in futures.items()})
    out["faults"] = (tmps["faults"], [*out["faults"][1], _resumed(tmps["faults"])])
    return out


def counting(folder):
    """The study export and its trials that count (abandoned ones left out)."""
    ds = xr.load_dataset(folder / "trials.nc")
    return ds, ds.isel(trial=np.flatnonzero(ds["abandoned"].values == ""))


def test_the_reference_study_starts_with_the_defaults(runs):
    tmp, p = runs["reference"]
    assert p.returncode == 0, p.stderr[-3000:]
    folder = tmp / "exp" / "studies" / "s"
    ds, _ = counting(folder)
    assert bool(ds["defaults"][0]) and list(ds["ordinal"].values) == [0, 1, 2]
    assert str(ds["overrides"].values[0]).startswith("filter.alpha=0.05 filter.rho=0.95 ")
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["defaults_trial"] == 0
    assert summary["defaults_objective"] == float(ds["objective_rmse"][0])


def test_a_study_stopped_by_every_kind_of_fault_resumes_as_if_uninterrupted(runs):
    tmp, (between, interrupted, full, killed, resumed) = runs["faults"]
    assert between.returncode == -9 and killed.returncode == -9, killed.stderr[-3000:]
    assert "1 of 3 trials finished" in interrupted.stdout  # nothing was running at the kill
    assert "marked failed" not in interrupted.stdout
    assert full.returncode == 2 and "marked failed (its process died" in killed.stdout
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert "2 of 3 trials finished" in resumed.stdout
    ds, kept = counting(tmp / "exp" / "studies" / "s")
    _, ref = counting(runs["reference"][0] / "exp" / "studies" / "s")
    assert kept.sizes["trial"] == ref.sizes["trial"] == 3
    for v in [*COMPARED, *(v for v in ref.data_vars if v.startswith("param_"))]:
        np.testing.assert_array_equal(kept[v].values, ref[v].values, err_msg=v)
    reasons = [str(r) for r in ds["abandoned"].values if r]
    assert len(reasons) == 3 and reasons[0] == "interrupted (Ctrl-C)"
    assert all(r.startswith("its process died") for r in reasons[1:])
    assert set(ds["state"].values) == {"COMPLETE", "FAIL"}  # nothing left RUNNING


def test_ctrl_c_exits_130_with_one_line(runs):
    _, (_, interrupted, *_) = runs["faults"]
    assert interrupted.returncode == 130, interrupted.stderr[-3000:]
    assert "Traceback" not in interrupted.stderr
    lines = [ln for ln in interrupted.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("interrupted: study 's' stopped")
    assert "resumes" in lines[0]


def test_a_full_sqlite_database_is_one_sentence(runs):
    tmp, (_, _, full, *_) = runs["faults"]
    db = tmp / "exp" / "studies" / "s" / "study.db"
    assert_one_sentence(full, 2, f"the study database '{db}' cannot be written: the disk is full")
    assert "run the same command again to resume" in full.stderr


def test_an_unbeaten_study_exports_no_tuned_config_and_removes_stale_ones(runs):
    tmp, p = runs["unbeaten"]
    assert p.returncode == 0, p.stderr[-3000:]
    folder, conf = tmp / "exp" / "studies" / "d", tmp / "exp" / "studies" / "conf"
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["defaults_beaten"] is False and summary["best_trial"] == 0
    assert "best_overrides" not in summary and "tuned_filter" not in summary["paths"]
    assert summary["removed"] == [str(conf / "filter" / "tuned_d.yaml")]
    assert "no trial beats the defaults" in " ".join(p.stdout.split())
    assert not (conf / "filter" / "tuned_d.yaml").exists()
    assert (conf / "model" / "tuned_d.yaml").exists()  # not written by tune: kept
    assert not (folder / "best_overrides.txt").exists()


def test_a_read_only_export_is_one_sentence_and_the_study_stays(runs):
    tmp, p = runs["read_only_export"]
    folder = tmp / "exp" / "studies" / "r"
    assert_one_sentence(p, 2, f"cannot write '{folder / 'trials.nc'}': permission denied")
    assert not (folder / "trials.nc").exists() and not list(folder.glob(".trials.nc*"))
    trials = optuna.load_study(study_name="r", storage=f"sqlite:///{folder / 'study.db'}").trials
    assert [t.state.name for t in trials] == ["COMPLETE"]  # the next run only exports


def test_a_damaged_study_database_is_one_sentence_and_left_as_it_is(runs):
    tmp, p = runs["damaged_db"]
    db = tmp / "exp" / "studies" / "b" / "study.db"
    assert_one_sentence(p, 2, f"the study database '{db}' is damaged")
    assert "move it away or pass a new study.name" in p.stderr
    assert db.read_bytes() == DAMAGED_DB


def test_a_path_like_study_name_is_refused_before_anything_is_written(runs):
    tmp, p = runs["path_like_name"]
    assert_one_sentence(p, 2, "study.name must be a plain name")
    assert list(tmp.iterdir()) == []  # not even Hydra's log folder (exp/studies/../../x)


def test_two_processes_creating_one_new_study_both_succeed(tmp_path):
    # both reach the storage creation together (a barrier): the race of the schema stamp
    fault = f"barrier:workbench.tune.storage.open_rdb:{tmp_path / 'barrier'}:2"
    cmd = [sys.executable, "-m", "workbench.tune", "study.name=c", *ONE]
    env = cli_env(tmp_path, fault)
    procs = [
        subprocess.Popen(cmd, env=env, cwd=tmp_path, stderr=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    errs = [p.communicate(timeout=300)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], errs
    assert len(list((tmp_path / "barrier").iterdir())) == 2  # both met at the hook
    db = tmp_path / "exp" / "studies" / "c" / "study.db"
    trials = optuna.load_study(study_name="c", storage=f"sqlite:///{db}").trials
    assert sum(bool(t.user_attrs.get("defaults")) for t in trials) == 1  # enqueued once
    assert {t.state.name for t in trials} == {"COMPLETE"}


# in-process: the storage is checked before any trial runs


def _tune_cfg(*overrides):
    from hydra import compose, initialize_config_dir

    from workbench.config import conf_dir

    with initialize_config_dir(config_dir=conf_dir(), version_base="1.3"):
        return compose(config_name="tune", overrides=list(overrides))


@pytest.fixture
def exp(tmp_path, monkeypatch):
    monkeypatch.setenv("WORKBENCH_EXPERIMENTS_DIR", str(tmp_path / "exp"))
    folder = tmp_path / "exp" / "studies" / "b"
    folder.mkdir(parents=True)
    return folder


def test_a_partial_last_journal_entry_of_a_dead_writer_is_dropped(exp):
    from workbench.tune import make_storage

    st = _tune_cfg("study.name=b", "study.storage=journal").study
    optuna.create_study(study_name="b", storage=make_storage(st, exp))
    whole = (exp / "study.journal").read_bytes()
    with open(exp / "study.journal", "ab") as fh:
        fh.write(b'{"op_code": 4, "worker_id": "dead", "tri')
    optuna.load_study(study_name="b", storage=make_storage(st, exp))
    assert (exp / "study.journal").read_bytes() == whole
    assert not (exp / "study.journal.lock").exists()


@pytest.mark.parametrize(
    "storage,content,match",
    [
        ("sqlite", None, "study.db' is damaged (truncated or overwritten); move it away"),
        ("journal", b'{"op_code": 0, "worker_id": "w"}\n{\n{}\n', "study.journal' is damaged"),
        ("journal", b"\x00\x01\x02 no entry at all", "damaged (not one complete entry)"),
    ],
)
def test_a_damaged_storage_is_refused_in_one_sentence_and_kept(exp, storage, content, match):
    from workbench.tune import make_storage, run_study

    cfg = _tune_cfg("study.name=b", f"study.storage={storage}", *ONE)
    path = exp / ("study.db" if storage == "sqlite" else "study.journal")
    if content is None:  # the first third of a real study database
        make_storage(cfg.study, exp)
        content = path.read_bytes()[: path.stat().st_size // 3]
    path.write_bytes(content)
    with pytest.raises(StorageError) as err:
        run_study(cfg)
    assert match in str(err.value) and "\n" not in str(err.value)
    assert path.read_bytes() == content and sorted(p.name for p in exp.iterdir()) == [path.name]


def test_only_trials_of_dead_owners_on_this_host_are_reclaimed(exp, caplog):
    from workbench.tune import make_storage, reclaim_abandoned, this_owner

    st = _tune_cfg("study.name=b", "study.storage=journal").study
    study = optuna.create_study(study_name="b", storage=make_storage(st, exp))
    me = this_owner()
    dead = _exited_pid()
    owners = {
        "live (another worker)": me,
        "dead": {**me, "pid": dead},
        "pid reused by a later process": {**me, "started": "1"},
        "another host": {**me, "host": me["host"] + "-elsewhere", "pid": dead},
    }
    for owner in owners.values():
        study.ask().set_user_attr("owner", owner)
    study.ask()  # no owner yet: a trial created this instant by another worker
    assert reclaim_abandoned(study) == [1, 2]
    states = [t.state.name for t in study.get_trials()]
    assert states == ["RUNNING", "FAIL", "FAIL", "RUNNING", "RUNNING"]
    assert "runs on host" in caplog.text and "left as it is" in caplog.text


def _exited_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_a_study_on_openfast_files_is_keyed_by_their_content(tmp_path):
    """A resumed study on another version of the same file names is refused, not continued."""
    from test_openfast import PCRUNCH

    from workbench.tune.plan import plan_study

    if not (PCRUNCH / "Test1.outb").is_file():
        pytest.skip("pCrunch's test runs are not installed")
    specs = []
    for run in ("Test1.outb", "Test2.outb"):
        for d in ("DLC1", "DLC2"):
            (tmp_path / f"{d}.outb").unlink(missing_ok=True)
            (tmp_path / f"{d}.outb").symlink_to(PCRUNCH / run)
        specs.append(plan_study(_tune_cfg("data=openfast", f"data.dir={tmp_path}")).spec)
    assert specs[0]["data"] != specs[1]["data"]
    assert {k: v for k, v in specs[0].items() if k != "data"} == {
        k: v for k, v in specs[1].items() if k != "data"
    }
    assert "data" not in plan_study(_tune_cfg()).spec  # the built-in simulator: its settings


def test_an_unknown_study_key_is_refused_before_anything_runs():
    from workbench.tune.plan import plan_study

    with pytest.raises(
        ConfigError, match=r"unknown setting study.timeout \(did you mean 'timeout_s'"
    ):
        plan_study(_tune_cfg("+study.timeout=60"))
