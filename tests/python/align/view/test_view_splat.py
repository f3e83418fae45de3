"""The C++ z-buffer splat (cpp/src/view/splat.cpp) against its numpy reference: bit for bit."""

import numpy as np
import pytest

from egohumanoid.align.view import reproject
from egohumanoid.native import view as native_view

pytestmark = pytest.mark.skipif(
    not native_view.available(), reason="the C++ library is not built (make build): the native splat is not tested"
)


def _random_move(rng, scale):
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rng.normal(0.0, 0.2 * scale, 3)).as_matrix()
    T[:3, 3] = rng.normal(0.0, 0.3 * scale, 3)
    return T


@pytest.mark.parametrize("seed", range(6))
def test_native_splat_equals_the_numpy_reference_bit_for_bit(seed):
    # a head camera into a 224x224 robot camera (decimated, or supersampled when the
    # move magnifies), random depth with invalid, NaN and behind-the-camera points, moves that
    # push points out of the image: image, mask and depth identical
    rng = np.random.default_rng(seed)
    h, w = 180, 320  # a head camera's 640x360 at half size (the test's time)
    K_src = np.array([[155.9, 0.0, 159.5], [0.0, 155.9, 89.5], [0.0, 0.0, 1.0]])
    f = 97.0 * (0.5, 1.0, 2.0)[seed % 3]  # coarser (decimated), equal, and a zoom that needs supersampling
    K_dst = np.array([[f, 0.0, 111.5], [0.0, f, 111.5], [0.0, 0.0, 1.0]])
    rgb = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    depth = rng.uniform(0.2, 4.0, (h, w)).astype(np.float32)
    depth[rng.random((h, w)) < 0.05] = 0.0
    depth[rng.random((h, w)) < 0.01] = np.nan
    depth[rng.random((h, w)) < 0.01] = -1.0
    T = _random_move(rng, 0.5 + seed / 6)
    got = reproject(rgb, depth, K_src, T, K_dst, (224, 224), return_depth=True, backend="native")
    ref = reproject(rgb, depth, K_src, T, K_dst, (224, 224), return_depth=True, backend="numpy")
    assert got[1].any()
    for a, b in zip(got, ref):
        np.testing.assert_array_equal(a, b)
