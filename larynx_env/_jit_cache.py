"""numba's on-disk cache of this package, invalidated when any of its compiled sources changes.

numba keys a cached function by the source of its own file only. A compiled function
holds copies of the functions it calls (numba inlines those marked ``inline="always"``,
LLVM inlines small ones), so after an edit of a callee in another file (a ``git pull``
into an editable install, say), a caller's cache would still run the old callee. Here the
package's functions use numba's own cache locators with one change: their source stamp
also holds a digest of the package's compiled sources (:func:`compiled_sources`: the
modules that import numba and the package modules they import, whose values numba freezes
into the compiled code; a mention of numba in a docstring does not count). Any change there
invalidates every cached function of the package once (a full recompile, about a minute),
and a stale copy is never run.

:func:`install` registers the locators; ``larynx_env/__init__.py`` calls it before any
compiled function is defined. Other packages' functions are not affected, and neither is a
user's own choice of locators (``NUMBA_CACHE_LOCATOR_CLASSES``). The digest is computed
once per process, on the first cached function.

A cache that cannot be used never stops a run; it is bypassed with one warning
(:class:`CacheWarning`, one line naming the file or directory):

* a corrupt cache file (a truncated ``.nbc``, a garbage ``.nbi``: numba's own loader
  raises ``UnpicklingError``) is removed and its function recompiled, and the fresh
  result is saved in its place; where it cannot be removed, the function is compiled for
  this process only;
* a read-only install with no writable cache directory (``NUMBA_CACHE_DIR`` unset or
  unwritable, the package's ``__pycache__`` and the user-wide cache read-only; numba
  alone fails at import: "cannot cache function ...: no locator available") loads the
  compiled functions from the package's ``__pycache__`` (a complete cache there: no
  compilation at all) and compiles what is missing without saving it.
"""
from __future__ import annotations

import ast
import hashlib
import os
import re
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parent
_digest: str | None = None


def _module_level(tree: ast.Module):
    """The module-level statements of ``tree``, also those inside a module-level ``if``,
    ``try`` or ``with`` (not inside functions or classes)."""
    todo = list(tree.body)
    while todo:
        node = todo.pop()
        yield node
        for field in ("body", "orelse", "finalbody", "handlers"):
            if isinstance(node, (ast.If, ast.Try, ast.With)) or type(node).__name__ == "TryStar":
                for child in getattr(node, field, ()):
                    todo.extend(child.body if isinstance(child, ast.ExceptHandler) else [child])


def _is_numba(name: str | None) -> bool:
    return name is not None and (name == "numba" or name.startswith("numba."))


def _imports(tree: ast.Module, module: str, is_package: bool, package: str, known) -> tuple:
    """``(imports_numba, modules)`` of a parsed module ``module`` (dotted, relative to the
    package root; ``""`` for the root's ``__init__``): whether it imports numba at module
    level, and the package modules (of ``known``) it imports there: ``from .x import y``
    names ``x.y`` if that is a module, else ``x``."""
    uses_numba = False
    mods: set = set()
    here = module.split(".") if module else []
    base_pkg = here if is_package else here[:-1]
    for node in _module_level(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                uses_numba |= _is_numba(a.name)
                if a.name.startswith(package + "."):
                    mods.add(a.name[len(package) + 1:])
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                uses_numba |= _is_numba(node.module)
                if node.module is None or not (node.module == package or node.module.startswith(package + ".")):
                    continue
                parts = node.module.split(".")[1:]
            else:
                if node.level - 1 > len(base_pkg):
                    continue                       # above the package root
                parts = base_pkg[:len(base_pkg) - (node.level - 1)] + (node.module.split(".") if node.module else [])
            for a in node.names:
                sub = ".".join(parts + [a.name])
                mods.add(sub if sub in known else ".".join(parts))
    return uses_numba, mods


_DEFINITION = re.compile(rb"^(?:def |class |async def |@)", re.M)


def _parse_imports(data: bytes) -> ast.Module:
    """The module's statements up to its first top-level definition (where its imports
    are), or all of them if that prefix does not parse on its own."""
    m = _DEFINITION.search(data)
    if m is not None:
        try:
            return ast.parse(data[:m.start()])
        except (SyntaxError, ValueError):
            pass
    return ast.parse(data)


def compiled_sources(root: Path = ROOT) -> list:
    """The ``.py`` files under ``root`` (``__pycache__`` skipped) whose content a compiled
    function of the package can depend on, sorted: those that import numba at module level
    (``import numba``, ``from numba import njit``, also inside a module-level ``try``), and
    the package modules they import at module level, transitively (numba freezes their
    global values, ``layout``'s indices say, into the compiled code). A mention of numba in
    a docstring or comment, or an import inside a function, does not make a module one; a
    file that cannot be read or parsed counts (it cannot be told apart)."""
    files = {}
    for p in root.rglob("*.py"):
        if "__pycache__" in p.parts:
            continue
        rel = p.relative_to(root).with_suffix("").parts
        is_package = rel[-1] == "__init__"
        files[".".join(rel[:-1] if is_package else rel)] = (p, is_package)
    package = root.name
    graph: dict = {}

    def imports(name):
        p, is_package = files[name]
        try:
            data = p.read_bytes()
            uses_numba, mods = _imports(_parse_imports(data), name, is_package, package, files)
        except (OSError, SyntaxError, ValueError):
            return True, set()
        return uses_numba, {m for m in mods if m in files and m != name}

    todo = []
    for name, (p, _) in files.items():
        try:
            mentions = b"numba" in p.read_bytes()
        except OSError:
            mentions = True
        if mentions:
            uses_numba, graph[name] = imports(name)
            if uses_numba:
                todo.append(name)
    keep: set = set()
    while todo:
        m = todo.pop()
        if m in keep:
            continue
        keep.add(m)
        if m not in graph:
            graph[m] = imports(m)[1]
        todo.extend(graph[m])
    return sorted(files[m][0] for m in keep)


def sources_digest(root: Path = ROOT) -> str:
    """SHA-1 of the relative paths and contents of :func:`compiled_sources` under ``root``
    (sorted by path; an unreadable file counts by its path, so that the import never fails here)."""
    h = hashlib.sha1()
    for p in compiled_sources(root):
        try:
            data = p.read_bytes()
        except OSError:                          # unreadable: its name still counts
            data = b"numba: unreadable"
        h.update(p.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(data)
        h.update(b"\0")
    return h.hexdigest()


def package_digest() -> str:
    """:func:`sources_digest` of this package, computed once per process."""
    global _digest
    if _digest is None:
        _digest = sources_digest(ROOT)
    return _digest


def _inside(py_file) -> bool:
    try:
        return Path(py_file).resolve().is_relative_to(ROOT)
    except (OSError, ValueError):
        return False


class _PackageStampMixin:
    """A numba cache locator for this package's files whose source stamp also holds
    :func:`package_digest`."""

    @classmethod
    def from_function(cls, py_func, py_file):
        if not _inside(py_file):
            return None
        return super().from_function(py_func, py_file)

    def get_source_stamp(self):
        return super().get_source_stamp(), package_digest()


class _ReadOnlyInTreeMixin:
    """The package's ``__pycache__`` as a cache to load from even when it is not writable:
    the last of this package's locators (after the user's, the writable in-tree and the
    user-wide directories). Saving there fails with ``OSError``, which the tolerant
    ``save_overload`` turns into one :class:`CacheWarning`."""

    @classmethod
    def from_function(cls, py_func, py_file):
        if not (_inside(py_file) and os.path.exists(py_file)):
            return None
        return cls(py_func, py_file)           # no writability check (numba's from_function makes one)


class CacheWarning(UserWarning):
    """numba's cache of this package could not be used (corrupt or unwritable) and was bypassed."""


_warned: set = set()


def _warn_once(key, message: str, where) -> None:
    """One :class:`CacheWarning` per ``key`` and process, on one line located at ``where``."""
    if key in _warned:
        return
    _warned.add(key)
    warnings.warn_explicit(message, CacheWarning, str(where), 0)    # line 0: no source line printed


def _ours(cache) -> bool:
    impl = getattr(cache, "_impl", None)
    return isinstance(getattr(impl, "locator", None), _PackageStampMixin)


def _tolerant_load(load):
    """numba's ``Cache.load_overload``; for this package's functions a cache entry that
    cannot be loaded is removed (or, read-only, bypassed) and the function recompiled."""
    def load_overload(self, sig, target_context):
        if not _ours(self):
            return load(self, sig, target_context)
        try:
            return load(self, sig, target_context)
        except Exception as exc:               # UnpicklingError, EOFError, ... from numba's loader
            cache_file = self._cache_file
            index = Path(cache_file._index_path)
            try:
                index.unlink(missing_ok=True)  # the recompiled function starts a fresh index
                action = "removed its index; recompiling and saving it afresh"
            except OSError:
                self.disable()
                action = "cannot remove it (read-only); compiling without the cache in this process"
            reason = " ".join(f"{type(exc).__name__}: {exc}".split())
            _warn_once(("corrupt", str(index)),
                       f"larynx_env: corrupt numba cache of {self._py_func.__qualname__} in {index.parent} "
                       f"({reason}); {action}", index)
            return None
    load_overload.__wrapped__ = load
    return load_overload


def _tolerant_save(save):
    """numba's ``Cache.save_overload``; for this package's functions a cache that cannot be
    written (read-only, full, a corrupt index left in place) is skipped with one warning."""
    def save_overload(self, sig, data):
        if not _ours(self):
            return save(self, sig, data)
        try:
            return save(self, sig, data)
        except Exception as exc:
            self.disable()
            reason = " ".join(f"{type(exc).__name__}: {exc}".split())
            _warn_once(("unwritable", self._cache_path),
                       f"larynx_env: cannot write numba's cache in {self._cache_path} ({reason}); compiled "
                       "functions are not saved (set NUMBA_CACHE_DIR to a writable directory to keep them)",
                       self._cache_path)
    save_overload.__wrapped__ = save
    return save_overload


_installed: tuple = ()


def install() -> bool:
    """Put this package's locators in front of numba's (once). Returns whether they are in
    use; False if this numba has no such hooks (its default caching then applies)."""
    global _installed
    if _installed:
        return True
    try:
        from numba.core import caching

        def public_or_private(name):            # numba < 0.62 spells these with a leading underscore
            return getattr(caching, name, None) or getattr(caching, "_" + name)
        impl = public_or_private("CacheImpl")
        bases = [public_or_private(n) for n in ("UserProvidedCacheLocator", "InTreeCacheLocator",
                                                "UserWideCacheLocator")]
        cache = caching.Cache
        load, save = cache.load_overload, cache.save_overload
        classes = list(impl._locator_classes)
    except (ImportError, AttributeError):       # pragma: no cover - another numba layout
        return False
    # the user's cache directory (NUMBA_CACHE_DIR) first, then __pycache__, then the
    # user-wide directory: numba's own order; last __pycache__ read-only
    ours = tuple(type(f"Package{b.__name__}", (_PackageStampMixin, b), {"__module__": __name__}) for b in bases)
    read_only = type("PackageReadOnlyInTreeCacheLocator", (_ReadOnlyInTreeMixin, ours[1]), {"__module__": __name__})
    impl._locator_classes = [*ours, read_only, *classes]
    if not hasattr(load, "__wrapped__"):
        cache.load_overload = _tolerant_load(load)
        cache.save_overload = _tolerant_save(save)
    _installed = (*ours, read_only)
    return True
