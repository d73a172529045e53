"""The documentation runs as written.

* The README's Python block is executed, and ``examples/own_arrays.py`` is run end to end.
* Every ``python -m workbench...`` command in a bash block of README.md, reports/README.md and
  docs/*.md is checked the way its entry point reads it: the Hydra commands (``workbench``,
  ``workbench.tune``) are composed with their overrides (an unknown key, group option or a bad
  override fails), the argparse commands are parsed (an unknown option or subcommand fails).
  Running them all would take hours (sweeps, studies); the Quickstart's two commands run for
  real in CI (.ci/run).
* Every ``python tools/...``, ``benchmarks/...`` or ``examples/...`` script named exists.
"""

from __future__ import annotations

import argparse
import importlib
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", ROOT / "reports" / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
HYDRA = {"workbench": "config", "workbench.tune": "tune"}
ARGPARSE = ("workbench.report", "workbench.runs", "workbench.data", "workbench.live")


def _blocks(path: Path, lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", path.read_text(), flags=re.S)


def _commands() -> list[tuple[str, str]]:
    out = []
    for path in DOCS:
        for block in _blocks(path, "bash"):
            for line in block.replace("\\\n", " ").splitlines():
                line = line.split(" #", 1)[0].strip()
                if line.startswith("python") and not line.startswith("python -m pytest"):
                    line = re.sub(r"\[(--[^\]]+)\]", r"\1", line)  # [--option value]: optional
                    out.append((f"{path.relative_to(ROOT)}: {line}", line))
    return out


COMMANDS = _commands()


def test_the_docs_have_commands_to_check():
    assert len(COMMANDS) > 40


def _first_of_sweeps(overrides: list[str]) -> list[str]:
    """A multirun's overrides with every sweep (``a=1,2``, ``range(2)``) at its first value."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    out = []
    for o in OverridesParser.create().parse_overrides(overrides):
        if o.is_sweep_override():
            first = next(iter(o.sweep_string_iterator()))
            out.append(f"{o.get_key_element()}={first}")
        else:
            out.append(o.input_line)
    return out


class _Parsed(Exception):
    """Raised once the arguments parsed: the command is well formed."""


def _parse_only(monkeypatch, module: str, argv: list[str]) -> None:
    real = argparse.ArgumentParser.parse_args

    def parse(self, args=None, namespace=None):
        real(self, args, namespace)
        raise _Parsed

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", parse)
    main = importlib.import_module(f"{module}.__main__" if module != "workbench.runs" else module)
    with pytest.raises(_Parsed):
        main.main(argv)


def _split(line: str) -> tuple[str, list[str]]:
    words = shlex.split(line)
    return (words[1], []) if words[1] != "-m" else (words[2], words[3:])


def test_every_documented_hydra_command_composes():
    """One Hydra context for all (its start-up is the slow part), each command composed."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    import workbench.config  # noqa: F401 - registers the resolvers

    GlobalHydra.instance().clear()
    bad = []
    with initialize_config_dir(str(ROOT / "conf"), version_base=None):
        for where, line in COMMANDS:
            module, args = _split(line)
            if module not in HYDRA:
                continue
            keep = [a for a in args if a not in ("-m", "--multirun") and not a.startswith("--")]
            try:
                compose(HYDRA[module], overrides=_first_of_sweeps(keep), return_hydra_config=True)
            except Exception as exc:  # noqa: BLE001 - every failure is reported with its place
                bad.append(f"{where}: {exc}")
    assert not bad, "\n".join(bad)


OTHERS = [c for c in COMMANDS if _split(c[1])[0] not in HYDRA]


@pytest.mark.parametrize(("where", "line"), OTHERS, ids=[w for w, _ in OTHERS])
def test_every_other_documented_command_is_well_formed(where, line, monkeypatch):
    module, args = _split(line)
    if module.endswith(".py"):  # python tools/x.py, benchmarks/, examples/
        assert (ROOT / module).is_file(), f"{where}: no such script"
    elif module in ARGPARSE:
        _parse_only(monkeypatch, module, args)
    else:
        pytest.fail(f"{where}: unknown entry point {module}")


def test_the_readme_python_block_runs(tmp_path, monkeypatch):
    (block,) = _blocks(ROOT / "README.md", "python")
    monkeypatch.chdir(tmp_path)
    exec(compile(block, "README.md", "exec"), {})


def test_the_example_runs_end_to_end(tmp_path):
    out = tmp_path / "own.png"
    p = subprocess.run(
        [
            sys.executable,
            str(ROOT / "examples" / "own_arrays.py"),
            "--seconds",
            "8",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    assert "PtfmHeave" in p.stdout and out.stat().st_size > 10_000


_WORK_ITEM = re.compile(r"\b(?:the|this|that|its) (?:\w+ )?(?:issue|ticket)\b|\bissue #?\d+", re.I)


def test_no_doc_or_code_refers_to_internal_work_items():
    """Docs and code describe the workbench, not the work items it was built in."""
    files = [
        *DOCS,
        *sorted((ROOT / "workbench").rglob("*.py")),
        *sorted(ROOT.glob("conf/**/*.yaml")),
    ]
    found = [
        f"{p.relative_to(ROOT)}:{i}: {line.strip()}"
        for p in files
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if _WORK_ITEM.search(line)
    ]
    assert not found, found
