"""The head camera's settings and sensor model (lola.perception.camera): the noise grows
with the depth squared, dropouts at the share asked for, no-return pixels kept, a bad
setting a ScenarioError naming its field."""

import numpy as np
import pytest

from lola.perception.camera import X_HC_camera, add_depth_noise
from lola.scenario import ScenarioError, load_scenario


def test_noise_grows_with_the_depth_squared_and_dropouts_take_their_share():
    rng = np.random.default_rng(0)
    depth = np.full((400, 400), 1.0, dtype=np.float32)
    depth[:200] = 2.0
    depth[0, :10] = np.inf
    depth[1, :10] = np.nan
    noisy = add_depth_noise(depth, 0.002, 0.0, rng)
    near, far = noisy[200:] - 1.0, noisy[2:200] - 2.0
    assert np.std(near) == pytest.approx(0.002, rel=0.05)
    assert np.std(far) == pytest.approx(0.008, rel=0.05)  # 0.002 * 2^2
    assert np.all(np.isinf(noisy[0, :10])) and np.all(np.isnan(noisy[1, :10]))
    dropped = add_depth_noise(depth, 0.0, 0.1, rng)
    assert np.mean(dropped[2:] == 0.0) == pytest.approx(0.1, abs=0.01)


def test_the_camera_looks_along_the_heads_x_axis_pitched_down():
    X = X_HC_camera(40.0)
    R = X[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    z_C = R[:, 2]  # the optical axis in the head frame
    assert np.degrees(np.arctan2(-z_C[2], z_C[0])) == pytest.approx(40.0)
    assert R[:, 0] @ [0.0, -1.0, 0.0] == pytest.approx(1.0)  # image x to the head's right
    assert X[0, 3] > 0.07  # in front of the head box (half depth 0.075 m)


@pytest.mark.parametrize("text, field", [
    ("{perception: {source: eyes}}", "perception.source"),
    ("{perception: {camera: {width: 2}}}", "perception.camera.width"),
    ("{perception: {camera: {range_m: [2.0, 1.0]}}}", "perception.camera.range_m"),
    ("{perception: {odometry_drift_m_per_s: [0.1]}}", "perception.odometry_drift_m_per_s"),
])
def test_a_bad_perception_setting_names_its_field(text, field):
    with pytest.raises(ScenarioError, match=field.replace(".", r"\.")):
        load_scenario(text=text)
