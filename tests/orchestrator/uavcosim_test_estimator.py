"""A small state estimator for the state_estimator role tests (bundled into a test FMU).

Not a filter worth flying: it reads MamboSensors' signal names and units and offers the role's
outputs, so that `uavcosim check --as state_estimator` has an FMU of ours to pass. Dead reckoning:
body rates from the gyro, altitude from the sonar, horizontal velocity from the flow, the rest
integrated over the step. No `pressure` input: the unit Pa is MamboSensors' addition to
uavcosim_fmus/components/units.py (the role lists pressure as optional, so it is not needed).
"""
from uavcosim_fmus.components.base import UavComponent

SENSORS = (("gyro_p", "rad/s"), ("gyro_q", "rad/s"), ("gyro_r", "rad/s"), ("accel_x", "m/s2"), ("accel_y", "m/s2"),
           ("accel_z", "m/s2"), ("sonar_alt", "m"), ("flow_vx", "m/s"), ("flow_vy", "m/s"))
STATE = (("x", "m"), ("y", "m"), ("z", "m"), ("vx", "m/s"), ("vy", "m/s"), ("vz", "m/s"),
         ("phi", "rad"), ("theta", "rad"), ("psi", "rad"), ("p", "rad/s"), ("q", "rad/s"), ("r", "rad/s"))


class ToyEstimator(UavComponent):
    description = "Test estimator: dead reckoning from MamboSensors' signals (tests of the state_estimator role)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name, unit in SENSORS:
            self.input(name, 0.0, unit, f"Sensor signal {name}")
        for name, unit in STATE:
            self.output(name, 0.0, unit, f"Estimated {name}", depends_on=())

    def step(self, t: float, h: float) -> None:
        self.p, self.q, self.r = self.gyro_p, self.gyro_q, self.gyro_r
        self.phi += h * self.p
        self.theta += h * self.q
        self.psi += h * self.r
        self.vx, self.vy = self.flow_vx, self.flow_vy
        self.x += h * self.vx
        self.y += h * self.vy
        self.vz = (self.sonar_alt - self.z) / h
        self.z = self.sonar_alt
