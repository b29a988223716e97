"""Tests of ``python -m cosim animate`` (:mod:`cosim.studies.animate`).

Oracles independent of the code under test: the closed forms of the arm's tip
at chosen angles; the model's energy (:func:`furuta_model.energy`) for the
sign of theta2 (the kinetic energy of a mass m2 moving with the drawn centre
of mass, differentiated numerically, must be the model's); the rows a frame
shows, computed here by integer arithmetic from the frame and row grids; the
written GIFs read back with Pillow; a diverged run made by the master itself.
Runs are tiny (at most a few seconds of log), figures small and fps low.
"""

from __future__ import annotations

import math
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from contract import SMC_COLUMNS as COLUMNS
from furuta_model import PendulumParameters, energy
from numpy.testing import assert_allclose
from PIL import Image

from cosim.api import simulate
from cosim.cli import main
from cosim.config import make_scenario
from cosim.results import write_csv
from cosim.studies import animate as anim

ROOT = Path(__file__).resolve().parents[2]
P = PendulumParameters()
STEP = 0.01  # logging step of the synthetic runs [s], the master's (100 rows per second)

# Closed forms evaluated with the same libm functions: a few ulp of 0.25 m.
GEOMETRY_ATOL = 1e-15
# Central differences of positions with step 1e-6 rad: error ~ (1e-6)^2 of
# terms of order 0.1 J; float cancellation ~ 1e-16 m / 1e-6 s in velocity.
ENERGY_RTOL = 1e-7
# Artists store what they were given as float64: no tolerance beyond rounding.
ARTIST_ATOL = 1e-15


def write_run(
    path: Path, t_end: float, theta1, theta2, diverge: str | None = None, extra: dict | None = None
) -> Path:
    """A run CSV of the master's layout, rows at k STEP, angles from functions of t.

    ``diverge``: "state" (the last row keeps its angles, empty controller
    columns) or "empty" (the last row has no measured outputs either).
    """
    import pandas as pd

    n = round(t_end / STEP)
    t = np.arange(n + 1) * STEP
    frame = pd.DataFrame({c: np.zeros(n + 1) for c in COLUMNS})
    frame["time"] = t
    frame["theta1"] = theta1(t)
    frame["theta2"] = theta2(t)
    frame["tau"] = 0.1
    if diverge:
        cols = ["tau", "s", "d_hat", "kappa"]
        if diverge == "empty":
            cols += ["theta1", "theta2", "omega1", "omega2"]
        frame.loc[n, cols] = np.nan
    for name, value in (extra or {}).items():
        frame[name] = value
    return write_csv(frame, path)


def linear_theta1(t):
    return 0.8 * t - 0.3


def swing_theta2(t):
    return 0.3 * np.sin(2 * t)


# -- geometry ----------------------------------------------------------------------


@pytest.mark.parametrize(
    "theta1, theta2, arm, bob",
    [
        (0.0, 0.0, (0.05, 0, 0), (0.05, 0, 0.2)),
        (math.pi / 2, 0.0, (0, 0.05, 0), (0, 0.05, 0.2)),
        (0.0, math.pi / 2, (0.05, 0, 0), (0.05, 0.2, 0)),  # leans towards +theta1: +y
        (math.pi / 2, math.pi / 2, (0, 0.05, 0), (-0.2, 0.05, 0)),
        (math.pi, -math.pi / 6, (-0.05, 0, 0), (-0.05, 0.1, 0.2 * math.cos(math.pi / 6))),
    ],
)
def test_arm_and_pendulum_closed_forms(theta1, theta2, arm, bob):
    a, b = anim.arm_and_pendulum(theta1, theta2, P)
    assert_allclose(a, arm, atol=GEOMETRY_ATOL)
    assert_allclose(b, bob, atol=GEOMETRY_ATOL)
    assert_allclose(np.linalg.norm(a), P.l1, atol=GEOMETRY_ATOL)
    assert_allclose(np.linalg.norm(b - a), P.l2, atol=GEOMETRY_ATOL)
    assert_allclose(np.dot(b - a, a), 0, atol=GEOMETRY_ATOL)  # perpendicular to the arm


def test_drawn_centre_of_mass_has_the_models_energy():
    # The model's T + V at states (theta1, theta2, omega1, omega2) equals
    # 1/2 I1 w1^2 + 1/2 I2 w2^2 + 1/2 m2 |v|^2 + m2 g z of the drawn centre of
    # mass; a pendulum leaning the other way flips the coupling term's sign.
    rng = np.random.default_rng(11)
    d = 1e-6
    for x in rng.uniform([-3, -1.4, -5, -5], [3, 1.4, 5, 5], size=(20, 4)):
        th1, th2, w1, w2 = x
        _, plus = anim.arm_and_pendulum(th1 + w1 * d, th2 + w2 * d, P)
        _, minus = anim.arm_and_pendulum(th1 - w1 * d, th2 - w2 * d, P)
        _, com = anim.arm_and_pendulum(th1, th2, P)
        v = (plus - minus) / (2 * d)
        drawn = 0.5 * P.I1 * w1**2 + 0.5 * P.I2 * w2**2 + 0.5 * P.m2 * v @ v + P.m2 * P.g * com[2]
        assert_allclose(drawn, energy(x, P), rtol=ENERGY_RTOL)


# -- frames -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "duration, fps, speed, count",
    [
        (1.0, 10, 1.0, 11),
        (1.0, 10, 2.0, 6),
        (0.99, 10, 1.0, 10),
        (2.0, 5, 0.5, 21),
        (0.3, 25, 3.0, 3),
    ],
)
def test_frame_count_is_duration_fps_over_speed_plus_one(duration, fps, speed, count):
    times = anim.frame_times(0.0, duration, fps, speed)
    assert len(times) == count  # floor(duration fps / speed) + 1, the first at t = 0
    assert_allclose(times, np.arange(count) * speed / fps)


@pytest.mark.parametrize(
    "fps, speed, decimals",
    [
        (25, 1.0, 2),
        (100, 1.0, 2),
        (25, 0.1, 3),
        (25, 0.01, 4),
        (10, 10.0, 2),
        (50, 0.5, 2),
    ],
)
def test_time_stamp_tells_frames_apart(fps, speed, decimals):
    # seconds per frame speed / fps: 0.04, 0.01, 0.004, 0.0004, 1, 0.01
    assert anim.stamp_decimals(fps, speed) == decimals


def test_too_many_frames_are_refused():
    with pytest.raises(anim.AnimationError, match="frames"):
        anim.frame_times(0.0, 10.0, 25, 0.001)


# (3, 1.7): frame times between rows, the last row by then is drawn; (10, 0.3):
# frame times on rows, which n speed / fps in floating point misses by an ulp.
@pytest.mark.parametrize("fps, speed, count", [(3, 1.7, 4), (10, 0.3, 67)])
def test_arm_tip_artists_follow_theta1(tmp_path, fps, speed, count):
    path = write_run(tmp_path / "lin.csv", 2.0, linear_theta1, swing_theta2)
    track = anim.read_track(path)
    times = anim.frame_times(0.0, 2.0, fps, speed)
    fig, panels, stamp = anim.build_figure([track], P, (160, 120))
    panels[0].rows = track.rows_at(times)
    for n, t in enumerate(times):
        anim.draw_frame(panels, stamp, P, n, float(t), speed)
        k = math.floor(Fraction(str(speed)) * n / fps * 100)  # the row at or before t_n
        th1, th2 = linear_theta1(k * STEP), swing_theta2(k * STEP)
        xs, ys, zs = panels[0].arm.get_data_3d()
        assert_allclose(
            [xs[1], ys[1], zs[1]], [P.l1 * math.cos(th1), P.l1 * math.sin(th1), 0], atol=ARTIST_ATOL
        )
        bx, by, bz = panels[0].bob.get_data_3d()
        lean = P.l2 * math.sin(th2)
        assert_allclose(
            [bx[0], by[0], bz[0]],
            [
                P.l1 * math.cos(th1) - lean * math.sin(th1),
                P.l1 * math.sin(th1) + lean * math.cos(th1),
                P.l2 * math.cos(th2),
            ],
            atol=ARTIST_ATOL,
        )
        assert stamp.get_text().startswith(f"t = {t:.2f} s   ({speed:g} x real time)")
        assert panels[0].status.get_text() == ""
    assert len(times) == count and {p.track.label for p in panels} == {"lin"}


def test_gif_has_the_frames_size_and_frame_duration(tmp_path):
    path = write_run(tmp_path / "smc-ann.csv", 1.0, linear_theta1, swing_theta2)
    out = tmp_path / "out" / "a.gif"
    summary = anim.animate(
        [path, path], out, labels=["one", "two"], fps=10, speed=1.0, size=(240, 120)
    )
    assert summary.frames == 11
    with Image.open(out) as im:
        assert im.format == "GIF" and im.size == (240, 120)
        assert im.n_frames == 11
        assert im.info["duration"] == 100  # [ms] = 1000 / fps
    assert sorted(p.name for p in out.parent.iterdir()) == ["a.gif"]  # no temporary left


def _projected_pixel(fig, ax, point) -> tuple[int, int]:
    """(row, column) of the pixel where ``ax`` draws the 3D ``point``."""
    from mpl_toolkits.mplot3d import proj3d

    x, y, _ = proj3d.proj_transform(*point, ax.get_proj())
    px, py = ax.transData.transform((x, y))
    return int(round(fig.bbox.height - py)), int(round(px))


def test_pixels_of_the_arm_follow_theta1(tmp_path):
    # A pixel check: where the arm's tip side projects, the image is the arm's
    # blue; where an arm at theta1 + pi would be, it is not.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import to_rgb

    path = write_run(tmp_path / "r.csv", 2.0, lambda t: 1.5 * t + 0.6, lambda t: 0 * t)
    track = anim.read_track(path)
    times = anim.frame_times(0.0, 2.0, 2, 1.0)
    fig, panels, stamp = anim.build_figure([track], P, (300, 300))
    canvas = FigureCanvasAgg(fig)
    panels[0].rows = track.rows_at(times)
    blue = np.array(to_rgb("tab:blue")) * 255
    for n, t in enumerate(times):
        anim.draw_frame(panels, stamp, P, n, float(t), 1.0)
        canvas.draw()
        image = np.asarray(canvas.buffer_rgba())[..., :3].astype(float)
        th1 = 1.5 * t + 0.6
        ax = fig.axes[0]
        for sign, expected in ((1, True), (-1, False)):
            point = (sign * 0.7 * P.l1 * math.cos(th1), sign * 0.7 * P.l1 * math.sin(th1), 0)
            r, c = _projected_pixel(fig, ax, point)
            around = image[r - 1 : r + 2, c - 1 : c + 2].reshape(-1, 3)
            # the line's core is its colour exactly; anti-aliased edges and grey
            # scenery are > 60 (of 255) away from it in some channel
            is_blue = (np.abs(around - blue).max(axis=1) < 60).any()
            assert is_blue == expected, (t, sign)


# -- divergence ---------------------------------------------------------------------


@pytest.mark.parametrize("mode", ["state", "empty"])
def test_diverged_run_stops_at_its_divergence_and_says_so(tmp_path, mode):
    path = write_run(tmp_path / "div.csv", 0.5, linear_theta1, swing_theta2, diverge=mode)
    good = write_run(tmp_path / "good.csv", 1.0, linear_theta1, swing_theta2)
    tracks = [anim.read_track(path), anim.read_track(good)]
    assert tracks[0].diverged_at == pytest.approx(0.5) and tracks[1].diverged_at is None
    times = anim.frame_times(0.0, 1.0, 10, 1.0)
    fig, panels, stamp = anim.build_figure(tracks, P, (200, 100))
    for panel in panels:
        panel.rows = panel.track.rows_at(times)
    last = 50 if mode == "state" else 49  # the divergence row, or the last one measured
    for n, t in enumerate(times):
        anim.draw_frame(panels, stamp, P, n, float(t), 1.0)
        k = min(round(t / STEP), last)
        xs, ys, _ = panels[0].arm.get_data_3d()
        th1 = linear_theta1(k * STEP)
        assert_allclose(
            [xs[1], ys[1]], [P.l1 * math.cos(th1), P.l1 * math.sin(th1)], atol=ARTIST_ATOL
        )
        text = panels[0].status.get_text()
        assert text == ("diverged at t = 0.5 s" if t >= 0.5 - 1e-9 else "")
        assert panels[1].status.get_text() == ""


def test_run_diverged_in_the_master_is_read_as_such(tmp_path):
    result = simulate(make_scenario("paper", controller="smc-sat"), backend="python")
    assert result.diverged  # the paper preset diverges within 0.1 s (README)
    path = write_csv(result.frame, tmp_path / "paper.csv")
    track = anim.read_track(path)
    assert track.diverged_at == pytest.approx(result.diverged_at)
    assert len(track.time) == len(result.frame)


# -- labels ------------------------------------------------------------------------


def test_label_from_controller_column_then_option_then_stem(tmp_path):
    with_column = write_run(
        tmp_path / "a.csv", 0.1, linear_theta1, swing_theta2, extra={"controller": "lqr"}
    )
    plain = write_run(tmp_path / "run-7.csv", 0.1, linear_theta1, swing_theta2)
    assert anim.read_track(with_column).label == "lqr"
    assert anim.read_track(plain).label == "run-7"
    assert anim.read_track(plain, "mine").label == "mine"


# -- refusals -----------------------------------------------------------------------


def _refused(tmp_path, capsys, argv):
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    status = main(["animate", *argv])
    err = capsys.readouterr().err
    after = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    assert status == 2
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert after == before  # nothing written
    return err


@pytest.fixture
def run_csv(tmp_path):
    return write_run(tmp_path / "r.csv", 0.2, linear_theta1, swing_theta2)


def _set_field(lines, line, column, text):
    fields = lines[line].split(",")
    fields[COLUMNS.index(column)] = text
    return lines[:line] + [",".join(fields)] + lines[line + 1 :]


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda lines: lines, None),
        (lambda lines: [lines[0].replace('"theta2"', '"angle"')] + lines[1:], "no column 'theta2'"),
        (lambda lines: [lines[0]], "no rows"),
        (
            lambda lines: _set_field(lines, 3, "theta1", "abc"),
            "row 3, column theta1: 'abc' is not a number",
        ),
        (lambda lines: _set_field(lines, 1, "time", "inf"), "row 1: time is not a finite"),
        (lambda lines: lines[:2] + [lines[3], lines[2]] + lines[4:], "time does not increase"),
        (lambda lines: _set_field(lines, 3, "tau", ""), "row 3: tau is not a finite number"),
        (lambda lines: _set_field(lines, 2, "theta2", "nan"), "row 2: theta2 is not a finite"),
    ],
)
def test_bad_run_csv_is_refused(tmp_path, capsys, run_csv, edit, message):
    lines = run_csv.read_text().splitlines()
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(edit(lines)) + "\n")
    if message is None:  # the unedited copy is accepted: the edits are what is refused
        assert anim.read_track(bad).label == "bad"
        return
    err = _refused(tmp_path, capsys, [str(bad), "--out", str(tmp_path / "a.gif")])
    assert message in err and str(bad) in err


def test_refusals(tmp_path, capsys, run_csv, monkeypatch):
    out = str(tmp_path / "a.gif")
    r = str(run_csv)
    assert "not found" in _refused(tmp_path, capsys, [str(tmp_path / "no.csv"), "--out", out])
    (tmp_path / "notes.txt").write_text("a,b\n1,2,3\n")
    assert "not a run CSV" in _refused(
        tmp_path, capsys, [str(tmp_path / "notes.txt"), "--out", out]
    )
    (tmp_path / "bin.csv").write_bytes(b"\xff\xfe\x00\x81")
    assert "not a run CSV" in _refused(tmp_path, capsys, [str(tmp_path / "bin.csv"), "--out", out])
    assert "unknown extension '.avi'" in _refused(
        tmp_path, capsys, [r, "--out", str(tmp_path / "a.avi")]
    )
    (tmp_path / "folder.gif").mkdir()
    assert "is a folder" in _refused(tmp_path, capsys, [r, "--out", str(tmp_path / "folder.gif")])
    assert "--fps" in _refused(tmp_path, capsys, [r, "--out", out, "--fps", "0"])
    assert "--speed" in _refused(tmp_path, capsys, [r, "--out", out, "--speed", "-2"])
    assert "--size" in _refused(tmp_path, capsys, [r, "--out", out, "--size", "100"])
    assert "--label" in _refused(tmp_path, capsys, [r, r, "--out", out, "--label", "x"])
    assert "l2" in _refused(tmp_path, capsys, [r, "--out", out, "--plant", "l2=0"])
    assert "--out" in _refused(tmp_path, capsys, [r])
    monkeypatch.setattr(anim.render, "ffmpeg_path", lambda: None)
    err = _refused(tmp_path, capsys, [r, "--out", str(tmp_path / "a.mp4")])
    assert "needs ffmpeg, which is not installed" in err


def test_failure_while_rendering_leaves_the_old_file(tmp_path, run_csv, monkeypatch):
    out = tmp_path / "a.gif"
    out.write_bytes(b"old")
    calls = []

    def fail(*args):
        calls.append(args)
        if len(calls) == 3:
            raise KeyboardInterrupt

    monkeypatch.setattr(anim.render, "draw_frame", fail)
    with pytest.raises(KeyboardInterrupt):
        anim.animate([run_csv], out, fps=25, size=(64, 64))
    assert out.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif", "r.csv"]


def test_mp4_with_the_bundled_ffmpeg(tmp_path, run_csv):
    """imageio-ffmpeg (a dependency) brings ffmpeg where none is installed."""
    import imageio_ffmpeg

    assert anim.render.ffmpeg_path() is not None
    out = tmp_path / "a.mp4"
    anim.animate([run_csv], out, fps=10, size=(160, 120))
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert frames == 3  # floor(0.2 s x 10 fps / speed 1) + 1, as for the GIF
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    assert tuple(meta["size"]) == (160, 120)
    reader.close()


def test_command_line(tmp_path, run_csv):
    out = tmp_path / "cli.gif"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim",
            "animate",
            str(run_csv),
            "--out",
            str(out),
            "--fps",
            "10",
            "--speed",
            "0.5",
            "--size",
            "96x64",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert "5 frames, 96x64 px" in proc.stdout  # floor(0.2 s x 10 / 0.5) + 1
    with Image.open(out) as im:
        assert im.n_frames == 5 and im.size == (96, 64)
