"""fmpy's `relative_tolerance` reaches rotor.fmu's integrator (issue 16, item 4): the FMU maps
fmi2SetupExperiment's tolerance (toleranceDefined) to `rtol`; without one (fmpy's default for a
co-simulation FMU whose DefaultExperiment gives none), `rtol` keeps its value."""
from fmpy import simulate_fmu

from conftest import fmu_path

START = {"drive.torque": 0.0338, "vx0": 0.5, "pin.count": 0}


def run(**kw):
    return simulate_fmu(fmu_path("rotor"), stop_time=0.3, output_interval=1e-3, start_values=dict(START),
                        output=["x", "omega"], **kw)


def test_fmpy_relative_tolerance_is_the_rotor_rtol():
    default = run()
    same = run(relative_tolerance=1e-8)
    loose = run(relative_tolerance=1e-4)
    assert (same["x"] == default["x"]).all() and (same["omega"] == default["omega"]).all()
    assert (loose["x"] != default["x"]).any(), "relative_tolerance 1e-4 did not reach the integrator"
    assert abs(loose["omega"][-1] - default["omega"][-1]) < 2e-2 * abs(default["omega"][-1])
    # An rtol given as a start value (set after fmi2SetupExperiment) takes precedence.
    explicit = simulate_fmu(fmu_path("rotor"), stop_time=0.3, output_interval=1e-3,
                            start_values=dict(START, rtol=1e-8), output=["x", "omega"], relative_tolerance=1e-4)
    assert (explicit["x"] == default["x"]).all()
