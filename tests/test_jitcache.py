"""Numba's on-disk cache is checked against all compiled sources of the package."""

from __future__ import annotations

import shutil

from quad_env import jitcache, program, tasks
from quad_env import kernel as K


def test_cached_functions_carry_the_package_stamp():
    assert jitcache.CACHE  # this numba has the locator hook
    for fn in (K.law, K.law_stage, tasks.observe_row, program.post_batch):
        locator = fn._cache._impl._locator
        assert getattr(locator, "quad_env_stamped", False), fn
        assert locator.get_source_stamp() == jitcache.package_stamp()


def test_stamp_changes_with_any_compiled_source(tmp_path, monkeypatch):
    for name in jitcache.SOURCES:
        shutil.copy(jitcache.PKG / name, tmp_path / name)
    monkeypatch.setattr(jitcache, "PKG", tmp_path)
    jitcache.package_stamp.cache_clear()
    try:
        before = jitcache.package_stamp()
        path = tmp_path / "kernel.py"  # a change to the law alone must invalidate vector.py's cache too
        path.write_text(path.read_text() + "\n# edited\n")
        jitcache.package_stamp.cache_clear()
        assert jitcache.package_stamp() != before
    finally:
        monkeypatch.undo()
        jitcache.package_stamp.cache_clear()


def test_every_module_with_compiled_code_is_a_stamped_source():
    """A module that defines compiled functions (helpers inline across files) must feed the stamp,
    or an edit to it alone would leave stale machine code in its callers' caches."""
    marks = ("K.jit", "K.inline", "@jit", "@inline", "numba.njit", "numba.cfunc", "inline(")
    compiled = {p.name for p in jitcache.PKG.glob("*.py") if any(m in p.read_text() for m in marks)}
    assert compiled - {"jitcache.py"} <= set(jitcache.SOURCES)
