"""lola.rotations against Drake's rotation classes."""

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis, Quaternion
from pydrake.math import RotationMatrix

from lola.rotations import matrix_to_quaternion, quaternion_to_matrix, rotation_vector_to_matrix


def test_quaternion_to_matrix_normalises_and_matches_drake():
    rng = np.random.default_rng(7)
    for _ in range(200):
        q = rng.standard_normal(4) * rng.uniform(0.1, 10.0)
        R = quaternion_to_matrix(q)
        R_drake = RotationMatrix(Quaternion(q / np.linalg.norm(q))).matrix()
        np.testing.assert_allclose(R, R_drake, atol=1e-14)
        np.testing.assert_allclose(matrix_to_quaternion(R) * np.sign(q[0]),
                                   q / np.linalg.norm(q), atol=1e-12)


@pytest.mark.parametrize("q", [[np.nan, 0, 0, 0], [0, 0, 0, 0], [np.inf, 1, 0, 0]])
def test_quaternion_to_matrix_rejects_non_finite_or_zero(q):
    assert quaternion_to_matrix(np.array(q, dtype=float)) is None


def test_rotation_vector_to_matrix_matches_drake():
    rng = np.random.default_rng(8)
    for _ in range(100):
        theta = rng.standard_normal(3)
        angle = np.linalg.norm(theta)
        R_drake = RotationMatrix(AngleAxis(angle, theta / angle)).matrix()
        np.testing.assert_allclose(rotation_vector_to_matrix(theta), R_drake, atol=1e-14)
    np.testing.assert_array_equal(rotation_vector_to_matrix(np.zeros(3)), np.eye(3))
