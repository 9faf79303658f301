"""The documentation runs and points at what exists: every Python block of the README
and of docs/usage.md executes as written, every relative link resolves, and nothing in
the repository cites a design file outside it."""
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", ROOT / "CONTRIBUTING.md", *sorted((ROOT / "docs").glob("*.md"))]


def python_blocks(path):
    return re.findall(r"```python\n(.*?)```", path.read_text(encoding="utf-8"), re.S)


@pytest.mark.parametrize("path", [ROOT / "README.md", ROOT / "docs" / "usage.md"],
                         ids=lambda p: p.name)
def test_python_examples_run(path, tmp_path, monkeypatch):
    pytest.importorskip("trimesh")
    pytest.importorskip("meshio")
    monkeypatch.chdir(tmp_path)            # the examples write files
    blocks = python_blocks(path)
    assert blocks, f"{path.name} has no Python example"
    for i, block in enumerate(blocks):
        exec(compile(block, f"{path.name}[block {i}]", "exec"), {"__name__": "__doc__"})


@pytest.mark.parametrize("path", DOCS, ids=lambda p: p.name)
def test_relative_links_resolve(path):
    text = path.read_text(encoding="utf-8")
    missing = []
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text):
        if re.match(r"[a-z]+://", target):
            continue
        if not (path.parent / target).exists():
            missing.append(target)
    assert not missing, f"{path.name} links to missing files: {missing}"


def test_readme_is_a_front_door():
    assert len((ROOT / "README.md").read_text(encoding="utf-8").splitlines()) <= 250


def test_no_citation_of_files_outside_the_repository():
    offenders = []
    for path in [*ROOT.glob("ndtree/**/*.py"), *ROOT.glob("planar/**/*.py"),
                 *ROOT.glob("blender_addon/**/*.py"), *ROOT.glob("tests/**/*.py"),
                 *ROOT.glob("benchmarks/**/*.py"), *ROOT.glob("tools/**/*.py"), *DOCS]:
        if path.name == "test_docs.py":
            continue
        text = path.read_text(encoding="utf-8")
        if "DESIGN.md" in text or "../shared" in text:
            offenders.append(str(path.relative_to(ROOT)))
    assert not offenders, f"cite files outside the repository: {offenders}"


def _resolves(dotted):
    import importlib
    parts = dotted.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        for p in parts[k:]:
            if not hasattr(obj, p):
                return False
            obj = getattr(obj, p)
        return True
    return False


@pytest.mark.parametrize("path", DOCS, ids=lambda p: p.name)
def test_named_modules_files_and_functions_exist(path):
    """Every ``planar.x`` / ``ndtree.x`` name and every project file path the text names."""
    text = path.read_text(encoding="utf-8")
    names = set(re.findall(r"\b((?:ndtree|planar)(?:\.[A-Za-z_][A-Za-z0-9_]*)+)", text))
    files = set(re.findall(r"\b((?:ndtree|planar|tests|benchmarks|tools|blender_addon)/[A-Za-z0-9_/.]*\.py)\b",
                           text))
    missing = sorted(n for n in names if not _resolves(n.rstrip(".")))
    missing += sorted(f for f in files if not (ROOT / f).exists())
    assert not missing, f"{path.name} names what does not exist: {missing}"
