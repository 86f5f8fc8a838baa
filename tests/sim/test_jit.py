"""sim.jit: numba comes in only when compiled code first runs, with every marked helper."""

import os
import subprocess
import sys

from sim import jit


def test_nothing_imports_numba_until_a_build_runs():
    code = (
        "import sys; import sim.team_game, learning.kernel, learning.cli; "
        "print('numba' in sys.modules)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"


def test_a_build_calls_helpers_marked_before_and_after_numba_came_in():
    @jit.register_jitable
    def twice(x):
        return 2.0 * x

    def outer(x):
        return twice(x) + 1.0

    build = jit.compiled(outer)
    assert build.py_func is outer
    assert build(3.0) == 7.0  # numba registers twice before compiling outer

    @jit.register_jitable
    def thrice(x):  # marked once numba is in use: registered at once
        return 3.0 * x

    def later(x):
        return thrice(x) - twice(x)

    assert jit.compiled(later)(2.0) == 2.0
    assert build.dispatcher is build.dispatcher  # built once


def test_a_build_is_cached_under_the_key_in_force_where_it_was_defined(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "here"))

    def f(x):
        return x + 1

    build = jit.compiled(f)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "later"))
    assert build(1) == 2
    assert os.environ["NUMBA_CACHE_DIR"] == str(tmp_path / "later")  # restored after the build
    assert os.fspath(build.dispatcher._cache._cache_path).startswith(str(tmp_path / "here"))
