import math
import random

import numpy as np
import pytest

from uavcosim_fmus.core import rotations as R


def random_attitudes(n=200, seed=1):
    rng = random.Random(seed)
    for _ in range(n):
        yield (rng.uniform(-1.4, 1.4), rng.uniform(-1.4, 1.4), rng.uniform(-math.pi, math.pi))


def rot_x(a):
    return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])


def rot_y(a):
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


def rot_z(a):
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])


@pytest.mark.parametrize("att", list(random_attitudes()))
def test_J1_is_the_ZYX_rotation_and_orthonormal(att):
    J1 = np.array(R.body_to_inertial(*att))
    phi, theta, psi = att
    np.testing.assert_allclose(J1, rot_z(psi) @ rot_y(theta) @ rot_x(phi), atol=1e-12)
    np.testing.assert_allclose(J1 @ J1.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(J1) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(R.thrust_axis(*att), J1[:, 2], atol=1e-15)


def test_J1_third_row_is_the_corrected_one():
    phi, theta, psi = 0.3, -0.2, 1.1
    row = R.body_to_inertial(phi, theta, psi)[2]
    assert row == pytest.approx((-math.sin(theta), math.sin(phi) * math.cos(theta), math.cos(phi) * math.cos(theta)))


@pytest.mark.parametrize("att", list(random_attitudes(50, seed=2)))
def test_J2_maps_body_rates_to_euler_rates_and_inverse_round_trips(att):
    phi, theta, _ = att
    nu = np.array([0.3, -0.7, 1.2])
    J2 = np.array(R.euler_rate_matrix(phi, theta))
    np.testing.assert_allclose(R.euler_rates(phi, theta, *nu), J2 @ nu, atol=1e-12)
    back = R.body_rates_from_euler_rates(phi, theta, *(J2 @ nu))
    np.testing.assert_allclose(back, nu, atol=1e-10)


def test_J2_matches_numerical_derivative_of_the_rotation():
    # Independent check: R' = R [w]x for body rates w; the Euler rates of J2 must reproduce it.
    phi, theta, psi = 0.2, 0.4, -0.5
    w = np.array([0.5, -0.3, 0.8])
    d = np.array(R.euler_rates(phi, theta, *w))
    eps = 1e-6
    Rp = np.array(R.body_to_inertial(*(np.array([phi, theta, psi]) + eps * d)))
    Rm = np.array(R.body_to_inertial(*(np.array([phi, theta, psi]) - eps * d)))
    Rdot = (Rp - Rm) / (2 * eps)
    W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    np.testing.assert_allclose(Rdot, np.array(R.body_to_inertial(phi, theta, psi)) @ W, atol=1e-8)


def test_singularity_is_refused_with_a_message():
    with pytest.raises(R.EulerSingularityError, match="theta"):
        R.euler_rate_matrix(0.1, math.pi / 2)


def test_wrap_angle():
    assert R.wrap_angle(2 * math.pi + 0.1) == pytest.approx(0.1)
    assert R.wrap_angle(-math.pi - 0.1) == pytest.approx(math.pi - 0.1)
