"""Undirected graphs as insertion-ordered adjacency dicts: the connection sets of `flatten` and the alias
classes of `eliminate_aliases`.

Both passes used networkx's `Graph`, `connected_components` and `bfs_edges`; on a chain of 1000 elements
that is a few thousand calls, each with networkx's dispatch and view objects. `Graph` keeps the same data
in the same order (nodes in the order they were added, each node's neighbours in the order its edges were
added, an edge added again keeping its place and taking the new data), and `components` and `bfs_edges`
visit it in the order networkx's functions do (checked against them in
tests/core/test_compile_fast_paths.py), so the equations the passes write and their order do not change.
"""

from __future__ import annotations


class Graph:
    """An undirected graph: `adj[node]` is the dict neighbour -> edge data (both directions share it)."""

    __slots__ = ("adj",)

    def __init__(self):
        self.adj: dict = {}

    def add_node(self, n):
        if n not in self.adj:
            self.adj[n] = {}

    def __contains__(self, n) -> bool:
        return n in self.adj

    def add_edge(self, a, b, data=None):
        """Add the edge a - b (its nodes too, a first); an existing edge keeps its place and gets `data`."""
        adj = self.adj
        if a not in adj:
            adj[a] = {}
        if b not in adj:
            adj[b] = {}
        adj[a][b] = data
        adj[b][a] = data

    def components(self):
        """The connected components (sets of nodes), in the order of their first node."""
        adj = self.adj
        seen: set = set()
        for v in adj:
            if v in seen:
                continue
            comp = {v}
            level = [v]
            while level:
                nxt = []
                for u in level:
                    for w in adj[u]:
                        if w not in comp:
                            comp.add(w)
                            nxt.append(w)
                level = nxt
            seen |= comp
            yield comp

    def bfs_edges(self, source) -> list:
        """The edges (parent, child) of a breadth-first search from `source`, in the order found."""
        adj = self.adj
        seen = {source}
        queue = [source]
        out = []
        for u in queue:                 # grows while it is read: first in, first out
            for w in adj[u]:
                if w not in seen:
                    seen.add(w)
                    queue.append(w)
                    out.append((u, w))
        return out

    def incident_edges(self, nodes) -> set:
        """The edges with an end in `nodes`, as frozensets of their ends."""
        adj = self.adj
        return {frozenset((u, w)) for u in nodes for w in adj[u]}
