"""Scenes: TOML round trip, strict validation with clear messages, paper scenes, the CLI."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

import wavefamily as wf
from wavefamily._validate import ValidationError
from wavefamily.scene import Effects, Filament, Observe, Run, Scene, SceneError, Steady, WallSpec

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("scene", [
    Scene(),
    wf.paper_scene(links=128, h=0.4, wall=True),
    Scene(name='odd "name"', filament=Filament(links=7, b=0.5), effects=Effects(dimension=2, h=-0.25),
          run=Run(integrator="rk4", dt=0.001, t_max=10.0, sample_dt=0.01, window=1.0, steady=None),
          observe=Observe(quantities=("period", "snapshots"), snapshot_dt=0.5)),
])
def test_toml_round_trip(scene, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(scene.to_toml())
    assert Scene.from_toml(path) == scene


def test_paper_scene_has_the_papers_settings_and_builds_no_flow_at_h0():
    s = wf.paper_scene()
    assert (s.filament.links, s.filament.b, s.filament.C, s.filament.f_k, s.filament.nu) == (64, 1.0, 20.0, 2.0, 1.0)
    assert s.effects.h is None and s.effects.wall is None and s.effects.dimension == 3
    assert wf.paper_scene(wall=True).effects.wall == WallSpec(1.0, 1.0)


@pytest.mark.parametrize("text, match", [
    ("[filament]\nlinkz = 64\n", r"unknown key\(s\) \['linkz'\] in \[filament\]"),
    ("colour = 1\n", r"unknown key\(s\) \['colour'\] in \[scene\]"),
    ("[effects]\nflow = { h = 0.2, v = 1 }\n", r"\['v'\] in \[effects.flow\]"),
    ("[filament]\nlinks = 1\n", r"filament.links must be an integer in \[2, .*got 1"),
    ("[filament]\nC = 0.0\n", r"filament.C must be a finite real number > 0, got 0.0"),
    ("[filament]\nC = -20.0\n", r"filament.C must be a finite real number > 0"),
    ("[filament]\nC = inf\n", r"filament.C must be a finite real number > 0, got inf"),
    ("[filament]\nb = nan\n", r"filament.b must be a finite real number > 0, got nan"),
    ("[filament]\nnu = \"1\"\n", r"filament.nu must be a finite real number > 0, got '1'"),
    ("[filament]\nend_drag = \"double\"\n", r"filament.end_drag must be one of 'half', 'full'"),
    ("[effects]\nflow = { h = 1.2 }\n", r"effects.flow.h must be a finite real number in \(-1, 1\), got 1.2"),
    ("[effects]\nflow = { h = -1.0 }\n", r"effects.flow.h must be .* in \(-1, 1\), got -1.0"),
    ("[effects]\nflow = 0.3\n", r"effects.flow must be a table, got 0.3"),
    ("[effects]\nflow = {}\n", r"effects.flow needs h"),
    ("[effects]\ndimension = 4\n", r"effects.dimension must be an integer in \[2, 3\], got 4"),
    ("[effects]\ndimension = 3.0\n", r"effects.dimension must be an integer in \[2, 3\], got 3.0"),
    ("[effects]\ndimension = true\n", r"effects.dimension must be an integer in \[2, 3\], got True"),
    ("[filament]\nlinks = 64.0\n", r"filament.links must be an integer in \[2, .*got 64.0"),
    ("[filament]\nlinks = 100000000\n", r"filament.links must be an integer in \[2, .*got 100000000"),
    ("[initial]\nseed = -1\n", r"initial.seed must be an integer in \[0, .*got -1"),
    ("[initial]\nseed = 1.5\n", r"initial.seed must be an integer"),
    ("[initial]\namplitude = 0.5\n", r"initial.amplitude must be a finite real number in \[0, 0.5\)"),
    ("filament = 3\n", r"\[filament\] must be a table, got filament = 3"),
    ("[run]\nsteady = true\n", r"run.steady must be a table .* or false, got True"),
    ("[run]\nsteady = { rtol = \"tight\" }\n", r"run.steady.rtol must be a finite real number in \(0, 1\)"),
    ("[run]\ndt = 1e-9\nsample_dt = 1e-7\nwindow = 1e-5\n", r"run.dt = 1e-09 asks for .* steps, more than"),
    ("[run]\ndt = 0\n", r"run.dt must be a finite real number > 0, got 0"),
    ("[observe]\nquantities = \"Rc_mid\"\n", r"observe.quantities must be a list of names"),
    ("[observe]\nquantities = [1]\n", r"observe.quantities must be a list of names"),
    ("[run]\nintegrator = \"euler\"\n", "run.integrator must be one of"),
    ("[run]\ndt = 0.03\nsample_dt = 0.1\n", "integer multiple"),
    ("[observe]\nquantities = [\"Rc\"]\n", r"unknown \['Rc'\]"),
    ("[run]\nt_max = 50.0\n", "at least one window"),
    ("[run]\nwindow = 1.0\n", "at least 20 samples"),
    ("[run]\nsteady = { window = 1.0 }\n", r"\['window'\] in \[run.steady\]"),
    ("[effects]\nwall = { strength = 0.0 }\n", "effects.wall.strength must be a finite real number > 0"),
    ("[filament\n", "not valid TOML"),
])
def test_bad_scenes_are_rejected_with_a_message_naming_the_problem(tmp_path, text, match):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(SceneError, match=match) as info:
        Scene.from_toml(path)
    assert str(info.value).startswith(f"{path}: ")  # the file is named
    assert isinstance(info.value, ValidationError)  # one validation layer: catch one type


def test_a_scene_file_that_is_not_utf8_or_missing_is_a_scene_error_naming_the_file(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes('name = "caf\xe9"\n'.encode("latin-1"))
    with pytest.raises(SceneError, match=r"latin1.toml: not a UTF-8 text file \(byte 11"):
        Scene.from_toml(path)
    with pytest.raises(SceneError, match=r"nothere.toml: cannot read the scene file"):
        Scene.from_toml(tmp_path / "nothere.toml")


def test_a_chain_too_large_for_memory_is_refused_before_it_is_built():
    # 1e5 links with snapshots every 0.1 for 3000 time units: 3e4 frames x 1e5 x 3 doubles = 67 GiB,
    # more than half of any machine this runs on; the message gives the size and the largest N
    with pytest.raises(SceneError, match=r"filament.links must be an integer in \[2, \d+\] for this scene on "
                                         r"this machine, got 100000 \(a chain of that size .* needs 6\d.\d GiB"):
        Scene(filament=Filament(links=100_000), run=Run(sample_dt=0.1),
              observe=Observe(quantities=("Rc_mid", "snapshots"), snapshot_dt=0.1))
    # the same chain without snapshots is small (O(N) arrays): accepted
    assert Scene(filament=Filament(links=100_000)).filament.links == 100_000


def test_the_default_free_end_drag_is_left_out_of_the_scene_record():
    # committed scenes and stored result keys predate the option: the default must not change them
    assert "end_drag" not in Scene().to_dict()["filament"]
    full = Scene(filament=Filament(end_drag="full"))
    assert full.to_dict()["filament"]["end_drag"] == "full" and Scene.from_dict(full.to_dict()) == full


def test_step_above_the_rk4_stability_limit_is_an_error():
    s = wf.paper_scene().with_(run=Run(integrator="rk4", dt=0.01, sample_dt=0.1))
    with pytest.raises(ValueError, match="exceeds the RK4 stability limit 0.0087"):
        wf.simulate(s)


def test_every_paper_scene_file_loads():
    files = sorted((ROOT / "paper_figures" / "scenes").glob("*.toml"))
    assert {f.stem for f in files} >= {"rad_curv_vs_h", "period_vs_h", "wall_period_vs_h", "r_vs_l"}
    for f in files:
        assert Scene.from_toml(f).filament.C == 20.0  # the paper's settings are their defaults


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "wavefamily", "simulate", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120, env={"PYTHONPATH": str(ROOT), "PATH": ""})


def test_cli_runs_a_scene_and_writes_json_and_csv(tmp_path):
    s = Scene(name="cli", filament=Filament(links=12), effects=Effects(dimension=2, h=0.2),
              run=Run(t_max=200.0, window=50.0, steady=Steady(rtol=1e-3)))
    # a file name with a dot in its stem (h0.2): the outputs keep the whole stem (h0.2.json, not
    # h0.json, which a run at h0.3 would overwrite)
    (tmp_path / "h0.2.toml").write_text(s.to_toml())
    p = _cli("h0.2.toml", "--quiet", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    summary = json.loads((tmp_path / "h0.2.json").read_text())
    assert summary["status"] == "steady" and summary["scene"] == s.to_dict()
    assert (tmp_path / "h0.2.csv").read_text().startswith("t_end,Rc_mid")
    assert (tmp_path / "h0.2.npz").exists() and not (tmp_path / "h0.json").exists()


def test_cli_reports_a_bad_scene(tmp_path):
    (tmp_path / "bad.toml").write_text("[filament]\nlinks = 0\n")
    p = _cli("bad.toml", cwd=tmp_path)
    assert p.returncode == 2 and "bad.toml: filament.links must be an integer in [2, " in p.stderr


def test_the_documented_examples_are_valid_scenes(tmp_path):
    # docs must not drift from the code: the TOML in the module docstring and in docs/chain.md
    import re
    import textwrap

    import wavefamily.scene as sc

    doc = sc.__doc__
    block = textwrap.dedent(doc[doc.index('name = "rad_curv_vs_h"'):doc.index("Units:")])
    path = tmp_path / "doc.toml"
    path.write_text(block)
    assert Scene.from_toml(path).effects.h == 0.2
    md = (ROOT / "docs" / "chain.md").read_text()
    toml_blocks = re.findall(r"```toml\n(.*?)```", md, flags=re.S)
    assert toml_blocks
    for text in toml_blocks:
        path.write_text(text)
        Scene.from_toml(path)


def test_cli_refuses_an_unwritable_output_folder_before_computing(tmp_path, capsys, monkeypatch):
    import argparse
    import importlib

    from wavefamily.chain import cli

    sim = importlib.import_module("wavefamily.chain.simulate")  # the module (the package re-exports the function)

    def no_compute(*a, **k):
        raise AssertionError("simulate ran although the output could not be written")

    monkeypatch.setattr(sim, "simulate", no_compute)
    (tmp_path / "s.toml").write_text(Scene().to_toml())
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    args = argparse.Namespace(scene=tmp_path / "s.toml", out=blocker / "sub" / "res", checkpoint=False, quiet=True)
    assert cli.run(args) == 2
    assert "--out must be a folder that can be created and written" in capsys.readouterr().err
