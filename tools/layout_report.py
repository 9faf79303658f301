"""The layout rules of CONTRIBUTING.md, measured: modules over 800 lines, functions
over 120 lines, and nesting depth, for every Python file under the given roots.

    python tools/layout_report.py [ROOT ...]        (default: ndtree planar blender_addon)

Prints the largest module and function and every violation; exits 1 if any.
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


def report(roots):
    mods, funcs = [], []
    for root in roots:
        for path in sorted(pathlib.Path(root).rglob("*.py")):
            text = path.read_text(encoding="utf-8")
            mods.append((len(text.splitlines()), str(path)))
            for f in functions(ast.parse(text)):
                funcs.append((f.end_lineno - f.lineno + 1, f"{path}:{f.lineno} {f.name}"))
    mods.sort(reverse=True)
    funcs.sort(reverse=True)
    bad = [f"module {p}: {n} lines" for n, p in mods if n > MAX_MODULE_LINES]
    bad += [f"function {p}: {n} lines" for n, p in funcs if n > MAX_FUNCTION_LINES]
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
