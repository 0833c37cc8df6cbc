"""Obstacles (issue 11): scene tables, the repulsion law, neighbour search against brute force,
contact refusal, and the integrators' orders away from contact."""

import math
import tomllib

import numpy as np
import pytest

from wavefamily.chain.model import Wall
from wavefamily.chain.obstacles import (ContactCheckedStepper, ObstacleChainSystem, ObstacleContact, ObstacleSet,
                                        field_posts, obstacle_model, obstacle_term)
from wavefamily.chain.simulate import initial_state, model_of
from wavefamily.scene import Obstacle, ObstacleField, Repulsion, Scene, SceneError, paper_scene


def _outside(T, pts):
    return pts[T.gaps(pts).min(axis=1) > 1e-3]


def test_force_law_is_eq_wallforce_at_exponent_2():
    # Independent reference: the package's Wall (Eq. wallforce) at x = s - l (the core's surface
    # is the singular plane).  Beads on the x axis to the right of a disc at the origin.
    rep = Repulsion(strength=1.7, range=1.3, exponent=2.0)
    T = ObstacleSet((Obstacle("disc", (0.0, 0.0), 2.0),), rep, 2)
    s = np.linspace(0.05, 2.0, 40)
    r = np.stack([2.0 + s, np.zeros_like(s)], axis=1)
    F = T.force_brute(r)
    W = Wall(strength=1.7, width=1.3).force_x(s - 1.3)
    assert np.allclose(F[:, 0], W, rtol=1e-12, atol=1e-12 * W.max()) and np.all(F[:, 1] == 0)
    assert np.all(F[s > 1.3 + 1e-9] == 0.0)


def _random_beads(rng, n, d, ext):
    return rng.uniform(-ext, ext, size=(n, d))


def test_neighbour_search_equals_brute_force_2d_random_field():
    # A random field of 2-D posts and 1500 random points outside the cores: the cell list and the
    # KD-tree give the brute-force N x M force to rounding (1e-12 relative).
    sc = paper_scene(64, 0.0, dimension=2).with_(obstacle_field=ObstacleField(
        lattice="random", density=0.02, radius=1.0, seed=3, repulsion=Repulsion(range=1.5)))
    T = obstacle_term(sc)
    assert T.n_obstacles > 100
    rng = np.random.default_rng(0)
    r = _outside(T, _random_beads(rng, 1500, 2, 80.0))
    ref = T.force_brute(r)
    assert np.count_nonzero(np.abs(ref).sum(1)) > 40  # many points feel a post
    for search in ("cells", "tree"):
        object.__setattr__(T, "search", search)
        T._memo.clear()
        assert np.allclose(T.force(r), ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_neighbour_search_equals_brute_force_3d_mixed():
    # Spheres and cylinders along x, y and a tilted axis in one set; 3-D points.
    obs = [Obstacle("sphere", (3.0, 1.0, 20.0), 1.5), Obstacle("sphere", (-4.0, 2.0, 10.0), 2.0),
           Obstacle("cylinder", (5.0, 0.0, 30.0), 1.0, axis="y"), Obstacle("cylinder", (0.0, -3.0, 40.0), 1.0, axis="x"),
           Obstacle("cylinder", (-6.0, 0.0, 5.0), 0.8, axis=(1.0, 1.0, 0.5))]
    T = ObstacleSet(tuple(obs), Repulsion(range=2.0, exponent=3.0), 3)
    rng = np.random.default_rng(1)
    r = _outside(T, _random_beads(rng, 3000, 3, 25.0) + np.array([0, 0, 25.0]))
    ref = T.force_brute(r)
    assert np.count_nonzero(np.abs(ref).sum(1)) > 50
    assert np.allclose(T.force(r), ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_neighbour_work_independent_of_far_obstacles():
    # O(1) in the far obstacles: the candidates per bead (cell-list width) of a square lattice do
    # not grow when the lattice covers 9x the area (3x the extent); a stated count, not a time.
    def width(ext):
        sc = paper_scene(64, 0.0, dimension=2).with_(obstacle_field=ObstacleField(
            lattice="square", spacing=8.0, radius=1.0, extent=ext))
        T = obstacle_term(sc)
        return T.n_obstacles, T._groups[0].cand.shape[1]
    (m1, k1), (m2, k2) = width(70.0), width(210.0)
    assert m2 > 8 * m1 and k2 == k1 <= 9  # 3x3 neighbour cells of side >= spacing / 4


def test_scene_tables_roundtrip_and_validation(tmp_path):
    sc = paper_scene(64, 0.0, dimension=2).with_(
        obstacles=(Obstacle("disc", (6.0, 30.0), 2.0),),
        obstacle_field=ObstacleField(lattice="hexagonal", spacing=9.0, radius=1.0,
                                     repulsion=Repulsion(strength=2.0, range=0.5, exponent=4.0)))
    p = tmp_path / "s.toml"
    p.write_text(sc.to_toml())
    back = Scene.from_toml(p)
    assert back == sc and back.to_dict() == sc.to_dict()
    # a scene without obstacles writes no key: its dict (the store's key) is unchanged
    assert set(paper_scene(64, 0.0).to_dict()) == {"name", "filament", "effects", "initial", "run", "observe"}
    base = paper_scene(64, 0.0, dimension=2).to_toml()
    bad = [
        ("[[obstacles]]\nshape = \"disc\"\ncentre = [0.5, 10.0]\nradius = 1.0\n", r"obstacles\[0\]: the tether or"),
        ("[[obstacles]]\nshape = \"sphere\"\ncentre = [5.0, 0.0, 10.0]\nradius = 1.0\n",
         r"obstacles\[0\].shape = 'sphere' needs effects.dimension = 3"),
        ("[[obstacles]]\nshape = \"disc\"\ncentre = [5.0, 10.0]\nradius = -1.0\n", r"obstacles\[0\].radius"),
        ("[[obstacles]]\nshape = \"disc\"\ncentre = [5.0, 10.0]\nradius = 1.0\ncolour = 1\n",
         r"unknown key\(s\) \['colour'\] in \[obstacles\[0\]\]"),
        ("[obstacle_field]\nlattice = \"square\"\n", r"obstacle_field.spacing is needed"),
        ("[obstacle_field]\nlattice = \"square\"\nspacing = 1.0\nradius = 1.0\n", r"must exceed the post diameter"),
        ("[obstacle_field]\nrepulsion = { exponent = 1.0 }\n", r"obstacle_field.repulsion.exponent"),
        ("[obstacle_field]\nlattice = \"triangular\"\n", r"obstacle_field.lattice must be one of"),
    ]
    for extra, msg in bad:
        q = tmp_path / "bad.toml"
        q.write_text(base + "\n" + extra)
        with pytest.raises(SceneError, match=msg) as exc:
            Scene.from_toml(q)
        assert str(q) in str(exc.value)  # the file is named
    # a lattice post on the initial filament: refused when the posts are built
    sc = paper_scene(64, 0.0, dimension=2).with_(obstacle_field=ObstacleField(
        lattice="square", spacing=8.0, radius=1.0, offset=(0.0, 4.0)))
    with pytest.raises(SceneError, match="obstacle_field: the square lattice has a post"):
        field_posts(sc)


def test_no_obstacles_builds_nothing():
    # A scene without obstacles: the model's terms are exactly today's and the SBDF2 fast path stays.
    m = model_of(paper_scene(64, 0.0, dimension=2))
    assert m.term_names() == ("Bending", "Motor") and m._fast_ok
    assert obstacle_term(paper_scene(64, 0.0, dimension=2)) is None


def _weak_post_scene():
    # an 8-link chain (it buckles and rotates about the tether) with a post on its swept circle
    # and a repulsion far too weak to stop it (strength 1e-3, range 0.05)
    return paper_scene(8, 0.0, dimension=2).with_(**{"run.dt": 0.05}).with_(
        obstacles=(Obstacle("disc", (4.0, 4.0), 1.5),),
        obstacle_field=ObstacleField(repulsion=Repulsion(strength=1e-3, range=0.05)))


def test_chain_system_of_obstacle_scenes():
    # Every scene that names obstacles -- entries or only a field of posts -- gets the obstacle
    # flow map (the force term in its model); a scene without gets the plain ChainSystem.
    from wavefamily.dynamics.lyapunov import chain_system
    from wavefamily.orbits.chain import ChainSystem
    base = paper_scene(64, 0.0, dimension=2)
    for sc in (base.with_(obstacles=(Obstacle("disc", (5.0, 0.0), 1.0),)),
               base.with_(obstacle_field=ObstacleField(lattice="square", spacing=8.0)),
               base.with_(obstacle_field=ObstacleField(lattice="random", density=0.02))):
        s = chain_system(sc, 1)
        assert isinstance(s, ObstacleChainSystem) and "ObstacleSet" in s.model.term_names()
    s = chain_system(base, 1)
    assert type(s) is ChainSystem and s.model.term_names() == ("Bending", "Motor")


def test_contact_refused_or_reduced():
    # Driven into the post: every accepted state has every bead outside the core; the steps that
    # would enter are refused and reduced (n_reduced >= 1) until even dt/64 enters, and then
    # ObstacleContact names the bead, the obstacle and the gap.
    sc = _weak_post_scene()
    T = obstacle_term(sc)
    model = obstacle_model(sc, term=T)
    st = ContactCheckedStepper("sbdf2", model, 0.05, T)
    s = st.start(initial_state(sc))
    with pytest.raises(ObstacleContact, match=r"bead \d+ reached the core of obstacle 0 .*refused"):
        for _ in range(4000):
            s = st.step(s)
            assert T.min_gap(s["r"])[0] > 0.0
    assert st.n_reduced >= 1


def test_lyapunov_reports_contact_status():
    # A post on the swept circle, with a repulsion too weak to stop the filament: the flow map
    # fails and lyapunov's status says so (with raise_on_failure=False, the exponents so far).
    import wavefamily as wf
    sc = _weak_post_scene()
    r = wf.lyapunov(sc, 1, t_transient=200.0, t_max=20.0, n_blocks=2, raise_on_failure=False)
    assert r.status.code == "flow_failed" and "obstacle" in r.info["failure"]


@pytest.mark.parametrize("name,order", [("sbdf2", 2), pytest.param("imex_euler", 1, marks=pytest.mark.slow),
                                        pytest.param("rk4", 4, marks=pytest.mark.slow)])
def test_integrator_orders_with_obstacle_in_range(name, order):
    # 12-link chain whose beads sit inside the repulsion range of a disc (but away from its core)
    # over t_end: errors at dt and dt/2 against dt/16 (dt/8 for RK4; same integrator), observed
    # order within 0.35 of the declared one (measured: SBDF2 2.0, IMEX Euler 1.0, RK4 4.22 at
    # dt = 0.002, 4.49 at 0.004: RK4 approaches 4 from above as dt falls).
    sc = paper_scene(12, 0.0, dimension=2).with_(
        obstacles=(Obstacle("disc", (2.6, 6.0), 2.0),), obstacle_field=ObstacleField(repulsion=Repulsion(range=1.0)))
    T = obstacle_term(sc)
    model = obstacle_model(sc, term=T)
    r0 = initial_state(sc)
    assert 0 < T.min_gap(r0)[0] < 1.0  # in range: the force acts
    dt0 = {"rk4": 0.002, "imex_euler": 0.01, "sbdf2": 0.01}[name]
    t_end = 0.1 if name == "rk4" else 0.4

    def run(dt):
        st = ContactCheckedStepper(name, model, dt, T)
        s = st.start(r0)
        for _ in range(int(round(t_end / dt))):
            s = st.step(s)
        assert st.n_reduced == 0
        return s["r"]

    ref = run(dt0 / (8 if name == "rk4" else 16))
    e1 = np.abs(run(dt0) - ref).max()
    e2 = np.abs(run(dt0 / 2) - ref).max()
    slope = math.log2(e1 / e2)
    assert abs(slope - order) < 0.35, (e1, e2, slope)


def test_3d_field_posts_are_cylinders_and_hexagonal_channel():
    # 3-D: lattice posts are infinite cylinders along the field's axis (default y) standing in the
    # x-z plane; the hexagonal lattice's default offset leaves the channel x = 0 clear by
    # a sqrt(3)/4 - R (computed here from the posts themselves).
    a, R = 9.0, 1.0
    sc = paper_scene(32, 0.0, dimension=3).with_(obstacle_field=ObstacleField(lattice="hexagonal", spacing=a, radius=R))
    posts = field_posts(sc)
    assert posts and all(p.shape == "cylinder" and p.axis == "y" and p.centre[1] == 0.0 for p in posts)
    clear = min(abs(p.centre[0]) for p in posts) - R
    assert clear == pytest.approx(a * math.sqrt(3) / 4 - R, rel=1e-12)
    T = obstacle_term(sc)
    r = initial_state(sc)
    assert T.min_gap(r)[0] > 0 and np.allclose(T.force(r), T.force_brute(r), rtol=1e-12, atol=1e-14)
    # posts are a^2 sqrt(3)/2 apart in area: nearest neighbours at distance a
    c = np.array([[p.centre[0], p.centre[2]] for p in posts])
    d = np.sqrt(((c[:, None] - c[None]) ** 2).sum(-1)) + np.eye(len(c)) * 1e9
    assert d.min() == pytest.approx(a, rel=1e-12)


def test_simulate_builds_the_obstacle_term_the_scene_names():
    """simulate() goes through model_of: a scene with [[obstacles]] must get the ObstacleSet term
    (it was silently ignored before the merge), and a scene without keeps exactly its old terms."""
    from wavefamily.chain.simulate import model_of
    from wavefamily.scene import Scene, paper_scene

    plain = paper_scene(16, h=0.0, dimension=2)
    d = plain.to_dict()
    d["obstacles"] = [{"shape": "disc", "centre": [1.0, 3.0], "radius": 0.3}]
    names = [type(t).__name__ for t in model_of(Scene.from_dict(d)).terms]
    assert "ObstacleSet" in names
    assert "ObstacleSet" not in [type(t).__name__ for t in model_of(plain).terms]



def test_simulate_steps_obstacles_with_the_implicit_repulsion():
    """simulate() builds its steps through integrator_for: with obstacles the linearly implicit
    repulsion (dense fields run at dt = 0.05, docs/chaos.md), without them exactly
    INTEGRATORS[name] (the same class, so a scene without obstacles costs what it did)."""
    from wavefamily.chain.integrators import INTEGRATORS
    from wavefamily.chain.obstacles import ImplicitObstacleSBDF2
    from wavefamily.chain.simulate import _integrator_for, model_of
    from wavefamily.scene import Scene, paper_scene

    plain = paper_scene(16, h=0.0, dimension=2)
    d = plain.to_dict()
    d["obstacles"] = [{"shape": "disc", "centre": [1.0, 3.0], "radius": 0.3}]
    assert isinstance(_integrator_for(model_of(Scene.from_dict(d)), "sbdf2", 0.05), ImplicitObstacleSBDF2)
    assert type(_integrator_for(model_of(plain), "sbdf2", 0.05)) is INTEGRATORS["sbdf2"]


def test_a_refused_obstacle_step_is_the_obstacle_contact_status(monkeypatch):
    """A step that enters an obstacle's core even after the substeps (ObstacleContact) ends the run
    with status obstacle_contact (its own message, not the wall's), a SolverError with the result."""
    from wavefamily.chain import obstacles as obs_mod
    from wavefamily.chain.simulate import simulate
    from wavefamily.errors import SolverError
    from wavefamily.scene import Scene, paper_scene

    d = paper_scene(8, h=0.0, dimension=2).to_dict()
    d["obstacles"] = [{"shape": "disc", "centre": [1.0, 3.0], "radius": 0.3}]
    d["run"].update(t_max=4.0, window=2.0)
    scene = Scene.from_dict(d)
    cls = type(obs_mod.integrator_for(obs_mod_model(scene), scene.run.integrator, scene.run.dt))

    def refuse(self, st):
        raise obs_mod.ObstacleContact("bead 3 inside obstacle 0")

    monkeypatch.setattr(cls, "step", refuse)
    with pytest.raises(SolverError, match="obstacle_contact") as info:
        simulate(scene)
    assert info.value.result.status.code == "obstacle_contact"
    assert "obstacle" in info.value.result.status.message


def obs_mod_model(scene):
    from wavefamily.chain.simulate import model_of

    return model_of(scene)

def test_lyapunov_start_inside_an_obstacle_is_a_clear_error():
    # A start state with a bead inside a core: SolverError naming the bead and the obstacle, not a
    # bare exception from the stepper.
    import wavefamily as wf
    from wavefamily.errors import SolverError
    sc = paper_scene(8, 0.0, dimension=2).with_(obstacles=(Obstacle("disc", (4.0, 4.0), 1.5),))
    r = initial_state(sc)
    start = r.copy()
    start[:, 0] += 4.0 - r[4, 0]  # shift the chain sideways so that bead 5 sits on the disc's centre row
    start[:, 1] += 4.0 - r[4, 1]
    with pytest.raises(SolverError, match=r"start state cannot be integrated: bead \d+ reached the core of obstacle 0"):
        wf.lyapunov(sc, 1, t_transient=1.0, t_max=4.0, n_blocks=2, start=start)
