"""The documentation: every public name has a docstring, and the site builds with warnings as errors.

The public names are found from the package itself by ``docs/api/public_api.py`` (the same code
that writes the API pages), so a new public function without a docstring fails here, and one
whose docstring does not parse as reST fails the Sphinx build.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _public_api():
    spec = importlib.util.spec_from_file_location("public_api", ROOT / "docs" / "api" / "public_api.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_every_public_name_has_a_docstring():
    api = _public_api()
    table = api.api()
    assert len(table) >= 30 and sum(len(v) for v in table.values()) >= 300  # the finder found the package
    import wavefamily

    assert set(table["wavefamily"]) == set(wavefamily.__all__)
    assert api.undocumented() == []


def test_an_undocumented_public_name_is_caught(monkeypatch):
    # the check can fail: a public function whose docstring is removed is reported
    import wavefamily.pendulum as pendulum

    monkeypatch.setattr(pendulum.alpha, "__doc__", None)
    assert "wavefamily.pendulum.alpha" in _public_api().undocumented()


@pytest.mark.slow
def test_sphinx_build_with_warnings_as_errors(tmp_path):
    pytest.importorskip("sphinx")
    pytest.importorskip("myst_parser")
    out = tmp_path / "html"
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q", "-b", "html",
                           str(ROOT / "docs"), str(out)], capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stdout[-5000:] + proc.stderr[-5000:]
    # every public name is in the site's inventory at its home (documented once, linkable)
    from sphinx.util.inventory import InventoryFile

    with open(out / "objects.inv", "rb") as fh:
        inv = InventoryFile.load(fh, "", lambda *a: "/".join(a[1:]) if len(a) > 1 else a[0])
    names = set()
    for kind, entries in inv.items() if hasattr(inv, "items") else inv.data.items():
        if kind.startswith("py:"):
            names.update(entries)
    api = _public_api()
    missing = [f"{home}.{n}" for m, table in api.api().items() for n, home in table.items()
               if home == m and f"{home}.{n}" not in names]
    assert missing == []
    for page in ("index.html", "examples.html", "which_method.html", "cli.html", "api/index.html",
                 "api/equations.html", "analytic.html"):
        assert (out / page).exists(), page
    # the gallery shows every example's output and pictures, made during this build
    gallery = (out / "examples.html").read_text()
    assert gallery.count("Output (run during this build") == len(list((ROOT / "examples").glob("*.py")))
