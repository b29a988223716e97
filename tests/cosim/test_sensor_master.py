"""The sensor in the master: what the controller sees, what the CSV logs, the flags.

Oracles: a recording controller (a plug-in) keeps every measurement it was
given; the standalone sensor (:mod:`cosim.sensor`, tested on its own in
tests/cosim/test_sensor.py) applied to the *logged* true state must give exactly
those measurements, and the logged ``theta*_meas`` columns.  Without a sensor
the CSV's columns and bytes are those of the paper's runs (the golden tests
check the values).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import cosim
from cosim import cli
from cosim.config import ScenarioError, make_scenario
from cosim.master import run_columns
from cosim.sensor import MEASURED_COLUMNS, Sensor, SensorParameters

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
    scenario, result = _run(encoder_counts=512, noise_std=0.002, rate_filter=0.02,
                            noise_seed=SEED)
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


@pytest.mark.parametrize("setting, needle", [
    ({"encoder_counts": -1}, "encoder_counts must be >= 0"),
    ({"encoder_counts": 2048.5}, "encoder_counts must be a whole number"),
    ({"rate_filter": -1.0}, "rate_filter must be finite and >= 0 [s]"),
    ({"noise_std": math.inf}, "noise_std must be finite"),
    ({"noise_seed": 0.5}, "noise_seed must be a whole number"),
])
def test_make_scenario_refuses_a_bad_sensor_setting_by_name(setting, needle):
    with pytest.raises(ScenarioError) as info:
        make_scenario("demo", **setting)
    assert needle in str(info.value)


@pytest.mark.parametrize("flags, needle", [
    (["--encoder-counts", "0"], "--encoder-counts: must be >= 1"),
    (["--encoder-counts", "x"], "--encoder-counts: 'x' is not a whole number"),
    (["--rate-filter", "-1"], "--rate-filter: must be finite and >= 0 [s]"),
    (["--noise-std", "nan"], "--noise-std: must be finite and >= 0 [rad]"),
    (["--seed", "-3"], "--seed: must be >= 0"),
])
def test_a_bad_sensor_flag_is_one_line_and_exit_status_2(flags, needle, tmp_path, capsys):
    out = tmp_path / "run.csv"
    assert cli.main(["run", *flags, "--out", str(out)]) == cli.EXIT_USAGE
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err
    assert not out.exists()


def test_run_with_sensor_flags_writes_the_measured_columns(tmp_path, plant_fmu):
    out = tmp_path / "run.csv"
    status = cli.main(["run", "--t-end", "0.2", "--encoder-counts", "2048", "--rate-filter",
                       "0.007", "--noise-std", "0.001", "--seed", "3", "--out", str(out)])
    assert status == cli.EXIT_OK
    header = out.read_text().splitlines()[0]
    assert header == ",".join(f'"{c}"' for c in (*run_columns(("s", "d_hat", "kappa")),
                                                  *MEASURED_COLUMNS))
    want = make_scenario("demo", t_end=0.2, encoder_counts=2048, rate_filter=0.007,
                         noise_std=0.001, noise_seed=3)
    assert cosim.simulate(want, plant_fmu).rows == [
        tuple(float(v) for v in line.split(",")) for line in out.read_text().splitlines()[1:]]
