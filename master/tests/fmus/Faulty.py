"""Counts time; raises (fmi2Error) once t reaches fail_at; kills its host process with abort()
once t reaches abort_at (a crashing binary, as far as the master can tell)."""
import os
from pythonfmu import Fmi2Causality, Fmi2Variability, Fmi2Slave, Real, Integer, Boolean, String


class Faulty(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.fail_at = 1e9
        self.abort_at = 1e9
        self.t = 0.0
        self.count = 0
        self.flag = False
        self.label = "a"
        self.u = 0.0
        self.register_variable(Real("fail_at", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("abort_at", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Integer("count", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Boolean("flag", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(String("label", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("t", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        if current_time + step_size >= self.abort_at - 1e-12:
            os.abort()
        if current_time + step_size >= self.fail_at - 1e-12:
            raise RuntimeError(f"deliberate failure at t = {current_time + step_size}")
        self.t = current_time + step_size
        return True
