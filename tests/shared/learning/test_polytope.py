"""Vertices, bases and neighbours of the feasible polytope (shared.learning.polytope)."""

from __future__ import annotations

import itertools

import numpy as np

from shared.learning.polytope import _basis, adjacent_vertices, stack, to_vertex, vertex_basis


def _greedy_by_rank(g: np.ndarray, active: np.ndarray) -> list[int]:
    chosen: list[int] = []
    for i in active:
        if np.linalg.matrix_rank(g[[*chosen, int(i)]], tol=1e-9) == len(chosen) + 1:
            chosen.append(int(i))
    return chosen


def _vertices(g: np.ndarray, h: np.ndarray) -> list[np.ndarray]:
    """Every vertex by brute force: each d-subset of rows solved and kept if feasible."""
    d, out = g.shape[1], []
    for rows in itertools.combinations(range(g.shape[0]), d):
        sub = g[list(rows)]
        if abs(np.linalg.det(sub)) < 1e-9:
            continue
        v = np.linalg.solve(sub, h[list(rows)])
        if np.all(g @ v <= h + 1e-9) and not any(np.allclose(v, u) for u in out):
            out.append(v)
    return out


def test_the_basis_is_the_first_independent_active_rows_in_order() -> None:
    rng = np.random.default_rng(2)
    for _ in range(20):
        d = int(rng.integers(2, 7))
        g = rng.normal(size=(12, d))
        g[3] = g[0] + 2 * g[1]  # dependent rows, and a zero row, that must be skipped
        g[5] = 0.0
        active = rng.permutation(12)
        assert _basis(g, active) == _greedy_by_rank(g, active)


def test_neighbours_are_the_vertices_joined_by_an_edge_and_carry_their_bases() -> None:
    # the unit cube cut by x + y + z <= 2.5: 7 + 3 = 10 vertices
    a, b = np.array([[1.0, 1.0, 1.0]]), np.array([2.5])
    g, h = stack(np.zeros(3), np.ones(3), a, b)
    vertices = _vertices(g, h)
    assert len(vertices) == 10
    for v in vertices:
        found = adjacent_vertices(g, h, v)
        # an edge: the segment's midpoint has d - 1 independent active rows
        expected = []
        for u in vertices:
            if np.allclose(u, v):
                continue
            mid = (u + v) / 2
            active = np.nonzero(h - g @ mid <= 1e-9)[0]
            if len(_basis(g, active)) == 2:
                expected.append(u)
        assert len(found) == len(expected)
        for u, basis in found:
            assert any(np.allclose(u, e) for e in expected)
            assert np.allclose(g[basis] @ u, h[basis])  # the inherited basis is active at u
            assert np.linalg.matrix_rank(g[basis]) == 3
            # and walking on from it gives the same neighbours as a basis found afresh
            again = sorted(tuple(np.round(x, 9)) for x, _ in adjacent_vertices(g, h, u, basis))
            fresh = sorted(tuple(np.round(x, 9)) for x, _ in adjacent_vertices(g, h, u, vertex_basis(g, h, u)))
            assert again == fresh


def test_to_vertex_moves_a_point_to_a_vertex_without_raising_the_objective() -> None:
    g, h = stack(np.zeros(3), np.ones(3), np.array([[1.0, 1.0, 1.0]]), np.array([2.5]))
    w = np.array([0.4, 0.7, 0.2])
    v = to_vertex(g, h, w)
    assert len(vertex_basis(g, h, v)) == 3 and v.sum() <= w.sum() + 1e-12
    assert np.all(g @ v <= h + 1e-9)
