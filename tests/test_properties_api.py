"""Property-based tests (hypothesis) of the public API beyond the closed forms (issue 9).

* Scenes: random valid scene dicts round-trip through from_dict / to_dict / TOML; random invalid
  values (wrong type, NaN, inf, negative, out of range, unknown key, huge links) raise a
  ValidationError (SceneError) whose message names the key.
* The solvers' argument checks (solve_wave, rotating_filament, critical_length, simulate): random
  invalid arguments raise a ValidationError naming the parameter before any computation.
* Budgets: a tiny max_seconds stops a solve quickly with a budget status; a few random librating
  waves come out finite and equal to the closed form.

The closed forms' properties are in tests/test_properties.py.
"""

import math
import os
import tempfile
import time

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import wavefamily as wf
from wavefamily import scene as S
from wavefamily._validate import ValidationError
from wavefamily.bvp.solve import WaveOptions, WaveStatus
from wavefamily.errors import SolverError
from wavefamily.filament.rotating import RotatingStatus

# wavefamily.critical_length() = 3.1268628134991387 (the docs' 3.126862813499139 is 1 ulp above:
# at that L the solver is asked to solve and reports STRAIGHT, found by the property below)
L_C = wf.critical_length()

FAST = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _raises_naming(name, fn, *args, **kwargs):
    """fn(*args, **kwargs) raises a ValidationError whose message names ``name``; returns it."""
    with pytest.raises(ValidationError) as info:
        fn(*args, **kwargs)
    assert name in str(info.value), f"{name!r} not named in: {info.value}"
    return info.value


# ---- scenes ---------------------------------------------------------------------------------

pos = st.floats(min_value=1e-3, max_value=1e3)


@st.composite
def valid_scene_dicts(draw):
    """A scene dict in to_dict's canonical form, every field drawn inside its valid range."""
    links = draw(st.integers(4, 512))
    h = draw(st.one_of(st.just(0.0), st.floats(-0.999, 0.999).filter(lambda x: x != 0.0)))
    d = S.paper_scene(links=links, h=h, wall=draw(st.booleans()), dimension=draw(st.sampled_from([2, 3]))).to_dict()
    d["name"] = draw(st.text(min_size=1, max_size=20))
    for k in ("b", "C", "f_k", "nu"):
        d["filament"][k] = draw(pos)
    if draw(st.booleans()):
        d["filament"]["end_drag"] = "full"  # "half" is the default, which to_dict leaves out
    if "wall" in d["effects"]:
        d["effects"]["wall"] = {"strength": draw(pos), "width": draw(pos)}
    d["initial"] = {"kind": "straight", "amplitude": draw(st.floats(0.0, 0.5, exclude_max=True)),
                    "seed": draw(st.integers(0, 2**63 - 1))}
    dt = draw(st.floats(1e-3, 0.1))
    sample_dt = dt * draw(st.integers(1, 10))
    window = sample_dt * draw(st.integers(20, 1000))
    d["run"] = {"integrator": draw(st.sampled_from(S.INTEGRATOR_NAMES)), "dt": dt, "sample_dt": sample_dt,
                "window": window, "t_max": window * draw(st.integers(1, 10)),
                "steady": draw(st.one_of(st.just(False),
                                         st.builds(lambda r: {"rtol": r}, st.floats(1e-12, 0.999))))}
    d["observe"] = {"quantities": draw(st.lists(st.sampled_from(S.QUANTITIES), unique=True)),
                    "snapshot_dt": draw(pos)}
    return d


@FAST
@given(valid_scene_dicts())
def test_valid_scene_dicts_round_trip(d):
    s = S.Scene.from_dict(d)
    # to_dict returns exactly what was given (the dict is in canonical form), and is a fixed point
    assert s.to_dict() == d
    assert S.Scene.from_dict(s.to_dict()) == s


@settings(max_examples=25, deadline=None)
@given(valid_scene_dicts())
def test_valid_scenes_round_trip_through_toml(d):
    s = S.Scene.from_dict(d)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "scene.toml")
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(s.to_toml())
        # floats are written with repr (shortest round trip), so equality is exact
        assert S.Scene.from_toml(path) == s


not_a_number = st.one_of(st.just(math.nan), st.just(math.inf), st.just(-math.inf), st.text(max_size=3),
                         st.none(), st.booleans(), st.lists(st.integers(), max_size=2))
# an integer field refuses integral floats too (3.0 is not an integer), and bool
not_an_integer = st.one_of(not_a_number, st.floats(allow_nan=False, allow_infinity=False))
not_positive = st.one_of(not_a_number, st.floats(max_value=0.0))

# dotted key -> invalid values for it (each one is wrong whatever the rest of the scene is)
BAD_VALUES = {
    "filament.links": st.one_of(not_an_integer, st.integers(max_value=1),
                                st.integers(min_value=S.MAX_LINKS + 1, max_value=10**30)),
    "filament.b": not_positive, "filament.C": not_positive, "filament.f_k": not_positive, "filament.nu": not_positive,
    "filament.end_drag": st.one_of(st.text(max_size=6).filter(lambda x: x not in S.END_DRAGS), st.integers()),
    "effects.dimension": st.one_of(not_an_integer, st.integers().filter(lambda x: x not in (2, 3))),
    "effects.flow.h": st.one_of(not_a_number.filter(lambda x: x is not None),
                                st.floats(min_value=1.0), st.floats(max_value=-1.0)),
    "effects.wall.strength": not_positive, "effects.wall.width": not_positive,
    "initial.kind": st.one_of(st.text(max_size=6).filter(lambda x: x not in S.INITIAL_KINDS), st.integers()),
    "initial.amplitude": st.one_of(not_a_number, st.floats(min_value=0.5), st.floats(max_value=-1e-300)),
    "initial.seed": st.one_of(not_an_integer, st.integers(max_value=-1), st.integers(min_value=2**63)),
    "run.integrator": st.one_of(st.text(max_size=6).filter(lambda x: x not in S.INTEGRATOR_NAMES), st.integers()),
    "run.dt": not_positive, "run.t_max": not_positive, "run.sample_dt": not_positive, "run.window": not_positive,
    "run.steady.rtol": st.one_of(not_a_number, st.floats(min_value=1.0), st.floats(max_value=0.0)),
    "observe.snapshot_dt": not_positive,
    "observe.quantities": st.one_of(st.text(min_size=1, max_size=3), st.integers(),
                                    st.lists(st.text(max_size=4).filter(lambda x: x not in S.QUANTITIES),
                                             min_size=1, max_size=2),
                                    st.just(["Rc_mid", "Rc_mid"])),
    "name": st.one_of(st.just(""), st.integers(), st.none(), st.floats()),
}


def _set(d, path, value):
    *tables, key = path.split(".")
    for t in tables:
        d = d.setdefault(t, {})  # e.g. effects.flow when the scene has no flow
    d[key] = value


@FAST
@given(valid_scene_dicts(), st.sampled_from(sorted(BAD_VALUES)), st.data())
def test_invalid_scene_values_name_the_key(d, path, data):
    bad = data.draw(BAD_VALUES[path], label=path)
    if path.startswith("effects.wall.") and "wall" not in d["effects"]:
        d["effects"]["wall"] = {"strength": 1.0, "width": 1.0}
    if path.startswith("run.steady.") and not isinstance(d["run"]["steady"], dict):
        d["run"]["steady"] = {"rtol": 1e-4}
    _set(d, path, bad)
    exc = _raises_naming(path, S.Scene.from_dict, d)
    assert isinstance(exc, S.SceneError) and exc.name == path


@FAST
@given(valid_scene_dicts(), st.sampled_from(["scene", "filament", "effects", "initial", "run", "observe",
                                             "effects.flow", "effects.wall", "run.steady"]),
       st.text(min_size=1, max_size=8))
def test_unknown_scene_keys_are_named(d, where, key):
    table = d if where == "scene" else None
    if table is None:
        head, *rest = where.split(".")
        table = d[head]
        if rest:
            sub = table.get(rest[0])
            if not isinstance(sub, dict):  # no flow / wall / steady table here: add a valid one
                sub = table[rest[0]] = {"effects.flow": {"h": 0.5}, "effects.wall": {"strength": 1.0, "width": 1.0},
                                        "run.steady": {"rtol": 1e-4}}[where]
            table = sub
    assume(key not in table and key not in {"flow", "wall", "steady", "h", "end_drag"})
    table[key] = 1.0
    exc = _raises_naming(repr(key), S.Scene.from_dict, d)
    assert where in str(exc)  # the message says in which table


@FAST
@given(valid_scene_dicts(), st.sampled_from(["filament", "effects", "initial", "run", "observe", "effects.flow",
                                             "effects.wall"]),
       st.one_of(st.integers(), st.text(max_size=3), st.lists(st.integers(), max_size=2), st.floats()))
def test_a_table_that_is_not_a_table_is_named(d, where, bad):
    _set(d, where, bad)
    _raises_naming(where, S.Scene.from_dict, d)


@settings(max_examples=20, deadline=None)
@given(st.integers(2, 3))
def test_rc_mid_needs_four_links_named(links):
    d = S.paper_scene(links=8).to_dict()
    d["filament"]["links"] = links
    _raises_naming("filament.links", S.Scene.from_dict, d)


@settings(max_examples=15, deadline=None)
@given(st.binary(max_size=40))
def test_from_toml_refuses_garbage_with_a_scene_error(raw):
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "bad.toml")
        with open(path, "wb") as fh:
            fh.write(raw + b"\n[filament]\nlinks = 1.5\n")  # whatever precedes, links is not an integer
        with pytest.raises(S.SceneError) as info:
            S.Scene.from_toml(path)
        assert path in str(info.value)  # the file is named


@settings(max_examples=20, deadline=None)
@given(st.integers(min_value=S.MAX_LINKS + 1, max_value=10**40), st.floats(-0.9, 0.9))
def test_paper_scene_refuses_huge_links(links, h):
    _raises_naming("filament.links", S.paper_scene, links=links, h=h)


# ---- solve_wave: refusals (nothing is computed) ---------------------------------------------

VALID_NAMES = {"librating", "rotating", "helix"}
bad_family = st.one_of(
    st.text(max_size=10).filter(lambda x: x not in VALID_NAMES and "/" not in x),
    st.integers(), st.floats(), st.none(),
    # p/q outside coprime 1/2 < p/q < 1 (or not integers)
    st.tuples(st.integers(-5, 20), st.integers(-5, 20))
      .filter(lambda pq: not (pq[0] >= 1 and pq[1] >= 2 and math.gcd(*pq) == 1 and 0.5 < pq[0] / pq[1] < 1))
      .map(lambda pq: f"{pq[0]}/{pq[1]}"),
    st.sampled_from(["1/2/3", "a/b", "2/", "/3", "2.0/3"]),
)


@FAST
@given(bad_family)
def test_solve_wave_refuses_bad_family(family):
    _raises_naming("family", wf.solve_wave, family, alpha=0.1)


bad_alpha = st.one_of(not_a_number.filter(lambda x: x is not None), st.floats(min_value=1.0), st.floats(max_value=-1.0))


@FAST
@given(st.sampled_from(["librating", "rotating", "helix"]), bad_alpha)
def test_solve_wave_refuses_alpha_off_the_sphere(family, a):
    _raises_naming("alpha", wf.solve_wave, family, alpha=a)


@FAST
@given(st.one_of(st.floats(max_value=-1e-300), st.just(0.0), st.floats(0.89941, 0.999)))
def test_solve_wave_refuses_alpha_outside_the_rotating_branch(a):
    # rotating alpha is in (2.5e-301, 0.89940) (solve_wave's docstring; 0.898758 measured)
    _raises_naming("alpha", wf.solve_wave, "rotating", alpha=a)


@FAST
@given(st.one_of(
    st.tuples(st.just("librating"), st.one_of(st.floats(min_value=1.0), st.floats(max_value=-1.0), not_a_number
                                              .filter(lambda x: x is not None))),
    st.tuples(st.just("rotating"), st.one_of(st.floats(max_value=1.0), st.floats(min_value=1.0001e300),
                                             not_a_number.filter(lambda x: x is not None))),
    st.tuples(st.just("helix"), st.floats(allow_nan=False))))
def test_solve_wave_refuses_energy_ratio_off_the_branch(case):
    family, e = case
    _raises_naming("energy_ratio", wf.solve_wave, family, energy_ratio=e)


@FAST
@given(st.one_of(not_positive.filter(lambda x: x is not None), st.just(0.0)))  # None: use options'
def test_solve_wave_refuses_bad_max_seconds(ms):
    exc = _raises_naming("max_seconds", wf.solve_wave, "librating", energy_ratio=0.3, max_seconds=ms)
    assert exc.name == "max_seconds"  # the argument, not the Budget it is passed on to


@FAST
@given(st.one_of(st.integers(), st.text(max_size=4).filter(lambda x: x != "stderr"), st.floats()))
def test_solve_wave_refuses_bad_progress(progress):
    _raises_naming("progress", wf.solve_wave, "librating", energy_ratio=0.3, progress=progress)


@FAST
@given(st.one_of(st.integers(), st.text(max_size=4), st.floats(), st.lists(st.floats(), max_size=3),
                 st.dictionaries(st.text(max_size=2), st.integers(), max_size=2)))
def test_solve_wave_refuses_bad_guess_and_options(bad):
    _raises_naming("guess", wf.solve_wave, "librating", energy_ratio=0.3, guess=bad)
    _raises_naming("options", wf.solve_wave, "librating", energy_ratio=0.3, options=bad)


@FAST
@given(st.integers(1, 12).filter(lambda k: k != 9), st.integers(2, 30))
def test_solve_wave_refuses_a_guess_of_the_wrong_shape(rows, m):
    import numpy as np

    from wavefamily.bvp.guesses import Guess

    g = Guess(np.linspace(0.0, 1.0, m), np.zeros((rows, m)), 1.0, 0.0, 0.3)
    exc = _raises_naming("guess.y", wf.solve_wave, "librating", energy_ratio=0.3, guess=g)
    assert exc.name == "guess.y"


WAVE_OPTION_BAD = {
    "tol": not_positive, "bc_tol": not_positive.filter(lambda x: x is not None),
    "unfold_tol": not_positive, "constraint_tol": not_positive.filter(lambda x: x is not None),
    "max_nodes": st.one_of(not_an_integer, st.integers(max_value=9), st.integers(min_value=10**6 + 1)),
    "nodes": st.one_of(not_an_integer, st.integers(max_value=4), st.integers(min_value=20001)),
    "max_seconds": not_positive.filter(lambda x: x is not None),
    "progress": st.one_of(st.integers(), st.text(max_size=3)),
    "formulation": st.one_of(st.text(max_size=6).filter(lambda x: x not in ("auto", "sphere", "pendulum")),
                             st.integers()),
    "raise_on_failure": st.one_of(st.integers(), st.none(), st.text(max_size=2)),
}


@FAST
@given(st.sampled_from(sorted(WAVE_OPTION_BAD)), st.data())
def test_wave_options_refuse_bad_fields(name, data):
    bad = data.draw(WAVE_OPTION_BAD[name], label=name)
    _raises_naming(f"WaveOptions.{name}", WaveOptions, **{name: bad})


# ---- rotating_filament, critical_length, simulate: refusals ---------------------------------

bad_length = st.one_of(not_a_number, st.floats(max_value=0.0), st.integers(max_value=0))


@FAST
@given(bad_length)
def test_rotating_filament_refuses_bad_L(L):
    _raises_naming("L", wf.rotating_filament, L)


@FAST
@given(st.one_of(not_a_number, st.floats(min_value=1.0), st.floats(max_value=-1e-300)))
def test_rotating_filament_refuses_h_outside_0_1(h):
    _raises_naming("h", wf.rotating_filament, 5.0, h)


@FAST
@given(st.one_of(not_positive.filter(lambda x: x is not None), st.just(0)))
def test_rotating_filament_refuses_bad_max_seconds(ms):
    _raises_naming("max_seconds", wf.rotating_filament, 5.0, max_seconds=ms)


@FAST
@given(st.one_of(st.integers(), st.none(), st.text(max_size=3), st.floats()))
def test_rotating_filament_refuses_non_bool_raise_on_failure(flag):
    _raises_naming("raise_on_failure", wf.rotating_filament, 5.0, raise_on_failure=flag)


@settings(max_examples=20, deadline=None)
@given(st.floats(min_value=1e-6, max_value=L_C))
def test_rotating_filament_below_onset_has_no_rotating_state(L):
    # L <= L_c (the computed one): a SolverError with status NO_ROTATING_STATE (not a
    # ValidationError: L is a valid length), decided without solving anything
    with pytest.raises(SolverError) as info:
        wf.rotating_filament(L)
    assert info.value.result.status is RotatingStatus.NO_ROTATING_STATE and "L_c" in str(info.value)
    res = wf.rotating_filament(L, raise_on_failure=False)
    assert res.status is RotatingStatus.NO_ROTATING_STATE and not res.ok


CRITICAL_BAD = {
    "method": st.one_of(st.text(max_size=6).filter(lambda x: x not in ("airy", "collocation")), st.integers()),
    "bracket": st.one_of(st.none(), st.integers(), st.tuples(st.floats(0.1, 10), st.floats(0.1, 10))
                         .filter(lambda b: not b[0] < b[1]), st.lists(st.floats(0.1, 10), min_size=3, max_size=4),
                         st.tuples(not_positive, st.just(3.5)), st.tuples(st.just(2.5), st.floats(min_value=1000.5))),
    "xtol": st.one_of(not_a_number, st.floats(max_value=9e-31), st.floats(min_value=1.0001)),
    "dps": st.one_of(not_an_integer, st.integers(max_value=19), st.integers(min_value=201)),
    "n": st.one_of(not_an_integer, st.integers(max_value=15), st.integers(min_value=257)),
    "maxiter": st.one_of(not_an_integer, st.integers(max_value=0), st.integers(min_value=10_001)),
    "full_result": st.one_of(st.integers(), st.none(), st.text(max_size=2)),
}


@FAST
@given(st.sampled_from(sorted(CRITICAL_BAD)), st.data())
def test_critical_length_refuses_bad_options(name, data):
    bad = data.draw(CRITICAL_BAD[name], label=name)
    kwargs = {name: bad}
    if name == "method":
        _raises_naming("method", wf.critical_length, bad)
    else:
        # "bracket[0]" / "bracket[1]" name an entry of the bracket
        _raises_naming(name, wf.critical_length, **kwargs)


SIM_SCENE = S.paper_scene(links=8)
SIM_BAD = {
    "max_seconds": st.one_of(not_positive.filter(lambda x: x is not None), st.just(0)),
    "max_steps": st.one_of(not_an_integer.filter(lambda x: x is not None), st.integers(max_value=0)),
    "raise_on_failure": st.one_of(st.integers(), st.none(), st.text(max_size=2)),
    "progress": st.one_of(st.integers(), st.floats(), st.text(max_size=3).filter(lambda x: x != "stderr")),
    "checkpoint": st.one_of(st.integers(), st.floats(), st.lists(st.integers(), max_size=2)),
    "initial": st.one_of(st.text(min_size=1, max_size=3),
                         st.lists(st.lists(st.floats(-1, 1), min_size=3, max_size=3), max_size=7),
                         st.just([[math.nan] * 3] * 8)),
}


@FAST
@given(st.sampled_from(sorted(SIM_BAD)), st.data())
def test_simulate_refuses_bad_arguments(name, data):
    bad = data.draw(SIM_BAD[name], label=name)
    _raises_naming(name, wf.simulate, SIM_SCENE, **{name: bad})


@FAST
@given(st.one_of(st.none(), st.integers(), st.text(max_size=3), st.just(SIM_SCENE.to_dict())))
def test_simulate_refuses_a_non_scene(scene):
    _raises_naming("scene", wf.simulate, scene)


# ---- budgets ----------------------------------------------------------------------------------

# Slack on the wall-time budget: the check runs once per right-hand-side evaluation (solve_wave)
# or per BVP solve (rotating_filament), and the first one includes building the closed-form guess
# (~0.05 s measured); 1 s leaves room for a loaded shared machine without hiding a hang.
BUDGET_SLACK = 1.0


@settings(max_examples=8, deadline=None)
@given(st.sampled_from(["librating", "rotating", "helix"]), st.floats(1e-4, 0.01))
def test_tiny_budget_stops_solve_wave_quickly(family, ms):
    kw = {"librating": {"energy_ratio": 0.5}, "rotating": {"energy_ratio": 3.0}, "helix": {"alpha": 0.3}}[family]
    t0 = time.perf_counter()
    with pytest.raises(SolverError) as info:
        wf.solve_wave(family, max_seconds=ms, **kw)
    assert time.perf_counter() - t0 < ms + BUDGET_SLACK
    assert info.value.result.status is WaveStatus.BUDGET_EXCEEDED


@settings(max_examples=4, deadline=None)
@given(st.floats(3.5, 20.0), st.floats(1e-4, 0.01))
def test_tiny_budget_stops_rotating_filament_quickly(L, ms):
    t0 = time.perf_counter()
    res = wf.rotating_filament(L, max_seconds=ms, raise_on_failure=False)
    assert time.perf_counter() - t0 < ms + BUDGET_SLACK
    assert res.status is RotatingStatus.BUDGET


@settings(max_examples=3, deadline=None)
@given(st.floats(-0.9, 0.9))
def test_librating_solves_are_finite_and_match_the_closed_form(e):
    # tol 1e-6 (not the default 1e-8) keeps each solve near 0.2 s; alpha is then within 5e-8 of
    # the closed form (measured at e = -0.9 ... 0.9: 1.3e-10 to 4.6e-8, largest at 0.9); the bound
    # 1e-6 is the collocation tol itself, 20x the largest measured error
    s = wf.solve_wave("librating", energy_ratio=e, options=WaveOptions(tol=1e-6), max_seconds=30.0)
    assert s.status is WaveStatus.SUCCESS
    assert math.isfinite(s.alpha) and -1.0 < s.alpha < 1.0
    assert abs(s.alpha - wf.alpha(e)) <= 1e-6


# ---- the closed forms refuse strings, even numeric ones (numpy would parse "0.3") ------------

numeric_text = st.floats(-0.99, 0.99).map(repr)


@FAST
@given(st.one_of(numeric_text, st.text(max_size=4)))
def test_closed_forms_refuse_strings_naming_the_parameter(text):
    with pytest.raises(ValueError, match="e = E/g"):
        wf.alpha(text)
    with pytest.raises(ValueError, match="alpha"):
        wf.energy_ratio(text, "librating")
    with pytest.raises(ValueError, match="alpha"):
        wf.helix_period(1.0, text)
    with pytest.raises(ValueError, match="Rc"):
        wf.helix_period(text, 0.3)
