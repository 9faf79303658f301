"""The layout rules of CONTRIBUTING.md, measured for every Python file under the given
roots: modules over 800 lines, functions over 120 lines, private names (``_x``) used
outside the module that defines them, and import cycles between project modules
(function-local imports included, since they only hide a cycle).

    python tools/layout_report.py [ROOT ...]        (default: ndtree planar blender_addon)

Prints the largest module and function and every violation; exits 1 if any.
Private *modules* (``ndtree._keys``) are internal to the distribution and may be
imported across its packages; the names they export are public within it.
"""
import ast
import pathlib
import sys

MAX_MODULE_LINES = 800
MAX_FUNCTION_LINES = 120


def functions(tree):
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield node


def module_name(path):
    parts = list(path.with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def resolve(current, is_package, level, name):
    """Absolute module name of a ``from`` import seen in module ``current``."""
    if level == 0:
        return name or ""
    base = current.split(".")
    base = base if is_package else base[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def imports(tree, current, is_package, known):
    """Yield (target module, imported name or None, line) for project imports; an
    ``import a.b as x`` or ``from a import b`` naming a module binds an alias whose
    ``x._name`` attribute uses are reported as (module, _name, line) too."""
    aliases = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] in ROOTS:
                    yield a.name, None, node.lineno
                    aliases[a.asname or a.name.split(".")[0]] = a.name if a.asname else a.name.split(".")[0]
        elif isinstance(node, ast.ImportFrom):
            mod = resolve(current, is_package, node.level, node.module)
            if mod.split(".")[0] not in ROOTS:
                continue
            for a in node.names:
                sub = f"{mod}.{a.name}"
                if sub in known:
                    yield sub, None, node.lineno
                    aliases[a.asname or a.name] = sub
                else:
                    yield mod, a.name, node.lineno
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in aliases and node.attr.startswith("_")
                and not node.attr.startswith("__")):
            yield aliases[node.value.id], node.attr, node.lineno


def cycles(graph):
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


ROOTS = set()


def report(roots):
    ROOTS.update(pathlib.Path(r).name for r in roots)
    paths = [p for r in roots for p in sorted(pathlib.Path(r).rglob("*.py"))]
    trees = {p: ast.parse(p.read_text(encoding="utf-8")) for p in paths}
    known = {module_name(p) for p in paths}
    mods, funcs, bad, graph = [], [], [], {}
    for path, tree in trees.items():
        mods.append((len(path.read_text(encoding="utf-8").splitlines()), str(path)))
        for f in functions(tree):
            funcs.append((f.end_lineno - f.lineno + 1, f"{path}:{f.lineno} {f.name}"))
        current = module_name(path)
        edges = graph.setdefault(current, set())
        for target, name, line in imports(tree, current, path.name == "__init__.py", known):
            if target in known and target != current and not current.startswith(target + "."):
                edges.add(target)
            if name and name.startswith("_") and not name.startswith("__") and target != current:
                bad.append(f"private name {target}.{name} used in {path}:{line}")
    mods.sort(reverse=True)
    funcs.sort(reverse=True)
    bad = [f"module {p}: {n} lines" for n, p in mods if n > MAX_MODULE_LINES] + [
        f"function {p}: {n} lines" for n, p in funcs if n > MAX_FUNCTION_LINES] + sorted(set(bad))
    bad += ["import cycle: " + " <-> ".join(c) for c in cycles(graph)]
    return mods, funcs, bad


def main(argv):
    roots = argv or ["ndtree", "planar", "blender_addon"]
    mods, funcs, bad = report(roots)
    if mods:
        print(f"largest module:   {mods[0][1]} ({mods[0][0]} lines)")
    if funcs:
        print(f"largest function: {funcs[0][1]} ({funcs[0][0]} lines)")
    for line in bad:
        print("over the limit:", line)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
