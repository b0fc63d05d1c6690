"""f2c_core.config_files: configs come from the checkout, else from an installed share/f2c_ros/config."""
from __future__ import annotations

import sys
from pathlib import Path

from f2c_core import config_files
from f2c_core.config_files import config_path, config_search_path

ROOT = Path(__file__).resolve().parent.parent


def test_the_checkout_comes_first() -> None:
    assert config_path("bipedal.yaml") == ROOT / "config" / "bipedal.yaml"
    assert config_search_path()[0] == ROOT / "config"


def test_an_installed_share_directory_is_found(tmp_path, monkeypatch) -> None:
    """A file only an install has (here: a prefix on AMENT_PREFIX_PATH, then sys.prefix) is found there."""
    ament, pip = tmp_path / "ament", tmp_path / "pip"
    for prefix, name in ((ament, "only_ament.yaml"), (pip, "only_pip.yaml")):
        d = prefix / "share" / config_files.PACKAGE / "config"
        d.mkdir(parents=True)
        (d / name).write_text("a: 1\n")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(ament))
    monkeypatch.setattr(sys, "prefix", str(pip))
    assert config_path("only_ament.yaml") == ament / "share" / "f2c_ros" / "config" / "only_ament.yaml"
    assert config_path("only_pip.yaml") == pip / "share" / "f2c_ros" / "config" / "only_pip.yaml"
    assert config_path("bipedal.yaml") == ROOT / "config" / "bipedal.yaml"     # the checkout still wins
    assert config_path("nowhere.yaml") == ROOT / "config" / "nowhere.yaml"     # the reader's error names it
