"""Ordering: the variable-level dependency graph of a resolved system, its algebraic loops, the
stepping schedule of one base tick (phase A in dependency order, phase B the late sets) and the
operations of initialisation mode (every connected value along the connections, in that order).

The graph's nodes are (component, variable); an output depends on the inputs its FMU declares
(``dependencies``, or every input when it declares none) and an input on the output that drives
it, so a plant whose output is state-only never makes a false loop with its controller. The
components are the ``CompStructure`` records of ``master.structure`` (not imported here, so the
two modules do not import each other).
"""
from __future__ import annotations

from orchestration.errors import ScenarioError
from orchestration.master.kinds import Algorithm, PlanOp, StepEntry


def feedthrough(comps: list, recorded: list[tuple[int, str]]):
    """Which outputs are got each tick and which inputs they feed through from; returns ``deps``,
    (component, output) -> the inputs that output depends on at the same tick."""
    needed: list[set[str]] = [set() for _ in comps]
    for ci, var in recorded:
        needed[ci].add(var)
    for cs in comps:
        for src in cs.inputs.values():
            if src.kind in ("output", "delayed"):
                needed[src.comp].add(src.var)
    for i, cs in enumerate(comps):
        if cs.itf.arrays:   # an FMI 3 array output is got whole: one call reads all its elements
            needed[i].update(e for n in list(needed[i]) if cs.itf.variables[n].parent
                             for e in cs.itf.arrays[cs.itf.variables[n].parent])
        order = [v.name for v in cs.itf.of("output")]
        cs.outputs = [n for n in order if n in needed[i]]

    def deps(ci: int, out: str) -> tuple[str, ...]:
        # Only inputs the master sets: an unconnected input of a third-party FMU keeps its start
        # value, so nothing has to be set before this output is read.
        d = comps[ci].itf.output_deps.get(out)
        d = tuple(v.name for v in comps[ci].itf.of("input")) if d is None else d
        return tuple(n for n in d if n in comps[ci].inputs)

    for i, cs in enumerate(comps):
        for out in cs.outputs:
            cs.feedthrough_inputs.update(deps(i, out))
    return deps


def loop_problems(comps: list, deps) -> list[str]:
    """One message per algebraic loop, naming its components and the variables along it."""
    out = []
    for cycle in find_algebraic_loops(comps, deps):
        comps_in = sorted({c for c, _ in cycle}, key=lambda c: c)
        path = " -> ".join(f"{comps[c].name}.{v}" for c, v in cycle)
        out.append(f"algebraic loop through {', '.join(comps[c].name for c in comps_in)}: {path}; break it with "
                   f"`delay = 1` on one of its connections, or use an FMU whose output there is state-only")
    return out


def find_algebraic_loops(comps: list, deps, torn: frozenset = frozenset()) -> list[list[tuple[int, str]]]:
    """Cycles of same-tick dependencies (output -> input -> output ...), one per strongly
    connected component of the variable-level graph, as lists of (component, variable).
    ``torn``: outputs whose edges to the inputs they feed are cut (the tear variables)."""
    graph = _graph(comps, deps, torn)
    return [_cycle_path(scc, graph) for scc in _sccs(graph)]


def _graph(comps: list, deps, torn: frozenset = frozenset()) -> dict[tuple[int, str], list[tuple[int, str]]]:
    """The variable-level graph: an output -> the inputs it drives at the same tick (none for a
    torn output), an input -> the outputs of its component that depend on it."""
    graph: dict[tuple[int, str], list[tuple[int, str]]] = {}
    for di, cs in enumerate(comps):
        for iname, src in cs.inputs.items():
            if src.kind == "output" and (src.comp, src.var) not in torn:
                graph.setdefault((src.comp, src.var), []).append((di, iname))
        for out in cs.outputs:
            for iname in deps(di, out):
                graph.setdefault((di, iname), []).append((di, out))
    return graph


def _sccs(graph: dict) -> list[list[tuple[int, str]]]:
    """The strongly connected sets of ``graph`` that hold a cycle (Tarjan's, iterative)."""
    index: dict = {}
    low: dict = {}
    on: set = set()
    stack: list = []
    sccs: list = []
    counter = [0]
    for root in list(graph):
        if root in index:
            continue
        work = [(root, iter(graph.get(root, ())))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            node, it = work[-1]
            nxt = next(it, None)
            if nxt is not None:
                if nxt not in index:
                    index[nxt] = low[nxt] = counter[0]
                    counter[0] += 1
                    stack.append(nxt)
                    on.add(nxt)
                    work.append((nxt, iter(graph.get(nxt, ()))))
                elif nxt in on:
                    low[node] = min(low[node], index[nxt])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == node:
                        break
                if len(comp) > 1 or node in graph.get(node, ()):
                    sccs.append(comp)
    return sccs


def loop_sets(comps: list, deps) -> list[tuple[list[tuple[int, str]], list[tuple[int, str]]]]:
    """Every algebraic loop as (its variables, its tear outputs): outputs are torn one at a time,
    the one feeding most of the loop first, until no cycle is left inside the loop."""
    graph = _graph(comps, deps)
    out = []
    for scc in _sccs(graph):
        members = set(scc)
        torn: set = set()
        while True:
            sub = {n: [m for m in graph.get(n, ()) if m in members] for n in members if n not in torn}
            left = _sccs(sub)
            if not left:
                break
            outputs = [n for n in left[0] if n[1] in comps[n[0]].outputs and n not in torn
                       and n[1] not in comps[n[0]].inputs]
            torn.add(max(sorted(outputs), key=lambda n: len(sub.get(n, ()))))
        out.append((sorted(members), sorted(torn)))
    return out


def _cycle_path(nodes: list, graph: dict) -> list:
    """One simple cycle inside a strongly connected set, for the message."""
    members = set(nodes)
    start = min(nodes)
    path, seen, cur = [start], {start}, start
    while True:
        nxt = next((n for n in graph.get(cur, ()) if n in members), None)
        if nxt is None or nxt == start:
            break
        if nxt in seen:
            path = path[path.index(nxt):]
            break
        path.append(nxt)
        seen.add(nxt)
        cur = nxt
    return path + [path[0]]


def schedule(comps: list, deps, algorithm: Algorithm, torn: frozenset = frozenset(),
             only: frozenset | None = None) -> tuple[list[PlanOp], list[StepEntry]]:
    """Phase A (set/get ops in dependency order) and phase B (late sets) of one base tick;
    ``torn`` and ``only``: see master/loops.py (the loops' tear outputs count as available)."""
    n = len(comps)

    def by_vr(ci: int, names) -> list[str]:
        # Value-reference order: the batches are then mostly runs of consecutive references,
        # which a face can copy as one slice instead of element by element. An FMI 3 array's
        # elements share its reference and follow each other in row-major order.
        v = comps[ci].itf.variables
        return sorted(names, key=lambda nm: (v[nm].vr, v[nm].elem))

    if algorithm == "jacobi":
        # Every component reads what the others output at this tick before any input changes;
        # then every input is set from those values and everybody steps.
        phase_a: list[PlanOp] = [PlanOp(i, "get", by_vr(i, comps[i].outputs)) for i in range(n) if comps[i].outputs]
        phase_b: list[StepEntry] = [StepEntry(i, by_vr(i, comps[i].inputs)) for i in range(n)]
        return phase_a, phase_b
    # Component order: Kahn on "A feeds a feedthrough input of B" (declaration order breaks ties);
    # a component-level cycle that is not a variable-level loop is resolved by the greedy rounds.
    succ: dict[int, set[int]] = {i: set() for i in range(n)}
    indeg = [0] * n
    for di, cs in enumerate(comps):
        for iname, src in cs.inputs.items():
            if (src.kind == "output" and iname in cs.feedthrough_inputs and src.comp != di and di not in succ[src.comp]
                    and (src.comp, src.var) not in torn):
                succ[src.comp].add(di)
                indeg[di] += 1
    order, ready = [], [i for i in range(n) if indeg[i] == 0]
    while ready:
        i = ready.pop(0)
        order.append(i)
        for j in sorted(succ[i]):
            indeg[j] -= 1
            if indeg[j] == 0:
                ready.append(j)
                ready.sort()
    order += [i for i in range(n) if i not in order]

    got: set[tuple[int, str]] = set()
    is_set: set[tuple[int, str]] = set()
    phase_a = []   # (component, "get" | "set", variables), as in the Jacobi branch

    def available(src) -> bool:   # src: a structure.Source
        return src.kind != "output" or (src.comp, src.var) in got or (src.comp, src.var) in torn

    def ordered(i: int, v: str) -> bool:   # an input outside ``only`` holds its last value
        return only is None or (i, v) in only
    remaining = sum(1 for i, c in enumerate(comps) for o in c.outputs if ordered(i, o))
    while remaining:
        progress = False
        for i in order:
            cs = comps[i]
            todo = [o for o in cs.outputs if (i, o) not in got and ordered(i, o)]
            if not todo:
                continue
            want = [v for v in cs.inputs if v in cs.feedthrough_inputs and (i, v) not in is_set and available(cs.inputs[v])
                    and ordered(i, v)]
            # Delayed and fixed inputs are always set in phase A (their values are known at the start).
            want += [v for v, s in cs.inputs.items() if s.kind != "output" and (i, v) not in is_set and v not in want
                     and only is None]
            if cs.itf.arrays:
                want = _whole_arrays(cs, want)
            if want:
                phase_a.append(PlanOp(i, "set", by_vr(i, want)))
                is_set.update((i, v) for v in want)
            ready_out = [o for o in todo if all((i, d) in is_set or not ordered(i, d) for d in deps(i, o))]
            if ready_out:
                phase_a.append(PlanOp(i, "get", by_vr(i, ready_out)))
                got.update((i, o) for o in ready_out)
                remaining -= len(ready_out)
                progress = True
        if not progress:  # pragma: no cover - excluded by find_algebraic_loops
            raise ScenarioError(["internal: no schedule found although no algebraic loop was detected"])
    phase_b = []
    for i, cs in enumerate(comps):
        late = [v for v in cs.inputs if (i, v) not in is_set]
        phase_b.append(StepEntry(i, by_vr(i, late)))
    return phase_a, phase_b


def _whole_arrays(cs, want: list[str]) -> list[str]:
    """``want`` without the elements of an FMI 3 array input that cannot be set whole yet (an
    array is set in one call, so its elements wait for the last of their sources)."""
    have = set(want)
    arrays = cs.itf.arrays
    return [n for n in want if not cs.itf.variables[n].parent or all(e in have for e in arrays[cs.itf.variables[n].parent])]


def initial_operations(comps: list, deps, algorithm: Algorithm, phase_a: list[PlanOp],
                       phase_b: list[StepEntry]) -> list[PlanOp]:
    """The set/get operations of initialisation mode, run once between entering and exiting it.

    Every connected input is set from the output that drives it, in dependency order: the
    Gauss-Seidel phase A (each component's feedthrough inputs set before the outputs they feed
    are read), then every remaining input, so every input at t0 agrees with its source and every
    output read at t0 with its inputs. Jacobi starts from the same consistent values; its own
    schedule reads every output before any input is set, so the Gauss-Seidel one is built for it.
    Gauss-Seidel has no algebraic loops here (``check`` refuses them), so one pass is exact; a
    delayed edge gives its ``initial`` value. A Jacobi system may hold a loop (Jacobi never
    closes one while stepping; FMI 1.0 outputs depend on every input): it is then initialised as
    libcosim does, with N passes of "get every output, set every input" (N components).
    ``phase_a`` / ``phase_b``: the schedule of ``algorithm``, reused when it is Gauss-Seidel.
    """
    if algorithm == "jacobi":
        if find_algebraic_loops(comps, deps):
            one = list(phase_a) + [PlanOp(i, "set", names) for i, names in phase_b if names]
            return one * max(1, len(comps))
        phase_a, phase_b = schedule(comps, deps, "gauss-seidel")
    return list(phase_a) + [PlanOp(i, "set", names) for i, names in phase_b if names]
