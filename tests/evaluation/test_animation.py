"""``evaluate --animate``: one GIF frame per time of the survey's grid, one colour per vehicle."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from PIL import Image

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bag"))

from bagdata import survey_messages, write_survey_bag  # noqa: E402

from stipp_planner.bag import stipp_typestore  # noqa: E402
from stipp_planner.evaluation.animation import vehicle_tracks, write_survey_gif  # noqa: E402
from stipp_planner.nodes.evaluate_cli import main  # noqa: E402

NT = 8


def test_tracks_split_at_nan_rows() -> None:
    poses = np.array([[0, 0, 0], [1, 1, 1], [np.nan] * 3, [5, 5, 0], [6, 6, 1], [np.nan] * 3])
    a, b = vehicle_tracks(poses)
    assert a.tolist() == [[0, 0, 0], [1, 1, 1]] and b.tolist() == [[5, 5, 0], [6, 6, 1]]
    assert len(vehicle_tracks(poses[:2])) == 1 and vehicle_tracks(np.zeros((0, 3))) == []


def test_evaluate_animate_writes_one_frame_per_grid_time(tmp_path: Path, capsys) -> None:
    ts = stipp_typestore()
    bag = write_survey_bag(tmp_path / "demo" / "demo_0", survey_messages(ts, nt=NT), ts)
    png, out = tmp_path / "r.png", tmp_path / "m.json"
    assert main([str(bag.parent), "--json", str(out), "--png", str(png), "--animate"]) == 0
    gif = png.with_suffix(".gif")
    doc = json.loads(out.read_text())
    assert doc["gif"] == str(gif) and f"and {gif}" in capsys.readouterr().out
    with Image.open(gif) as im:
        assert im.format == "GIF" and im.n_frames == NT == len(doc["metrics"]["curves"]["times"])


def _orange_pixels(path: Path) -> int:
    with Image.open(path) as im:
        im.seek(im.n_frames - 1)
        rgb = np.asarray(im.convert("RGB"), dtype=int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]  # matplotlib's C1, after the GIF palette
    return int(np.sum((r > 190) & (g > 100) & (g < 170) & (b < 80)))


def test_each_vehicle_has_its_own_colour(tmp_path: Path) -> None:
    times = np.linspace(0, 10, 3)
    cube = np.zeros((3, 4, 4))
    one = np.array([[10, 10, 0], [90, 10, 5], [90, 90, 10]], dtype=float)
    two = np.vstack([one, [[np.nan] * 3], one[:, [1, 0, 2]] * [1, 0.5, 1]])
    samples = np.zeros((0, 4))
    for name, poses in (("one", one), ("two", two)):
        frames = write_survey_gif(tmp_path / f"{name}.gif", times, cube, cube + 1.0, cube,
                                  poses, samples, (0, 100, 0, 100), name)
        assert frames == 3
    assert _orange_pixels(tmp_path / "two.gif") > 50 + _orange_pixels(tmp_path / "one.gif")
