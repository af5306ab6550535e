"""Animations (pi2kcca.animation, `pi2kcca animate`, `run --animate`, reproduce's GIFs): the
frames are read back with Pillow (GIF) and imageio-ffmpeg (MP4), the real libraries, and
checked: their number (one every 1/fps s of the movement, and the end), their size, the via
points' crosses where the via points project, and the tool where its forward kinematics puts
it. Bad input is refused with a message naming it, and leaves no file.
"""

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pi2kcca
import PIL.Image
import pytest
from pi2kcca import animation, cli, plotting



def rgb(colour):
    return np.array([int(colour[i:i + 2], 16) for i in (1, 3, 5)])


def gif_frames(path):
    """Every frame of a GIF as an (H, W, 3) array, and the frames' durations (ms)."""
    frames, durations = [], []
    with PIL.Image.open(path) as image:
        assert image.format == "GIF"
        for k in range(image.n_frames):
            image.seek(k)
            frames.append(np.asarray(image.convert("RGB")))
            durations.append(image.info["duration"])
    return frames, durations


def near(pixel, colour, tolerance=0):
    return int(np.abs(pixel.astype(int) - rgb(colour)).max()) <= tolerance


def pixels_of(frame, colour, left_of=None):
    """(x, y) of the pixels of exactly one colour, of those left of x = left_of if given."""
    ys, xs = np.nonzero((frame.astype(int) == rgb(colour)).all(axis=2))
    keep = xs < left_of if left_of is not None else slice(None)
    return np.column_stack([xs[keep], ys[keep]])


@pytest.fixture(scope="module")
def scara():
    task = pi2kcca.load_task("scara-two-via")
    return task, task.dmp.rollout(task.grid)


@pytest.fixture(scope="module")
def sawyer():
    task = pi2kcca.load_task("sawyer-one-via")
    return task, task.dmp.rollout(task.grid)


@pytest.fixture(scope="module")
def scara_gif(scara, tmp_path_factory):
    task, trajectory = scara
    path = tmp_path_factory.mktemp("scara") / "scara.gif"
    drawn = animation.animate(task, trajectory, path)
    return drawn, gif_frames(path)


def test_a_gif_has_a_frame_every_1_over_fps_seconds_and_the_promised_size(scara_gif):
    drawn, (frames, durations) = scara_gif
    # 5 s at 20 fps: frames at 0, 0.05, ..., 5.0 s, 101 of them, each shown for 50 ms.
    assert drawn.frames == len(frames) == 101
    assert drawn.steps == tuple(range(0, 501, 5))
    assert all(d == 50 for d in durations)
    assert all(f.shape == (480, 640, 3) for f in frames)
    assert (drawn.width, drawn.height, drawn.view) == (640, 480, "top")
    with PIL.Image.open(drawn.path) as image:
        assert image.size == (640, 480) and image.info["loop"] == 0
    # The arm moves: no two consecutive frames are the same picture.
    assert all((a != b).any() for a, b in zip(frames, frames[1:]))
    # The background is white (the palette keeps the pure colours exactly).
    assert near(frames[0][2, 2], "#ffffff")


def test_the_via_crosses_are_drawn_where_the_via_points_project(scara_gif, scara):
    drawn, (frames, _) = scara_gif
    task, _ = scara
    assert len(drawn.via_pixels) == len(task.via_points) == 2
    for frame in (frames[0], frames[36], frames[72], frames[-1]):  # before, at, after the vias
        for x, y in drawn.via_pixels:
            assert near(frame[round(y), round(x)], animation.VIA_COLOUR), (x, y)
    # The red pixels of the plot (the legend's cross is right of it, beyond x = 480) are the
    # two crosses: each within 10 pixels of a via point's projection, and centred on it.
    red = pixels_of(frames[0], animation.VIA_COLOUR, left_of=480)
    distance = np.array([np.hypot(*(red - v).T) for v in drawn.via_pixels])  # (2, pixels)
    assert (distance.min(axis=0) < 10).all()
    for i, v in enumerate(drawn.via_pixels):
        cross = red[distance.argmin(axis=0) == i]
        assert len(cross) > 40 and np.hypot(*(cross.mean(axis=0) - v)) < 1.5


def test_the_tool_is_drawn_where_its_forward_kinematics_puts_it(scara_gif, scara):
    # From above, a pixel is an affine image of x, y with one scale and y upwards: the two via
    # points give it, independently of the drawing code's transforms. The tool's marker (its
    # orange centre) must then be where the forward kinematics puts the tool, in every frame.
    drawn, (frames, _) = scara_gif
    task, trajectory = scara
    via_mm = np.array([v.target_position for v in task.via_points])[:, :2] * 1e3
    via_px = np.array(drawn.via_pixels)
    scale = np.linalg.norm(via_px[1] - via_px[0]) / np.linalg.norm(via_mm[1] - via_mm[0])
    flip = np.array([1.0, -1.0])
    assert np.allclose((via_px[1] - via_px[0]) * flip, scale * (via_mm[1] - via_mm[0]),
                       atol=1.0)  # equal scale on both axes, y up
    tool = pi2kcca.KinematicsSolver(task.chain).positions(trajectory.positions, "tool")
    for k in (0, 20, 50, 80, 100):
        x, y = via_px[0] + flip * scale * (tool[drawn.steps[k], :2] * 1e3 - via_mm[0])
        assert near(frames[k][round(y), round(x)], animation.TRAIL_COLOUR), k


def test_a_sawyer_gif_is_drawn_in_3d_with_its_via_cross(sawyer, tmp_path):
    task, trajectory = sawyer
    drawn = animation.animate(task, trajectory, tmp_path / "sawyer.gif", fps=10)
    frames, durations = gif_frames(tmp_path / "sawyer.gif")
    assert drawn.view == "3d"
    assert len(frames) == drawn.frames == 31 and durations[0] == 100  # 3 s at 10 fps
    assert frames[0].shape == (480, 640, 3)
    (x, y), = drawn.via_pixels
    assert 0 < x < 640 and 0 < y < 480
    for frame in frames:
        assert near(frame[round(y), round(x)], animation.VIA_COLOUR)
    red = pixels_of(frames[0], animation.VIA_COLOUR, left_of=480)
    assert len(red) > 40 and (np.hypot(*(red - (x, y)).T) < 10).all()
    # The arm (blue) is there in every frame, and moves.
    assert all((np.abs(f.astype(int) - rgb(animation.ARM_COLOUR)).max(axis=2) == 0).sum() > 200
               for f in frames)
    assert (frames[0] != frames[-1]).any()


def test_frame_steps_take_the_nearest_step_and_end_at_the_last():
    times = np.arange(301) * 0.01
    assert animation.frame_steps(times, 20) == list(range(0, 301, 5))
    assert animation.frame_steps(times, 7) == [round(k / 7 * 100) for k in range(22)]
    # 3 s at 7.3 fps: 22 frames to 2.88 s, then the end.
    steps = animation.frame_steps(times, 7.3)
    assert len(steps) == 23 and steps[-2] == 288 and steps[-1] == 300
    assert animation.frame_steps(np.array([0.0]), 20) == [0]


def test_the_same_movement_gives_the_same_file(scara, tmp_path):
    task, trajectory = scara
    a = animation.animate(task, trajectory, tmp_path / "a.gif", fps=5)
    b = animation.animate(task, trajectory.positions, tmp_path / "b.gif", fps=5)  # an array
    assert a.path.read_bytes() == b.path.read_bytes()
    assert not list(tmp_path.glob(".*.tmp"))


def test_plotting_reexports_animate():
    assert plotting.animate is animation.animate


def test_an_mp4_reads_back_with_its_frames_and_via_cross(sawyer, tmp_path):
    import imageio_ffmpeg

    task, trajectory = sawyer
    drawn = animation.animate(task, trajectory, tmp_path / "sawyer.mp4", fps=20)
    reader = imageio_ffmpeg.read_frames(str(drawn.path))
    meta = next(reader)
    assert tuple(meta["size"]) == (640, 480) and meta["fps"] == 20
    frames = [np.frombuffer(f, dtype=np.uint8).reshape(480, 640, 3) for f in reader]
    assert len(frames) == drawn.frames == 61
    (x, y), = drawn.via_pixels
    # H.264 is lossy: the cross's centre is near its colour, not exactly it.
    assert near(frames[0][round(y), round(x)], animation.VIA_COLOUR, tolerance=40)
    assert near(frames[0][2, 2], "#ffffff", tolerance=8)
    assert oct(drawn.path.stat().st_mode & 0o777) == oct(0o666 & ~current_umask())


def current_umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_mp4_without_ffmpeg_says_what_to_install_and_gif_still_works(tmp_path):
    # imageio-ffmpeg made unimportable and no ffmpeg on PATH, in a process of its own.
    script = textwrap.dedent(f"""
        import sys
        sys.modules["imageio_ffmpeg"] = None
        import pi2kcca
        from pi2kcca import animation, cli
        task = pi2kcca.load_task("scara-one-via")
        try:
            animation.animate(task, task.dmp.rollout(task.grid), {str(tmp_path / 'a.mp4')!r})
        except RuntimeError as error:
            print("refused:", error)
        drawn = animation.animate(task, task.dmp.rollout(task.grid), {str(tmp_path / 'a.gif')!r},
                                  fps=2)
        print("gif frames:", drawn.frames)
        cli.main(["run", "scara-one-via", "--iterations", "1", "--no-figures", "-q",
                  "--output", {str(tmp_path / 'run')!r}])
        sys.exit(cli.main(["animate", {str(tmp_path / 'run')!r}, "-o",
                           {str(tmp_path / 'run' / 'a.mp4')!r}]))
    """)
    empty = tmp_path / "bin"
    empty.mkdir()
    # This interpreter's environment (the same pi2kcca: in CI the installed one) without a PATH.
    env = {**os.environ, "PATH": str(empty)}
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         env=env, timeout=120, check=False)
    assert out.returncode == 2, out.stderr
    assert "refused: writing MP4 needs ffmpeg" in out.stdout
    assert "pi2kcca[animation]" in out.stdout and "pip install imageio-ffmpeg" in out.stdout
    assert "apt install ffmpeg" in out.stdout
    assert "gif frames: 11" in out.stdout
    assert not (tmp_path / "a.mp4").exists() and not (tmp_path / "run" / "a.mp4").exists()
    errors = out.stderr.strip().splitlines()
    assert len(errors) == 1 and errors[0].startswith("pi2kcca: error: writing MP4 needs ffmpeg")


@pytest.mark.parametrize("kwargs, message", [
    ({"path": "a.avi"}, ("unknown animation format '.avi' of a.avi: expected a file name "
                         "ending in .gif or .mp4")),
    ({"path": "animation"}, "unknown animation format '(no suffix)'"),
    ({"fps": 0}, "fps must be in [0.01, 50] frames per second, got 0"),
    # A GIF's frame delay is 16 bits of 1/100 s: these raised OverflowError in Pillow.
    ({"fps": 0.001}, "fps must be in [0.01, 50] frames per second, got 0.001"),
    ({"fps": 1e-9}, "got 1e-09"),
    ({"fps": 0.0099}, "got 0.0099"),
    ({"fps": -5}, "got -5"),
    ({"fps": float("nan")}, "got nan"),
    ({"fps": float("inf")}, "got inf"),
    ({"fps": 51}, "got 51"),
    ({"fps": "fast"}, "fps must be a number, got 'fast'"),
    ({"size": (50, 480)}, ("size must be (width, height) in whole pixels from 100 to 4000, "
                           "got (50, 480)")),
    ({"size": (640.5, 480)}, "got (640.5, 480)"),
    ({"size": 640}, "got 640"),
    ({"size": (641, 480), "path": "a.mp4"}, "an MP4's size must be even"),
    ({"view": "side"}, "view must be one of auto, top, 3d, got 'side'"),
])
def test_bad_arguments_are_refused_by_name(scara, tmp_path, monkeypatch, kwargs, message):
    monkeypatch.chdir(tmp_path)
    task, trajectory = scara
    kwargs = {"path": "a.gif", **kwargs}
    with pytest.raises(ValueError) as error:
        animation.animate(task, trajectory, **kwargs)
    assert message in str(error.value)
    assert not list(tmp_path.iterdir())


def test_the_slowest_frame_rate_writes_a_gif_of_100_s_frames(scara, tmp_path):
    # The lower bound is a frame rate a GIF can hold (issue 27: 0.001 fps raised OverflowError).
    task, trajectory = scara
    drawn = animation.animate(task, trajectory, tmp_path / "slow.gif", fps=animation.MIN_FPS)
    frames, durations = gif_frames(drawn.path)
    # 5 s at 0.01 fps: the start and the end, each shown for 100 s.
    assert drawn.steps == (0, 500) and len(frames) == 2 and durations == [100_000, 100_000]


@pytest.mark.parametrize("positions, times, message", [
    (np.zeros((501, 2)), None, ("positions must be (N, 3) for the task's 3 joints, got shape "
                                "(501, 2)")),
    (np.zeros(501), None, "got shape (501,)"),
    (np.zeros((0, 3)), None, "got shape (0, 3)"),
    (np.zeros((10, 3)), None, "the trajectory has 10 positions but 501 times"),
    (np.full((3, 3), np.nan), [0.0, 0.1, 0.2], "non-finite positions or times"),
    (np.zeros((3, 3)), [0.0, 0.2, 0.1], "the trajectory's times must increase"),
])
def test_bad_trajectories_are_refused(scara, tmp_path, positions, times, message):
    task, _ = scara
    movement = positions if times is None else type(
        "Movement", (), {"positions": positions, "times": np.array(times)})()
    with pytest.raises(ValueError) as error:
        animation.animate(task, movement, tmp_path / "a.gif")
    assert message in str(error.value)
    assert not list(tmp_path.iterdir())


# --- The command line ----------------------------------------------------------------------


def one_error_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    return err[0]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """`pi2kcca run sawyer-one-via --animate` of 2 iterations."""
    output = tmp_path_factory.mktemp("run")
    code = cli.main(["run", "sawyer-one-via", "--iterations", "2", "--no-figures", "--animate",
                     "-q", "--output", str(output)])
    assert code == 0
    return output


def test_run_animate_writes_the_animation(run_dir):
    frames, _ = gif_frames(run_dir / "animation.gif")
    assert len(frames) == 61 and frames[0].shape == (480, 640, 3)
    assert not (run_dir / "joints.png").exists()


def test_animate_draws_a_run_folder(run_dir, tmp_path, capsys):
    out = tmp_path / "sawyer.mp4"
    assert cli.main(["animate", str(run_dir), "--output", str(out), "--fps", "10"]) == 0
    assert capsys.readouterr().out.strip() == (f"wrote {out}: 31 frames at 10 fps, 640 x 480 "
                                               "pixels, in 3-D")
    assert out.stat().st_size > 10_000
    assert cli.main(["animate", str(run_dir), "-o", str(tmp_path / "a.gif"), "--view",
                     "top", "--fps", "5"]) == 0
    frames, _ = gif_frames(tmp_path / "a.gif")
    assert len(frames) == 16
    # The default file: RUN_DIR/animation.gif, the same as `run --animate` wrote.
    before = (run_dir / "animation.gif").read_bytes()
    assert cli.main(["animate", str(run_dir)]) == 0
    assert (run_dir / "animation.gif").read_bytes() == before


def test_animate_of_a_folder_without_a_run_is_one_line(tmp_path, capsys):
    assert cli.main(["animate", str(tmp_path)]) == 2
    assert one_error_line(capsys) == (
        f"pi2kcca: error: {tmp_path} holds no run: no trajectory.json (expected the output "
        "folder of `pi2kcca run` or a learned/TASK/ALGORITHM/ folder of `pi2kcca reproduce`)")
    assert cli.main(["animate", str(tmp_path / "nowhere")]) == 2
    assert "nowhere is not a folder" in one_error_line(capsys)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("args, message", [
    (["-o", "x.avi"], "unknown animation format '.avi' of x.avi"),
    (["-o", "x.GIF.txt"], "unknown animation format '.txt'"),
    (["--fps", "0"], "argument --fps: expected frames per second in [0.01, 50], got '0'"),
    (["--fps", "0.001"], "argument --fps: expected frames per second in [0.01, 50], got "
                         "'0.001'"),
    (["--fps", "1e-9"], "got '1e-9'"),
    (["--fps", "-1"], "got '-1'"),
    (["--fps", "nan"], "got 'nan'"),
    (["--fps", "100"], "got '100'"),
    (["--view", "side"], "argument --view: invalid choice: 'side'"),
    # A task of another name is refused by name (issue 27), before its joints are compared.
    (["--task", "scara-one-via"], ("--task scara-one-via is the task 'scara-one-via', but this "
                                   "run is of the task 'sawyer-one-via' (its run.json): give "
                                   "'sawyer-one-via' or its task file")),
    (["--task", "no-such-task"], "unknown task 'no-such-task'"),
])
def test_animate_refuses_bad_options_in_one_line(run_dir, tmp_path, monkeypatch, capsys, args,
                                                message):
    monkeypatch.chdir(tmp_path)
    assert status_of(["animate", str(run_dir), "-o", "out.gif", *args]) == 2
    assert message in one_error_line(capsys)
    assert not list(tmp_path.iterdir())


def status_of(argv):
    """The exit status of the command line, whether main returns it or argparse exits."""
    try:
        return cli.main(argv)
    except SystemExit as exit:
        return exit.code


def copy_run(run_dir, tmp_path, edit=None):
    folder = tmp_path / "copy"
    folder.mkdir()
    for name in ("run.json", "trajectory.json"):
        document = json.loads((run_dir / name).read_text())
        if edit and name in edit:
            edit[name](document)
        (folder / name).write_text(json.dumps(document))
    return folder


@pytest.mark.parametrize("edit, message", [
    ({"trajectory.json": lambda d: d.pop("points")}, "points must be a non-empty list"),
    ({"trajectory.json": lambda d: d.update(format="other")}, "is not a pi2kcca trajectory"),
    ({"trajectory.json": lambda d: d["points"][3].pop("positions")},
     "trajectory.json: point 3 needs a time_from_start and 6 positions, one per joint"),
    ({"trajectory.json": lambda d: d["points"][3].update(positions=[0.0])},
     "point 3 needs a time_from_start and 6 positions"),
    ({"trajectory.json": lambda d: d["points"][5].update(time_from_start="soon")},
     "point 5 needs a time_from_start"),
    ({"trajectory.json": lambda d: d["points"].__setitem__(7, [])}, "point 7 needs"),
    ({"trajectory.json": lambda d: d.pop("task")}, "names no task: give it with --task"),
    ({"trajectory.json": lambda d: d.update(task="my-own")},
     "the run's task 'my-own' is not a preset: give its task file with --task FILE"),
    ({"run.json": lambda d: d.update(task_sha256="0" * 64)},
     "the run's task is named 'sawyer-one-via' but is not that preset"),
    # Not the task's grid (issue 27: drawn without a word).
    ({"trajectory.json": lambda d: d.update(points=d["points"][:100])},
     "trajectory.json has 100 points, but the task sawyer-one-via has 301 time steps (3 s "
     "every 0.01 s): not a whole movement of this task"),
    ({"trajectory.json": lambda d: [p.update(time_from_start=2 * p["time_from_start"])
                                    for p in d["points"]]},
     "trajectory.json: point 1 is at time_from_start 0.02 s, but step 1 of the task "
     "sawyer-one-via is at 0.01 s (every 0.01 s): not this task's time grid"),
])
def test_a_broken_run_folder_is_one_line(run_dir, tmp_path, capsys, edit, message):
    folder = copy_run(run_dir, tmp_path, edit)
    assert cli.main(["animate", str(folder)]) == 2
    assert message in one_error_line(capsys)
    assert not (folder / "animation.gif").exists()


def test_a_trajectory_json_that_is_not_json_is_one_line(run_dir, tmp_path, capsys):
    folder = copy_run(run_dir, tmp_path)
    (folder / "trajectory.json").write_text("{not json")
    assert cli.main(["animate", str(folder)]) == 2
    assert f"cannot read {folder / 'trajectory.json'}: Expecting property name" in \
        one_error_line(capsys)


def test_an_edited_preset_is_animated_with_its_task_file(tmp_path, capsys):
    # The run of an edited copy of a preset (same name, another via time) is refused as the
    # preset, and drawn with its own file given by --task.
    path = tmp_path / "mine.toml"
    path.write_text(pi2kcca.preset_toml("scara-one-via").replace("time = 1.8", "time = 2.0"))
    output = tmp_path / "run"
    assert cli.main(["run", str(path), "--iterations", "1", "--no-figures", "-q", "--output",
                     str(output)]) == 0
    capsys.readouterr()
    assert cli.main(["animate", str(output)]) == 2
    assert "is named 'scara-one-via' but is not that preset" in one_error_line(capsys)
    assert cli.main(["animate", str(output), "--task", str(path), "--fps", "2"]) == 0
    assert len(gif_frames(output / "animation.gif")[0]) == 11


def test_reproduce_puts_one_gif_per_task_in_the_report(tmp_path, capsys):
    code = cli.main(["reproduce", "--tasks", "sawyer-one-via", "--algorithms", "pi2",
                     "pi2_cma", "--repeats", "2", "--iterations", "2", "--workers", "2",
                     "--quiet", "--output", str(tmp_path)])
    assert code == 0
    results = json.loads((tmp_path / "results.json").read_text())
    report = (tmp_path / "report.md").read_text()
    for task, frames in (("sawyer-one-via", 31),):  # 3 s at 10 fps
        assert report.count(f"](figures/{task}-animation.gif)") == 1
        drawn, _ = gif_frames(tmp_path / "figures" / f"{task}-animation.gif")
        assert len(drawn) == frames
        best = min((r for r in results["runs"] if r["task"] == task),
                   key=lambda r: r["final_cost"])
        # The GIF is of the task's best run: the same frames as animate() of its weights.
        t = pi2kcca.load_task(task)
        again = animation.animate(t, t.dmp.rollout(t.grid, np.array(best["final_weights"])),
                                  tmp_path / "again.gif", fps=10,
                                  title=f"{task}: the best run ({pi2kcca_label(best)}, repeat "
                                        f"{best['repeat']}) after 2 iterations")
        assert again.path.read_bytes() == \
            (tmp_path / "figures" / f"{task}-animation.gif").read_bytes()
    # A learned/TASK/ALGORITHM/ folder is animated with the task results.json holds.
    learned = tmp_path / "learned" / "sawyer-one-via" / "pi2"
    assert cli.main(["animate", str(learned), "--fps", "5"]) == 0
    assert len(gif_frames(learned / "animation.gif")[0]) == 16


def pi2kcca_label(run):
    from pi2kcca.paper import ALGORITHM_LABELS

    return ALGORITHM_LABELS[run["algorithm"]]


def test_a_task_without_via_points_has_no_cross(tmp_path):
    # The control of the via tests above: without via points, no pixel of the plot has the
    # crosses' colour (the legend's cross, right of x = 480, aside).
    text = pi2kcca.preset_toml("scara-one-via")
    via = "[[via]]\ntime = 1.8\nposition_cm = [18.2, 8.1, 0.0]\n"
    assert via in text
    task = pi2kcca.Task.from_toml(text.replace(via, ""))
    assert len(task.via_points) == 0
    drawn = animation.animate(task, task.dmp.rollout(task.grid), tmp_path / "a.gif", fps=5)
    frames, _ = gif_frames(drawn.path)
    assert drawn.via_pixels == () and len(frames) == 26
    assert all(len(pixels_of(f, animation.VIA_COLOUR, left_of=480)) == 0 for f in frames)
    assert len(pixels_of(frames[0], animation.VIA_COLOUR)) > 20  # the legend's
