"""The master's schedule: feedthrough, algebraic loops and the Gauss-Seidel step order."""

from __future__ import annotations

import heapq
from collections.abc import Callable, Iterable, Mapping, Sequence

from fmpy.model_description import ModelDescription

from cosim.engine.system import Connection

__all__ = ["find_algebraic_loop", "output_dependencies", "step_order"]


def output_dependencies(md: ModelDescription) -> dict[str, set[str]]:
    """Return the inputs each output depends on directly (feedthrough).

    Parameters
    ----------
    md : fmpy.model_description.ModelDescription

    Returns
    -------
    dict of str to set of str
        Output name -> names of the inputs it depends on. An output without a
        ``dependencies`` attribute depends on every input (FMI 2.0, section 3.3.1);
        ``dependencies=""`` declares no feedthrough.
    """
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    deps: dict[str, set[str]] = {}
    for unknown in md.outputs:
        if unknown.dependencies is None:
            deps[unknown.variable.name] = set(inputs)
        else:
            deps[unknown.variable.name] = {v.name for v in unknown.dependencies} & inputs
    return deps


def find_algebraic_loop(
    connections: Iterable[Connection], feedthrough: Mapping[str, Mapping[str, set[str]]]
) -> list[str] | None:
    """Find a loop of direct feedthrough through the connections.

    Parameters
    ----------
    connections : iterable of Connection
    feedthrough : mapping
        Instance name -> output name -> inputs it depends on directly
        (see :func:`output_dependencies`).

    Returns
    -------
    list of str or None
        The variables of one loop as ``instance.variable`` in signal order, or None.
    """
    graph: dict[str, list[str]] = {}
    for con in connections:
        src = f"{con.start_component}.{con.start_variable}"
        dst = f"{con.end_component}.{con.end_variable}"
        graph.setdefault(src, []).append(dst)
    for instance, outputs in feedthrough.items():
        for output, inputs in outputs.items():
            for name in sorted(inputs):
                graph.setdefault(f"{instance}.{name}", []).append(f"{instance}.{output}")
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    for root in sorted(graph):
        if state.get(root):
            continue
        stack: list[tuple[str, Iterable[str]]] = [(root, iter(graph.get(root, ())))]
        path = [root]
        state[root] = 1
        while stack:
            node, children = stack[-1]
            child = next(children, None)
            if child is None:
                stack.pop()
                path.pop()
                state[node] = 2
            elif state.get(child) == 1:
                return path[path.index(child) :]
            elif not state.get(child):
                state[child] = 1
                path.append(child)
                stack.append((child, iter(graph.get(child, ()))))
    return None


def _strongly_connected(nodes: Sequence[str], edges: set[tuple[str, str]]) -> list[list[str]]:
    """Tarjan's algorithm; components in no particular order."""
    succ: dict[str, list[str]] = {n: [] for n in nodes}
    for a, b in sorted(edges):
        succ[a].append(b)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    result: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in succ[node]:
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            group = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                group.append(top)
                if top == node:
                    break
            result.append(group)

    for n in nodes:
        if n not in index:
            visit(n)
    return result


def _priority_toposort(
    nodes: Sequence[str], edges: set[tuple[str, str]], key: Callable[[str], tuple]
) -> list[str]:
    """Kahn's algorithm, smallest key first; a cycle is broken at its smallest key."""
    remaining = set(nodes)
    indegree = {n: 0 for n in nodes}
    for a, b in edges:
        if a in remaining and b in remaining and a != b:
            indegree[b] += 1
    ready = [(key(n), n) for n in nodes if indegree[n] == 0]
    heapq.heapify(ready)
    order: list[str] = []
    while remaining:
        if not ready:
            pick = min(remaining, key=key)
            ready.append((key(pick), pick))
        _, node = heapq.heappop(ready)
        if node not in remaining:
            continue
        remaining.discard(node)
        order.append(node)
        for a, b in edges:
            if a == node and b in remaining and a != b:
                indegree[b] -= 1
                if indegree[b] == 0:
                    heapq.heappush(ready, (key(b), b))
    return order


def step_order(
    instances: Sequence[str],
    connections: Iterable[Connection],
    feedthrough: Mapping[str, Mapping[str, set[str]]],
    step_ticks: Mapping[str, int],
) -> list[str]:
    """Derive the Gauss-Seidel step order.

    Every component is stepped after the components it takes inputs from, except
    inside a feedback cycle. Inside a cycle a component whose receiving input feeds
    through to an output is stepped after its source; the remaining ties go to the
    component with the longer step first ("slowest first": the controller before the
    plant), then to declaration order. Connections that point backwards in the order
    carry the value from the start of the macro step (a one-step delay).

    Parameters
    ----------
    instances : sequence of str
        Instance names in declaration order.
    connections : iterable of Connection
    feedthrough : mapping
        Instance -> output -> inputs it depends on (:func:`output_dependencies`).
    step_ticks : mapping of str to int
        Each instance's own step [ns].

    Returns
    -------
    list of str
        Instance names in step order.
    """
    connections = list(connections)
    rank = {name: i for i, name in enumerate(instances)}

    def key(name: str) -> tuple[int, int]:
        return (-step_ticks[name], rank[name])

    edges = {
        (c.start_component, c.end_component)
        for c in connections
        if c.start_component != c.end_component
    }
    fed = {
        (c.start_component, c.end_component)
        for c in connections
        if c.start_component != c.end_component
        and any(c.end_variable in ins for ins in feedthrough.get(c.end_component, {}).values())
    }
    groups = _strongly_connected(list(instances), edges)
    group_of = {n: i for i, g in enumerate(groups) for n in g}
    group_edges = {(group_of[a], group_of[b]) for a, b in edges if group_of[a] != group_of[b]}
    group_ids = [str(i) for i in range(len(groups))]
    group_order = _priority_toposort(
        group_ids,
        {(str(a), str(b)) for a, b in group_edges},
        lambda g: (min(rank[n] for n in groups[int(g)]),),
    )
    order: list[str] = []
    for g in group_order:
        members = groups[int(g)]
        inner = {(a, b) for a, b in fed if a in members and b in members}
        order += _priority_toposort(sorted(members, key=key), inner, key)
    return order
