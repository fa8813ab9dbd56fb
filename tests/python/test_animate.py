"""`slung animate`: an MP4 (ffmpeg) and a GIF (Pillow) of a real run have the frame count
the run's length, --fps and --speed give, a frame shows the obstacle (its red pixels; a run
without obstacle has none), progress goes to stderr, and bad input exits 2."""
import json
import os
import shutil
import subprocess

import numpy as np
import pytest

BIN = os.environ.get("SLUNG_BINARY")
SCENARIO = {"reference": {"kind": "min_jerk", "start": [0, 0, 0], "goal": [3, 3, 3], "duration": 4},
            "obstacles": [{"center": [1.5, 2.2, 1.9], "radius": 0.3}],  # beside the path: no flip, 5 s
            "metrics": {"stop_on_collision": False},
            "integration": {"t_end": 5, "abs_tol": 1e-4, "rel_tol": 1e-4}}


def slung(*args):
    if not BIN:
        pytest.skip("SLUNG_BINARY is not set (ctest sets it)")
    return subprocess.run([BIN, *map(str, args)], capture_output=True, text=True, timeout=600)


def sim(tmp_path, name, scenario):
    (tmp_path / (name + ".json")).write_text(json.dumps(scenario))
    p = slung("sim", tmp_path / (name + ".json"), "-o", tmp_path / (name + ".h5"))
    assert p.returncode == 0, p.stdout + p.stderr
    import h5py
    with h5py.File(tmp_path / (name + ".h5"), "r") as f:
        t = f["trajectories/0/t"][()]
    return tmp_path / (name + ".h5"), t


def expected_frames(t, fps, speed):
    return int(np.floor((t[-1] - t[0]) * fps / speed + 1e-9)) + 1


def red_pixels(rgb):
    """Pixels of the obstacle's colour (tab:red, shaded): red well above green and blue.
    The UAVs are blue and orange, the load and cables black, the influence sphere pale pink."""
    r, g, b = (rgb[..., k].astype(int) for k in range(3))
    return int(np.sum((r > 90) & (r > 2.2 * g) & (r > 2.2 * b)))


def gif_frames(path):
    from PIL import Image
    im = Image.open(path)
    frames = []
    for k in range(im.n_frames):
        im.seek(k)
        frames.append(np.asarray(im.convert("RGB")))
    return frames


def test_gif_frames_and_the_obstacle_in_them(tmp_path):
    h5, t = sim(tmp_path, "near", SCENARIO)
    assert t[-1] == pytest.approx(5.0)
    p = slung("animate", h5, "-o", tmp_path / "run.gif", "--fps", 10, "--speed", 1)
    assert p.returncode == 0, p.stdout + p.stderr
    n = expected_frames(t, 10, 1)
    assert n == 51
    assert "%d/%d frames" % (n, n) in p.stderr and "animate: [" in p.stderr  # the progress bar
    frames = gif_frames(tmp_path / "run.gif")
    assert len(frames) == n
    assert frames[0].shape == (520, 1000, 3)
    assert min(red_pixels(f) for f in frames[::10]) > 150  # 323 to 1925 today
    # frames differ as the team moves: not one picture repeated
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).sum() > 0
    # the same run without its obstacle: no red at all, so the count above is the obstacle's
    h5_free, t_free = sim(tmp_path, "free", {**SCENARIO, "obstacles": []})
    p = slung("animate", h5_free, "-o", tmp_path / "free.gif", "--fps", 2, "--speed", 1, "--quiet")
    assert p.returncode == 0 and "frames" not in p.stderr, p.stdout + p.stderr
    free = gif_frames(tmp_path / "free.gif")
    assert len(free) == expected_frames(t_free, 2, 1) == 11
    assert max(red_pixels(f) for f in free) < 30


def test_mp4_frame_count_and_a_frame_with_the_obstacle(tmp_path):
    if not (shutil.which("ffmpeg") and shutil.which("ffprobe")):
        pytest.fail("ffmpeg is not installed (it is in deps/apt.txt)")
    h5, t = sim(tmp_path, "near", SCENARIO)
    out = tmp_path / "run.mp4"
    p = slung("animate", h5, "-o", out, "--fps", 8, "--speed", 2, "--quiet")
    assert p.returncode == 0, p.stdout + p.stderr
    n = expected_frames(t, 8, 2)
    q = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0", "-show_entries",
                        "stream=nb_read_frames,width,height", "-of", "json", str(out)],
                       capture_output=True, text=True, timeout=120)
    stream = json.loads(q.stdout)["streams"][0]
    assert int(stream["nb_read_frames"]) == n == 21 and (stream["width"], stream["height"]) == (1000, 520)
    png = tmp_path / "frame.png"
    subprocess.run(["ffmpeg", "-v", "error", "-y", "-i", str(out), "-vf", r"select=eq(n\,%d)" % (n // 2),
                    "-vframes", "1", str(png)], check=True, timeout=120)
    from PIL import Image
    assert red_pixels(np.asarray(Image.open(png).convert("RGB"))) > 150


def test_bad_input_exits_2(tmp_path):
    h5, _ = sim(tmp_path, "near", {**SCENARIO, "integration": {"t_end": 1}})
    p = slung("animate", h5, "-o", tmp_path / "run.avi")
    assert p.returncode == 2 and "run.avi" in p.stderr and ".mp4" in p.stderr, p.stderr
    p = slung("animate", h5, "-o", tmp_path / "run.gif", "--run", 4)
    assert p.returncode == 2 and "--run 4" in p.stderr, p.stderr
    p = slung("animate", tmp_path / "missing.h5", "-o", tmp_path / "run.gif")
    assert p.returncode == 2 and "missing.h5" in p.stderr, p.stderr
    p = slung("animate", h5, "-o", tmp_path / "run.gif", "--fps", 0)
    assert p.returncode == 2 and "--fps" in p.stderr, p.stderr
    assert not (tmp_path / "run.gif").exists()
