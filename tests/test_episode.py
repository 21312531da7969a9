"""Tests of ``lasersim episode`` (lasersim.envs.episode): outputs, the video, bad input leaves nothing."""

from __future__ import annotations

import csv
import json
import math

import imageio.v2 as imageio
import numpy as np
import pytest

from lasersim.cli import main
from lasersim.envs.episode import FIRING_FRAMES
from lasersim.envs.film import FRAME_SIZE

SMALL = {"raster_size": [0.0024, 0.0012], "raster_spacing": 0.0012}  # 3 x 2 pulses on the default target
REQUIRED = ("n_pulses", "beam_angle_error_deg_median", "center_error_mm_median", "removed_target_mm3",
            "overcut_mm3", "ik_failures", "wall_s", "policy", "seed", "config")


def write_config(tmp_path, values: dict) -> str:
    path = tmp_path / "episode.json"
    path.write_text(json.dumps(values))
    return str(path)


@pytest.fixture(scope="module")
def filmed_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("episode")
    config = write_config(root, SMALL)
    out = root / "out"
    code = main(["episode", "--config", config, "--policy", "planner", "--out", str(out), "--video", "--compare"])
    return code, out


def test_episode_writes_metrics_csv_and_plots(filmed_run):
    code, out = filmed_run
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "cavity.png", "comparison.json", "comparison.png", "metrics.json", "pulses.csv", "pulses.png", "video.mp4",
    ]
    assert not any(p.name.endswith(".partial") for p in out.parent.iterdir())
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(REQUIRED) <= set(metrics)
    assert metrics["n_pulses"] == 6 and metrics["policy"] == "planner" and metrics["seed"] == 0
    assert metrics["config"]["raster_size"] == SMALL["raster_size"]
    assert metrics["beam_angle_error_deg_median"] < 0.1 and metrics["center_error_mm_median"] < 0.1
    with open(out / "pulses.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 6 and [int(r["index"]) for r in rows] == list(range(6))
    assert sum(float(r["overcut_mm3"]) for r in rows) == pytest.approx(metrics["overcut_mm3"], rel=1e-9)
    assert sum(float(r["removed_target_mm3"]) for r in rows) == pytest.approx(metrics["removed_target_mm3"], rel=1e-9)
    for name in ("cavity.png", "pulses.png", "comparison.png"):
        image = imageio.imread(out / name)
        assert image.ndim == 3 and image.shape[0] > 200 and image.std() > 10
    comparison = json.loads((out / "comparison.json").read_text())
    assert set(comparison) == {"planner", "perpendicular", "overcut_ratio", "removed_target_ratio"}
    assert comparison["planner"]["overcut_mm3"] == pytest.approx(metrics["overcut_mm3"])


def test_video_decodes_with_the_expected_frames(filmed_run):
    _, out = filmed_run
    with open(out / "pulses.csv", newline="") as handle:
        steps = [int(r["settle_steps"]) for r in csv.DictReader(handle)]
    expected = sum(math.ceil(s / 17) + FIRING_FRAMES for s in steps)  # a frame every 17 steps, then the beam
    reader = imageio.get_reader(out / "video.mp4", "ffmpeg")
    meta = reader.get_meta_data()
    frames = [np.asarray(f) for f in reader]
    reader.close()
    assert meta["fps"] == pytest.approx(30.0) and meta["codec"] == "h264"
    assert len(frames) == expected == json.loads((out / "metrics.json").read_text())["video_frames"]
    assert frames[0].shape == (FRAME_SIZE[1], 2 * FRAME_SIZE[0], 3)
    assert min(f.std() for f in frames) > 10  # never blank
    red = [((f[..., 0] > 200) & (f[..., 1] < 90) & (f[..., 2] < 90)).sum() for f in frames]
    firing = np.cumsum([math.ceil(s / 17) + FIRING_FRAMES for s in steps]) - 1  # last frame of each pulse
    assert all(red[k] > 50 for k in firing)  # the beam is drawn while firing
    assert red[0] < 5
    close_first = frames[0][:, FRAME_SIZE[0]:].astype(int)
    close_last = frames[-1][:, FRAME_SIZE[0]:].astype(int)
    assert np.abs(close_last - close_first).sum(axis=2).max() > 60  # the cavity has grown in the close-up


def test_same_seed_same_metrics(tmp_path):
    config = write_config(tmp_path, {**SMALL, "raster_jitter": 1e-4})
    results = []
    for name in ("a", "b"):
        assert main(["episode", "--config", config, "--policy", "planner", "--out", str(tmp_path / name),
                     "--seed", "3"]) == 0
        metrics = json.loads((tmp_path / name / "metrics.json").read_text())
        results.append({k: v for k, v in metrics.items() if not k.endswith("_s") and not k.endswith("_ms_mean")
                        and k != "pulses_per_s"})
        results[-1]["csv"] = [
            {k: v for k, v in row.items() if not k.endswith("_ms")}
            for row in csv.DictReader(open(tmp_path / name / "pulses.csv", newline=""))
        ]
    assert results[0] == results[1]


@pytest.mark.parametrize(
    "values, message",
    [
        ({"raster_spacin": 0.001}, "unknown episode config key"),
        ({"raster_center": [0.013, 0.0]}, "target outside the tissue"),
        ({"boundary": {"kind": "tilted_plane", "slope": 0.5, "azimuth": 0.0, "offset": 0.002}}, "over healthy"),
        (
            {**SMALL, "scene": {"tissue_center": [0.7, 0.1, 0.8], "table_size": [2.0, 0.8]},
             "boundary": {"kind": "tilted_plane", "slope": 0.5236, "azimuth": 3.1416, "offset": -0.003,
                          "floor": 0.0005}},
            "out of reach",
        ),
    ],
)
def test_bad_input_exits_2_and_leaves_nothing(tmp_path, capsys, values, message):
    out = tmp_path / "out"
    out.mkdir()
    (out / "metrics.json").write_text("earlier results")  # an earlier run (a folder of other files is refused)
    code = main(["episode", "--config", write_config(tmp_path, values), "--out", str(out), "--video"])
    assert code == 2
    assert message in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["episode.json", "out"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--policy", "greedy"], "unknown policy 'greedy'"),
        (["--policy", "no_such_module_xyz:Policy"], "cannot import policy module"),
        (["--policy", "planner", "--compare", "planner"], "another policy"),
        (["--policy", "planner", "--compare", "greedy"], "unknown policy 'greedy'"),
    ],
)
def test_bad_policy_exits_2_before_anything_runs(tmp_path, capsys, argv, message):
    assert main(["episode", *argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


USER_POLICY = """
import numpy as np
from lasersim.policy import PulseCommand


class TiltAway:
    \"\"\"A user's policy: a fixed tilt of -0.3 rad about y, away from the default sloped margin.\"\"\"

    name = "tilt_away"

    def reset(self, seed=None):
        self.pulses = 0

    def act(self, view):
        assert not view.heights.flags.writeable and view.pulse_index == self.pulses
        self.pulses += 1
        return PulseCommand(np.array([0.0, -0.3, 0.0]))
"""


def _run_cli(tmp_path, *argv):
    import os
    import subprocess
    import sys

    (tmp_path / "my_policies.py").write_text(USER_POLICY)
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    return subprocess.run([sys.executable, "-m", "lasersim.cli", *argv], capture_output=True, text=True,
                          env=env, cwd="/", timeout=600)


def test_a_user_policy_class_runs_under_episode_and_compares(tmp_path):
    config = write_config(tmp_path, SMALL)
    out = tmp_path / "out"
    done = _run_cli(tmp_path, "episode", "--config", config, "--policy", "my_policies:TiltAway",
                    "--compare", "perpendicular", "--out", str(out))
    assert done.returncode == 0, done.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["policy"] == "tilt_away" and metrics["n_pulses"] == 6
    with open(out / "pulses.csv", newline="") as handle:
        assert {round(float(row["theta_y_deg"]), 9) for row in csv.DictReader(handle)} == {
            round(math.degrees(-0.3), 9)}
    comparison = json.loads((out / "comparison.json").read_text())
    assert set(comparison) == {"tilt_away", "perpendicular", "overcut_ratio", "removed_target_ratio"}
    assert comparison["removed_target_ratio"] == pytest.approx(
        comparison["tilt_away"]["removed_target_mm3"] / comparison["perpendicular"]["removed_target_mm3"])
    assert comparison["tilt_away"]["tilt_deg_median"] == pytest.approx(math.degrees(0.3))


def test_a_user_policy_class_runs_under_evaluate(tmp_path):
    done = _run_cli(tmp_path, "evaluate", "--policy", "my_policies:TiltAway", "--policy", "perpendicular",
                    "--episodes", "1", "--json")
    assert done.returncode == 0, done.stderr
    results = json.loads(done.stdout)
    assert list(results) == ["my_policies:TiltAway", "perpendicular"]
    assert results["my_policies:TiltAway"]["n_pulses"] == 36
    # tilting away from the sloped margin cuts less healthy tissue than firing straight down
    assert results["my_policies:TiltAway"]["overcut_mm3_mean"] < results["perpendicular"]["overcut_mm3_mean"]
