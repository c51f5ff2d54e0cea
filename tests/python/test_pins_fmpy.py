"""pins.fmu under fmpy: the stepper staircase, identical values whatever the communication step,
retraction, reversal, length control and lost steps (issue 4)."""
import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import fmu_path

STEP = 1.25e-3 * 1.8 / 360.0  # lead x step angle / full turn = 6.25 um


def run(step, stop, start_values=None, inputs=None, outputs=None):
    return simulate_fmu(fmu_path("pins"), output_interval=step, stop_time=stop,
                        start_values=start_values or {}, input=inputs,
                        output=outputs or ["pin[1].protrusion", "pin[1].steps", "pin[4].steps",
                                           "inserted", "done", "moving", "pin[1].lost_steps",
                                           "pin[2].lost_steps"])


def command_table(*points):
    """Piecewise-constant integer command: [(t, command), ...]."""
    return np.array(list(points), dtype=[("time", np.float64), ("command", np.int32)])


def test_insertion_takes_280_steps_and_2_80_s():
    r = run(0.01, 3.0, inputs=command_table((0.0, 1), (3.0, 1)))
    # 1.1 L_min = 1.74859 mm -> ceil(279.77) = 280 steps at 100 pulses/s
    i279, i280 = (int(np.argmin(np.abs(r["time"] - t))) for t in (2.79, 2.8))
    assert r["pin[1].steps"][i279] == 279 and not r["inserted"][i279]
    assert r["pin[1].steps"][i280] == 280 and r["pin[4].steps"][i280] == 280
    assert r["inserted"][i280] and r["done"][i280] and not r["moving"][i280]
    assert r["pin[1].protrusion"][-1] == pytest.approx(280 * STEP, rel=1e-12)


@pytest.mark.parametrize("step", [1e-3, 7e-3, 50e-3])
def test_staircase_is_exact_at_every_communication_step(step):
    r = run(step, 3.5, inputs=command_table((0.0, 1), (3.5, 1)))
    for t, p, n in zip(r["time"], r["pin[1].protrusion"], r["pin[1].steps"]):
        k = min(int(np.floor(t * 100 + 1e-6)), 280)  # pulses at k / 100 s, first at 0.01 s
        assert n == k, t
        assert p == pytest.approx(k * STEP, rel=1e-12, abs=1e-15)


def test_common_instants_agree_between_steps():
    runs = {h: run(h, 3.5, inputs=command_table((0.0, 1), (3.5, 1))) for h in (1e-3, 7e-3, 50e-3)}
    common = [0.35 * k for k in range(11)]  # multiples of 1, 7 and 50 ms
    def at(r, t):
        return r["pin[1].steps"][int(np.argmin(np.abs(r["time"] - t)))]
    for t in common:
        assert at(runs[1e-3], t) == at(runs[7e-3], t) == at(runs[50e-3], t), t


def test_retract_and_reversal():
    r = run(0.01, 7.0, inputs=command_table((0.0, 1), (3.0, -1), (7.0, -1)))
    i3, i58, i59 = (int(np.argmin(np.abs(r["time"] - t))) for t in (3.0, 5.79, 5.8))
    assert r["pin[1].steps"][i3] == 280
    assert r["pin[1].steps"][i58] == 1 and r["pin[1].steps"][i59] == 0  # 280 pulses back
    # reversal mid-way: insert for 1 s (100 steps), retract: back at 0 one second later
    r = run(0.01, 3.0, inputs=command_table((0.0, 1), (1.0, -1), (3.0, -1)))
    i1, i2 = (int(np.argmin(np.abs(r["time"] - t))) for t in (1.0, 2.0))
    assert r["pin[1].steps"][i1] == 100 and r["pin[1].steps"][i2] == 0


def test_length_control_to_per_pin_targets():
    targets = {"pin[1].target": 1e-3, "pin[2].target": 0.5e-3, "pin[3].target": 0.0, "pin[4].target": 6e-3}
    r = run(0.01, 10.0, start_values={"mode": 1, **targets},
            outputs=[f"pin[{i}].steps" for i in range(1, 5)])
    assert r["pin[1].steps"][-1] == 160  # 1 mm / 6.25 um
    assert r["pin[2].steps"][-1] == 80
    assert r["pin[3].steps"][-1] == 0
    assert r["pin[4].steps"][-1] == 800  # clipped to the 5 mm stroke


def test_lost_steps_only_above_the_holding_force():
    # the legacy load law (load.law 1): a held force against holding_force at every clock instant
    r = run(0.01, 1.0, start_values={"load.law": 1, "holding_force": 1500.0, "pin[1].force": 2000.0,
                                     "pin[2].force": 1000.0},
            inputs=command_table((0.0, 1), (1.0, 1)))
    assert r["pin[1].lost_steps"][-1] > 0
    assert r["pin[2].lost_steps"][-1] == 0


@pytest.mark.parametrize("step", [5e-3, 1e-3, 1e-4])
@pytest.mark.parametrize("rate", [100.0, 400.0])
def test_impact_slips_are_applied_once_whatever_the_step_and_the_pulse_rate(step, rate):
    # load.law 0 (the default): pin 1 inserted by 2.8 s, then two impacts slip it 2 and 3 motor
    # periods (the rotor's running count), 4 steps each: 20 steps lost at every step and rate
    table = np.array([(0.0, 1, 0), (3.0004, 1, 0), (3.0004, 1, 2), (3.2502, 1, 2), (3.2502, 1, 5),
                      (4.0, 1, 5)],
                     dtype=[("time", np.float64), ("command", np.int32), ("pin[1].slips", np.int32)])
    r = run(step, 4.0, start_values={"pulse_rate": rate}, inputs=table, outputs=OUT)
    assert r["pin[1].lost_steps"][-1] == 20 and r["pin[1].steps"][-1] == 280 - 20
    assert r["pin[1].drive_steps"][-1] == 280


def test_the_rig_screw_is_self_locking_and_an_ideal_one_is_not():
    from fmpy import read_model_description
    md = read_model_description(fmu_path("pins"))
    names = {v.name for v in md.modelVariables}
    assert {"backdrive.slip_impulse", "backdrive.holding_force", "backdrive.push_force"} <= names
    r = run(0.01, 0.02, outputs=["backdrive.slip_impulse", "backdrive.efficiency", "backdrive.push_force"])
    assert r["backdrive.slip_impulse"][-1] == 0.0 and r["backdrive.efficiency"][-1] == 0.0
    # 2 T_h / (d_m tan(lambda + phi)), lambda = atan(l / (pi d_m)), phi = atan(0.15 / cos 30 deg)
    lam, phi = np.arctan(1.25e-3 / (np.pi * 8e-3)), np.arctan(0.15 / np.cos(np.pi / 6))
    assert r["backdrive.push_force"][-1] == pytest.approx(0.6 / (8e-3 * np.tan(lam + phi)), rel=1e-12)
    r = run(0.01, 0.02, start_values={"screw.friction": 0.0},
            outputs=["backdrive.efficiency", "backdrive.holding_force", "backdrive.slip_impulse"])
    assert r["backdrive.efficiency"][-1] == pytest.approx(1.0, rel=1e-12)
    assert r["backdrive.holding_force"][-1] == pytest.approx(2 * np.pi * 0.3 / 1.25e-3, rel=1e-12)
    # J_1 = sqrt(2 J_m E_1) 2 pi / l, E_1 = (2 T_h + pi T_f) / 50
    e1 = (0.6 + np.pi * 0.02) / 50
    assert r["backdrive.slip_impulse"][-1] == pytest.approx(np.sqrt(2 * 5e-6 * e1) * 2 * np.pi / 1.25e-3, rel=1e-12)


def test_bad_parameters_are_refused():
    for bad in ({"pulse_rate": -1.0}, {"stroke": 6e-3}, {"insert_length": 5.5e-3, "stroke": 5e-3}):
        with pytest.raises(Exception):
            run(0.01, 0.1, start_values=bad)


# -------------------------------------------------------------------------------------------------
# issue 17, item 3: speed profile, pull-out, closed loop

def _profile(v0, vmax, accel, n, t0=0.0):
    """The documented pulse instants of a move of n steps from rest (docs/model.md, speed profile)."""
    t = t0 + 1.0 / v0
    times = [t]
    for done in range(1, n):
        left = n - done
        v = min(np.sqrt(v0 * v0 + 2 * accel * done), np.sqrt(v0 * v0 + 2 * accel * (left - 1)))
        t += 1.0 / min(max(v, v0), vmax)
        times.append(t)
    return np.array(times)


RAMP = {"start_rate": 100.0, "pulse_rate": 1000.0, "accel": 1e4}
OUT = ["pin[1].steps", "pin[1].drive_steps", "pin[1].lost_steps", "pin[1].resteps", "pin[1].reached_at",
       "pin[1].rate", "reached_at", "inserted"]


@pytest.mark.parametrize("step", [1e-3, 7e-3])
def test_a_ramped_insertion_follows_the_trapezoid(step):
    times = _profile(100.0, 1000.0, 1e4, 280)
    r = run(step, 0.7, start_values=RAMP, inputs=command_table((0.0, 1), (0.7, 1)), outputs=OUT)
    for t, n in zip(r["time"], r["pin[1].steps"]):
        assert n == np.count_nonzero(times <= t + 1e-9), t
    assert r["pin[1].rate"].max() == 1000.0
    # the continuous trapezoid takes 0.361 s; the discrete one a little more; 2.80 s without a ramp
    assert 0.361 < times[-1] < 0.361 * 1.04
    assert r["reached_at"][-1] == pytest.approx(times[-1], abs=1e-12)
    assert r["pin[1].reached_at"][-1] == r["reached_at"][-1] and r["inserted"][-1]


def test_defaults_have_no_ramp_no_pullout_no_encoder():
    r = run(0.01, 3.0, inputs=command_table((0.0, 1), (3.0, 1)), outputs=OUT)
    k = int(np.argmin(np.abs(r["time"] - 2.8)))
    assert r["pin[1].steps"][k] == 280 and r["pin[1].steps"][k - 1] == 279
    assert r["reached_at"][-1] == pytest.approx(2.8, abs=1e-12)
    assert np.all(r["pin[1].resteps"] == 0) and set(r["pin[1].rate"]) <= {0.0, 100.0}


def test_above_the_pull_out_rate_the_open_loop_drive_loses_steps_and_the_closed_one_recovers():
    start = {"start_rate": 100.0, "pulse_rate": 3000.0, "accel": 2e5, "pullout_rate": 1500.0}
    r = run(1e-3, 3.0, start_values=start, inputs=command_table((0.0, 1), (3.0, 1)), outputs=OUT)
    lost = r["pin[1].lost_steps"][-1]
    assert lost > 100 and r["pin[1].steps"][-1] == 280 - lost and r["pin[1].drive_steps"][-1] == 280
    assert r["inserted"][-1] and r["reached_at"][-1] == -1.0  # the drive believes; the pin is not in
    r = run(1e-3, 3.0, start_values={**start, "feedback": True}, inputs=command_table((0.0, 1), (3.0, 1)),
            outputs=OUT)
    assert r["pin[1].steps"][-1] == 280 and r["reached_at"][-1] > 0.0
    assert r["pin[1].resteps"][-1] == r["pin[1].lost_steps"][-1] > 0


def test_the_encoder_restores_a_pin_pushed_back_by_overload():
    # inserted at 2.8 s; pin 1 above its holding force over [3.0, 3.5): 50 clock instants
    table = np.array([(0.0, 1, 0.0), (3.0, 1, 0.0), (3.0, 1, 2000.0), (3.5, 1, 2000.0), (3.5, 1, 0.0),
                      (5.0, 1, 0.0)],
                     dtype=[("time", np.float64), ("command", np.int32), ("pin[1].force", np.float64)])
    open_loop = run(0.01, 5.0, start_values={"load.law": 1}, inputs=table, outputs=OUT)
    closed = run(0.01, 5.0, start_values={"load.law": 1, "feedback": True}, inputs=table, outputs=OUT)
    assert open_loop["pin[1].steps"][-1] == 230 and open_loop["pin[1].lost_steps"][-1] == 50
    # reached_at is the first arrival: 2.80 s for both
    assert open_loop["reached_at"][-1] == pytest.approx(2.8, abs=1e-12) and open_loop["inserted"][-1]
    # by hand (models/tests/pins_ramp.rs): 99 lost, 99 issued again, back in at 4.00 s
    assert closed["pin[1].steps"][-1] == 280
    assert closed["pin[1].lost_steps"][-1] == 99 and closed["pin[1].resteps"][-1] == 99
    k = int(np.argmin(np.abs(closed["time"] - 4.0)))
    assert closed["pin[1].steps"][k] == 280 and closed["pin[1].steps"][k - 1] == 279
    assert closed["reached_at"][-1] == pytest.approx(2.8, abs=1e-12)


def test_bad_profile_values_are_refused():
    for bad in ({"start_rate": 0.0}, {"accel": -1.0}, {"pullout_rate": 0.0}):
        with pytest.raises(Exception):
            run(0.01, 0.1, start_values=bad)
