"""Rendering, video recording, and fuzzed action sequences."""

import copy

import gymnasium as gym
import numpy as np
import pytest
from conftest import assert_lines_inside_limits
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import an_envs  # noqa: F401
from an_envs.envs import ENV_IDS


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_rgb_array_frame_keeps_every_line_inside_a_cubic_view(env_id):
    pytest.importorskip("matplotlib")
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=3)
    for _ in range(20):
        env.step(env.action_space.sample())
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 0  # something was drawn
    ax = _frame_axes(env)
    assert_lines_inside_limits(ax)
    spans = [np.ptp(lim) for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
    np.testing.assert_allclose(spans, spans[0])  # a cube: the formation keeps its shape
    env.close()


def test_record_video_writes_a_file(tmp_path):
    pytest.importorskip("moviepy")
    env = gym.make("an_envs/SourceSeeking-v0", render_mode="rgb_array", max_episode_steps=20)
    env = gym.wrappers.RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda e: True,
                                   disable_logger=True)  # fmt: skip
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        done = term or trunc
    env.close()
    assert list((tmp_path / "videos").glob("*.mp4"))


@pytest.mark.parametrize("autoreset", ["NextStep", "SameStep"])
def test_native_vector_env_renders_each_cluster_as_its_single_env_would(autoreset):
    # One frame per cluster, as SyncVectorEnv gives (what the vector RecordVideo takes), each
    # drawing that cluster's own path, which starts again when the cluster is reset.
    pytest.importorskip("matplotlib")
    quiet = dict(wind="off", noise="off")
    starts = [(-150.0, 80.0, 200.0, 0.3), (120.0, -60.0, 300.0, -1.0)]
    native = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=2, max_episode_steps=6,
                          vectorization_mode="vector_entry_point", render_mode="rgb_array",
                          autoreset_mode=autoreset, start=starts, **quiet)  # fmt: skip
    singles = [gym.make("an_envs/SourceSeeking-v0", render_mode="rgb_array", start=s, **quiet)
               for s in starts]  # fmt: skip
    native.reset(seed=0)
    for env in singles:
        env.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(4):
        action = rng.uniform(-1, 1, (2, 3)).astype(np.float32)
        native.step(action)
        for env, a in zip(singles, action):
            env.step(a)
    frames = native.render()
    assert len(frames) == 2
    for frame, viewer, env in zip(frames, native.unwrapped._renderer.viewers, singles):
        assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8 and frame.std() > 0
        alone = np.asarray(env.unwrapped._renderer.viewer.trail)
        assert viewer.trail.shape == alone.shape == (5, 3)
        np.testing.assert_allclose(viewer.trail, alone, atol=1e-6)
    for _ in range(3):  # the episodes end at step 6; each cluster then starts a new path
        native.step(rng.uniform(-1, 1, (2, 3)).astype(np.float32))
    native.render()
    truth = native.unwrapped.engine.truth
    for viewer in native.unwrapped._renderer.viewers:
        want = 1 if autoreset == "NextStep" else 2  # reset on step 7, or within step 6
        assert len(viewer.trail) == want
        np.testing.assert_array_equal(viewer.trail[-1], truth.point[viewer.row])
    with pytest.raises(ValueError, match="'human'"):
        gym.make_vec("an_envs/SourceSeeking-v0", num_envs=2, render_mode="human",
                     vectorization_mode="vector_entry_point")  # fmt: skip


@pytest.mark.parametrize("autoreset", ["NextStep", "SameStep"])
def test_a_rendering_vector_env_keeps_only_the_running_episodes_points(autoreset):
    # A video of a long training run must not hold every step the batch ever flew: the points
    # kept go back only to the start of the oldest episode still running.
    pytest.importorskip("matplotlib")
    native = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=3, max_episode_steps=4,
                          vectorization_mode="vector_entry_point", render_mode="rgb_array",
                          autoreset_mode=autoreset)  # fmt: skip
    native.reset(seed=0)
    native.action_space.seed(0)
    for _ in range(40):
        native.step(native.action_space.sample())
    assert len(native.unwrapped._renderer._points) <= 6
    for viewer, frame in zip(native.unwrapped._renderer.viewers, native.render()):
        assert 1 <= len(viewer.trail) <= 5 and frame.std() > 0
    native.close()


def test_each_episode_draws_its_own_path_from_its_own_start():
    # A single env's new episode, and one cluster of a vector env reset alone, start a new path;
    # the clusters not reset keep theirs.
    pytest.importorskip("matplotlib")
    env = gym.make("an_envs/SourceSeeking-v0", render_mode="rgb_array")
    env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(3):
        env.step(env.action_space.sample())
    env.reset()
    env.step(env.action_space.sample())
    env.render()
    assert len(env.unwrapped._renderer.viewer.trail) == 2
    native = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=2, render_mode="rgb_array",
                          vectorization_mode="vector_entry_point")  # fmt: skip
    native.reset(seed=0)
    native.action_space.seed(0)
    for _ in range(3):
        native.step(native.action_space.sample())
    native.reset(options={"reset_mask": np.array([True, False])})
    first = native.unwrapped.engine.truth.point[0].copy()
    for _ in range(2):
        native.step(native.action_space.sample())
    native.render()
    viewers = native.unwrapped._renderer.viewers
    assert [len(v.trail) for v in viewers] == [3, 6]
    np.testing.assert_array_equal(viewers[0].trail[0], first)


def test_each_frame_draws_its_own_clusters_drones_frame_and_time():
    """A vector env's frame of cluster k draws cluster k: its drones where they are, its
    frame's axes from its point, one cluster length long (X_C along its heading and Z_C up,
    flying level without wind or noise), and its own time, after a reset of the other alone."""
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    starts = [[0.0, 0.0, 100.0, 1.0], [150.0, -80.0, 120.0, -2.0]]
    native = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=2, render_mode="rgb_array",
                          vectorization_mode="vector_entry_point", wind="off",
                          noise="off")  # fmt: skip
    native.reset(seed=0, options={"start": starts})
    hold = np.zeros(native.action_space.shape)
    for _ in range(3):
        native.step(hold)
    native.reset(options={"reset_mask": np.array([True, False]), "start": starts})
    native.step(hold)
    eng = native.unwrapped.engine
    assert eng.sim.t.tolist() == pytest.approx([0.1, 0.4])
    for viewer, (_, _, _, heading), t in zip(native.unwrapped._renderer.viewers, starts,
                                             ("0.1", "0.4")):  # fmt: skip
        fig = Figure()
        viewer._draw(fig)
        ax = fig.axes[0]
        row = viewer.row
        (drones,) = [c for c in ax.collections if c.get_label() == "drones"]
        np.testing.assert_allclose(np.column_stack(drones._offsets3d), eng.sim.state.pos[row])
        # Each arrow's shaft is its first segment, from its tip back to its tail.
        shafts = [np.asarray(c._segments3d)[0] for c in ax.collections
                  if type(c).__name__ == "Line3DCollection"]  # fmt: skip
        assert len(shafts) == 3
        point, length = eng.truth.point[row], eng.length_scale
        for tip, tail in shafts:
            np.testing.assert_allclose(tail, point)
            assert np.linalg.norm(tip - tail) == pytest.approx(length)
        x_axis, _, z_axis = (tip - tail for tip, tail in shafts)
        along = length * np.array([np.cos(heading), np.sin(heading), 0.0])
        np.testing.assert_allclose(x_axis, along, atol=1e-6 * length)
        np.testing.assert_allclose(z_axis, [0.0, 0.0, length], atol=1e-6 * length)
        assert ax.get_title().endswith(f"t = {t} s")
    native.close()


def test_vector_record_video_records_the_native_vector_env(tmp_path):
    pytest.importorskip("moviepy")
    from gymnasium.wrappers.vector import RecordVideo

    env = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=2, max_episode_steps=5,
                       render_mode="rgb_array",
                       vectorization_mode="vector_entry_point")  # fmt: skip
    env = RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda e: True,
                      disable_logger=True)  # fmt: skip
    env.reset(seed=0)
    for _ in range(6):
        env.step(env.action_space.sample())
    env.close()
    assert list((tmp_path / "videos").glob("*.mp4"))


def test_a_rendering_env_copies_and_pickles():
    pytest.importorskip("matplotlib")
    import pickle

    env = gym.make("an_envs/SourceSeeking-v0", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    for twin in (copy.deepcopy(env), pickle.loads(pickle.dumps(env))):
        np.testing.assert_array_equal(twin.render(), env.render())
    native = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=2, render_mode="rgb_array",
                          vectorization_mode="vector_entry_point")  # fmt: skip
    native.reset(seed=0)
    assert len(copy.deepcopy(native).render()) == 2


def test_render_and_state_before_reset_are_named_on_every_front():
    # The vector env's was NumPy's "need at least one array to stack", the PettingZoo env's an
    # AttributeError, and so was a single env's unwrapped (its OrderEnforcing raises
    # ResetNeeded first). The renderers now say it, once for every front.
    from an_envs.multiagent import source_seeking_v0

    for mode in (None, "rgb_array"):
        vec = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=2, render_mode=mode,
                           vectorization_mode="vector_entry_point")  # fmt: skip
        with pytest.raises(RuntimeError, match=r"^render\(\) called before reset\(\)"):
            vec.render()
        with pytest.raises(RuntimeError, match=r"^render\(\) called before reset\(\)"):
            gym.make("an_envs/SourceSeeking-v0", render_mode=mode).unwrapped.render()
        with pytest.raises(RuntimeError, match=r"reset\(\) before step\(\)"):
            vec.step(np.zeros((2, 3)))
        with pytest.raises(RuntimeError, match=r"render\(\) called before reset\(\)"):
            source_seeking_v0.parallel_env(render_mode=mode).render()
        with pytest.raises(gym.error.ResetNeeded):
            gym.make("an_envs/SourceSeeking-v0", render_mode=mode).render()
    with pytest.raises(RuntimeError, match=r"state\(\) called before reset\(\)"):
        source_seeking_v0.parallel_env().state()  # was an AttributeError too


def test_render_without_a_render_mode_warns_and_draws_nothing():
    # On every front, as Gymnasium's own envs do (the PettingZoo env once said nothing).
    from an_envs.multiagent import source_seeking_v0

    fronts = [
        gym.make("an_envs/SourceSeeking-v0"),
        gym.make_vec(
            "an_envs/SourceSeeking-v0", num_envs=2, vectorization_mode="vector_entry_point"
        ),
        source_seeking_v0.parallel_env(),
    ]
    for env in fronts:
        env.reset(seed=0)
        with pytest.warns(UserWarning, match="render\\(\\) called without a render_mode"):
            assert env.render() is None


def test_render_mode_is_checked_at_construction():
    # Gymnasium's make warns of a mode outside the metadata's; the env itself refuses it.
    from an_envs.multiagent import source_seeking_v0

    with pytest.raises(ValueError, match="render_mode"), pytest.warns(UserWarning, match="ascii"):
        gym.make("an_envs/SourceSeeking-v0", render_mode="ascii")
    native_only = r"render_mode must be one of \['rgb_array'\] or None for the native vector env"
    with pytest.raises(ValueError, match=native_only):
        gym.make_vec("an_envs/SourceSeeking-v0", num_envs=2, render_mode="human",
                     vectorization_mode="vector_entry_point")  # fmt: skip
    with pytest.raises(
        ValueError, match="render_mode must be 'rgb_array', 'human' or None, got 'ascii'"
    ):
        source_seeking_v0.parallel_env(render_mode="ascii")


finite = st.floats(-1e6, 1e6, width=32)
special = st.sampled_from([np.nan, np.inf, -np.inf, 1e30, -1e30, 0.0, 1.0, -1.0])
entry = st.one_of(finite, special)


@settings(
    max_examples=8,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.large_base_example],
)
@given(st.lists(st.tuples(st.lists(entry, min_size=5, max_size=5), st.integers(1, 120)),
                min_size=8, max_size=40),
       st.sampled_from(["an_envs/SourceSeeking-v0", "an_envs/PlumeFollowing-v0",
                        "an_envs/IsosurfaceMapping-v0"]))  # fmt: skip
def test_fuzzed_actions_never_produce_nan_and_bad_ones_are_rejected(rows, env_id):
    """Each fuzzed action is held for a fuzzed number of steps: thousands of steps per example."""
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    size = env.action_space.shape[0]
    for row, repeat in rows:
        action = np.array(row[:size], np.float32)
        if not np.all(np.isfinite(action)):
            twin = copy.deepcopy(env)
            with pytest.raises(ValueError, match="index"):
                env.step(action)
            probe = np.zeros(size, np.float32)
            np.testing.assert_array_equal(env.step(probe)[0], twin.step(probe)[0])
            continue
        for _ in range(repeat):
            obs, reward, term, trunc, _ = env.step(action)
            assert np.all(np.isfinite(obs)) and np.isfinite(reward)
            assert env.observation_space.contains(obs)
            if term or trunc:
                obs, _ = env.reset()


def test_missing_matplotlib_raises_dependency_not_installed(monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_matplotlib(name, *args, **kwargs):
        if name.startswith("matplotlib"):
            raise ImportError("no matplotlib here")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_matplotlib)
    with pytest.raises(gym.error.DependencyNotInstalled, match="plot"):
        gym.make("an_envs/SourceSeeking-v0", render_mode="rgb_array")
    gym.make("an_envs/SourceSeeking-v0").reset(seed=0)  # no render mode: no matplotlib needed


def test_a_frame_shows_the_field_around_the_cluster_at_its_altitude(monkeypatch):
    # The view spans at least half the workspace's narrowest side, centred on the cluster, so
    # that the field's context shows; a source-seeking field is cut at the cluster's altitude.
    pytest.importorskip("matplotlib")
    from an_envs.envs import viewer

    cuts = []
    draw = viewer.draw_field_context
    monkeypatch.setattr(viewer, "draw_field_context",
                        lambda *args, plane_z, **kw: cuts.append(plane_z) or draw(
                            *args, plane_z=plane_z, **kw))  # fmt: skip
    env = gym.make("an_envs/SourceSeeking-v0", render_mode="rgb_array")
    env.reset(seed=2)
    env.action_space.seed(2)
    env.step(env.action_space.sample())
    ax = _frame_axes(env)
    point = env.unwrapped.engine.truth.point[0]
    assert cuts == [point[2]]
    ws = env.unwrapped.engine.task.workspace
    half = 0.25 * np.min(ws[:, 1] - ws[:, 0])  # 200 m for SourceSeeking's 800 m workspace
    for lim, centre in zip((ax.get_xlim(), ax.get_ylim(), ax.get_zlim()), point):
        assert lim[0] <= centre - half + 1e-6 and lim[1] >= centre + half - 1e-6


def _frame_axes(env):
    from matplotlib.figure import Figure

    fig = Figure()
    env.unwrapped._renderer.viewer._draw(fig)
    return fig.axes[0]


@pytest.mark.parametrize("field", ["plume_1", "plume_2", "line"])
def test_plume_frame_draws_the_axis_cut_to_the_view(field):
    """D1's axes bend away exponentially (plume 1's is 1e6 m off at 400 m): the frame cuts them
    to the view box instead of drawing kilometres outside it, and a LinePlume draws too."""
    pytest.importorskip("matplotlib")
    from an_envs.fields import LinePlume

    if field == "line":
        field = LinePlume(source=(0.0, 0.0, 50.0), direction=(1.0, 0.0, 0.2), length=300.0)
    env = gym.make("an_envs/PlumeFollowing-v0", render_mode="rgb_array", field=field,
                   start=(20.0, 10.0, 60.0, 0.0))  # fmt: skip
    env.reset(seed=0)
    for _ in range(5):
        env.step(env.action_space.sample())
    ax = _frame_axes(env)
    axis = [line for line in ax.lines if line.get_label() == "plume axis"]
    assert len(axis) == 1
    assert np.isfinite(np.asarray(axis[0].get_data_3d(), float)).any()
    assert_lines_inside_limits(ax)
    assert env.render().shape == (480, 640, 3)


def test_field_context_cuts_curves_to_the_box_and_marks_the_source():
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    from an_envs.envs.field_context import clipped, draw_field_context, plume_axis_points
    from an_envs.fields import LinePlume, paper_field

    lo, hi = np.array([-50.0, -50.0, 0.0]), np.array([50.0, 50.0, 200.0])
    cut = clipped([[0.0, 0.0, 50.0], [60.0, 0.0, 50.0], [0.0, 0.0, -1.0]], lo, hi)
    assert np.isfinite(cut[0]).all() and np.isnan(cut[1:]).all()
    # Points on plume 1's axis, where D1 peaks across it; the rest of the axis is off the box.
    plume = paper_field("plume_1")
    points = plume_axis_points(plume, lo, hi, 0.0)
    inside = points[np.isfinite(points).all(axis=1)]
    assert 0 < len(inside) < len(points)
    np.testing.assert_allclose(plume.axis(inside[:, 2]), inside[:, :2], atol=1e-9)
    line = plume_axis_points(LinePlume(source=(0, 0, 10), direction=(1, 0, 0), length=200.0),
                             lo, hi, 0.0)  # fmt: skip
    finite = line[np.isfinite(line).all(axis=1)]
    assert finite[:, 0].max() <= 50.0 and np.allclose(finite[:, 1:], [0.0, 10.0])

    env = gym.make("an_envs/SourceSeeking-v0")
    env.reset(seed=0)
    ax = Figure().add_subplot(projection="3d")
    engine = env.unwrapped.engine
    draw_field_context(ax, engine.task, engine.field, [-100, -100, -10], [100, 100, 190], 0.0,
                       plane_z=100.0)  # fmt: skip
    (source,) = [c for c in ax.collections if c.get_label() == "source"]
    np.testing.assert_allclose(np.asarray(source._offsets3d, float).ravel(), [0.0, 0.0, 0.0])


def test_a_view_box_is_a_cube_a_tenth_wider_than_what_it_holds():
    from an_envs.envs.field_context import view_box

    lo, hi = view_box([[0.0, 0.0, 0.0], [100.0, 50.0, 20.0], [40.0, 10.0, 5.0]], min_half=10.0)
    np.testing.assert_allclose((lo + hi) / 2, [50.0, 25.0, 10.0])
    np.testing.assert_allclose(hi - lo, [110.0, 110.0, 110.0])  # the widest side, and a tenth
    lo, hi = view_box([[5.0, 5.0, 5.0]], min_half=30.0)
    np.testing.assert_allclose([lo, hi], [[-25.0] * 3, [35.0] * 3])


def test_a_moving_sources_path_runs_over_the_flight_to_where_the_source_is_at_its_end():
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    from an_envs.envs.field_context import draw_field_context, view_box

    env = gym.make("an_envs/MovingSourceSeeking-v0")
    env.reset(seed=0)
    engine = env.unwrapped.engine
    t0, t_end = 10.0, 300.0
    ends = engine.task.source(np.array([t0, t_end]))
    assert np.linalg.norm(ends[1] - ends[0]) > 10.0  # the source moved
    lo, hi = view_box(ends, min_half=50.0)
    ax = Figure().add_subplot(projection="3d")
    draw_field_context(ax, engine.task, engine.field, lo, hi, t0, plane_z=100.0, t_end=t_end)
    (path,) = [line for line in ax.lines if line.get_label() == "source path"]
    xyz = np.column_stack(path.get_data_3d())
    np.testing.assert_allclose(xyz[[0, -1]], ends)
    (star,) = [c for c in ax.collections if c.get_label() == "source"]
    np.testing.assert_allclose(np.column_stack(star._offsets3d)[0], ends[1])


def test_field_context_draws_only_what_lies_in_the_field_and_the_box():
    # Below z_min D1 is continued as constant in z (an_envs/fields.py), which is no plume: its
    # axis is drawn from z_min up. An isosurface the box does not cross draws no contour (and
    # matplotlib's "no contour levels" warning is not raised).
    pytest.importorskip("matplotlib")
    import warnings

    from matplotlib.figure import Figure

    from an_envs.envs.field_context import draw_field_context, plume_axis_points
    from an_envs.fields import paper_field

    plume = paper_field("plume_1")
    points = plume_axis_points(plume, np.array([-50.0, -50.0, -60.0]),
                               np.array([50.0, 50.0, 100.0]), 0.0)  # fmt: skip
    drawn = points[np.isfinite(points).all(axis=1)]
    assert len(drawn) and drawn[:, 2].min() == plume.z_min

    env = gym.make("an_envs/IsosurfaceNavigation-v0")
    env.reset(seed=0)
    engine = env.unwrapped.engine

    def contours(lo, hi):
        ax = Figure().add_subplot(projection="3d")
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            draw_field_context(ax, engine.task, engine.field, lo, hi, 0.0, plane_z=0.0)
        return len(ax.collections)

    assert contours([-400, -400, 0], [400, 400, 400]) > 0
    assert contours([-1000, -1000, 2000], [1000, 1000, 4000]) == 0
