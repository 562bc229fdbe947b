"""The offline playback page in a real headless Chromium (software WebGL): the robot is drawn and it walks.

The animation time is chosen with the page's ``#t=SECONDS`` hook, which pauses the animation there.
Without Chromium the tests are skipped locally and fail under CI=true.
"""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from ernie_rws.playback import gait_html
from ernie_rws.playback.browser import screenshot

from factories import synthetic_gait

pytestmark = pytest.mark.browser

SIZE = (800, 560)  # [px]
CHANGED = 40  # a pixel differs when a channel differs by more than this (of 255)



@pytest.fixture(scope="module")
def shots(chromium, tmp_path_factory):
    """Screenshots of the wheel gait at two animation times and of the same scene without robots."""
    out = tmp_path_factory.mktemp("browser")
    gait = synthetic_gait("wheel")
    page, info = gait_html(gait, steps=2)
    empty, _ = gait_html(gait, steps=2, show_robots=False)
    (out / "gait.html").write_text(page)
    (out / "empty.html").write_text(empty)
    times = {"start": 0.0, "later": 0.4 * info.duration}
    pngs = {name: screenshot(out / "gait.html", out / f"{name}.png", t=t, size=SIZE, chromium=chromium) for name, t in times.items()}
    pngs["empty"] = screenshot(out / "empty.html", out / "empty.png", t=0.0, size=SIZE, chromium=chromium)
    return {name: np.asarray(Image.open(p).convert("RGB"), dtype=int) for name, p in pngs.items()}


def _changed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a - b).max(axis=2) > CHANGED


def _box(mask: np.ndarray, margin: int = 0) -> tuple[slice, slice]:
    rows, cols = np.nonzero(mask)
    return (slice(max(rows.min() - margin, 0), rows.max() + 1 + margin), slice(max(cols.min() - margin, 0), cols.max() + 1 + margin))


def test_screenshots_have_the_window_size(shots):
    """Chromium rendered pages of the requested size."""
    for img in shots.values():
        assert img.shape == (SIZE[1], SIZE[0], 3)


def test_ground_is_drawn(shots):
    """The empty scene is not blank: the grey ground covers a good part of the picture."""
    img = shots["empty"]
    grey = (np.ptp(img, axis=2) < 12) & (img.mean(axis=2) > 60) & (img.mean(axis=2) < 220)
    assert grey.mean() > 0.15, f"only {grey.mean():.1%} of the picture is ground-grey"


def test_robot_is_drawn(shots):
    """The page with the robot differs from the empty scene, in a region the size of a robot, with its colours."""
    robot = _changed(shots["start"], shots["empty"])
    assert robot.sum() > 2000, f"only {robot.sum()} pixels differ from the empty scene"
    rows, _ = _box(robot)
    assert 80 < rows.stop - rows.start < SIZE[1] * 0.9  # a robot about 1 m tall, seen from about 2 m
    img = shots["start"][robot]
    red = (img[:, 0] > 150) & (img[:, 1] < 90) & (img[:, 2] < 90)  # thighs (thigh_red)
    yellow = (img[:, 0] > 170) & (img[:, 1] > 140) & (img[:, 2] < 110)  # torso and shanks
    assert red.sum() > 100 and yellow.sum() > 100, (red.sum(), yellow.sum())


def test_animation_moves_the_robot(shots):
    """Two animation times differ in the robot's region, and nowhere else."""
    region = _changed(shots["start"], shots["empty"]) | _changed(shots["later"], shots["empty"])
    moved = _changed(shots["start"], shots["later"])
    assert moved.sum() > 1000, f"only {moved.sum()} pixels changed between the two animation times"
    rows, cols = _box(region, margin=3)
    outside = moved.copy()
    outside[rows, cols] = False
    assert outside.sum() == 0, f"{outside.sum()} pixels changed outside the robot's region"
