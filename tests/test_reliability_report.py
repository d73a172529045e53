"""The report never deletes what it did not write and never leaves half a report.

Builds here use a stand-in for the document (two small matplotlib figures saved through the
report's own ``save``, every input variable read, one table), so a build takes milliseconds;
everything around it is the real code: the check of the output folder, the hidden folder, the
swap, the repair of what a killed build left, the fault handling. Kills and faults run in a
forked child with the shared fault harness (tests/faultinject/sitecustomize.py) installed in it:
a real process, really killed, without the seconds of a fresh interpreter. Two tests run the
real command line in a subprocess.
"""

from __future__ import annotations

import ctypes
import importlib.util
import json
import os
import shutil
import sys
import time
import traceback
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from faults import FAULTS, assert_one_sentence, leftovers, run_cli, snapshot

from workbench.errors import DataError
from workbench.report import build
from workbench.report.__main__ import main
from workbench.report.build import MARKER, build_report
from workbench.report.document import Document, Table

PAPER_REPORT = Path(__file__).resolve().parents[1] / "reports" / "paper"


# --------------------------------------------------------------------------- inputs and builds
def _write_inputs(folder: Path) -> dict[str, Path]:
    """Small results/analysis/trials files; ``series`` is checksummed so damage is detected."""
    folder.mkdir(parents=True, exist_ok=True)
    t = np.linspace(0, 100, 20000)
    series = (("sample", "time"), np.stack([np.sin(t), np.cos(t)]))
    enc = {"series": {"zlib": True, "fletcher32": True}}
    made = {
        "results": xr.Dataset(
            {"rmse_overall": (("sample",), [0.1, 0.2]), "series": series},
            coords={"sample": ["S1", "S5"]},
        ),
        "analysis": xr.Dataset(
            {"series": series},
            coords={"sample": ["S1", "S5"]},
            attrs={"result_kind": "paper_analysis"},
        ),
        "trials": xr.Dataset(
            {"objective_rmse": (("trial",), [1.0, 0.5]), "series": series},
            coords={"sample": ["S1", "S5"]},
        ),
    }
    paths = {}
    for kind, ds in made.items():
        paths[kind] = folder / f"{kind}.nc"
        ds.to_netcdf(paths[kind], encoding=enc)
    return paths


def _stand_in(inp, out, title, say):
    """Read every input variable, save two figures through the report's ``save``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure as MplFigure

    from workbench.report.figures import common as F

    for ds in (inp.results, inp.analysis, inp.study):
        for v in ds.data_vars if ds is not None else []:
            _ = ds[v].values
    doc = Document(title or "stand-in")
    doc.p("A stand-in document.")
    for name in ("one", "two"):
        fig = MplFigure(figsize=(1, 1))
        FigureCanvasAgg(fig)
        fig.subplots().plot([0, 1])
        doc.add(F.save(fig, out / "figures", name, "a line"))
    doc.add(Table("t", "a table", ["a"], [[1]]))
    return doc, []


@pytest.fixture(autouse=True)
def stand_in(monkeypatch):
    monkeypatch.setattr(build, "document", _stand_in)


@pytest.fixture
def nc(tmp_path) -> dict[str, Path]:
    return _write_inputs(tmp_path / "inputs")


@pytest.fixture
def old(tmp_path, nc) -> Path:
    """An earlier report at ``tmp_path/reports/rep``."""
    out = tmp_path / "reports" / "rep"
    build_report([nc["results"]], out, title="old report")
    return out


def _title(out: Path) -> str:
    """The title of the whole report at ``out`` (asserts it is whole)."""
    assert (out / "index.html").is_file(), sorted(p.name for p in out.parent.iterdir())
    meta = json.loads((out / "report.json").read_text())
    assert isinstance(meta, dict) and meta["figures"] == ["one", "two"]
    return (out / "index.md").read_text().splitlines()[0].lstrip("# ")


# --------------------------------------------------------------------------- forked faults
def _inject(fault: str) -> None:
    """Install the shared fault harness in this (child) process."""
    os.environ["WORKBENCH_TEST_FAULT"] = fault
    spec = importlib.util.spec_from_file_location("_report_faults", FAULTS / "sitecustomize.py")
    spec.loader.exec_module(importlib.util.module_from_spec(spec))


def _forked(fault: str, argv: list, log: Path) -> tuple[int, str]:
    """``main(argv)`` in a forked child with ``fault``: (exit code, -signal if killed; output)."""
    pid = os.fork()
    if pid == 0:  # the child never returns into pytest
        code = 99
        try:
            fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            os.dup2(fd, 1)
            os.dup2(fd, 2)
            sys.stdout = sys.stderr = open(fd, "w", buffering=1, closefd=False)
            _inject(fault)
            code = main([str(a) for a in argv])
        except BaseException:
            traceback.print_exc()
        finally:
            sys.stderr.flush()
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status), log.read_text()


def _one_sentence(code: int, text: str, want: int = 2, match: str = "") -> str:
    assert code == want, text
    assert "Traceback" not in text, text
    lines = [ln for ln in text.splitlines() if ln.startswith(("error: ", "interrupted"))]
    assert len(lines) == 1, text
    assert match.lower() in lines[0].lower(), lines[0]
    return lines[0]


def _can_exchange(folder: Path) -> bool:
    """Whether the file system swaps two folders atomically (Linux ``RENAME_EXCHANGE``)."""
    libc = ctypes.CDLL(None, use_errno=True)
    if not hasattr(libc, "renameat2"):
        return False
    a, b = folder / "xa", folder / "xb"
    a.mkdir()
    b.mkdir()
    ok = libc.renameat2(-100, bytes(a), -100, bytes(b), 2) == 0
    a.rmdir()
    b.rmdir()
    return ok


def _no_exchange(monkeypatch) -> None:
    """Force the two-rename replacement (systems without an atomic exchange)."""
    monkeypatch.setattr(build, "_exchange", lambda a, b: False, raising=False)


# --------------------------------------------------------------------------- what may be replaced
def _sweep_like(folder: Path) -> None:
    (folder / "0_job").mkdir(parents=True)
    (folder / "0_job" / "result.nc").write_bytes(b"job")
    (folder / "results.nc").write_bytes(b"results")
    (folder / "multirun.yaml").write_text("a: 1\n")


def _store_like(folder: Path) -> None:
    (folder / ".store").mkdir(parents=True)
    (folder / ".store" / "abc.nc").write_bytes(b"store")
    (folder / "runs").mkdir()


def _report_plus_notes(folder: Path) -> None:
    build_report([_write_inputs(folder.parent / "in2")["results"]], folder)
    (folder / "notes.txt").write_text("mine")


def _report_plus_folder(folder: Path) -> None:
    build_report([_write_inputs(folder.parent / "in2")["results"]], folder)
    (folder / "figures" / "drafts").mkdir()


def _legacy_plus_png(folder: Path) -> None:
    shutil.copytree(PAPER_REPORT, folder)
    (folder / "figures" / "my_own.png").write_bytes(b"png")


def _foreign_json(folder: Path) -> None:
    folder.mkdir(parents=True)
    (folder / "index.html").write_text("<html></html>")
    (folder / "report.json").write_text('{"name": "something else"}')


def _a_file(folder: Path) -> None:
    folder.parent.mkdir(parents=True, exist_ok=True)
    folder.write_text("a file")


def _a_link(folder: Path) -> None:
    build_report([_write_inputs(folder.parent / "in2")["results"]], folder.parent / "real")
    folder.symlink_to(folder.parent / "real")


@pytest.mark.parametrize(
    "make,why",
    [
        (_sweep_like, "not a folder a report was written to"),
        (_store_like, "not a folder a report was written to"),
        (_report_plus_notes, "notes.txt"),
        (_report_plus_folder, "figures/drafts/"),
        (_legacy_plus_png, "figures/my_own.png"),
        (_foreign_json, "not a folder a report was written to"),
        (_a_file, "is a file"),
        (_a_link, "symbolic link"),
    ],
)
def test_only_a_report_folder_is_replaced(tmp_path, nc, make, why):
    out = tmp_path / "place" / "rep"
    make(out)
    before = snapshot(out.parent)
    with pytest.raises(DataError, match="refusing to replace") as err:
        build_report([nc["results"]], out)
    assert str(out) in str(err.value) and why in str(err.value)
    assert snapshot(out.parent) == before and leftovers(out.parent) == []


def test_the_command_line_refuses_a_sweep_folder(tmp_path, nc):
    sweep = tmp_path / "sweep"
    _sweep_like(sweep)
    before = snapshot(tmp_path)
    p = run_cli("workbench.report", [nc["results"], "--out", sweep], tmp_path)
    assert_one_sentence(p, 2, match=f"refusing to replace '{sweep}'")
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("earlier", ["legacy", "marked", "figureless", "empty", "absent"])
def test_an_earlier_report_or_an_empty_folder_is_replaced(tmp_path, nc, earlier):
    out = tmp_path / "reports" / "rep"
    if earlier == "legacy":  # the committed reference report, written before the marker
        shutil.copytree(PAPER_REPORT, out)
    elif earlier in ("marked", "figureless"):
        build_report([nc["results"]], out, title="old report")
        for png in (out / "figures").glob("*.png") if earlier == "figureless" else []:
            png.unlink()  # listed but absent: still only what the report wrote
    elif earlier == "empty":
        out.mkdir(parents=True)
    assert build_report([nc["results"]], out, title="new report") == out / "index.html"
    assert _title(out) == "new report"
    meta = json.loads((out / "report.json").read_text())
    assert meta[MARKER] == 1
    files = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    assert meta["files"] == files
    assert leftovers(out.parent) == []


# --------------------------------------------------------------------------- kills
KILLS = {  # name: (fault, atomic exchange?, what is at the final name right after the kill)
    "while drawing": ("kill:workbench.report.figures.common.save:2", True, "old"),
    "before the exchange": ("kill:workbench.report.build._exchange:1", True, "old"),
    "after the exchange": ("kill:rmtree:1", True, "new"),
    "while deleting the old": ("kill:unlink:2", True, "new"),
    "before the first rename": ("kill:rename:1", False, "old"),
    "between the renames": ("kill:rename:2", False, None),
    "after the renames": ("kill:rmtree:1", False, "new"),
    "while deleting the aside": ("kill:unlink:2", False, "new"),
}


@pytest.mark.parametrize("step", list(KILLS))
def test_a_kill_at_any_step_leaves_a_whole_report_and_is_repaired(
    tmp_path, nc, old, monkeypatch, step
):
    fault, exchange, left = KILLS[step]
    if not exchange:
        _no_exchange(monkeypatch)
    elif not _can_exchange(tmp_path):
        pytest.skip("no atomic exchange on this file system")
    before = snapshot(old)
    argv = [nc["results"], "--out", old, "--title", "new report"]
    code, text = _forked(fault, argv, tmp_path / "log")
    assert code == -9, text
    hidden = sorted(p.name for p in old.parent.iterdir() if p.name.startswith("."))
    assert hidden and all(h.startswith(".rep.") for h in hidden)  # what the repair must handle
    if left is None:  # the instant between the renames: the whole old report is aside
        (aside,) = old.parent.glob(".rep.old.*")
        assert snapshot(aside) == before and not old.exists()
    else:
        assert _title(old) == f"{left} report"
        if left == "old":
            assert snapshot(old) == before
    build_report([nc["results"]], old, title="after")
    assert _title(old) == "after" and leftovers(old.parent) == []


def test_the_next_build_restores_the_report_a_kill_left_aside(tmp_path, nc, old, monkeypatch):
    _no_exchange(monkeypatch)
    before = snapshot(old)
    argv = [nc["results"], "--out", old, "--title", "new report"]
    assert _forked("kill:rename:2", argv, tmp_path / "log")[0] == -9
    assert not old.exists()
    with pytest.raises(DataError, match="does not exist"):  # even a build that fails repairs
        build_report([tmp_path / "missing.nc"], old)
    assert snapshot(old) == before and leftovers(old.parent) == []


def test_folders_of_running_builds_and_foreign_folders_are_left_alone(tmp_path, nc, monkeypatch):
    out = tmp_path / "reports" / "rep"
    pid = os.fork()
    if pid == 0:
        os._exit(0)
    os.waitpid(pid, 0)  # a process id that is gone
    host = build._host_tag()
    other = "000000" if host != "000000" else "111111"

    def leftover(name: str, files=("figures/x.png",), age_h: float = 0) -> Path:
        path = out.parent / name
        for f in files:
            (path / f).parent.mkdir(parents=True, exist_ok=True)
            (path / f).write_text("{}" if f == "report.json" else "x")
        path.mkdir(parents=True, exist_ok=True)
        t = time.time() - age_h * 3600
        os.utime(path, (t, t))
        return path

    gone = [
        leftover(f".rep.new.{host}-{pid}.abc_123"),
        leftover(f".rep.old.{host}-{pid}.abc_124", files=("index.html", "figures/y.png")),
        leftover(f".rep.new.{host}-{pid}.abc_125", files=()),
        leftover(".rep.abcd_123", age_h=7),  # a build before the manifest, hours ago
    ]
    whole = ("index.html", "report.json")
    kept = [
        leftover(f".rep.new.{host}-{os.getppid()}.abc_126"),  # a running build
        leftover(f".rep.new.{other}-{pid}.abc_127"),  # another host's, recent
        leftover(f".rep.new.{host}-{pid}.abc_128", files=("data.nc",)),  # not report files
        leftover(".rep.abcd_129"),  # recent, without an owner
        leftover(".rep.backup"),  # not a name of ours
        leftover(f".other.new.{host}-{pid}.abc_130"),  # another report's
        leftover(".rep.abcd_131", files=whole, age_h=7),  # a whole copy: maybe the only one
    ]
    build_report([nc["results"]], out)
    assert not any(p.exists() for p in gone) and all(p.exists() for p in kept)
    monkeypatch.setattr(build, "STALE_AFTER_S", 0.0)  # after hours, a live pid was reused
    build_report([nc["results"]], out)
    assert [p.exists() for p in kept] == [False, False, True, False, True, True, True]


# --------------------------------------------------------------------------- storage faults
# every write a build makes (renames need no new space on a full disk)
@pytest.mark.parametrize("writes", range(7))
def test_a_full_disk_at_any_write_gives_one_sentence_and_keeps_the_old(tmp_path, nc, old, writes):
    before = snapshot(old.parent)
    code, text = _forked(f"enospc:{writes}", [nc["results"], "--out", old], tmp_path / "log")
    _one_sentence(code, text, 2, match=f"cannot write the report '{old}': the disk is full")
    assert snapshot(old.parent) == before and leftovers(old.parent) == []


def test_a_full_disk_without_an_old_report(tmp_path, nc):
    out = tmp_path / "reports" / "rep"
    code, text = _forked("enospc:3", [nc["results"], "--out", out], tmp_path / "log")
    _one_sentence(code, text, 2, match="the disk is full")
    assert not out.exists() and leftovers(out.parent) == []


def test_a_read_only_folder_gives_one_sentence(tmp_path, nc, old):
    before = snapshot(old.parent)
    code, text = _forked(f"readonly:{old.parent}", [nc["results"], "--out", old], tmp_path / "log")
    _one_sentence(code, text, 2, match="read-only")
    assert snapshot(old.parent) == before and leftovers(old.parent) == []


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores file permissions")
@pytest.mark.parametrize("locked", ["parent", "report"])
def test_a_read_only_folder_by_permissions(tmp_path, nc, old, capsys, locked):
    folder = old.parent if locked == "parent" else old
    before = snapshot(old.parent)
    folder.chmod(0o555)
    try:
        assert main([str(nc["results"]), "--out", str(old)]) == 2
    finally:
        folder.chmod(0o755)
    err = capsys.readouterr().err
    assert "Traceback" not in err and "error: cannot" in err and "read-only" in err
    assert snapshot(old.parent) == before and leftovers(old.parent) == []


# --------------------------------------------------------------------------- Ctrl-C
def test_ctrl_c_on_the_command_line_exits_130_and_keeps_the_old(tmp_path, nc, old):
    before = snapshot(old.parent)
    fault = "interrupt:workbench.report.figures.make_figures:1"
    p = run_cli("workbench.report", [nc["results"], "--out", old], tmp_path, fault=fault)
    assert p.returncode == 130 and "Traceback" not in p.stderr, p.stderr[-3000:]
    assert f"interrupted; no report was written (the old one at '{old}' is unchanged)." in p.stderr
    assert snapshot(old.parent) == before and leftovers(old.parent) == []


@pytest.mark.parametrize(
    "fault,exchange,left",
    [
        ("interrupt:workbench.report.build._exchange:1", True, "old"),
        ("interrupt:rename:1", False, "old"),
        ("interrupt:rename:2", False, "old"),  # between the renames: the old one is put back
        ("interrupt:rmtree:1", True, "new"),
        ("interrupt:rmtree:1", False, "new"),
    ],
)
def test_ctrl_c_during_the_swap(tmp_path, nc, old, monkeypatch, fault, exchange, left):
    if not exchange:
        _no_exchange(monkeypatch)
    before = snapshot(old)
    argv = [nc["results"], "--out", old, "--title", "new report"]
    code, text = _forked(fault, argv, tmp_path / "log")
    line = _one_sentence(code, text, 130, match="interrupted")
    assert _title(old) == f"{left} report"
    if left == "old":
        assert snapshot(old) == before and leftovers(old.parent) == []
        assert "is unchanged" in line
    else:
        assert "put in place" in line
        build_report([nc["results"]], old)
        assert leftovers(old.parent) == []


# --------------------------------------------------------------------------- damaged inputs
def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _random(path: Path) -> None:
    path.write_bytes(np.random.default_rng(1).bytes(path.stat().st_size))


def _damage_a_chunk(path: Path) -> None:
    """Overwrite bytes inside the data of ``series``: the file still opens, the read fails."""
    data = bytearray(path.read_bytes())
    mid = len(data) // 2
    data[mid : mid + 64] = bytes(64)
    path.write_bytes(bytes(data))
    with xr.open_dataset(path) as ds:
        assert "series" in ds  # the header is intact: only reading the data can tell


@pytest.mark.parametrize("damage", [_truncate, _random, _damage_a_chunk])
@pytest.mark.parametrize("kind", ["results", "analysis", "trials"])
def test_a_damaged_input_gives_one_sentence_naming_it(tmp_path, nc, capsys, damage, kind):
    damage(nc[kind])
    args = [nc["results"]] if kind == "results" else [nc["results"], nc[kind]]
    out = tmp_path / "rep"
    assert main([*map(str, args), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    (line,) = [ln for ln in err.splitlines() if ln.startswith("error: ")]
    assert f"{nc[kind].name}'" in line and ("damaged" in line or "not a readable" in line)
    assert not out.exists() and leftovers(tmp_path) == []
