"""Gain.py as an FMI 3.0 FMU (pythonfmu3): y = k * u (direct feedthrough); x integrates u with
the input held over the step."""
from pythonfmu3 import Fmi3Causality, Fmi3Variability, Fmi3Slave, Float64


class Gain3(Fmi3Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.k = 1.0
        self.u = 0.0
        self.x = 0.0
        self.register_variable(Float64("time", causality=Fmi3Causality.independent, variability=Fmi3Variability.continuous))
        self.register_variable(Float64("k", causality=Fmi3Causality.parameter, variability=Fmi3Variability.tunable))
        self.register_variable(Float64("u", causality=Fmi3Causality.input))
        self.register_variable(Float64("y", causality=Fmi3Causality.output, getter=lambda: self.k * self.u))
        self.register_variable(Float64("x", causality=Fmi3Causality.output))

    def do_step(self, current_time, step_size):
        self.x += step_size * self.u
        return True
