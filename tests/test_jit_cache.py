"""numba's on-disk cache of the package is keyed by all of its compiled sources
(larynx_env._jit_cache): a cached caller never runs a stale copy of an edited callee."""
from __future__ import annotations

import textwrap

import larynx_env  # noqa: F401  (installs the locators)
from larynx_env import _jit_cache as J
from conftest import load_module


def test_package_functions_use_the_package_locators():
    from larynx_env.physics import kernel
    from larynx_env.vector import kernel as vkernel
    for f in (kernel.advance, vkernel.advance_block):      # (advance_blocks is a Python driver)
        loc = f._cache._impl.locator
        assert isinstance(loc, J._PackageStampMixin)
        stamp = loc.get_source_stamp()
        assert stamp[1] == J.package_digest() == J.sources_digest()


def test_digest_follows_numba_sources_only(tmp_path):
    (tmp_path / "a.py").write_text("import numba\n")
    (tmp_path / "b.py").write_text("x = 1\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "c.py").write_text("from numba import njit\n")
    d0 = J.sources_digest(tmp_path)
    (tmp_path / "b.py").write_text("x = 2\n")                 # no numba: not part of the digest
    (tmp_path / "__pycache__").mkdir()
    (tmp_path / "__pycache__" / "d.py").write_text("import numba\n")
    assert J.sources_digest(tmp_path) == d0
    (tmp_path / "sub" / "c.py").write_text("from numba import njit  # edited\n")
    d1 = J.sources_digest(tmp_path)
    assert d1 != d0
    (tmp_path / "sub" / "c.py").rename(tmp_path / "c.py")     # the same bytes under another path
    assert J.sources_digest(tmp_path) not in (d0, d1)


def test_digest_counts_compiled_sources_and_their_imports_only(tmp_path):
    """A module that only mentions numba (a docstring, a version report importing it in a
    function) is not a compiled source; a module a compiled one imports (its constants,
    frozen into the compiled code) is, also through a package and transitively."""
    (tmp_path / "__init__.py").write_text('"""A package; numba compiles its kernels."""\n')
    (tmp_path / "layout.py").write_text("from .sizes import N\nX = N + 1\n")
    (tmp_path / "sizes.py").write_text("N = 3\n")
    (tmp_path / "kern").mkdir()
    (tmp_path / "kern" / "__init__.py").write_text("")
    (tmp_path / "kern" / "k.py").write_text(
        "import math\ntry:\n    import numba\nexcept ImportError:\n    numba = None\n"
        "from .. import layout as L\n\n\ndef f():\n    return L.X\n")
    (tmp_path / "api.py").write_text('"""Steps the numba kernels."""\nfrom .kern.k import f\n\n\n'
                                     'def versions():\n    import numba\n    return numba.__version__\n')
    d0 = J.sources_digest(tmp_path)
    (tmp_path / "__init__.py").write_text('"""A package; numba compiles its kernels (edited)."""\n')
    (tmp_path / "api.py").write_text('"""Steps the numba kernels (edited)."""\nfrom .kern.k import f\n')
    assert J.sources_digest(tmp_path) == d0
    found = [p.relative_to(tmp_path).as_posix() for p in J.compiled_sources(tmp_path)]
    assert found == ["kern/k.py", "layout.py", "sizes.py"]
    (tmp_path / "sizes.py").write_text("N = 4\n")
    d1 = J.sources_digest(tmp_path)
    assert d1 != d0
    (tmp_path / "kern" / "k.py").write_text("import numba\n\n\ndef f():\n    return 2\n")
    assert J.sources_digest(tmp_path) not in (d0, d1)
    # layout.py (and sizes.py) no longer imported by a compiled module: not counted
    assert [p.name for p in J.compiled_sources(tmp_path)] == ["k.py"]


def test_compiled_sources_of_the_package():
    names = {p.relative_to(J.ROOT).as_posix() for p in J.compiled_sources()}
    assert {"physics/kernel.py", "vector/kernel.py", "envs/features.py", "layout.py", "constants.py"} <= names
    # these mention numba, but only in prose or in a function-local import
    assert not names & {"__init__.py", "contracts.py", "vector/env.py", "vector/profile.py", "_jit_cache.py"}


_SOURCE = textwrap.dedent("""
    from numba import njit

    @njit(cache=True)
    def f(x):
        return x + 1.0
""")


def test_a_changed_digest_invalidates_the_cache(tmp_path, monkeypatch):
    """The file of a cached function is unchanged, another compiled source changed (the
    digest): the cache is not used and the function is compiled again."""
    path = tmp_path / "jitmod.py"
    path.write_text(_SOURCE)
    monkeypatch.setattr(J, "ROOT", tmp_path.resolve())       # tmp_path plays the package
    monkeypatch.setattr(J, "_digest", "digest-A")
    m1 = load_module(path, "jitmod_a1")
    assert isinstance(m1.f._cache._impl.locator, J._PackageStampMixin)
    assert m1.f(1.0) == 2.0
    assert m1.f.stats.cache_misses and not m1.f.stats.cache_hits       # compiled and saved
    m2 = load_module(path, "jitmod_a2")
    assert m2.f(1.0) == 2.0
    assert m2.f.stats.cache_hits and not m2.f.stats.cache_misses       # loaded: same digest
    monkeypatch.setattr(J, "_digest", "digest-B")
    m3 = load_module(path, "jitmod_b")
    assert m3.f(1.0) == 2.0
    assert m3.f.stats.cache_misses and not m3.f.stats.cache_hits       # the stale entry is not used


def test_functions_outside_the_package_keep_numba_locators(tmp_path):
    path = tmp_path / "othermod.py"
    path.write_text(_SOURCE)
    m = load_module(path, "othermod")
    assert not isinstance(m.f._cache._impl.locator, J._PackageStampMixin)
    assert m.f(1.0) == 2.0


def test_install_is_idempotent():
    from numba.core import caching
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl")
    before = list(impl._locator_classes)
    assert J.install() is True
    assert list(impl._locator_classes) == before
    assert sum(isinstance(c, type) and issubclass(c, J._PackageStampMixin) for c in before) == 4
    from larynx_env.physics import kernel
    assert J._inside(kernel.__file__) and not J._inside(__file__)


def test_an_unreadable_source_does_not_break_the_import(tmp_path, monkeypatch):
    (tmp_path / "a.py").write_text("import numba\n")
    (tmp_path / "b.py").write_text("import numba  # b\n")
    d0 = J.sources_digest(tmp_path)
    real = type(tmp_path).read_bytes

    def read_bytes(self):
        if self.name == "b.py":
            raise PermissionError(13, "Permission denied")
        return real(self)
    monkeypatch.setattr(type(tmp_path), "read_bytes", read_bytes)
    d1 = J.sources_digest(tmp_path)
    assert isinstance(d1, str) and d1 != d0
