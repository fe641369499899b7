import math

import pytest

from uavcosim_fmus.core.position_pd import position_pd
from uavcosim_fmus.core.rotations import thrust_axis

M, G = 0.063, 9.8
ZERO = (0.0, 0.0, 0.0)


def pd(**kw):
    args = dict(pos_ref=ZERO, vel_ref=ZERO, acc_ref=ZERO, psi_ref=0.0, pos=ZERO, vel=ZERO, att=ZERO,
                m=M, g=G, k_t=0.0, Kp=(1.0, 1.0, 1.0), Kd=(1.0, 1.0, 1.0))
    args.update(kw)
    return position_pd(**args)


def test_hover_thrust_is_mg_and_level():
    assert pd() == pytest.approx((M * G, 0.0, 0.0, 0.0))


def test_hand_computed_case():
    # errors: p_ref - p = (0.5, -0.2, 0.1), v_ref - v = (0.1, 0, -0.3), a_ref = (0.05, 0, 0), Kp = (2,1,1), Kd = (1,3,1)
    out = pd(pos_ref=(1.0, 0.0, 1.1), pos=(0.5, 0.2, 1.0), vel_ref=(0.1, 0.0, 0.0), vel=(0.0, 0.0, 0.3),
             acc_ref=(0.05, 0.0, 0.0), Kp=(2.0, 1.0, 1.0), Kd=(1.0, 3.0, 1.0), psi_ref=0.3, att=(0.05, -0.1, 0.2))
    ax = 0.05 + 1.0 * 0.1 + 2.0 * 0.5            # 1.15
    ay = 0.0 + 3.0 * 0.0 + 1.0 * (-0.2)          # -0.2
    az = 0.0 + 1.0 * (-0.3) + 1.0 * 0.1 + G      # 9.6
    b3 = (math.cos(0.05) * math.sin(-0.1) * math.cos(0.2) + math.sin(0.05) * math.sin(0.2),
          math.cos(0.05) * math.sin(-0.1) * math.sin(0.2) - math.sin(0.05) * math.cos(0.2),
          math.cos(0.05) * math.cos(-0.1))
    thrust = M * (ax * b3[0] + ay * b3[1] + az * b3[2])
    norm = math.sqrt(ax ** 2 + ay ** 2 + az ** 2)
    phi = math.asin((ax * math.sin(0.3) - ay * math.cos(0.3)) / norm)
    theta = math.atan((ax * math.cos(0.3) + ay * math.sin(0.3)) / az)
    assert out == pytest.approx((thrust, phi, theta, 0.3), rel=1e-14)


def test_desired_attitude_points_thrust_along_the_demanded_acceleration():
    for psi in (0.0, 0.7, -2.0):
        thrust, phi, theta, _ = pd(pos_ref=(0.3, -0.4, 0.2), psi_ref=psi)
        a = (0.3, -0.4, 0.2 + G)
        b3 = thrust_axis(phi, theta, psi)
        norm = math.sqrt(sum(x * x for x in a))
        assert b3 == pytest.approx(tuple(x / norm for x in a), abs=1e-12)


def test_translational_drag_is_compensated_with_measured_velocity():
    k_t = 0.01
    thrust, *_ = pd(vel=(0.0, 0.0, 0.5), Kd=(0.0, 0.0, 0.0), k_t=k_t)
    assert thrust == pytest.approx(M * (G + k_t / M * 0.5))
