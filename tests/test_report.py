"""The automatic report: builds from a tiny stored sweep; figures, tables, bad input."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from inprocess import run_main_once

from workbench.report import tables as T
from workbench.report.document import Document, Table
from workbench.report.inputs import load_inputs

PNG = b"\x89PNG\r\n\x1a\n"


def run(args, exp, module="workbench", timeout=900):
    env = dict(os.environ, WORKBENCH_EXPERIMENTS_DIR=str(exp))
    return subprocess.run(
        [sys.executable, "-m", module, *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=exp.parent,
        timeout=timeout,
    )


def report(args, exp, capfd, monkeypatch):
    """``python -m workbench.report ARGS`` in this process (the ``built`` fixture runs it as a
    command): its exit code and output, as ``run`` gives them."""
    from workbench.report.__main__ import main

    monkeypatch.setenv("WORKBENCH_EXPERIMENTS_DIR", str(exp))
    monkeypatch.chdir(exp.parent)
    capfd.readouterr()
    code = main([str(a) for a in args])
    out, err = capfd.readouterr()
    return subprocess.CompletedProcess(["workbench.report", *map(str, args)], code, out, err)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A rank sweep (3, 6) over S1 and S6 (Table 4's) on 10 s segments, plus the analyses.

    The sweep runs as ``main()`` in this process (tests/inprocess.py); the report is built by
    the command (``built``).
    """
    from workbench.__main__ import main

    exp = tmp_path_factory.mktemp("report") / "exp"
    exp.mkdir()
    args = ["-m", "job=analysis,estimate", "model.rank=3,6", "case=list", "case.samples=[S1,S6]"]
    args += ["case.segment_s=10", "analysis.rank_window=DLC2@1600-1610", "analysis.rank_seeds=2"]
    env = {"WORKBENCH_EXPERIMENTS_DIR": str(exp)}
    p = run_main_once(main, "workbench", args, exp.parent, **env)
    assert p.returncode == 0, p.stderr
    (sweep,) = (exp / "sweeps" / "adhoc").iterdir()
    analyses = sorted(sweep.glob("analysis_*.nc"))
    assert len(analyses) == 2  # one per rank; the report takes one
    return exp, sweep, sweep / "results.nc", analyses[0]


@pytest.fixture(scope="module")
def built(tiny):
    exp, sweep, results, analysis = tiny
    out = exp.parent / "reports" / "tiny"
    p = run([str(results), str(analysis), "--out", str(out)], exp, module="workbench.report")
    assert p.returncode == 0, p.stderr
    return out, p


def test_report_builds_from_the_stored_sweep(built):
    out, p = built
    assert (out / "index.md").stat().st_size > 1000
    html = (out / "index.html").read_text()
    assert "data:image/png;base64," in html and 'src="figures' not in html  # self-contained
    ids = re.findall(r' id="([^"]+)"', html)
    assert len(ids) == len(set(ids)) > 10  # anchors are unique (the contents links work)
    meta = json.loads((out / "report.json").read_text())
    assert {
        "table1",
        "table3",
        "table4",
        "claims",
        "ablation",
        "uncertainty",
        "filter_diagnosis",
    } <= set(meta["tables"])
    assert meta["inputs"]["results"].endswith("results.nc")
    md = (out / "index.md").read_text()
    for f in meta["figures"]:
        assert f"figures/{f}.png" in md
    # the analyses' figures are all there; so is the rank sensitivity
    for f in (
        "fig05_wind",
        "fig07_dmd_dlc1",
        "fig09_singular_values",
        "fig10_AB",
        "sens_rank",
        "consistency",
    ):
        assert f in meta["figures"], f
    assert any(s["item"] == "Optuna study" for s in meta["skipped"])  # no study given


def test_every_figure_is_a_non_empty_png(built):
    out, _ = built
    pngs = sorted((out / "figures").glob("*.png"))
    assert len(pngs) >= 15
    for f in pngs:
        data = f.read_bytes()
        assert data[:8] == PNG and len(data) > 5000, f.name


def test_tables_have_the_expected_rows_and_columns(tiny):
    _, _, results, analysis = tiny
    inp = load_inputs([results, analysis])
    t3 = T.table3(inp)
    assert [r[0] for r in t3.rows] == ["S1", "S6", "mean"] and len(t3.columns) == 13
    assert t3.columns[11] == "kinematic KF ours" and 0 < t3.rows[-1][12] < 1
    assert all(len(r) == len(t3.columns) for r in t3.rows)
    t4 = T.table4(inp)
    assert len(t4.rows) == 9 and t4.rows[-1][0] == "Overall" and len(t4.columns) == 7
    assert t4.rows[0][1] == 0.4462  # the paper's number beside ours
    t2 = T.table2(inp)
    assert [len(t.rows) for t in t2] == [8, 8] and all(len(t.columns) == 8 for t in t2)
    cl = T.claims(inp)
    assert [r[0] for r in cl.rows] == [f"C{i}" for i in range(1, 12)]
    assert all(r[4] in ("yes", "partly", "no", "n.a.") for r in cl.rows)
    c2 = next(r for r in cl.rows if r[0] == "C2")
    assert c2[4] == "yes"  # DMD and FFT agree on the regular wave (built-in simulator)
    t1 = T.table1(inp)
    assert [r[0] for r in t1.rows] == ["S1", "S6"] and len(t1.columns) == 13
    sens = T.sensitivity_table(inp, "rank")
    assert [r[0] for r in sens.rows] == ["rank 3", "rank 6"]
    # our numbers are the stored ones
    ds = xr.load_dataset(results)
    ours = float(
        ds["rmse_overall"]
        .sel(model_rank=6, sample="S6", estimator="astkf")  # the base point: the paper's rank
        .sel(group="displacements")
        .squeeze()
    )
    assert t3.rows[1][7] == pytest.approx(ours)
    assert "model_rank 6" in t3.caption
    c9 = next(r for r in cl.rows if r[0] == "C9")  # over samples and over the window's seeds
    assert "over the 2 samples" in c9[3] and "over the 2 noise seeds" in c9[3], c9[3]
    assert "DLC2 1600-1610 s" in c9[3] and c9[5].endswith("analysis: rw_rmse")
    c10 = next(r for r in cl.rows if r[0] == "C10")
    assert c10[4] == "n.a." and "2 of the 32 samples" in c10[3]  # not judged on two samples


def test_missing_variable_gives_one_sentence_and_exit_2(tiny, tmp_path, capfd, monkeypatch):
    exp, _, results, _ = tiny
    bad = tmp_path / "results.nc"
    xr.load_dataset(results).drop_vars("rmse").to_netcdf(bad)
    # the results alone: with the analysis beside them the 20 figures are drawn before Table 4
    p = report([bad, "--out", tmp_path / "r"], exp, capfd, monkeypatch)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    err = [ln for ln in p.stderr.splitlines() if ln.startswith("error:")]
    assert len(err) == 1 and "'rmse'" in err[0] and "Table 4" in err[0]
    assert not (tmp_path / "r").exists()  # nothing half-written


def _junk(path):
    path.write_bytes(b"not netcdf")
    return path


@pytest.mark.parametrize(
    "make,msg",
    [
        (lambda d: d / "nothing-here", "python -m workbench +sweep=paper"),
        (lambda d: _junk(d / "junk.nc"), "not a readable"),
        (lambda d: d, "holds no results.nc"),
    ],
)
def test_bad_inputs_exit_2_naming_what_to_run(tiny, tmp_path, make, msg, capfd, monkeypatch):
    exp = tiny[0]
    p = report([make(tmp_path), "--out", tmp_path / "r"], exp, capfd, monkeypatch)
    assert p.returncode == 2 and msg in p.stderr and "Traceback" not in p.stderr


def test_a_sweep_name_folder_means_its_newest_launch(tiny):
    _, sweep, results, _ = tiny
    inp = load_inputs([sweep.parent])
    assert inp.paths["results"] == results and inp.analysis is None  # two analyses: none picked


def _not_in_report(out) -> dict:
    meta = json.loads((out / "report.json").read_text())
    return {s["item"]: s["reason"] for s in meta["skipped"]}


@pytest.mark.parametrize("which", ["rank sweep", "one job", "analysis"])
def test_the_report_builds_what_its_inputs_allow_and_lists_the_rest(
    tiny, tmp_path, which, capfd, monkeypatch
):
    exp, sweep, results, analysis = tiny
    given = {
        "rank sweep": results,
        "one job": next(p for p in sorted(sweep.glob("*/result.nc")) if "job=estimate" in str(p)),
        "analysis": analysis,
    }[which]
    out = tmp_path / "r"
    p = report([given, "--out", out], exp, capfd, monkeypatch)
    assert p.returncode == 0, p.stderr
    skipped = _not_in_report(out)
    md = (out / "index.md").read_text()
    assert "## Not in this report" in md
    if which == "analysis":
        assert "estimation results" in skipped["Table 3"] and "Table 2" not in skipped
    else:  # no analysis: Table 2 and the analysis figures are listed, the rest is there
        assert "paper analyses" in skipped["Table 2"] and "fig07_dmd_dlc1" in skipped
        assert "Table 3" not in skipped and "Table 1 -" in md


def test_document_renders_markdown_and_html(tmp_path):
    fig = tmp_path / "f.png"
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.plot([0, 1])
    plt.savefig(fig)
    plt.close()
    from workbench.report.document import Figure

    doc = Document("t")
    doc.h(2, "a | b")
    doc.add(Table("x", "cap", ["c1", "c2"], [["a|b", 1.23456], [None, float("nan")]], digits=2))
    doc.add(Figure("f", "caption `code`", fig))
    md = doc.markdown(tmp_path)
    assert "| a\\|b | 1.23 |" in md and "|  |  |" in md and "![f](f.png)" in md
    html = doc.html()
    assert "<code>code</code>" in html and html.count("<tr>") == 3
    assert np.char.startswith(html, "<!DOCTYPE html>")


def test_analysis_settings_read_json_and_the_older_literal_alike():
    from workbench.errors import DataError
    from workbench.report.select import analysis_settings

    d = {"rank": 4, "rom_window": [1690.0, 1700.0], "forecast_rank": None}
    as_json = xr.Dataset(attrs={"settings": json.dumps(d)})
    as_literal = xr.Dataset(attrs={"settings": repr({**d, "rom_window": (1690.0, 1700.0)})})
    read = analysis_settings(as_json)
    assert read == analysis_settings(as_literal) and {k: read[k] for k in d} == d
    # what a file does not record is AnalysisConfig's default (Fig. 12's forecast start)
    assert read["forecast_start"] == 1685.0 and read["svd_window"] == [1685.0, 1700.0]
    with pytest.raises(DataError, match="unreadable"):
        analysis_settings(xr.Dataset(attrs={"settings": "rank=6"}))


def test_list_attributes_read_json_and_the_older_literal_and_refuse_other_kinds():
    from workbench.errors import DataError
    from workbench.report.select import stored_attr

    new = xr.Dataset(attrs={"rom_dropped_inputs": json.dumps(["wind"])})
    old = xr.Dataset(attrs={"rom_dropped_inputs": repr(["wind"])})
    assert stored_attr(new, "rom_dropped_inputs", list, []) == ["wind"]
    assert stored_attr(old, "rom_dropped_inputs", list, []) == ["wind"]
    assert stored_attr(xr.Dataset(), "rom_dropped_inputs", list, []) == []
    with pytest.raises(DataError, match="not a list"):
        stored_attr(
            xr.Dataset(attrs={"rom_dropped_inputs": '{"a": 1}'}), "rom_dropped_inputs", list, []
        )
