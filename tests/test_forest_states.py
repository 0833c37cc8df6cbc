"""The forest_states figure at its quick level: it computes, stores its points, plots, and writes a GIF
that decodes (Pillow reads every frame back)."""
import numpy as np
import pytest


@pytest.mark.slow
def test_forest_states_quick(tmp_path):
    from PIL import Image

    from wavefamily.figures import forest_states as f
    from wavefamily.figures._framework import Context

    d = f.compute(f.params("quick"), Context("forest_states", tmp_path))
    P = d.tables["points"]
    assert P["density"].size == 2 and np.all(np.isfinite(P["coherence"]))
    # order parameters are bounded by construction: coherence, polar, contacts in [0, 1], swirl in [-1, 1]
    assert np.all((P["coherence"] >= 0) & (P["coherence"] <= 1)) and np.all(np.abs(P["swirl"]) <= 1)
    assert all(m["patterns"] for m in d.meta["patterns"])  # every point gets a verdict
    assert len(list((tmp_path / "points").glob("collective-*.json"))) == 3
    f.plot(d, tmp_path / "forest_states")
    assert (tmp_path / "forest_states.png").stat().st_size > 10_000
    with Image.open(tmp_path / "forest_states.gif") as im:
        K = int(d.tables["frames"]["frame"].max()) + 1
        assert im.n_frames == K and K >= 20


@pytest.mark.slow  # matplotlib's animation machinery: ~13 s on this loaded machine, too much for the default run
def test_animation_is_written_and_decodes(tmp_path):
    # write_animation on 6 frames of 2 filaments of 4 beads: a GIF whose 6 frames Pillow reads back
    from PIL import Image

    from wavefamily.figures.forest_states import write_animation

    t = np.linspace(0, 1, 6)[:, None]
    X = np.hstack([np.cos(t + np.arange(4)[None] * 0.3), 3 + np.cos(t - np.arange(4)[None] * 0.3)])
    Y = np.hstack([np.sin(t + np.arange(4)[None] * 0.3), np.sin(t - np.arange(4)[None] * 0.3)])
    write_animation(X, Y, 4, tmp_path / "a.gif")
    with Image.open(tmp_path / "a.gif") as im:
        assert im.n_frames == 6
        im.seek(5)
        im.convert("RGB").load()  # the last frame decodes
