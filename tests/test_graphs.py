"""Connected components against a plain breadth-first search."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from polyprims.graphs import connected_components


def bfs_labels(n, edges):
    adj = [[] for _ in range(n)]
    for a, b in edges:
        adj[a].append(b)
        adj[b].append(a)
    labels = [-1] * n
    count = 0
    for s in range(n):
        if labels[s] < 0:
            stack, labels[s] = [s], count
            while stack:
                for v in adj[stack.pop()]:
                    if labels[v] < 0:
                        labels[v] = count
                        stack.append(v)
            count += 1
    return count, np.array(labels)


@settings(max_examples=60, deadline=None)
@given(
    st.integers(1, 60).flatmap(
        lambda n: st.tuples(st.just(n), st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=90))
    )
)
def test_matches_breadth_first_search(case):
    n, edges = case
    count, labels = connected_components(n, np.array(edges, dtype=np.int64).reshape(-1, 2))
    ref_count, ref = bfs_labels(n, edges)
    assert count == ref_count
    # Same partition: labels map one-to-one.
    pairs = set(zip(labels.tolist(), ref.tolist(), strict=True))
    assert len(pairs) == count


def test_long_path_and_empty_graph():
    n = 100_000
    perm = np.random.default_rng(0).permutation(n)
    count, labels = connected_components(n, np.stack([perm[:-1], perm[1:]], axis=1))
    assert count == 1 and not labels.any()
    assert connected_components(3, np.zeros((0, 2)))[0] == 3
