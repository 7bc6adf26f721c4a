"""The package in its ecosystem: license, typing marker, one version, docs shipped, a logger, load_config by name."""

from __future__ import annotations

import logging
import tomllib
from pathlib import Path

import feedmix
from feedmix.config import bundled_dir, load_config

ROOT = Path(__file__).resolve().parents[1]


def test_license_typing_marker_and_one_version_source():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert project["project"]["license"] == "MIT" and "MIT License" in (ROOT / "LICENSE").read_text()
    assert "version" not in project["project"] and "version" in project["project"]["dynamic"]
    assert project["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "feedmix.__version__"}
    data = project["tool"]["setuptools"]["package-data"]["feedmix"]
    assert "py.typed" in data and (ROOT / "src" / "feedmix" / "py.typed").is_file()
    assert any(c.startswith("Programming Language :: Python :: 3") for c in project["project"]["classifiers"])


def test_the_docs_ship_with_the_package():
    shipped = sorted(p.name for p in (bundled_dir() / "docs").glob("*.md"))
    assert shipped == sorted(p.name for p in (ROOT / "docs").glob("*.md")) and "contact.md" in shipped


def test_the_feedmix_logger_is_silent_until_configured():
    log = logging.getLogger("feedmix")
    assert any(isinstance(h, logging.NullHandler) for h in log.handlers)
    assert feedmix.__version__


def test_load_config_finds_a_definition_by_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert load_config("default").path == bundled_dir() / "pipelines" / "default.toml"
    (tmp_path / "pipelines").mkdir()
    (tmp_path / "pipelines" / "default.toml").write_text("[mixer]\nm = 3100\n")
    cfg = load_config("default", require_cycle=False)
    assert cfg.path == Path("pipelines") / "default.toml" and cfg.params.m == 3100  # the checkout's own copy first
