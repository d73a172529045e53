"""The git commit a job records: environment, checkout, installed metadata, CI, "unknown"."""

from __future__ import annotations

import json
import subprocess

import pytest

from workbench.results import git_commit, git_state
from workbench.results.provenance import (
    CI_COMMIT_VARIABLES,
    COMMIT_VARIABLE,
    DISTRIBUTION,
    checkout_commit,
    installed_commit,
    source_folder,
)

SHA = "0123456789abcdef0123456789abcdef01234567"


@pytest.fixture
def clean_env(monkeypatch):
    """No commit variable set (the tests may run in CI, where GITHUB_SHA is)."""
    for var in (COMMIT_VARIABLE, *CI_COMMIT_VARIABLES):
        monkeypatch.delenv(var, raising=False)
    return monkeypatch


def _fake_distribution(monkeypatch, tmp_path, direct_url: dict | str | None):
    """An installed ``workbench`` distribution found before the real one (a dist-info folder)."""
    site = tmp_path / "site"
    info = site / f"{DISTRIBUTION}-99.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {DISTRIBUTION}\nVersion: 99.0\n")
    if direct_url is not None:
        text = direct_url if isinstance(direct_url, str) else json.dumps(direct_url)
        (info / "direct_url.json").write_text(text)
    monkeypatch.syspath_prepend(str(site))


def _git(cwd, *args):
    return subprocess.run(
        ["git", "-c", "user.name=t", "-c", "user.email=t@example.org", *args],
        cwd=cwd,
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()


def _checkout(folder):
    """A git repository at ``folder`` holding a ``workbench`` package, one commit."""
    (folder / "workbench").mkdir(parents=True)
    (folder / "workbench" / "__init__.py").write_text("")
    _git(folder, "init", "-q")
    _git(folder, "add", ".")
    _git(folder, "commit", "-q", "-m", "x")
    return _git(folder, "rev-parse", "HEAD")


VCS = {"url": "https://example.org/wb.git", "vcs_info": {"vcs": "git", "commit_id": SHA}}
EDITABLE = {"url": "file:///src/wb", "dir_info": {"editable": True}}


def test_a_vcs_install_records_the_commit_of_its_metadata(clean_env, tmp_path):
    _fake_distribution(clean_env, tmp_path, VCS)
    assert installed_commit() == SHA
    assert git_commit(tmp_path) == SHA  # tmp_path: an installed copy, no checkout


def test_the_environment_variable_wins_over_every_other_source(clean_env, tmp_path):
    _fake_distribution(clean_env, tmp_path, VCS)
    clean_env.setenv("GITHUB_SHA", "f" * 40)
    clean_env.setenv(COMMIT_VARIABLE, " abc123 ")
    assert git_commit(tmp_path) == "abc123"
    assert git_commit(source_folder()) == "abc123"  # also over the checkout the tests run from


def test_a_wheel_or_local_install_takes_the_ci_commit_else_unknown(clean_env, tmp_path):
    _fake_distribution(clean_env, tmp_path, EDITABLE)  # pip install . / -e: no vcs_info
    assert installed_commit() == ""
    assert git_commit(tmp_path) == "unknown"
    clean_env.setenv("CI_COMMIT_SHA", SHA)
    assert git_commit(tmp_path) == SHA


@pytest.mark.parametrize(
    "direct_url",
    [None, "{not json", {"url": "x", "vcs_info": {"vcs": "hg", "commit_id": "1" * 40}}],
    ids=["no direct_url.json", "damaged", "not git"],
)
def test_metadata_without_a_git_commit_gives_none(clean_env, tmp_path, direct_url):
    _fake_distribution(clean_env, tmp_path, direct_url)
    assert installed_commit() == ""
    assert git_commit(tmp_path) == "unknown"


def test_a_checkout_records_its_head_before_metadata_and_ci(clean_env, tmp_path):
    repo = tmp_path / "repo"
    head = _checkout(repo)
    _fake_distribution(clean_env, tmp_path, VCS)
    clean_env.setenv("GITHUB_SHA", "f" * 40)
    assert checkout_commit(repo) == head
    assert git_commit(repo) == head


def test_a_folder_inside_another_repository_is_not_a_checkout(clean_env, tmp_path):
    repo = tmp_path / "project"
    _checkout(repo)
    site = repo / "venv" / "site-packages"  # a virtual environment kept in a project's clone
    (site / "workbench").mkdir(parents=True)
    _fake_distribution(clean_env, tmp_path, None)
    assert checkout_commit(site) == ""
    assert git_commit(site) == "unknown"  # not the project's commit


@pytest.fixture
def fresh_state():
    git_state.cache_clear()
    yield git_state
    git_state.cache_clear()


def test_the_dirty_flag_is_of_the_checkout_only_when_its_head_is_recorded(clean_env, fresh_state):
    head = checkout_commit(source_folder())
    state = fresh_state()
    if head:  # the tests run from a checkout
        assert state["git_commit"] == head and isinstance(state["git_dirty"], bool)
    fresh_state.cache_clear()
    clean_env.setenv(COMMIT_VARIABLE, "not-the-head")
    assert fresh_state() == {"git_commit": "not-the-head", "git_dirty": None, "git_diff_hash": ""}
