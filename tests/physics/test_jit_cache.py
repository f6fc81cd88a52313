"""Without a writable numba cache location, omnid.physics compiles uncached and warns once."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

from omnid.physics import MODE_SPEED, RobotParams, Robots, body_to_motor_radps

# Every numba cache locator probes its directory with ensure_cache_path (makedirs, then a
# temporary file); on a read-only tree that raises PermissionError and the locator declines.
# The child makes that probe fail for all locators, as a read-only install without a
# writable home does, then imports omnid.physics and runs the kernel.
_CHILD = """
import json, warnings
import numba.core.caching as caching

def read_only(self):
    raise PermissionError(13, "Read-only file system", self.get_cache_path())

caching._CacheLocator.ensure_cache_path = read_only
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    import omnid.physics as ph
    from omnid.physics.jit import NumbaCacheWarning
    p = ph.RobotParams()
    r = ph.Robots(p)
    r.mode[:] = ph.MODE_SPEED
    r.target_motor_radps[:] = ph.body_to_motor_radps(p, 2.0, 0.0, 0.0)
    r.tick(200)
print(json.dumps({
    "warnings": [str(w.message) for w in caught if issubclass(w.category, NumbaCacheWarning)],
    "others": [str(w.message) for w in caught if not issubclass(w.category, NumbaCacheWarning)],
    "x_m": float(r.x_m[0]),
    "vx_mps": float(r.vx_mps[0]),
}))
"""


def test_import_without_a_writable_cache_compiles_uncached_and_warns_once() -> None:
    out = subprocess.run(
        [sys.executable, "-c", _CHILD], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert len(got["warnings"]) == 1, got
    assert "NUMBA_CACHE_DIR" in got["warnings"][0]
    assert "no locator available" in got["warnings"][0]
    # the uncached kernel computes what the cached one does, bit for bit
    p = RobotParams()
    r = Robots(p)
    r.mode[:] = MODE_SPEED
    r.target_motor_radps[:] = body_to_motor_radps(p, 2.0, 0.0, 0.0)
    r.tick(200)
    assert r.vx_mps[0] > 0.1
    assert (got["x_m"], got["vx_mps"]) == (float(r.x_m[0]), float(r.vx_mps[0]))
    assert np.isfinite(got["x_m"])


_BLAS_CHILD = """
import json, sys
import omnid.physics as ph
r = ph.Robots(ph.RobotParams())
r.tick(10)
before = "scipy.linalg" in sys.modules
import scipy.linalg
print(json.dumps({"before": before, "solve": float(scipy.linalg.solve([[2.0]], [1.0])[0])}))
"""


def test_running_the_kernel_leaves_scipy_linalg_unimported_and_importable() -> None:
    """numba's BLAS probe (an import of scipy.linalg) is skipped; scipy works afterwards."""
    done = subprocess.run(
        [sys.executable, "-c", _BLAS_CHILD], capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert out == {"before": False, "solve": 0.5}
