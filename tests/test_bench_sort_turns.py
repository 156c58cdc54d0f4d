"""bench/sort_throughput.py's turns: every timed run follows an untimed run of
the same engine and view, the turn rotates, and the medians are of the timed
runs only.  No timing is asserted."""

from tetsprite.bench import sort_throughput


def test_each_timed_run_follows_a_run_of_its_own_engine():
    calls = []

    def engine(name):
        def run(view):
            calls.append((name, view))
            # the n-th call of this engine returns n (warm-ups and untimed runs included)
            return {"total": float(sum(1 for c in calls if c[0] == name))}
        return run

    names = ["a", "b", "c"]
    out = sort_throughput.interleaved_medians([(n, engine(n)) for n in names], repeat=4)
    views = sort_throughput.VIEWS
    warm = [(n, v) for n in names for v in views]
    assert calls[:len(warm)] == warm
    timed = calls[len(warm):]
    assert len(timed) == 2 * 4 * len(names)
    firsts = []
    for i in range(0, len(timed), 2):
        assert timed[i] == timed[i + 1]                    # untimed, then timed, same view
        firsts.append(timed[i][0])
    # the turn starts one engine later each run
    assert [firsts[3 * r] for r in range(4)] == ["a", "b", "c", "a"]
    # engine calls: 2 warm-ups, then (untimed, timed) pairs: timed runs are calls 4, 6, 8, 10
    assert all(out[n]["total"] == 7.0 for n in names)
