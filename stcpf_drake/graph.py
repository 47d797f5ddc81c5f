"""The communication graph of the team (Section II-A).

An undirected graph given by an edge list over 1-based UAV ids; it yields the
Laplacian L = D - A, its diagonal l_ii and the algebraic connectivity rho2(L)
of Lemma 1.
"""
from __future__ import annotations

import dataclasses

import numpy as np

GRAPH_KINDS = ("path", "ring", "complete", "random_geometric")


@dataclasses.dataclass(frozen=True)
class CommunicationGraph:
    """Undirected, unweighted graph on UAVs 1..n (ids are 1-based)."""

    n: int
    edges: tuple[tuple[int, int], ...]

    @classmethod
    def from_edges(cls, n: int, edges) -> "CommunicationGraph":
        """Checks the edge list and normalises it to sorted pairs (i < j).

        Raises ValueError for self edges, ids outside 1..n, repeated edges and
        graphs that are not connected (consensus needs rho2(L) > 0).
        """
        if n < 1:
            raise ValueError(f"a team needs at least one UAV, got n = {n}")
        seen = set()
        for index, edge in enumerate(edges):
            if len(edge) != 2:
                raise ValueError(f"team.edges[{index}] = {list(edge)}: an edge is a pair [i, j]")
            i, j = (int(v) for v in edge)
            if i != edge[0] or j != edge[1]:
                raise ValueError(f"team.edges[{index}] = {list(edge)}: UAV ids are integers")
            for v in (i, j):
                if not 1 <= v <= n:
                    raise ValueError(
                        f"team.edges[{index}] = {[i, j]}: UAV {v} does not exist; "
                        f"ids run from 1 to {n} (one per entry of team.start_times)")
            if i == j:
                raise ValueError(f"team.edges[{index}] = {[i, j]}: a self edge is not allowed")
            pair = (min(i, j), max(i, j))
            if pair in seen:
                raise ValueError(
                    f"team.edges[{index}] = {[i, j]}: edge {list(pair)} is given twice; "
                    "the graph is undirected, so [i, j] and [j, i] are the same edge")
            seen.add(pair)
        graph = cls(n=n, edges=tuple(sorted(seen)))
        components = graph.components()
        if len(components) > 1:
            raise ValueError(
                "team.edges: the communication graph is not connected; its components are "
                + ", ".join(str(sorted(c)) for c in components)
                + ". Add edges so that every UAV can reach every other one.")
        return graph

    @property
    def adjacency(self) -> np.ndarray:
        a = np.zeros((self.n, self.n))
        for i, j in self.edges:
            a[i - 1, j - 1] = a[j - 1, i - 1] = 1.0
        return a

    @property
    def laplacian(self) -> np.ndarray:
        """L = D - A; every row sums to zero."""
        a = self.adjacency
        return np.diag(a.sum(axis=1)) - a

    @property
    def degrees(self) -> np.ndarray:
        """l_ii, the number of neighbours of each UAV."""
        return self.adjacency.sum(axis=1)

    @property
    def rho2(self) -> float:
        """The smallest positive eigenvalue of L (Lemma 1)."""
        if self.n == 1:
            return 0.0
        return float(np.linalg.eigvalsh(self.laplacian)[1])

    def neighbours(self, uav: int) -> tuple[int, ...]:
        """Neighbours of a UAV, 1-based ids in increasing order."""
        return self._neighbourhoods()[uav - 1]

    def _neighbourhoods(self) -> tuple[tuple[int, ...], ...]:
        if "_nbrs" not in self.__dict__:
            sets = [set() for _ in range(self.n)]
            for i, j in self.edges:
                sets[i - 1].add(j)
                sets[j - 1].add(i)
            object.__setattr__(self, "_nbrs", tuple(tuple(sorted(x)) for x in sets))
        return self.__dict__["_nbrs"]

    @classmethod
    def generate(cls, n: int, kind: str, *, radius: float = 0.3, seed: int = 0
                 ) -> "CommunicationGraph":
        """A generated graph on n UAVs: `path`, `ring`, `complete`, or `random_geometric`
        (n points uniform in the unit square, seeded, joined when closer than `radius`);
        always checked connected."""
        if kind == "path":
            edges = [(i, i + 1) for i in range(1, n)]
        elif kind == "ring":
            edges = [(i, i % n + 1) for i in range(1, n + 1)] if n > 2 else [(1, 2)]
        elif kind == "complete":
            edges = [(i, j) for i in range(1, n + 1) for j in range(i + 1, n + 1)]
        elif kind == "random_geometric":
            points = np.random.default_rng(seed).random((n, 2))
            close = np.linalg.norm(points[:, None] - points[None], axis=2) < radius
            edges = [(i + 1, j + 1) for i in range(n) for j in range(i + 1, n) if close[i, j]]
        else:
            raise ValueError(f"team.generate.graph = {kind!r}: allowed: {', '.join(GRAPH_KINDS)}")
        try:
            return cls.from_edges(n, edges)
        except ValueError as error:
            if kind == "random_geometric":
                raise ValueError(
                    f"team.generate: the random geometric graph of {n} UAVs (radius {radius}, "
                    f"seed {seed}) is not connected; raise team.generate.radius or change the "
                    "seed") from None
            raise error

    def components(self) -> list[set[int]]:
        left = set(range(1, self.n + 1))
        found = []
        while left:
            stack = [left.pop()]
            component = set(stack)
            while stack:
                for v in self.neighbours(stack.pop()):
                    if v in left:
                        left.remove(v)
                        component.add(v)
                        stack.append(v)
            found.append(component)
        return found
