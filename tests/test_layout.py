"""The layout rules of CONTRIBUTING.md hold: no module over 800 lines, no function over
120, no private name used outside its module, no import cycle (tools/layout_report.py),
and every public function of a public module documents its Parameters and Returns
(numpydoc)."""
import ast
import importlib.util
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _layout_report():
    spec = importlib.util.spec_from_file_location("layout_report", ROOT / "tools" / "layout_report.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_layout_rules(monkeypatch):
    monkeypatch.chdir(ROOT)
    _, _, bad = _layout_report().report(["ndtree", "planar", "blender_addon"])
    assert bad == []


def _public_functions(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    exported = None
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "__all__" for t in node.targets):
            exported = set(ast.literal_eval(node.value))
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and not node.name.startswith("_"):
            if exported is None or node.name in exported:
                yield node


def test_public_functions_have_numpydoc_sections():
    missing = []
    for path in sorted([*(ROOT / "ndtree").rglob("*.py"), *(ROOT / "planar").rglob("*.py")]):
        if any(part.startswith("_") and part != "__init__.py" for part in path.relative_to(ROOT).parts):
            continue                         # private modules: internal to the distribution
        for fn in _public_functions(path):
            doc = ast.get_docstring(fn) or ""
            args = [a.arg for a in fn.args.args + fn.args.kwonlyargs if a.arg not in ("self", "cls")]
            need = [s for s, needed in (("Parameters", bool(args)), ("Returns", True))
                    if needed and s not in doc and not (s == "Returns" and "Yields" in doc)]
            if need:
                missing.append(f"{path.relative_to(ROOT)}:{fn.lineno} {fn.name} lacks {need}")
    assert not missing, "\n".join(missing)
