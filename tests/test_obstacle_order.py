"""The obstacle study submits its points longest first (issue 14: the two cores finish together) and
still returns them in the order asked, each stored through the memo."""

from concurrent.futures import Executor, Future


class _Recorder(Executor):
    """Runs nothing: records the order of submission and returns a stand-in record per point."""

    def __init__(self):
        self.order = []

    def submit(self, fn, *args, **kwargs):
        geometry, value, seed = args[0], args[1], args[2]
        self.order.append((geometry, value, seed))
        f = Future()
        f.set_result({"geometry": geometry, "value": value, "seed": seed, "status": "done", "lambda": [0.0],
                      "lambda_err": [0.0], "verdict": "periodic", "seconds": 0.0})
        return f


def test_points_are_submitted_longest_first_and_returned_in_order():
    from wavefamily.dynamics.obstacle_study import point_cost, run_points

    points = [["free", None], ["square", 12.0], ["post", 4.0], ["random", 0.02, 1], ["square", 6.0],
              ["random", 0.04, 0]]
    store = {}

    def memo(key, fn):
        k = repr(sorted(key.items()))
        if k not in store:
            store[k] = fn()
        return store[k]

    ex = _Recorder()
    out = run_points(points, {"k": 1}, memo, executor=ex)
    costs = [point_cost(g, v) for g, v, _ in ex.order]
    assert costs == sorted(costs, reverse=True)  # non-increasing: the dense fields and posts first
    assert ex.order[0][:2] in (("post", 4.0), ("square", 6.0)) and ex.order[-1][0] == "free"
    assert [(r["geometry"], r["value"]) for r in out] == [(p[0], p[1]) for p in points]
    assert len(store) == len(points)
    # a second call finds every point in the memo and submits nothing
    ex2 = _Recorder()
    assert run_points(points, {"k": 1}, memo, executor=ex2) == out and ex2.order == []
