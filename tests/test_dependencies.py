"""Every module imported anywhere in the project is the standard library's, the project's
own, or a package declared in pyproject.toml (so README's install gets it)."""

import ast
import re
import sys
from importlib.metadata import packages_distributions
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SCANNED_DIRS = ("lola", "experiments", "tests")


def declared_distributions() -> set[str]:
    """Normalized names of pyproject.toml's [project] dependencies."""
    text = (REPO / "pyproject.toml").read_text()
    block = re.search(r"^dependencies\s*=\s*\[(.*?)^\]", text, re.S | re.M)
    assert block, "pyproject.toml has no [project] dependencies list"
    names = re.findall(r"[\"']\s*([A-Za-z0-9][A-Za-z0-9._-]*)", block.group(1))
    return {normalize(n) for n in names}


def normalize(distribution: str) -> str:
    """PEP 503 name normalization."""
    return re.sub(r"[-_.]+", "-", distribution).lower()


def imported_top_level_modules() -> dict[str, set[str]]:
    """{top-level module: files importing it} over the scanned folders (absolute imports)."""
    found: dict[str, set[str]] = {}
    for folder in SCANNED_DIRS:
        for path in sorted((REPO / folder).rglob("*.py")):
            tree = ast.parse(path.read_text(), filename=str(path))
            for node in ast.walk(tree):
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names = [node.module]
                else:
                    continue
                for name in names:
                    found.setdefault(name.split(".")[0], set()).add(
                        str(path.relative_to(REPO)))
    return found


def project_modules() -> set[str]:
    """The project's own top-level names: the package and the scripts' modules."""
    own = {"lola"}
    for folder in ("experiments", "tests"):
        own |= {p.stem for p in (REPO / folder).glob("*.py")}
    return own


def undeclared_imports(declared: set[str]) -> dict[str, str]:
    """{module: why} for every imported module that no declared distribution provides."""
    providers = packages_distributions()
    own = project_modules()
    problems = {}
    for module, files in imported_top_level_modules().items():
        if module in sys.stdlib_module_names or module in own:
            continue
        dists = {normalize(d) for d in providers.get(module, [])}
        if not dists:
            problems[module] = f"not installed, imported by {sorted(files)}"
        elif not dists & declared:
            problems[module] = (f"provided by {sorted(dists)}, not declared in pyproject.toml; "
                                f"imported by {sorted(files)}")
    return problems


def test_every_import_is_declared():
    problems = undeclared_imports(declared_distributions())
    assert not problems, "\n".join(f"{m}: {why}" for m, why in sorted(problems.items()))


def test_scan_finds_an_undeclared_package():
    """The scan itself: with sympy's distribution left out of the declared set, the test
    module that imports it is reported."""
    declared = declared_distributions()
    assert "sympy" in declared
    problems = undeclared_imports(declared - {"sympy"})
    assert "sympy" in problems and "test_prediction_model.py" in problems["sympy"]
    assert "numpy" not in problems


def test_scan_sees_the_project_imports():
    """The scan reads real imports (not an empty set that would pass anything)."""
    modules = imported_top_level_modules()
    for name in ("pydrake", "numpy", "numba", "matplotlib", "pytest", "sympy"):
        assert name in modules, name
