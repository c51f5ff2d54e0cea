"""Counts steps; do_step returns False (pythonfmu: fmi2Discard, terminated) once t >= stop_at."""
from pythonfmu import Fmi2Causality, Fmi2Variability, Fmi2Slave, Real, Integer


class Stopper(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.stop_at = 1e9
        self.n = 0
        self.register_variable(Real("stop_at", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Integer("n", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))

    def do_step(self, current_time, step_size):
        if current_time + step_size > self.stop_at + 1e-12:
            return False
        self.n += 1
        return True
