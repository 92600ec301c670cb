"""The observed-variables function: generated numpy source that evaluates every variable of the model
from the work matrix, following the BLT assignments one by one, vectorised over time points.
"""

from __future__ import annotations

import ast
import re

from .backends import NumpyPrinter
from .ir import Assign, LinearBlock, ReducedSystem
from .relations import _REL, segment_time
from .symbolic import atoms


class _Identifiers(dict):
    """Variable name -> identifier v<k>, k in order of first use (a new name gets the next one)."""

    def __missing__(self, n):
        v = self[n] = f"v{len(self)}"
        return v


def _observed_source(red: ReducedSystem, slots, external, keep, constant, tspecs, rel_map=None,
                     conditions=True):
    """numpy source of `observed(W) -> dict name -> array`, W of shape (n_slots, n_points).

    `conditions` False: the model has no relation or floor() (`codegen.has_conditions`), nothing to
    rewrite."""
    ident = _Identifiers()
    name_of = ident.__getitem__
    _pr = NumpyPrinter(ident)

    class _Lines(list):
        """Source lines; the temporaries a statement's expression needed go in just before it."""

        def append(self, line):
            if _pr.pre:
                self.extend(_pr.take_pre())
            super().append(line)

    lines = _Lines(["def observed(W, numeric_blocks=None):", "    out = {}"])
    for i, n in enumerate(slots):
        lines.append(f"    {name_of(n)} = W[{i}]")

    def pr(e):
        if not conditions:
            return _pr(e)
        e = segment_time(e, constant, tspecs)
        if rel_map:
            try:
                m = {a: rel_map[a] for a in atoms(e, *_REL, ordered=False) if a in rel_map}
            except TypeError:
                m = {}
            if m:
                e = e.xreplace(m)
        return _pr(e)
    for k, e in red.dependent_parameters.items():
        lines.append(f"    {name_of(k)} = {pr(e)}")
    for k, e in red.input_bindings.items():
        if k in keep or k in slots:
            continue
        lines.append(f"    {name_of(k)} = {pr(e)} + 0.0*W[0]")
    produced = []
    for it in list(red.rhs_items) + list(red.observed_items):
        if isinstance(it, Assign):
            lines.append(f"    {name_of(it.var)} = {pr(it.expr)} + 0.0*W[0]")
            produced.append(it.var)
        else:
            if isinstance(it, LinearBlock) and not all(v in slots for v in it.vars):
                k = len(it.vars)
                lines.append("    _n = np.shape(W)[1]")
                lines.append("    _A = np.stack([np.broadcast_to(np.asarray(_e, dtype=float), (_n,)) for _e in ["
                             + ", ".join(pr(a) for a in it.A) + f"]], axis=-1).reshape(_n, {k}, {k})")
                lines.append("    _b = np.stack([np.broadcast_to(np.asarray(_e, dtype=float), (_n,)) for _e in ["
                             + ", ".join(pr(b) for b in it.b) + "]], axis=-1)")
                lines.append("    _z = np.linalg.solve(_A, _b[..., None])[..., 0].T")
                for j, v in enumerate(it.vars):
                    lines.append(f"    {name_of(v)} = _z[{j}]")
            elif not all(v in slots for v in it.vars):
                lines.append(f"    _z = numeric_blocks({it.vars!r})")
                for j, v in enumerate(it.vars):
                    lines.append(f"    {name_of(v)} = _z[{j}]")
            for a in it.inner:
                lines.append(f"    {name_of(a.var)} = {pr(a.expr)} + 0.0*W[0]")
                produced.append(a.var)
            produced.extend(v for v in it.vars)
    for k, e in red.aliases:
        lines.append(f"    {name_of(k)} = {pr(e)} + 0.0*W[0]")
        produced.append(k)
    allnames = list(dict.fromkeys(list(slots) + list(red.dependent_parameters) +
                                  [k for k in red.input_bindings if k not in keep] + produced))
    lines.extend([f"    out[{n!r}] = {name_of(n)}" for n in allnames])     # no temporaries to place
    lines.append("    return out")
    return "\n".join(lines) + "\n", tuple(allnames)



_ASSIGN = re.compile(r"    ([A-Za-z_]\w*) = (.*)$")
_OUT = re.compile(r"    out\[(.+)\] = ([A-Za-z_]\w*)$")
_IDENT = re.compile(r"[A-Za-z_]\w*")


def statement_table(source: str):
    """The statements of an `observed` source as `_observed_source` writes them, one per line: (lines, rows)
    with rows [(kind, name, reads)] per body line: kind "out" (`out[name] = v`, name its key), "assign"
    (`name = expression`) or "keep" (`out = {}`, `return out`); reads: the identifiers the line reads (an
    over-approximation: attribute names and words in string constants too, which no statement defines).
    None when a line has another form (the slice then parses the source, `subset_source`)."""
    lines = source.splitlines()
    if not lines or not lines[0].startswith("def observed("):
        return None
    rows = []
    for ln in lines[1:]:
        m = _OUT.match(ln)
        if m is not None:
            try:
                key = ast.literal_eval(m.group(1))
            except (ValueError, SyntaxError):
                return None
            rows.append(("out", key, {m.group(2)}))
            continue
        m = _ASSIGN.match(ln)
        if m is not None and m.group(1) != "out":
            rows.append(("assign", m.group(1), set(_IDENT.findall(m.group(2)))))
        elif ln in ("    out = {}", "    return out"):
            rows.append(("keep", None, set()))
        else:
            return None
    return lines, rows


def subset_source(source: str, names, table=None) -> str:
    """The source of an `observed` function (as `_observed_source` writes it) cut down to the statements that
    the variables `names` need: a backward slice of its straight-line body, the kept statements copied as they
    are (same text, same order), so every value it returns is computed by the same operations on the same
    operands as in the full function. Names the function does not produce are left out of its result.

    `table`: the source's `statement_table` (computed here when not given; the slice of a source with a
    statement of another form parses it with `ast`, slower, and keeps such statements with everything they
    read)."""
    if table is None:
        table = statement_table(source)
    if table is None:
        return _subset_source_ast(source, names)
    lines, rows = table
    wanted = set(names)
    keep = [False] * len(rows)
    needed = set()
    for i in range(len(rows) - 1, -1, -1):
        kind, name, reads = rows[i]
        if kind == "out":
            if name in wanted:
                keep[i] = True
                needed |= reads
        elif kind == "assign":
            if name in needed:
                keep[i] = True
                needed.discard(name)
                needed |= reads
        else:
            keep[i] = True
    return "\n".join([lines[0]] + [lines[i + 1] for i in range(len(rows)) if keep[i]]) + "\n"


def _subset_source_ast(source: str, names) -> str:
    """`subset_source` for any straight-line source, by its syntax tree: a statement of another form than
    `name = expression` or `out[name] = expression` is kept (with everything it reads)."""
    tree = ast.parse(source)
    fn = tree.body[0]
    lines = source.splitlines()
    wanted = set(names)

    def reads(node):
        return {n.id for n in ast.walk(node) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load)}

    def out_key(st):
        """The name of `out[name] = ...`, else None."""
        if isinstance(st, ast.Assign) and len(st.targets) == 1 and isinstance(st.targets[0], ast.Subscript):
            tg = st.targets[0]
            if isinstance(tg.value, ast.Name) and tg.value.id == "out" and isinstance(tg.slice, ast.Constant):
                return tg.slice.value
        return None

    body = fn.body
    keep = [False] * len(body)
    needed = set()
    for i in range(len(body) - 1, -1, -1):
        st = body[i]
        key = out_key(st)
        if key is not None:
            if key in wanted:
                keep[i] = True
                needed |= reads(st.value)
            continue
        if isinstance(st, ast.Assign) and all(isinstance(tg, ast.Name) for tg in st.targets):
            defined = {tg.id for tg in st.targets}
            if defined & needed:
                keep[i] = True
                needed -= defined
                needed |= reads(st.value)
            continue
        keep[i] = True                           # out = {}, return out, anything else: kept as it is
        needed |= reads(st)
    head = lines[fn.lineno - 1:body[0].lineno - 1]
    kept = [ln for i, st in enumerate(body) if keep[i] for ln in lines[st.lineno - 1:st.end_lineno]]
    return "\n".join(head + kept) + "\n"
