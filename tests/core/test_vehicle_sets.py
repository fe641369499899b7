"""The vehicle sets of fmus/params/vehicle.toml: [mambo_flight], the flight test's physical Mambo."""
import pytest

from uavcosim_fmus.core import params
from uavcosim_fmus.core.mixer import forces_from_commands
from uavcosim_fmus.core.motors import CMD_PER_NEWTON

PLANT_KEYS = {"m", "g", "k_t", "k_r", "l", "d", "I_R", "Ix", "Iy", "Iz", "k_f", "delta"}


def test_every_set_has_every_plant_parameter():
    for name in ("paper", "mambo", "mambo_flight"):
        assert set(params.vehicle(name)) == PLANT_KEYS, name


def test_mambo_flight_is_mathworks_mambo_with_table_1_drag():
    v = params.vehicle("mambo_flight")
    assert (v["m"], v["Ix"], v["Iy"], v["Iz"]) == (0.063, 5.82857e-5, 7.16914e-5, 1.0e-4)
    assert (v["l"], v["k_f"], v["I_R"]) == (0.0624, 4.72e-8, 1.0209e-7)
    assert v["d"] == pytest.approx(1.139e-10 / 4.72e-8, rel=1e-9)
    paper = params.vehicle("paper")
    assert (v["k_t"], v["k_r"]) == (paper["k_t"], paper["k_r"])
    assert (v["Ix"], v["Iy"], v["Iz"]) != (paper["Ix"], paper["Iy"], paper["Iz"])  # the model mismatch of the flight


def test_mambo_flight_hovers_at_command_237_and_0_1545_n_per_rotor():
    v = params.vehicle("mambo_flight")
    forces = forces_from_commands(v["m"] * v["g"], 0.0, 0.0, 0.0, l=v["l"], d=v["d"])
    assert forces == pytest.approx((0.1545,) * 4, abs=1e-4)
    assert [CMD_PER_NEWTON * f for f in forces] == pytest.approx([237.0] * 4, abs=1.0)


def test_an_unknown_set_names_the_file_and_the_sets():
    with pytest.raises(KeyError, match="vehicle.toml.*mambo_flight"):
        params.vehicle("mambo_flght")
