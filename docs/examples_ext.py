"""Sphinx directive ``example``: run one script of ``examples/`` during the build and show it.

In a MyST page::

    ```{example} alpha_curve.py
    ```

The script runs in a fresh Python process (``python3 examples/NAME``) with the checkout first on
``sys.path``, in its own folder ``docs/_generated/examples/NAME/``, under a time limit
(``WAVEFAMILY_EXAMPLE_TIMEOUT`` seconds, default 900: a loaded machine is slow).  The page shows the source, what it
printed, and every PNG or GIF it wrote.  A script that fails or times out is a build error,
so the gallery never shows code that does not run.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import Directive
from sphinx.errors import ExtensionError

ROOT = Path(__file__).resolve().parent.parent


def run_example(name: str, workdir: Path, timeout: float) -> tuple[str, float]:
    """Run ``examples/name`` in ``workdir``; return (stdout + stderr, seconds).  Raises on failure."""
    script = ROOT / "examples" / name
    workdir.mkdir(parents=True, exist_ok=True)
    for old in workdir.iterdir():
        if old.is_file():
            old.unlink()
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
               MPLBACKEND="Agg")
    t0 = time.perf_counter()
    try:
        proc = subprocess.run([sys.executable, str(script)], cwd=workdir, env=env, capture_output=True,
                              text=True, timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        raise ExtensionError(f"example {name} did not finish in {timeout:g} s") from exc
    seconds = time.perf_counter() - t0
    if proc.returncode != 0:
        raise ExtensionError(f"example {name} exited {proc.returncode}:\n{proc.stdout}\n{proc.stderr}")
    return proc.stdout + (proc.stderr if proc.stderr else ""), seconds


class ExampleDirective(Directive):
    required_arguments = 1
    has_content = False

    def run(self):
        env = self.state.document.settings.env
        name = self.arguments[0]
        src = ROOT / "examples" / name
        if not src.exists():
            raise self.error(f"no such example: examples/{name}")
        env.note_dependency(str(src))
        workdir = Path(env.srcdir) / "_generated" / "examples" / src.stem
        timeout = float(os.environ.get("WAVEFAMILY_EXAMPLE_TIMEOUT", "900"))
        output, seconds = run_example(name, workdir, timeout)
        code = nodes.literal_block(src.read_text(), src.read_text(), language="python")
        code["source"] = str(src)
        out = [code, nodes.paragraph(text=f"Output (run during this build, {seconds:.1f} s):"),
               nodes.literal_block(output, output, language="text")]
        for pic in sorted(workdir.iterdir()):
            if pic.suffix.lower() in (".png", ".gif"):
                rel = "/" + pic.relative_to(env.srcdir).as_posix()
                out.append(nodes.image(uri=rel.lstrip("/"), alt=pic.name, candidates={"*": rel.lstrip("/")}))
        return out


def setup(app):
    app.add_directive("example", ExampleDirective)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
