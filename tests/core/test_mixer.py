import math

import numpy as np
import pytest

from uavcosim_fmus.core import mixer
from uavcosim_fmus.core.params import vehicle

V = vehicle("paper")


def test_mixer_rows_are_the_corrected_ones():
    M = np.array(mixer.mixer_matrix(l=V["l"], d=V["d"]))
    c = V["l"] * math.sqrt(2) / 2
    np.testing.assert_allclose(M[0], [1, 1, 1, 1])
    np.testing.assert_allclose(M[1], [c, -c, -c, c])
    np.testing.assert_allclose(M[2], [c, c, -c, -c])
    np.testing.assert_allclose(M[3], [V["d"], -V["d"], V["d"], -V["d"]])
    # equal forces give pure thrust: every torque row sums to zero
    np.testing.assert_allclose(M[1:].sum(axis=1), 0, atol=1e-18)


def test_forces_and_commands_round_trip_and_match_matrix_inverse():
    rng = np.random.default_rng(0)
    M = np.array(mixer.mixer_matrix(l=V["l"], d=V["d"]))
    for _ in range(100):
        cmd = rng.normal(size=4) * [1, 1e-3, 1e-3, 1e-4]
        f = mixer.forces_from_commands(*cmd, l=V["l"], d=V["d"])
        np.testing.assert_allclose(f, np.linalg.solve(M, cmd), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(mixer.commands_from_forces(f, l=V["l"], d=V["d"]), cmd, rtol=1e-12, atol=1e-15)


def test_hover_splits_thrust_equally():
    f = mixer.forces_from_commands(V["m"] * V["g"], 0, 0, 0, l=V["l"], d=V["d"])
    assert f == pytest.approx((V["m"] * V["g"] / 4,) * 4)


def test_rotor_speeds_and_relative_speed_from_forces():
    k_f = 4.72e-8
    f = (0.16, 0.15, 0.14, 0.155)
    w = mixer.rotor_speeds(f, k_f=k_f)
    assert w == pytest.approx(tuple(math.sqrt(fi / k_f) for fi in f))
    assert mixer.relative_rotor_speed(f, k_f=k_f) == pytest.approx(w[0] - w[1] + w[2] - w[3])
    # at hover all rotors spin equally: the relative speed vanishes
    assert mixer.relative_rotor_speed((0.15,) * 4, k_f=k_f) == pytest.approx(0.0, abs=1e-9)


def test_negative_force_is_clipped_to_zero_speed():
    assert mixer.rotor_speeds((-0.1, 0.0, 0.04, 0.01), k_f=1.0) == pytest.approx((0.0, 0.0, 0.2, 0.1))
