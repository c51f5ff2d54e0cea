"""One mass of a damped two-mass oscillator, as fmu-oscillator (the Rust test FMU) is, written
with pythonfmu: m x'' = -k x - cg v - kc (x - x_other) - c (v - v_other), stepped exactly with
the inputs held (y' = A y + b: y(t+h) = y* + e^{Ah} (y - y*), e^{Ah} by scaling and squaring).
Built with --handle-state, so the adaptive algorithm can roll it back."""
import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


def expm(a, h):
    """e^{A h} of a 2x2 matrix: scale below 1/2, Taylor to order 16, square back."""
    norm = max(abs(a[0][0]) + abs(a[0][1]), abs(a[1][0]) + abs(a[1][1])) * h
    s = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    sc = h / 2 ** s
    x = [[a[0][0] * sc, a[0][1] * sc], [a[1][0] * sc, a[1][1] * sc]]
    term = [[1.0, 0.0], [0.0, 1.0]]
    total = [[1.0, 0.0], [0.0, 1.0]]
    mul = lambda p, q: [[p[i][0] * q[0][j] + p[i][1] * q[1][j] for j in range(2)] for i in range(2)]
    for n in range(1, 17):
        term = [[e / n for e in row] for row in mul(term, x)]
        total = [[total[i][j] + term[i][j] for j in range(2)] for i in range(2)]
    for _ in range(s):
        total = mul(total, total)
    return total


class Oscillator(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.m, self.k, self.kc, self.c, self.cg = 1.0, 1.0, 1.0, 0.0, 0.0
        self.x0, self.v0 = 0.0, 0.0
        self.x_other, self.v_other = 0.0, 0.0
        self.x, self.v = 0.0, 0.0
        for name in ["m", "k", "kc", "c", "cg", "x0", "v0"]:
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("x_other", causality=Fmi2Causality.input))
        self.register_variable(Real("v_other", causality=Fmi2Causality.input))
        self.register_variable(Real("x", causality=Fmi2Causality.output))
        self.register_variable(Real("v", causality=Fmi2Causality.output))

    def exit_initialization_mode(self):
        self.x, self.v = self.x0, self.v0

    def do_step(self, current_time, step_size):
        kk = self.k + self.kc
        a = [[0.0, 1.0], [-kk / self.m, -(self.c + self.cg) / self.m]]
        xs = (self.kc * self.x_other + self.c * self.v_other) / kk
        e = expm(a, step_size)
        dx, dv = self.x - xs, self.v
        self.x = xs + e[0][0] * dx + e[0][1] * dv
        self.v = e[1][0] * dx + e[1][1] * dv
        return True
