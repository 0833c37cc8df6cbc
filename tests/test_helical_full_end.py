"""helical_branch at the full level: a helix that ends on the straight state beyond onset_length's range
(h_last > H_MAX_ONSET = 0.98: the 128-link branch of the full level ends at h = 0.984) leaves out the
Hopf-length row with its reason instead of failing the figure (it raised ValidationError after ~520 CPU s)."""

import numpy as np


class _Ctx:
    """A figure context whose memo already holds the synthetic branch (nothing is computed)."""

    def __init__(self, run):
        self.run = run

    def probe(self, key):
        return self.run

    def memo(self, key, fn):
        return self.run

    def progress(self, *a, **k):
        pass


def _run(h_last):
    h = np.array([0.0, 0.2, 0.4, 0.6, 0.7, 0.9, h_last])
    Rc = 2.7 + 0.1 * h  # a smooth stand-in branch (values do not matter for the row under test)
    alpha = h.copy()
    P = 2 * np.pi * Rc * np.sqrt(1 - alpha**2)
    return {"L": 59.4123, "h": h.tolist(), "omega": (2 * np.pi / P).tolist(), "period": P.tolist(),
            "Rc_mid": Rc.tolist(), "alpha_mid": alpha.tolist(), "n_nodes": [100] * h.size, "status": "STRAIGHT",
            "folds": [], "max_nodes_used": 100, "h_last": h_last, "shapes": {}}


def test_branch_ending_beyond_onset_range_leaves_out_the_hopf_row():
    from wavefamily.figures import helical_branch as hb

    p = dict(hb.params("full"), links=[128], shape_h=[], stability=False)
    data = hb.compute(p, _Ctx(_run(0.984)))
    assert not any("Hopf length" in c.statement for c in data.comparisons)
    assert str(data.meta["links128"]["L_H_at_h_last"]).startswith("not computed: h_last = 0.984000 > 0.98")
    assert any(c.statement.startswith("alpha = h") for c in data.comparisons)  # the other rows are still made
