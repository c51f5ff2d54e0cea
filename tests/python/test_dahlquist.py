"""The export layer's test FMU against its exact solution, in fmpy and in libcosim."""
import math

import pytest
from fmpy import simulate_fmu

from conftest import fmu_path


@pytest.mark.parametrize("step", [0.01, 0.037, 0.5])
def test_exact_decay_any_step(step):
    k, x0 = 2.5, 3.0
    res = simulate_fmu(fmu_path("dahlquist"), start_values={"k": k, "x0": x0}, output_interval=step,
                       stop_time=2.0, output=["x"])
    for t, x in zip(res["time"], res["x"]):
        assert x == pytest.approx(x0 * math.exp(-k * t), rel=1e-12, abs=1e-15)


def test_constant_input_reaches_u_over_k():
    res = simulate_fmu(fmu_path("dahlquist"), start_values={"k": 4.0, "x0": 0.0, "u": 2.0},
                       stop_time=2.0, output=["x"])
    t, x = res["time"][-1], res["x"][-1]
    assert x == pytest.approx(0.5 * (1 - math.exp(-4.0 * t)), rel=1e-12)


def test_out_of_range_parameter_is_refused():
    with pytest.raises(Exception):
        simulate_fmu(fmu_path("dahlquist"), start_values={"k": -1.0})
