"""feedmix.compiled: an empty numba cache is seen as such (the first run says it compiles)."""

import os
import subprocess
import sys


def test_an_empty_numba_cache_is_not_filled_and_a_filled_one_is(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    script = ("from feedmix.compiled import kernels_cached\n"
              "from feedmix.fusion import kalman\n"
              "from feedmix import simulate\n"
              "print(kernels_cached())\n"
              "for k in (simulate._rk4_steps, kalman._forward, kalman._backward):\n"
              "    path = k._cache._cache_file._index_path\n"
              "    assert path.startswith(%r), path\n"
              "    os.makedirs(os.path.dirname(path), exist_ok=True)\n"
              "    open(path, 'wb').close()\n"   # an index as numba writes after a compile
              "print(kernels_cached())\n") % str(tmp_path)
    out = subprocess.run([sys.executable, "-c", "import os\n" + script], env=env, capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["False", "True"]
