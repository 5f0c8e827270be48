"""numba's on-disk cache of this package, invalidated when any of its compiled sources changes.

numba keys a cached function by the source of its own file only. A compiled function
holds copies of the functions it calls (numba inlines those marked ``inline="always"``,
LLVM inlines small ones), so after an edit of a callee in another file (a ``git pull``
into an editable install, say), a caller's cache would still run the old callee. Here the
package's functions use numba's own cache locators with one change: their source stamp
also holds a digest of every source file of the package that uses numba. Any change there
invalidates every cached function of the package once (a full recompile, about a minute),
and a stale copy is never run.

:func:`install` registers the locators; ``larynx_env/__init__.py`` calls it before any
compiled function is defined. Other packages' functions are not affected, and neither is a
user's own choice of locators (``NUMBA_CACHE_LOCATOR_CLASSES``). The digest is computed
once per process, on the first cached function.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent
_digest: str | None = None


def sources_digest(root: Path = ROOT) -> str:
    """SHA-1 of the relative paths and contents of the ``.py`` files under ``root`` that
    mention numba (sorted by path; ``__pycache__`` skipped; an unreadable file counts by its
    path, so that the import never fails here)."""
    h = hashlib.sha1()
    for p in sorted(root.rglob("*.py")):
        if "__pycache__" in p.parts:
            continue
        try:
            data = p.read_bytes()
        except OSError:                          # unreadable: its name still counts
            data = b"numba: unreadable"
        if b"numba" not in data:
            continue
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
        classes = list(impl._locator_classes)
    except (ImportError, AttributeError):       # pragma: no cover - another numba layout
        return False
    # the user's cache directory (NUMBA_CACHE_DIR) first, then __pycache__, then the
    # user-wide directory: numba's own order
    ours = tuple(type(f"Package{b.__name__}", (_PackageStampMixin, b), {"__module__": __name__}) for b in bases)
    impl._locator_classes = [*ours, *classes]
    _installed = ours
    return True
