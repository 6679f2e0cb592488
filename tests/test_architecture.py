"""The code's shape, read from the source with ``ast``: imports go only downward through
lola's layers, no module uses another module's private (``_name``) names, and files and
functions stay short. Each check is a function over a folder; each is also run on a small
synthetic tree with one violation of its kind, to show that it reports it."""

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
PACKAGE = "lola"
SCANNED_DIRS = ("lola", "experiments", "tests")

#: lola's layers, lowest first; a module may import only from its own layer or below.
#: Each entry lists the top-level names under ``lola`` (sub-packages or modules) in it.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("rotations", "machine"),
    ("robot",),
    ("geometry",),
    ("world",),
    ("planning",),
    ("stabilization",),
    ("control",),
    ("perception",),
    ("systems",),
    ("visualization",),
    ("evaluation",),
    ("scenario",),
    ("station", "controller"),
    ("diagram",),
    ("experiment", "block_diagram"),
)

MAX_FILE_LINES = 800
MAX_FUNCTION_LINES = 120
#: A numba kernel may be longer than MAX_FUNCTION_LINES if a comment right above it or its
#: docstring gives the reason, starting with this marker (case-insensitive).
KERNEL_REASON_MARKER = "one kernel:"


def python_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*.py") if "__pycache__" not in p.parts)


def module_name(path: Path, package_dir: Path) -> str:
    """Dotted module name of ``path`` inside the package at ``package_dir``."""
    parts = list(path.relative_to(package_dir.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imported_modules(tree: ast.AST) -> list[tuple[int, str, list[str]]]:
    """(line, module, imported names) of every absolute import anywhere in ``tree``."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.extend((node.lineno, a.name, []) for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.append((node.lineno, node.module, [a.name for a in node.names]))
    return found


def layer_rank(dotted: str) -> int | None:
    """Index in LAYERS of the lola module ``dotted`` (None for ``lola`` itself or others)."""
    parts = dotted.split(".")
    if parts[0] != PACKAGE or len(parts) < 2:
        return None
    for rank, names in enumerate(LAYERS):
        if parts[1] in names:
            return rank
    raise AssertionError(f"{dotted}: lola.{parts[1]} is in no layer of LAYERS")


def layer_violations(package_dir: Path) -> list[str]:
    """Imports inside the package at ``package_dir`` from a higher layer than the importer's."""
    violations = []
    for path in python_files(package_dir):
        source = module_name(path, package_dir)
        source_rank = layer_rank(source)
        if source_rank is None:
            continue
        for line, module, names in imported_modules(ast.parse(path.read_text())):
            targets = [module]
            if module == PACKAGE:  # from lola import geometry
                targets = [f"{PACKAGE}.{n}" for n in names]
            for target in targets:
                rank = layer_rank(target)
                if rank is not None and rank > source_rank:
                    violations.append(f"{path}:{line}: {source} imports {target} "
                                      f"(layer {LAYERS[rank]} is above {LAYERS[source_rank]})")
    return violations


def is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def is_package_module(dotted: str, package_dir: Path) -> bool:
    """True if ``dotted`` names a module or sub-package of the package at ``package_dir``."""
    parts = dotted.split(".")
    if parts[0] != PACKAGE:
        return False
    base = package_dir.joinpath(*parts[1:])
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


def dotted_name(node: ast.AST) -> str | None:
    """``a.b.c`` for a chain of attribute reads on a plain name, else None."""
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        base = dotted_name(node.value)
        return None if base is None else f"{base}.{node.attr}"
    return None


def private_name_violations(folder: Path, package_dir: Path) -> list[str]:
    """In the files under ``folder``: imports of a lola module's private names
    (``from lola.x import _y``, ``import lola._x``) and private attribute reads on an
    imported lola module (``x._y`` after ``from lola import x`` or ``import lola.x as x``)."""
    violations = []
    for path in python_files(folder):
        tree = ast.parse(path.read_text())
        module_aliases: dict[str, str] = {}  # local name -> lola module it is bound to
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    if not alias.name.startswith(f"{PACKAGE}.") and alias.name != PACKAGE:
                        continue
                    if any(is_private(p) for p in alias.name.split(".")):
                        violations.append(f"{path}:{node.lineno}: imports {alias.name}")
                    if alias.asname:
                        module_aliases[alias.asname] = alias.name
                    else:
                        module_aliases[PACKAGE] = PACKAGE
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                if node.module != PACKAGE and not node.module.startswith(f"{PACKAGE}."):
                    continue
                for alias in node.names:
                    if is_private(alias.name) or any(is_private(p)
                                                     for p in node.module.split(".")):
                        violations.append(
                            f"{path}:{node.lineno}: imports {alias.name} from {node.module}")
                    full = f"{node.module}.{alias.name}"
                    if is_package_module(full, package_dir):
                        module_aliases[alias.asname or alias.name] = full
        for node in ast.walk(tree):
            if not (isinstance(node, ast.Attribute) and is_private(node.attr)):
                continue
            base = dotted_name(node.value)
            if base is None:
                continue
            head, _, rest = base.partition(".")
            if head not in module_aliases:
                continue
            target = module_aliases[head] + (f".{rest}" if rest else "")
            if is_package_module(target, package_dir):
                violations.append(f"{path}:{node.lineno}: reads {target}.{node.attr}")
    return violations


def long_files(folder: Path, max_lines: int = MAX_FILE_LINES) -> list[str]:
    """Files under ``folder`` longer than ``max_lines`` lines."""
    violations = []
    for path in python_files(folder):
        n_lines = len(path.read_text().splitlines())
        if n_lines > max_lines:
            violations.append(f"{path}: {n_lines} lines")
    return violations


def is_numba_decorated(node: ast.FunctionDef) -> bool:
    for decorator in node.decorator_list:
        target = decorator.func if isinstance(decorator, ast.Call) else decorator
        name = dotted_name(target) or ""
        if name.split(".")[-1] in ("njit", "jit", "vectorize", "guvectorize"):
            return True
    return False


def states_kernel_reason(node: ast.FunctionDef, lines: list[str]) -> bool:
    """True if the docstring of ``node`` or the comment block right above its first
    decorator contains KERNEL_REASON_MARKER."""
    docstring = ast.get_docstring(node) or ""
    if KERNEL_REASON_MARKER in docstring.lower():
        return True
    first = min([node.lineno] + [d.lineno for d in node.decorator_list]) - 2
    comment = []
    while first >= 0 and lines[first].lstrip().startswith("#"):
        comment.append(lines[first].lstrip("# ").lower())
        first -= 1
    return KERNEL_REASON_MARKER in " ".join(reversed(comment))


def long_functions(folder: Path, max_lines: int = MAX_FUNCTION_LINES) -> list[str]:
    """Functions under ``folder`` longer than ``max_lines`` lines (from ``def`` to the last
    line), except numba kernels that state why they are one function."""
    violations = []
    for path in python_files(folder):
        text = path.read_text()
        lines = text.splitlines()
        for node in ast.walk(ast.parse(text)):
            if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            n_lines = node.end_lineno - node.lineno + 1
            if n_lines <= max_lines:
                continue
            if is_numba_decorated(node) and states_kernel_reason(node, lines):
                continue
            violations.append(f"{path}:{node.lineno}: {node.name} has {n_lines} lines")
    return violations


# ---------------------------------------------------------------------------------------
# The project's source


def test_imports_follow_the_layers():
    assert layer_violations(REPO / PACKAGE) == []


def test_no_module_uses_another_modules_private_names():
    violations = []
    for folder in SCANNED_DIRS:
        violations += private_name_violations(REPO / folder, REPO / PACKAGE)
    assert violations == []


def test_no_file_is_too_long():
    violations = []
    for folder in SCANNED_DIRS:
        violations += long_files(REPO / folder)
    assert violations == []


def test_no_function_is_too_long():
    violations = []
    for folder in SCANNED_DIRS:
        violations += long_functions(REPO / folder)
    assert violations == []


# ---------------------------------------------------------------------------------------
# The checks on a synthetic tree with one violation of each kind


def write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


def synthetic_tree(root: Path) -> Path:
    """A package ``lola`` with one violation of each kind (and their allowed twins)."""
    package = root / PACKAGE
    write(package / "__init__.py", "")
    write(package / "robot" / "__init__.py", "")
    write(package / "robot" / "kinematics.py", "def _fk():\n    pass\n\n\ndef fk():\n    pass\n")
    write(package / "geometry" / "__init__.py", "")
    write(package / "geometry" / "polygon.py",
          "from lola.robot.kinematics import fk\n"        # downward: allowed
          "from lola.robot.kinematics import _fk\n"       # private import
          "from lola import planning\n")                  # upward (line 3)
    write(package / "planning" / "__init__.py", "")
    write(package / "planning" / "motion.py",
          "from lola.robot import kinematics\n"
          "import lola.robot.kinematics as kin\n"
          "x = kinematics.fk\n"                           # public read: allowed
          "y = kin._fk\n"                                 # private read (line 4)
          "def f():\n"
          "    from lola.stabilization import quintic\n"  # upward, inside a function
          "    return quintic\n")
    write(package / "stabilization" / "__init__.py", "")
    write(package / "stabilization" / "quintic.py", "import numpy\n")
    body = "".join(f"    x{i} = {i}\n" for i in range(MAX_FUNCTION_LINES))
    write(package / "control" / "__init__.py", "")
    write(package / "control" / "long.py",
          "from numba import njit\n\n\n"
          f"def too_long():\n{body}\n\n"                  # line 4, 121 lines
          f"@njit(cache=True)\ndef kernel_without_reason():\n{body}\n\n"
          "# One kernel: calls between compiled functions cost time.\n"
          f"@njit(cache=True)\ndef kernel_with_reason():\n{body}\n\n"
          f"@njit\ndef kernel_with_docstring():\n    \"\"\"One kernel: see above.\"\"\"\n{body}")
    write(package / "control" / "short.py", "x = 1\n" * MAX_FILE_LINES)
    write(package / "control" / "over.py", "x = 1\n" * (MAX_FILE_LINES + 1))
    write(root / "tests" / "test_x.py",
          "import lola.robot.kinematics\n"
          "def test():\n"
          "    lola.robot.kinematics._fk()\n")           # private read via the full name
    return package


def test_layer_check_reports_an_upward_import(tmp_path):
    package = synthetic_tree(tmp_path)
    violations = layer_violations(package)
    assert len(violations) == 2, violations
    assert "polygon.py:3: lola.geometry.polygon imports lola.planning" in violations[0]
    assert "motion.py:6: lola.planning.motion imports lola.stabilization" in violations[1]


def test_private_name_check_reports_imports_and_reads(tmp_path):
    package = synthetic_tree(tmp_path)
    violations = private_name_violations(package, package)
    assert len(violations) == 2, violations
    assert "polygon.py:2: imports _fk from lola.robot.kinematics" in violations[0]
    assert "motion.py:4: reads lola.robot.kinematics._fk" in violations[1]
    in_tests = private_name_violations(tmp_path / "tests", package)
    assert len(in_tests) == 1 and "test_x.py:3: reads lola.robot.kinematics._fk" in in_tests[0]


def test_file_length_check_reports_a_long_file(tmp_path):
    package = synthetic_tree(tmp_path)
    violations = long_files(package)
    assert len(violations) == 1 and "over.py" in violations[0], violations


def test_function_length_check_exempts_only_kernels_with_a_reason(tmp_path):
    package = synthetic_tree(tmp_path)
    violations = long_functions(package)
    assert len(violations) == 2, violations
    assert f"long.py:4: too_long has {MAX_FUNCTION_LINES + 1} lines" in violations[0]
    assert "kernel_without_reason" in violations[1]
