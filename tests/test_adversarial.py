"""The project's adversarial suite: hostile configs and CLI arguments end in a named error, never a traceback.

Every CLI case asserts exit code 2, one line on stderr, nothing written and an older output
folder intact; the work itself (building the surgery, running the tests, training) is
replaced by a tripwire, so a case also proves that the check comes *before* the work.
Config cases are property-based (hypothesis): each bad value of each numeric key, nested
scene and planner options included, raises a :class:`~lasersim.errors.LasersimError`.
"""

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lasersim.cli import main
from lasersim.envs import commands, training
from lasersim.envs.surgery import EpisodeConfig
from lasersim.errors import LasersimError
from lasersim.planners import experiments


@pytest.fixture
def tripwire(monkeypatch):
    """Make the expensive work of every command fail the test if it is reached."""
    def reached(*args, **kwargs):
        raise AssertionError("the command started its work before rejecting the input")

    monkeypatch.setattr(commands, "LaserSurgery", reached)
    monkeypatch.setattr(training, "train", reached)
    for name in experiments.TESTS:
        monkeypatch.setitem(experiments.TESTS, name, reached)


@pytest.fixture
def workspace(tmp_path):
    """A folder holding an older run ``old/`` (one file), a regular file and a dangling symlink."""
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "metrics.json").write_text("older run")
    (tmp_path / "file").write_text("x")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere" / "dir")
    return tmp_path


def _snapshot(root):
    return sorted((str(p.relative_to(root)), p.read_bytes() if p.is_file() and not p.is_symlink() else None)
                  for p in root.rglob("*"))


def _rejected(argv, workspace, capsys, needle):
    """Run ``lasersim ARGV``: exit 2, one line naming ``needle``, ``workspace`` unchanged; return the line."""
    before = _snapshot(workspace)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and needle in err, err
    assert _snapshot(workspace) == before
    return err


COMMANDS = {
    "episode": ["episode"],
    "episode --video --compare": ["episode", "--video", "--compare"],
    "experiment": ["experiment", "test1"],
    "train": ["train", "ppo", "--timesteps", "10"],
}


@pytest.mark.parametrize("seed", ["-1", "1.5", "abc", "", str(2**64), "1e3"])
@pytest.mark.parametrize("command", [["episode", "--out", "{old}"], ["fit", "--synthetic"],
                                     ["evaluate", "--policy", "random", "--episodes", "1"],
                                     ["experiment", "test1", "--out", "{old}"],
                                     ["train", "ppo", "--timesteps", "10", "--out", "{old}"]])
def test_bad_seeds_exit_2(command, seed, workspace, capsys, tripwire):
    argv = [arg.format(old=workspace / "old") for arg in command] + ["--seed", seed]
    _rejected(argv, workspace, capsys, "--seed")


@pytest.mark.parametrize("out", ["file/out", "file", "dangling", "/proc/lasersim-test/out", "/sys/lasersim-test", "."])
@pytest.mark.parametrize("command", list(COMMANDS))
def test_unwritable_out_exits_2_before_the_work(command, out, workspace, capsys, tripwire):
    """... and a folder of other files (here the workspace itself), which replacing whole would delete."""
    target = out if out.startswith("/") else str(workspace / out)
    _rejected([*COMMANDS[command], "--out", target], workspace, capsys, "--out")


def test_train_with_bad_timesteps_leaves_no_empty_folders(workspace, capsys):
    _rejected(["train", "ppo", "--timesteps", "-1", "--out", str(workspace / "a" / "b" / "c" / "o")],
              workspace, capsys, "timesteps")


@pytest.mark.parametrize("text, needle", [
    (b'{"eps": 6e-4, "laser": "co2_\xff"}', "UTF-8"),
    (b'{"raster_passes": ' + b"7" * 5000 + b"}", "5000 digits"),
    (b"[" * 100000 + b"]" * 100000, "nested"),
    (b'{"eps": NaN}', "NaN"),
    (b'{"eps": 1e999}', "overflows"),
    (b'{"eps": true}', "eps"),
    (b'{"scene": {"standoff": true}}', "standoff"),
    (b'{"raster_size": [0.006, false]}', "raster_size"),
])
def test_hostile_config_files_exit_2(text, needle, workspace, capsys, tripwire):
    (workspace / "config.json").write_bytes(text)
    _rejected(["episode", "--config", str(workspace / "config.json"), "--out", str(workspace / "old")],
              workspace, capsys, needle)


# -- property-based: every numeric config key refuses every kind of bad value -------------------------

BAD_SCALARS = st.one_of(
    st.booleans(), st.none(), st.text(max_size=3), st.lists(st.floats(), max_size=2),
    st.floats(max_value=0.0), st.sampled_from([math.nan, math.inf, -math.inf]), st.integers(max_value=0),
)
POSITIVE_KEYS = ["field_spacing", "field_margin", "raster_spacing", "eps", "contour_radius", "contour_spacing"]
SCENE_POSITIVE_KEYS = ["thickness", "max_depth", "standoff", "table_height"]
VECTOR_KEYS = {"raster_center": 2, "raster_size": 2, "theta_lower": 3, "theta_upper": 3}
INTEGER_KEYS = ["raster_passes", "settle_steps"]


@settings(max_examples=80, deadline=None)
@given(key=st.sampled_from(POSITIVE_KEYS + ["amplitude", "raster_jitter"]), value=BAD_SCALARS)
def test_positive_keys_refuse_bad_values(key, value):
    if key == "amplitude" and value is None or key == "raster_jitter" and value in (0, 0.0) and value is not False:
        return  # the two values these keys accept
    with pytest.raises(LasersimError, match=key):
        EpisodeConfig.from_dict({key: value})


@settings(max_examples=40, deadline=None)
@given(key=st.sampled_from(SCENE_POSITIVE_KEYS), value=BAD_SCALARS)
def test_scene_keys_refuse_bad_values(key, value):
    with pytest.raises(LasersimError, match=key):
        EpisodeConfig.from_dict({"scene": {key: value}})


@settings(max_examples=60, deadline=None)
@given(key=st.sampled_from(sorted(VECTOR_KEYS)), data=st.data())
def test_vector_keys_refuse_booleans_non_finite_and_wrong_lengths(key, data):
    size = VECTOR_KEYS[key]
    good = list(EpisodeConfig.default().to_dict()[key])
    position = data.draw(st.integers(0, size - 1))
    bad_item = data.draw(st.one_of(st.booleans(), st.sampled_from([math.nan, math.inf]), st.text(max_size=2)))
    value = data.draw(st.sampled_from([
        good[:position] + [bad_item] + good[position + 1:],
        good + [0.0],
        good[:-1],
    ]))
    with pytest.raises(LasersimError, match=key):
        EpisodeConfig.from_dict({key: value})


@settings(max_examples=40, deadline=None)
@given(key=st.sampled_from(INTEGER_KEYS),
       value=st.one_of(st.booleans(), st.integers(max_value=0), st.floats(), st.text(max_size=2), st.none()))
def test_integer_keys_refuse_bad_values(key, value):
    with pytest.raises(LasersimError, match=key):
        EpisodeConfig.from_dict({key: value})


JSON_VALUES = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(), st.floats(allow_nan=False), st.text(max_size=4)),
    lambda children: st.lists(children, max_size=3) | st.dictionaries(st.text(max_size=4), children, max_size=3),
    max_leaves=8,
)


@settings(max_examples=150, deadline=None)
@given(values=st.dictionaries(st.sampled_from(sorted(EpisodeConfig.default().to_dict())), JSON_VALUES, max_size=3))
def test_any_json_config_is_accepted_or_a_named_error(values, tmp_path_factory):
    path = tmp_path_factory.mktemp("config") / "config.json"
    path.write_text(json.dumps(values))
    try:
        EpisodeConfig.from_json(path)
    except LasersimError:
        pass


# -- sizes: every size a user controls is refused before anything is allocated -------------------------

@pytest.mark.parametrize("config, key", [
    ({"raster_size": [1000, 1000]}, "raster_size"),
    ({"raster_spacing": 1e-7}, "raster_spacing"),
    ({"raster_passes": 10**17}, "raster_passes"),
    ({"field_spacing": 2e-5}, "field_spacing"),
    ({"contour_spacing": 1e-7}, "contour_spacing"),
    ({"scene": {"hfield_shape": [30001, 30001]}}, "hfield_shape"),
    ({"planner": {"method": "grid", "resolution": 1e-7}}, "resolution"),
    ({"planner": {"method": "multistart", "seeds": 10**9}}, "seeds"),
])
def test_oversized_configs_exit_2_naming_key_and_limit(config, key, workspace, capsys, tripwire):
    (workspace / "config.json").write_text(json.dumps(config))
    line = _rejected(["episode", "--config", str(workspace / "config.json"), "--out", str(workspace / "old")],
                     workspace, capsys, key)
    assert "256 MiB" in line


@pytest.mark.parametrize("planner, needle", [
    ({"method": "proj_gd_selection", "step": -1.0}, "step"),
    ({"method": "proj_gd_selection", "step": True}, "step"),
    ({"method": "lbfgsb", "max_iterations": 2.5}, "max_iterations"),
    ({"method": "grid", "batch": 0}, "batch"),
    ({"method": "multistart", "starts": "2"}, "starts"),
])
@pytest.mark.parametrize("flags", [["--policy", "perpendicular"], ["--compare"]])
def test_bad_planner_option_values_are_refused_before_the_episode(planner, needle, flags, workspace, capsys,
                                                                   tripwire):
    (workspace / "config.json").write_text(json.dumps({"planner": planner}))
    _rejected(["episode", *flags, "--config", str(workspace / "config.json"), "--out", str(workspace / "old")],
              workspace, capsys, needle)


def test_a_coarse_heightfield_gets_a_real_message():
    from lasersim.envs.surgery import LaserSurgery

    with pytest.raises(LasersimError, match="hfield_shape.*coarser than an eighth of a pulse's footprint radius"):
        LaserSurgery({"scene": {"hfield_shape": [3, 3], "visual_shape": [3, 3]}}, arm="kinematic")


def test_the_env_refuses_a_huge_patch_before_allocating_it():
    import gymnasium

    import lasersim.envs  # noqa: F401  (registers the env)

    with pytest.raises(LasersimError, match=r"patch_size must be in \[2, 256\], got 100000"):  # PATCH_SIZE_MAX
        gymnasium.make("lasersim/LaserAblation-v0", arm="kinematic", patch_size=10**5)
