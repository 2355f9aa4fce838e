"""The demo says that its default seed (1) is not the dataset command's (0)."""

from __future__ import annotations

import pytest

from ringseg.cli import main


def test_demo_help_names_both_default_seeds(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")
    with pytest.raises(SystemExit):
        main(["demo", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "default 1; `ringseg dataset` defaults to 0" in out and "test-c --seed 1" in out
