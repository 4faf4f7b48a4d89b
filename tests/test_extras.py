"""A command that needs an optional extra the environment lacks says which one, in one sentence
with exit status 2 (stages.extras)."""

import sys

import pytest
from click.testing import CliRunner

from sphincs_cli import analyze
from stages.errors import UserInputError
from stages.extras import need


def test_a_missing_module_names_its_extra():
    with pytest.raises(UserInputError, match=r"optional extra 'viz' installs: pip install -e '\.\[viz\]'"):
        need("sphincs_no_such_module", "viz", "rendering")


def test_render_without_sarracen(monkeypatch, tmp_path):
    for name in [m for m in sys.modules if m == "sarracen" or m.startswith("sarracen.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "sarracen", None)  # import sarracen now raises ImportError
    (tmp_path / "snap_000000.h5").write_bytes(b"")
    r = CliRunner().invoke(analyze.main, ["render", str(tmp_path), "--out", str(tmp_path / "a.png")])
    assert r.exit_code == 2 and "extra 'viz'" in r.output and "Traceback" not in r.output
