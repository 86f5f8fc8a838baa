"""sim.util.jit: numba comes in only when compiled code first runs, with every marked helper."""

import os
import subprocess
import sys

from sim.util import jit


def test_nothing_imports_numba_until_a_build_runs():
    code = (
        "import sys; import sim.team.game, learning.kernels.pair, learning.cli; "
        "print('numba' in sys.modules)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"


def test_numba_loads_without_scipy_and_scipy_still_imports_after():
    # Numba's BLAS probe would import scipy.linalg (a third of a second); it is refused while
    # numba loads, and only then: SciPy's linear algebra works afterwards as usual.
    code = (
        "import sys, numpy as np\n"
        "from sim.core.backend import KinematicBackend\n"
        "from sim.core.config import GameConfig\n"
        "from sim.core.game import play_game\n"
        "from sim.core.policies import FixedInvader, Guard\n"
        "c = GameConfig()\n"
        "def game(compiled):\n"
        "    i, g = FixedInvader(c, 'ne', compiled), Guard(c, 'optimal', compiled)\n"
        "    return play_game(KinematicBackend(c), i, g, (5, 5, 0), (5, 25, 0)).payoff\n"
        "assert game(True) == game(False)\n"
        "assert 'numba' in sys.modules and 'scipy.linalg' not in sys.modules\n"
        "assert 'scipy.linalg.cython_blas' not in sys.modules\n"
        "from scipy.linalg import solve_discrete_are\n"
        "import scipy.linalg.cython_blas\n"
        "x = solve_discrete_are(np.eye(1), np.eye(1), np.eye(1), np.eye(1))\n"
        "assert abs(x[0, 0] - (1 + 5 ** 0.5) / 2) < 1e-12\n"
    )
    subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)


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
