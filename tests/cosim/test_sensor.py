"""The sensor model (``cosim.sensor``) on its own and in the master.

On its own: encoder counts, noise, filtered rate estimates.  Oracles: the
count grid 2 pi / N written out, the continuous first-order filter's step
response 1 - exp(-t / T) at the samples (the discretisation is exact for a
constant rate), the steady-state lag of a first-order filter to a ramp,
h / 2 + h a / (1 - a), summed by hand from its impulse response, and the
moments of the normal distribution.

In the master: what the controller sees, what the CSV logs, the flags.
Oracles: a recording controller (a plug-in) keeps every measurement it was
given; the standalone sensor, tested on its own above, applied to the
*logged* true state must give exactly those measurements, and the logged
``theta*_meas`` columns.  Without a sensor the CSV's columns and bytes are
those of the paper's runs (the golden tests check the values).
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import cosim
from cosim import cli
from cosim.config import ScenarioError, make_scenario
from cosim.run_rules import run_columns
from cosim.sensor import (
    MEASURED_COLUMNS,
    Sensor,
    SensorError,
    SensorParameters,
    filter_coefficient,
    quantise,
)

H = 0.01  # communication step [s]
COUNTS = 2048  # the swing-up preset's encoder
Q = 2.0 * math.pi / COUNTS  # its count step [rad]
#: So many counts that the quantisation (6e-12 rad) is below every tolerance here:
#: the filter seen alone.
FINE_COUNTS = 2**40
#: Seed of the random states of the identity and quantisation tests.
SEED_STATES = 3


def _ramp(sensor, rate, n, theta0=0.3):
    """Measurements of theta1 = theta0 + rate t_k, theta2 = -theta1, k = 0..n-1."""
    return np.array(
        [
            sensor.measure((theta0 + rate * k * H, -(theta0 + rate * k * H), 0.0, 0.0))
            for k in range(n)
        ]
    )


def test_without_any_setting_the_controller_sees_the_exact_state():
    rng = np.random.default_rng(SEED_STATES)
    sensor = Sensor(SensorParameters(), H)
    assert SensorParameters().is_exact
    for _ in range(100):
        x = tuple(rng.uniform(-10.0, 10.0, size=4))
        assert sensor.measure(x) == x


def test_the_identity_sensor_hands_the_controller_on_as_it_is():
    """The master feeds the controller through the sensor: the identity is no call at all."""
    sensor = Sensor(SensorParameters(), H)

    def step(y):
        return y

    assert sensor.columns == ()
    assert sensor.feed(step, tuple) == (step, tuple)


def test_a_sensor_model_feeds_its_measurement_and_logs_its_angles_after_the_controller():
    sensor = Sensor(SensorParameters(encoder_counts=COUNTS), H)
    seen = []

    def step(y):
        seen.append(y)
        return (0.5, 7.0)  # a controller's torque and one logged column

    assert [c.name for c in sensor.columns] == ["theta1_meas", "theta2_meas"]
    fed, read = sensor.feed(step, tuple)
    x = (0.3 + Q / 3, -0.2 - Q / 3, 1.0, 2.0)
    row = read(fed(x))
    # the controller saw the measurement of x, its angles on the count grid
    assert seen == [Sensor(SensorParameters(encoder_counts=COUNTS), H).measure(x)]
    assert seen[0][:2] == (quantise(x[0], Q), quantise(x[1], Q)) != x[:2]
    assert row == (0.5, 7.0, *seen[0][:2])


def test_a_rate_filter_alone_estimates_the_rates_from_exact_angles():
    """The rig has no rate sensor: a filter asked for alone filters the difference."""
    params = SensorParameters(rate_filter=0.05)
    assert not params.is_exact
    sensor = Sensor(params, H)
    first = sensor.measure((0.1, 0.2, 5.0, -5.0))
    second = sensor.measure((0.11, 0.19, 5.0, -5.0))
    a = filter_coefficient(0.05, H)
    assert first == (0.1, 0.2, 0.0, 0.0)  # the angles exact, the rates at rest
    assert_allclose(second[2:], ((1 - a) * 0.01 / H, -(1 - a) * 0.01 / H), rtol=1e-12)


def test_angles_are_quantised_to_the_nearest_count():
    """Multiples of 2 pi / N within half a count; the rig's hanging angle pi is a count."""
    sensor = Sensor(SensorParameters(encoder_counts=COUNTS), H)
    rng = np.random.default_rng(SEED_STATES)
    for _ in range(500):
        x = tuple(rng.uniform(-20.0, 20.0, size=2)) + (0.0, 0.0)
        m = sensor.measure(x)
        for true, got in zip(x[:2], m[:2]):
            assert got == Q * round(got / Q)  # on the grid: a whole number of counts
            assert abs(got - true) <= Q / 2 * (1 + 1e-12)
    assert quantise(math.pi, Q) == math.pi  # 1024 counts
    assert SensorParameters(encoder_counts=COUNTS).count_step == Q


def test_a_slow_sweep_steps_by_one_count():
    """Through 10 counts in 1000 samples, successive readings differ by 0 or q."""
    sensor = Sensor(SensorParameters(encoder_counts=COUNTS), H)
    m = _ramp(sensor, rate=10 * Q / (1000 * H), n=1000)
    steps = np.diff(m[:, 0])
    assert set(np.round(steps / Q).astype(int)) == {0, 1}
    assert_allclose(steps[steps > 0], Q, rtol=1e-9)  # rounding of the subtraction only
    assert np.sum(steps > 0) == 10


@pytest.mark.parametrize("rate_filter", [0.0, 0.005, 0.02, 0.1])
def test_a_constant_rate_is_the_continuous_filters_step_response(rate_filter):
    """theta = v t: omega_k = v (1 - exp(-t_k / T)), exactly the continuous filter (DC gain 1)."""
    v = 2.5
    sensor = Sensor(SensorParameters(encoder_counts=FINE_COUNTS, rate_filter=rate_filter), H)
    m = _ramp(sensor, v, 400)
    t = H * np.arange(400)
    want = v * (1.0 - np.exp(-t / rate_filter)) if rate_filter else np.where(t > 0, v, 0.0)
    # the count step 2 pi / 2^40 = 5.7e-12 rad over h: <= 1.2e-9 rad/s per difference
    assert_allclose(m[:, 2], want, atol=2e-9, rtol=0)
    assert_allclose(m[:, 3], -want, atol=2e-9, rtol=0)
    assert_allclose(m[-1, 2], v, rtol=1e-8)  # DC gain 1 once the transient is over


def _ramp_lag(a, h, terms=100_000):
    """Steady-state lag [s] of the filtered difference to a rate ramp, summed by hand.

    The difference of an angle parabola is the rate at the step's midpoint (lag
    h/2); the filter's impulse response (1 - a) a^j delays it by sum_j j h (1 - a) a^j.
    """
    return h / 2 + sum(j * h * (1 - a) * a**j for j in range(terms))


@pytest.mark.parametrize("rate_filter", [0.0, 0.01, 0.03])
def test_a_rate_ramp_is_followed_with_the_filters_lag(rate_filter):
    """theta = alpha t^2 / 2: omega_k -> alpha (t_k - L), L = h/2 + h a / (1 - a)."""
    alpha = 4.0
    params = SensorParameters(encoder_counts=FINE_COUNTS, rate_filter=rate_filter)
    sensor = Sensor(params, H)
    n = 600
    m = np.array([sensor.measure((0.5 * alpha * (k * H) ** 2, 0.0, 0.0, 0.0)) for k in range(n)])
    a = filter_coefficient(rate_filter, H)
    lag = _ramp_lag(a, H)
    assert_allclose(lag, H / 2 + H * a / (1 - a), rtol=1e-12)
    t = H * np.arange(n)
    # after 600 steps the transient a^k is below 1e-40; the quantisation as above
    assert_allclose(m[-100:, 2], alpha * (t[-100:] - lag), atol=1e-8, rtol=0)
    if rate_filter:  # the filter's own lag is about its time constant
        assert abs((lag - H / 2) - rate_filter) < H


def test_the_filter_coefficient_is_the_exact_pole():
    assert filter_coefficient(0.02, 0.01) == math.exp(-0.5)
    assert filter_coefficient(0.0, 0.01) == 0.0


def test_the_noise_has_the_stated_moments_and_is_independent_per_angle():
    """Mean 0, std noise_std, uncorrelated between the angles (no quantisation)."""
    std, n = 0.002, 20_000
    sensor = Sensor(SensorParameters(noise_std=std, noise_seed=11), H)
    m = np.array([sensor.measure((1.0, -2.0, 0.0, 0.0)) for _ in range(n)])
    e1, e2 = m[:, 0] - 1.0, m[:, 1] + 2.0
    # standard errors: mean std/sqrt(n) = 1.4e-5, std std/sqrt(2n) = 0.5 % -> 4 sigma
    for e in (e1, e2):
        assert abs(e.mean()) < 4 * std / math.sqrt(n)
        assert abs(e.std() / std - 1.0) < 4 / math.sqrt(2 * n)
    assert abs(np.corrcoef(e1, e2)[0, 1]) < 4 / math.sqrt(n)


def test_the_noise_is_a_pure_function_of_the_seed():
    """The Box-Muller transform on random(): the same seed gives the same samples
    (written out here from random.Random), another seed others, reset starts again."""
    std = 0.01
    sensor = Sensor(SensorParameters(noise_std=std, noise_seed=5), H)
    first = [sensor.measure((0.0, 0.0, 0.0, 0.0))[:2] for _ in range(50)]
    rng = random.Random(5)
    want = []
    for _ in range(50):
        r = math.sqrt(-2.0 * math.log(1.0 - rng.random()))
        phi = 2.0 * math.pi * rng.random()
        want.append((std * (r * math.cos(phi)), std * (r * math.sin(phi))))
    assert first == want
    sensor.reset()
    assert [sensor.measure((0.0, 0.0, 0.0, 0.0))[:2] for _ in range(50)] == first
    other = Sensor(SensorParameters(noise_std=std, noise_seed=6), H)
    assert [other.measure((0.0, 0.0, 0.0, 0.0))[:2] for _ in range(50)] != first


def test_noise_is_counted_by_the_encoder():
    """With counts the noisy angle is quantised: every reading stays on the grid."""
    sensor = Sensor(SensorParameters(encoder_counts=COUNTS, noise_std=3 * Q, noise_seed=2), H)
    m = np.array([sensor.measure((0.1, 3.0, 0.0, 0.0)) for _ in range(200)])
    assert_array_equal(Q * np.round(m[:, :2] / Q), m[:, :2])
    assert len(np.unique(m[:, 0])) > 3  # the noise of 3 counts shows


def test_the_rate_estimate_starts_at_rest_and_reset_forgets_the_past():
    sensor = Sensor(SensorParameters(encoder_counts=COUNTS, rate_filter=0.02), H)
    assert sensor.measure((1.0, 2.0, 5.0, -5.0))[2:] == (0.0, 0.0)
    sensor.measure((1.1, 2.0, 0.0, 0.0))
    sensor.reset()
    assert sensor.measure((3.0, 2.0, 0.0, 0.0))[2:] == (0.0, 0.0)


@pytest.mark.parametrize(
    "settings, needle",
    [
        ({"encoder_counts": -1}, "encoder_counts must be >= 0"),
        ({"encoder_counts": 2048.0}, "encoder_counts must be a whole number"),
        ({"encoder_counts": True}, "encoder_counts must be a whole number"),
        ({"noise_std": -1e-3}, "noise_std must be finite and >= 0 [rad]"),
        ({"noise_std": math.nan}, "noise_std must be finite"),
        ({"rate_filter": math.inf}, "rate_filter must be finite and >= 0 [s]"),
        ({"rate_filter": "0.01"}, "rate_filter must be finite"),
        ({"noise_seed": 1.5}, "noise_seed must be a whole number"),
    ],
)
def test_bad_settings_are_refused_by_name(settings, needle):
    with pytest.raises(SensorError) as info:
        SensorParameters(**settings)
    assert needle in str(info.value)


@pytest.mark.parametrize("step", [0.0, -0.01, math.nan, math.inf])
def test_a_bad_step_is_refused(step):
    with pytest.raises(SensorError, match="sensor step"):
        Sensor(SensorParameters(), step)


# -- the sensor in the master ------------------------------------------------------------

RECORDER = f"{__name__}:Recorder"
#: Short enough that the pendulum, barely pushed, stays above the horizontal.
T_END = 0.3
#: Seed of the noise of these runs.
SEED = 7


class Recorder:
    """A plug-in that records what it sees and returns a torque that depends on it."""

    seen: list = []

    def __init__(self, scenario, params):
        Recorder.seen = []

    def step(self, y):
        Recorder.seen.append(tuple(y))
        return 0.01 * math.sin(y[1])


def _run(**overrides):
    scenario = make_scenario("demo", controller=RECORDER, t_end=T_END, **overrides)
    return scenario, cosim.simulate(scenario, backend="python")


def test_the_controller_sees_the_sensor_and_the_csv_logs_the_true_state():
    scenario, result = _run(encoder_counts=512, noise_std=0.002, rate_filter=0.02, noise_seed=SEED)
    assert result.names == (*run_columns(), *MEASURED_COLUMNS) and not result.diverged
    columns = result.columns()
    true = np.column_stack([columns[c] for c in ("theta1", "theta2", "omega1", "omega2")])
    sensor = Sensor(scenario.sensor, scenario.step)
    replay = [sensor.measure(tuple(x)) for x in true]
    # exact equality: the same floats through the same operations
    assert Recorder.seen == replay
    assert_array_equal(columns["theta1_meas"], [m[0] for m in replay])
    assert_array_equal(columns["theta2_meas"], [m[1] for m in replay])
    # the logged state is the plant's, not the measurement: they differ
    assert not np.array_equal(columns["theta2"], columns["theta2_meas"])
    q = 2 * math.pi / 512
    assert_array_equal(np.round(columns["theta2_meas"] / q) * q, columns["theta2_meas"])


def test_without_a_sensor_the_csv_keeps_its_columns_and_the_controller_sees_the_state():
    scenario, result = _run()
    assert scenario.sensor == SensorParameters() and scenario.sensor.is_exact
    assert result.names == run_columns() and not result.diverged
    columns = result.columns()
    true = list(zip(*(columns[c].tolist() for c in ("theta1", "theta2", "omega1", "omega2"))))
    assert Recorder.seen == true


def test_the_seed_fixes_the_noise():
    _, first = _run(noise_std=0.01, noise_seed=SEED)
    _, again = _run(noise_std=0.01, noise_seed=SEED)
    _, other = _run(noise_std=0.01, noise_seed=SEED + 1)
    assert first.rows == again.rows
    assert first.rows != other.rows


@pytest.mark.parametrize(
    "setting, needle",
    [
        ({"encoder_counts": -1}, "encoder_counts must be >= 0"),
        ({"encoder_counts": 2048.5}, "encoder_counts must be a whole number"),
        ({"rate_filter": -1.0}, "rate_filter must be finite and >= 0 [s]"),
        ({"noise_std": math.inf}, "noise_std must be finite"),
        ({"noise_seed": 0.5}, "noise_seed must be a whole number"),
    ],
)
def test_make_scenario_refuses_a_bad_sensor_setting_by_name(setting, needle):
    with pytest.raises(ScenarioError) as info:
        make_scenario("demo", **setting)
    assert needle in str(info.value)


@pytest.mark.parametrize(
    "flags, needle",
    [
        (["--encoder-counts", "0"], "--encoder-counts: must be >= 1"),
        (["--encoder-counts", "x"], "--encoder-counts: 'x' is not a whole number"),
        (["--rate-filter", "-1"], "--rate-filter: must be finite and >= 0 [s]"),
        (["--noise-std", "nan"], "--noise-std: must be finite and >= 0 [rad]"),
        (["--noise-seed", "-3"], "--noise-seed: must be >= 0"),
        # the noise's seed is --noise-seed; --seed is the Monte Carlo draw's, of sweep and report
        (["--seed", "3"], "unrecognized arguments: --seed 3"),
    ],
)
def test_a_bad_sensor_flag_is_one_line_and_exit_status_2(flags, needle, tmp_path, capsys):
    out = tmp_path / "run.csv"
    assert cli.main(["run", *flags, "--out", str(out)]) == cli.EXIT_USAGE
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err
    assert not out.exists()


def test_run_with_sensor_flags_writes_the_measured_columns(tmp_path, plant_fmu):
    out = tmp_path / "run.csv"
    status = cli.main(
        [
            "run",
            "--t-end",
            "0.2",
            "--encoder-counts",
            "2048",
            "--rate-filter",
            "0.007",
            "--noise-std",
            "0.001",
            "--noise-seed",
            "3",
            "--out",
            str(out),
        ]
    )
    assert status == cli.EXIT_OK
    header = out.read_text().splitlines()[0]
    assert header == ",".join(
        f'"{c}"' for c in (*run_columns(("s", "d_hat", "kappa")), *MEASURED_COLUMNS)
    )
    want = make_scenario(
        "demo", t_end=0.2, encoder_counts=2048, rate_filter=0.007, noise_std=0.001, noise_seed=3
    )
    assert cosim.simulate(want, plant_fmu).rows == [
        tuple(float(v) for v in line.split(",")) for line in out.read_text().splitlines()[1:]
    ]
