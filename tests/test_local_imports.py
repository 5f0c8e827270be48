"""The package's own modules are imported at module level, not inside functions.

``larynx_env/`` and ``agents/``, read with :mod:`ast`: an ``import`` or ``from ... import``
inside a function or method (at any depth) whose module is relative or under
``larynx_env`` / ``agents`` must be an entry of :data:`ALLOWED`. A function-local import
otherwise hides an import circle or an arrow back up the layers (``tests/test_layers.py``
counts it as an arrow all the same) and re-runs an import lookup at every call.

The one reason to keep such an import local is an optional dependency: the imported
module needs an extra (``torch``, ``stable_baselines3``, ...) at import time that the
importing module must load without (``import larynx_env`` and ``import agents`` stay
torch-free, see ``tests/test_envs.py`` and ``tests/test_inverse.py``). Each entry names
that dependency; the test checks that the imported module really imports it at its top
level, that the importing module does not, and that the import line says why
(``# optional: <dependency>``).
"""
from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("larynx_env", "agents")

#: (importing file, imported module) -> the optional dependency the imported module needs
ALLOWED = {
    ("agents/vec.py", "larynx_env.vector.sb3"): "stable_baselines3",   # the "native" VecEnv of SB3 runs
}
#: (file, function) whose source is shipped to a worker process (``inspect.getsource``)
#: that runs it against another checkout: its imports must be inside it
SHIPPED = {
    ("larynx_env/tools/bench_sim.py", "cases"),      # bench_sim --baseline: the old tree's workers
}


def _module_name(path: Path, root: Path) -> tuple[str, bool]:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        return ".".join(parts[:-1]), True
    return ".".join(parts), False


def _imported(node, mod: str, is_pkg: bool) -> list[str]:
    """The absolute module names an import statement names (``from . import x``: the package)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if not node.level:
        return [node.module]
    base = mod.split(".") if is_pkg else mod.split(".")[:-1]
    base = base[:len(base) - node.level + 1]
    return [".".join(base + ([node.module] if node.module else []))]


def local_package_imports(path: Path, root: Path = REPO) -> list[tuple[str, int, str]]:
    """``(file, line, imported module)`` of every function-local import of a package module."""
    mod, is_pkg = _module_name(path, root)
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = []
    for fn in ast.walk(tree):
        if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        if (path.relative_to(root).as_posix(), fn.name) in SHIPPED:
            continue
        for stmt in fn.body:
            for node in ast.walk(stmt):
                if not isinstance(node, (ast.Import, ast.ImportFrom)):
                    continue
                for name in _imported(node, mod, is_pkg):
                    if name.split(".")[0] in PACKAGES:
                        out.append((path.relative_to(root).as_posix(), node.lineno, name))
    return sorted(set(out))        # nested functions are walked twice


def all_local_package_imports(root: Path = REPO) -> list[tuple[str, int, str]]:
    out = []
    for pkg in PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            out += local_package_imports(path, root)
    return out


def _top_level_imports(path: Path) -> set[str]:
    """Top-level distribution names a module imports when it is imported (also in ``try``/``if``)."""
    names = set()

    def visit(body):
        for node in body:
            if isinstance(node, ast.Import):
                names.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                names.add(node.module.split(".")[0])
            elif isinstance(node, (ast.Try, ast.If)):
                visit(node.body)
                visit(node.orelse)
                for h in getattr(node, "handlers", ()):
                    visit(h.body)
    visit(ast.parse(path.read_text(encoding="utf-8")).body)
    return names


def _source(module: str, root: Path = REPO) -> Path:
    p = root.joinpath(*module.split("."))
    return p / "__init__.py" if p.is_dir() else p.with_suffix(".py")


FOUND = all_local_package_imports()


def test_the_scan_sees_the_packages():
    assert len(list((REPO / "larynx_env").rglob("*.py"))) > 40
    assert any(f == "agents/vec.py" for f, _, _ in FOUND)           # the allowed one is seen


def test_no_function_local_import_of_a_package_module():
    bad = [f"{f}:{line}: {m}" for f, line, m in FOUND if (f, m) not in ALLOWED]
    assert not bad, ("function-local imports of the package's own modules (move them to module "
                     "level, or add an optional-dependency entry to ALLOWED):\n" + "\n".join(bad))


def test_every_allowed_entry_is_used_and_justified():
    lines = {(f, m): line for f, line, m in FOUND}
    for (path, module), dep in ALLOWED.items():
        assert (path, module) in lines, f"{path}: no longer imports {module} locally; drop the ALLOWED entry"
        text = (REPO / path).read_text(encoding="utf-8").splitlines()[lines[path, module] - 1]
        assert f"# optional: {dep}" in text, f"{path}:{lines[path, module]}: say why: '# optional: {dep}'"
        assert dep in _top_level_imports(_source(module)), f"{module} does not import {dep} at its top level"
        assert dep not in _top_level_imports(REPO / path), f"{path} imports {dep} anyway: import {module} there"


def test_the_checker_finds_such_imports(tmp_path):
    """The scan is not vacuous: it finds what main had (nested, relative, absolute, methods)."""
    pkg = tmp_path / "larynx_env" / "envs"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("from . import config\n")
    src = pkg / "config.py"
    src.write_text("import numpy as np\nfrom ..constants import FS\n\n"
                   "def f():\n    import json\n    from ..registration import task_of\n"
                   "    def g():\n        import larynx_env.envs\n    return g\n\n"
                   "class C:\n    def m(self):\n        if self:\n            from .tasks import TASKS\n"
                   "        from . import features\n")
    found = local_package_imports(src, tmp_path)
    assert found == [("larynx_env/envs/config.py", 6, "larynx_env.registration"),
                     ("larynx_env/envs/config.py", 8, "larynx_env.envs"),
                     ("larynx_env/envs/config.py", 14, "larynx_env.envs.tasks"),
                     ("larynx_env/envs/config.py", 15, "larynx_env.envs")]
    assert local_package_imports(pkg / "__init__.py", tmp_path) == []


def test_every_shipped_function_is_shipped():
    """Each :data:`SHIPPED` function's source is really sent elsewhere by its module."""
    for path, name in SHIPPED:
        src = (REPO / path).read_text(encoding="utf-8")
        assert f"def {name}(" in src and f"inspect.getsource({name})" in src, (path, name)
