"""controller.fmu under fmpy: speed quantisation of the rig's sampled Hall pulse, edge timing,
alarm and command through a resonance and through 0.9 r0, seeded noise (issue 5)."""
import math

import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import fmu_path

TAU = 2 * math.pi


def spin_table(theta_of_t, omega_of_t, stop, dt=1e-3, x=0.0):
    t = np.arange(0.0, stop + dt / 2, dt)
    rows = [(ti, theta_of_t(ti), omega_of_t(ti), x) for ti in t]
    return np.array(rows, dtype=[("time", float), ("theta", float), ("omega", float), ("x", float)])


def run(inputs, stop, **start):
    return simulate_fmu(fmu_path("controller"), output_interval=1e-3, stop_time=stop, input=inputs,
                        start_values=start,
                        output=["omega_reading", "omega_est", "command", "alarm", "alarm.resonance",
                                "alarm.position", "r_est"])


def test_single_readings_at_23_hz_are_20_or_25_hz_and_edge_timing_removes_it():
    f = 23.0
    table = spin_table(lambda t: TAU * f * t, lambda t: TAU * f, 2.0)
    r = run(table, 2.0, **{"f_res[1]": 23.0})
    late = r["omega_reading"][r["time"] > 0.5] / TAU
    # 10 ms sampling, one pulse per revolution: 100/23 = 4.35 samples per turn -> 4 or 5
    assert set(np.round(late, 9)) == {20.0, 25.0}
    r = run(table, 2.0, **{"f_res[1]": 23.0, "estimator": 1})
    late = r["omega_reading"][r["time"] > 0.5] / TAU
    assert np.all(np.abs(late - f) < 1e-6 * f)


def test_alarm_and_command_through_a_resonance():
    # speed f(t) = 30 t Hz: enters the +-20 % band of 23 Hz at 18.4 Hz (t = 0.613 s)
    a = 30.0
    table = spin_table(lambda t: TAU * a * t * t / 2, lambda t: TAU * a * t, 1.5)
    r = run(table, 1.5, **{"f_res[1]": 23.0, "estimator": 1})
    t, cmd, res = r["time"], r["command"], r["alarm.resonance"]
    t_enter = 0.8 * 23.0 / a
    t_leave = 1.2 * 23.0 / a
    assert np.all(cmd[(t > 0.02) & (t < t_enter)] == -1)  # standstill-then-slow: retract order stands
    first_alarm = t[np.argmax(res)]
    # Independently: edges where theta = 2 pi n, i.e. t_n = sqrt(2 n / a); edge timing reads
    # 1/(t_n - t_{n-1}) Hz; the alarm is the first edge whose 5-reading mean reaches 18.4 Hz,
    # seen by the next 10 ms sample and output at the following communication point.
    tn = [math.sqrt(2 * n / a) for n in range(200)]
    readings = [1 / (tn[n] - tn[n - 1]) for n in range(1, 200)]
    t_edge = next(tn[n] for n in range(5, 199) if sum(readings[n - 5:n]) / 5 >= 0.8 * 23.0)
    assert t_enter < t_edge <= first_alarm <= t_edge + 0.01 + 1e-3 + 1e-9
    first_insert = t[np.argmax(cmd == 1)]
    assert first_alarm <= first_insert <= first_alarm + 0.011
    assert not res[-1] and t[len(res) - 1 - np.argmax(res[::-1])] >= t_leave
    # the pins were never reported in: the order stands after the alarm clears (no retract while spinning)
    assert np.all(cmd[t > first_insert] == 1)


def test_position_alarm_at_90_percent_of_the_gap():
    table = spin_table(lambda t: 0.0, lambda t: 0.0, 0.2, x=0.0)
    table["x"] = np.where(table["time"] < 0.1, 0.85 * 5e-3, 0.95 * 5e-3)
    r = run(table, 0.2)
    t, pos = r["time"], r["alarm.position"]
    assert not np.any(pos[t < 0.1])
    assert np.all(pos[t > 0.111])  # the next 10 ms sample sees it


def test_same_seed_same_noise_other_seed_other_noise():
    table = spin_table(lambda t: 0.0, lambda t: 0.0, 0.3, x=2e-3)
    a = run(table, 0.3, noise=1e-4, seed=1)["r_est"]
    b = run(table, 0.3, noise=1e-4, seed=1)["r_est"]
    c = run(table, 0.3, noise=1e-4, seed=2)["r_est"]
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.std(a[a > 0]) > 1e-5


# -------------------------------------------------------------------------------------------------
# issue 17, item 1: a wrapped angle (unwrap_theta)

def _revs(t):
    """5 -> 35 Hz in 3 s (through the +-20 % band of 23 Hz), back to 5 Hz at 6 s."""
    return np.where(t < 3.0, 5.0 * t + 5.0 * t * t, 60.0 + 35.0 * (t - 3.0) - 5.0 * (t - 3.0) ** 2)


def _freq(t):
    return np.where(t < 3.0, 5.0 + 10.0 * t, 35.0 - 10.0 * (t - 3.0))


def _wrap(theta, convention):
    if convention == "unwrapped":
        return theta
    w = np.mod(theta, TAU)  # [0, 2 pi)
    return w if convention == "0..2pi" else np.where(w > math.pi, w - TAU, w)  # (-pi, pi]


def _run_wrapped(convention, estimator, unwrap, magnets=1, stop=6.0):
    t = np.arange(0.0, stop + 5e-4, 1e-3)
    theta = TAU * _revs(t) + 0.3
    table = np.zeros(len(t), dtype=[("time", float), ("theta", float), ("omega", float)])
    table["time"], table["theta"], table["omega"] = t, _wrap(theta, convention), TAU * _freq(t)
    return simulate_fmu(fmu_path("controller"), output_interval=1e-3, stop_time=stop, input=table,
                        start_values={"f_res[1]": 23.0, "estimator": estimator, "magnets": magnets,
                                      "unwrap_theta": unwrap},
                        output=["edges", "omega_est", "omega_reading", "alarm", "alarm.resonance",
                                "command"])


@pytest.mark.parametrize("estimator", [0, 1])
def test_wrapped_angles_give_the_same_pulses_alarms_and_estimates(estimator):
    today = _run_wrapped("unwrapped", estimator, False)
    assert today["alarm.resonance"].any() and today["edges"][-1] > 100
    for convention in ["unwrapped", "0..2pi", "-pi..pi"]:
        r = _run_wrapped(convention, estimator, True)
        for name in ["edges", "alarm", "alarm.resonance", "command"]:
            assert np.array_equal(r[name], today[name]), (convention, name)
        if estimator == 0 or convention == "unwrapped":
            # the sample-count reading uses only the samples the edges fall on: identical
            assert np.array_equal(r["omega_est"], today["omega_est"]), convention
        else:
            # edge timing interpolates the crossing from the resolved angle: equal to rounding
            assert np.allclose(r["omega_est"], today["omega_est"], rtol=1e-9, atol=1e-9), convention
            assert np.allclose(r["omega_reading"], today["omega_reading"], rtol=1e-9, atol=1e-9)


def test_a_wrapped_angle_read_as_it_is_never_raises_the_alarm():
    # the symptom: one magnet, [0, 2 pi): floor(theta / 2 pi) is always 0
    r = _run_wrapped("0..2pi", 0, False, stop=3.0)
    assert r["edges"][-1] == 0 and not r["alarm.resonance"].any()
    assert _run_wrapped("0..2pi", 0, True, stop=3.0)["alarm.resonance"].any()


# -------------------------------------------------------------------------------------------------
# issue 17, item 2: the tracking filter against the moving average (models/tests/controller_estimator.rs
# measures the same over 100 seeded runs; here 20, through the FMU)

@pytest.fixture(scope="module")
def controller_dir(tmp_path_factory):
    from fmpy import extract
    return extract(fmu_path("controller"), unzipdir=str(tmp_path_factory.mktemp("controller")))


def _rig_run(unzipdir, estimator, revs, freq, stop, seed=0, speed_noise=0.0, phase=0.0, **extra):
    dt = 0.01  # = Ts: the same decisions as with 1 ms steps
    t = np.arange(0.0, stop + dt / 2, dt)
    table = np.zeros(len(t), dtype=[("time", float), ("theta", float), ("omega", float)])
    table["time"], table["theta"], table["omega"] = t, TAU * revs(t) + phase, TAU * freq(t)
    start = {"f_res[1]": 23.0, "f_res[2]": 75.0, "gap": 2.75e-3, "estimator": estimator, "seed": seed,
             "speed_noise": speed_noise, **extra}
    r = simulate_fmu(unzipdir, output_interval=dt, stop_time=stop, input=table, start_values=start,
                     output=["alarm.resonance", "omega_est"])
    return r["time"], r["alarm.resonance"]


def test_the_tracking_filter_sees_the_band_edge_sooner_on_the_rigs_pulses(controller_dir):
    # 15 Hz/s from 5 Hz: the true speed reaches 0.8 x 23 Hz at 0.8933 s
    t_edge = (0.8 * 23.0 - 5.0) / 15.0
    delay = {0: [], 2: []}
    for seed in range(20):
        phase = TAU * np.random.RandomState(seed).uniform()
        for est in delay:
            t, res = _rig_run(controller_dir, est, lambda t: 5.0 * t + 7.5 * t * t, lambda t: 5.0 + 15.0 * t,
                              2.0, phase=phase)
            delay[est].append(t[np.argmax(res)] - t_edge)
    ma, kf = np.mean(delay[0]), np.mean(delay[2])
    assert res.any() and kf < 0.8 * ma, (kf, ma)


def test_a_quieter_tracking_filter_raises_fewer_false_alarms_near_the_band(controller_dir):
    # constant 0.75 x 23 Hz (below the band's 18.4 Hz), 5 % noise on each reading, 10 s
    f = 0.75 * 23.0
    runs = {0: 0, 2: 0}
    for seed in range(20):
        phase = TAU * np.random.RandomState(100 + seed).uniform()
        for est in runs:
            t, res = _rig_run(controller_dir, est, lambda t: f * t, lambda t: f + 0 * t, 10.0, seed=seed,
                              speed_noise=0.05, phase=phase, **{"track.q": 100.0})
            runs[est] += bool(res[t > 0.5].any())
    assert runs[0] >= 5 and 2 * runs[2] < runs[0], runs


# -------------------------------------------------------------------------------------------------
# issue 17, item 4: the length law as a PID (derivative on r_est, back-calculation anti-windup)

def _length_run(x_of_t, stop, **start):
    dt = 0.01
    t = np.arange(0.0, stop + dt / 2, dt)
    table = np.zeros(len(t), dtype=[("time", float), ("theta", float), ("omega", float), ("x", float)])
    table["time"], table["theta"], table["omega"], table["x"] = t, TAU * 4.0 * t + 0.3, TAU * 4.0, x_of_t(t)
    r = simulate_fmu(fmu_path("controller"), output_interval=dt, stop_time=stop, input=table,
                     start_values={"mode": 1, "length_ref": 2.5e-3, "length_max": 1.74859e-3, **start},
                     output=["target", "standstill"])
    return r["time"], r["target"], r["standstill"]


def test_the_derivative_on_the_radius_settles_at_kd_times_its_rate():
    # kp = ki = 0: the target is kd x dr/dt through the 50 ms filter: 0.5 s x 1 mm/s = 0.5 mm
    t, target, still = _length_run(lambda t: 1e-3 + 1e-3 * t, 6.0, kp=0.0, ki=0.0, kd=0.5, td_filter=0.05)
    t, target, still = t[1:], target[1:], still[1:]  # the row at t = 0 is before the first sample
    assert np.all(target[still] == 0.0)
    a = 0.05 / 0.06
    k = np.arange(np.count_nonzero(~still))
    assert np.allclose(target[~still], 0.5e-3 * (1 - a ** k), rtol=0, atol=1e-15)


def test_back_calculation_leaves_saturation_at_once_the_clamp_does_not():
    # r = 8 mm for 20 s (saturated), then 4.5 mm: kp = 0.5, ki = 0.2, tt = 0.5 s
    x = lambda t: np.where(t < 20.0 - 1e-9, 8e-3, 4.5e-3)
    t, back, _ = _length_run(x, 20.5, kp=0.5, ki=0.2, anti_windup=1, tt=0.5)
    _, clamp, _ = _length_run(x, 20.5, kp=0.5, ki=0.2)
    k = int(np.argmin(np.abs(t - 20.01)))  # the output after the sample at 20 s
    i_star = 1.74859e-3 - 0.5 * 5.5e-3 + 0.2 * 5.5e-3 * 0.5  # the saturated integral's fixed point
    assert back[k - 1] == clamp[k - 1] == 1.74859e-3
    assert back[k] == pytest.approx(0.5 * 2e-3 + i_star, abs=1e-12)
    assert clamp[k] == 1.74859e-3
