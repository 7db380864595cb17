"""`dynarm animate` and :mod:`dynarm_cli.report.animation`: the arm in motion as MP4 / GIF."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import imageio.v2 as imageio
import numpy as np
import pytest

from dynarm_cli.cli.main import main
from dynarm_cli.interrupts import Interrupted
from dynarm_cli.report import animation
from dynarm_cli.report.animation import (
    AnimationError,
    ArmMotion,
    arm_motion,
    choose_view,
    frame_times,
    write_animation,
)
from dynarm_cli.resources import samples_dir
from dynarm_cli.runs.load import load_dataset
from tests.conftest import ROOT
from tests.test_ingest import spec_for, write_bag
from tests.test_ingest_tf import _add_tf

SAMPLE_BAG = samples_dir() / "robot_run.bag"


@pytest.fixture(scope="module")
def plan_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The Fig. 5 task (1 s) planned at 200 Hz."""
    root = tmp_path_factory.mktemp("anim")
    scenario = root / "s.yaml"
    text = (ROOT / "scenarios" / "fig5_case_C.yaml").read_text()
    scenario.write_text(text.replace("rate_hz: 1000", "rate_hz: 200"))
    assert main(["plan", str(scenario), "-o", str(root / "plan")]) == 0
    return root / "plan" / "plan.mcap"


def _frames(path: Path) -> np.ndarray:
    reader = imageio.get_reader(path)
    try:
        return np.array([np.asarray(f)[..., :3] for f in reader])
    finally:
        reader.close()


@pytest.mark.parametrize(
    ("suffix", "fps", "speed"), [(".gif", 20.0, 1.0), (".mp4", 20.0, 1.0), (".gif", 10.0, 0.5)]
)
def test_frames_decode_and_count_duration_times_fps_over_speed(
    plan_log: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    suffix: str,
    fps: float,
    speed: float,
) -> None:
    out = tmp_path / f"arm{suffix}"
    args = ["animate", str(plan_log), "-o", str(out), "--fps", str(fps), "--speed", str(speed)]
    assert main(args) == 0, capsys.readouterr().err
    assert f"animation: {out}" in capsys.readouterr().out
    frames = _frames(out)
    duration = 1.0
    assert abs(len(frames) - duration * fps / speed) <= 1
    assert frames.shape[1:] == (480, 640, 3)
    # not blank: drawn lines on white, and the arm moves between the first and the last frame
    assert frames[len(frames) // 2].std() > 10.0
    assert (frames[0] < 128).mean() > 0.005
    assert np.abs(frames[0].astype(float) - frames[-1].astype(float)).mean() > 0.5
    assert [p.name for p in tmp_path.iterdir()] == [out.name]


def test_motion_of_a_plan_log_follows_its_tf(plan_log: Path) -> None:
    ds = load_dataset([plan_log])
    motion = arm_motion(ds, None, fps=20.0, speed=1.0)
    assert motion.n_frames == 21 and motion.label == "plan" and motion.source == "/tf"
    assert motion.name == "fig5_case_C"
    assert motion.rotor_pos.shape == (21, 3, 3)  # rotor frames found by name without a robot
    frames = ds.link_frames()
    assert frames is not None
    # frame 10 is t = 0.5 s = grid row 100; the last link ends at the end effector
    np.testing.assert_allclose(motion.t[10], 0.5)
    ee = frames.position[100, frames.index("ee")]
    assert any(np.allclose(seg[1], ee) for seg in motion.segments[10])
    # arrows along the rotor +z (thrust vertical in this planar task), λ · 0.01 m/N long
    thrust = ds.get("thrust_id", list(ds.rotor_names))[100]
    np.testing.assert_allclose(
        np.linalg.norm(motion.thrust_vec[10], axis=1), thrust * 0.01, rtol=1e-9
    )
    assert choose_view(motion) == "xz"


def test_a_bag_without_tf_needs_the_robot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "bag.gif"
    assert main(["animate", str(SAMPLE_BAG), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "has no /tf: give the robot (--robot)" in err[0]
    assert not out.exists()
    assert (
        main(["animate", str(SAMPLE_BAG), "-o", str(out), "--robot", "dynarm3", "--fps", "10"]) == 0
    )
    assert "view xz" in capsys.readouterr().out
    frames = _frames(out)
    assert abs(len(frames) - 0.6 * 10) <= 1 and frames[3].std() > 10.0


def test_a_bag_with_tf_animates_without_a_robot(tmp_path: Path, dynarm3: Any) -> None:
    bag = write_bag(tmp_path / "tf.bag", spec_for(dynarm3), 1, extra=_add_tf(dynarm3, 1))
    ds = load_dataset([bag])
    motion = arm_motion(ds, None, fps=10.0)
    assert motion.label == "robot" and motion.source == "/tf" and motion.n_frames == 11
    # the same run by FK of its joint angles on the robot: the same links
    fk = arm_motion(ds, dynarm3, fps=10.0)
    assert fk.rotor_pos.shape[1] == 3
    result = write_animation(motion, tmp_path / "tf.gif", fps=10.0)
    assert result.frames == 11 and (tmp_path / "tf.gif").is_file()


def _motion(moving_axis: tuple[float, float, float]) -> ArmMotion:
    f = 5
    t = np.arange(f) * 0.1
    base = np.zeros((f, 3))
    tip = np.array([1.0, 0.0, 0.0]) + np.outer(np.sin(t * 10), moving_axis) * 0.5
    seg = np.stack((base, tip), axis=1)[:, None]
    return ArmMotion(
        t=t,
        segments=seg,
        rotor_pos=np.zeros((f, 0, 3)),
        thrust_vec=np.zeros((f, 0, 3)),
        ee=tip,
        ee_trace=tip,
        trace_end=np.arange(1, f + 1),
        target=tip,
        target_path=tip,
        label="plan",
        name="synthetic",
        thrust_scale=0.01,
        source="test",
    )


@pytest.mark.parametrize(
    ("axis", "view"),
    [((0.0, 0.0, 1.0), "xz"), ((0.0, 1.0, 1.0), "3d"), ((0.0, 1.0, 0.0), "xy")],
)
def test_view_is_the_plane_of_motion(axis: tuple[float, float, float], view: str) -> None:
    assert choose_view(_motion(axis)) == view


def test_frame_times() -> None:
    assert frame_times(1.0, 20.0, 1.0).size == 21
    assert frame_times(2.0, 20.0, 2.0).size == 21
    np.testing.assert_allclose(frame_times(1.0, 10.0, 0.5)[:3], [0.0, 0.05, 0.1])


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["-o", "{tmp}/arm.avi"],
            r"-o .*arm\.avi: unknown suffix '\.avi' \(allowed: \.mp4, \.gif\)",
        ),
        (["-o", "{tmp}/arm"], r"unknown suffix '\(none\)'"),
        (["-o", "{tmp}/a.gif", "--fps", "0"], r"--fps 0: allowed 1 \.\.\. 120"),
        (["-o", "{tmp}/a.gif", "--speed", "1000"], r"--speed 1000: allowed 0\.01 \.\.\. 100"),
        (["-o", "{tmp}/a.gif", "--dpi", "5"], r"--dpi 5: allowed 20 \.\.\. 400"),
        (["-o", "{tmp}"], r"unknown suffix"),
        (["-o", "{tmp}/d.gif", "--robot", "nosuch"], r"--robot nosuch: no such robot"),
    ],
)
def test_errors_are_one_line_and_write_nothing(
    plan_log: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    args: list[str],
    message: str,
) -> None:
    import re

    argv = ["animate", str(plan_log), *(a.replace("{tmp}", str(tmp_path)) for a in args)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(message, err[0]), err
    assert list(tmp_path.iterdir()) == []


def test_output_directory_is_refused(
    plan_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "x.gif").mkdir()
    assert main(["animate", str(plan_log), "-o", str(tmp_path / "x.gif")]) == 2
    assert "is a directory" in capsys.readouterr().err


def test_library_errors(plan_log: Path, tmp_path: Path) -> None:
    ds = load_dataset([plan_log])
    motion = arm_motion(ds, None, fps=5.0)
    with pytest.raises(AnimationError, match=r"--view top: allowed auto, xz, yz, xy, 3d"):
        write_animation(motion, tmp_path / "a.gif", view="top")
    with pytest.raises(AnimationError, match=r"unknown suffix '\.png'"):
        write_animation(motion, tmp_path / "a.png")
    with pytest.raises(AnimationError, match=r"--speed 0: allowed"):
        arm_motion(ds, None, speed=0.0)
    empty = ds.__class__(name="e", t=np.empty(0), t0_ns=0, quantities={})
    with pytest.raises(AnimationError, match="run e has no steps to animate"):
        arm_motion(empty, None)
    assert list(tmp_path.iterdir()) == []


def test_an_interrupt_leaves_no_file(
    plan_log: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    ds = load_dataset([plan_log])
    motion = arm_motion(ds, None, fps=5.0)
    drawn = animation._Scene.frame

    def frame(self: Any, k: int) -> np.ndarray:
        if k == 3:
            raise Interrupted(2)
        return drawn(self, k)

    monkeypatch.setattr(animation._Scene, "frame", frame)
    for suffix in (".gif", ".mp4"):
        with pytest.raises(Interrupted):
            write_animation(motion, tmp_path / f"a{suffix}", fps=5.0)
    assert list(tmp_path.iterdir()) == []


def test_report_embeds_the_animation(
    plan_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import base64
    import re

    out = tmp_path / "rep"
    assert main(["report", str(plan_log), "--animate", "--format", "html", "-o", str(out)]) == 0
    assert f"animation: {out / 'arm.gif'}" in capsys.readouterr().out
    html = (out / "report.html").read_text()
    assert '<section id="animation">' in html
    match = re.search(r'src="data:image/gif;base64,([A-Za-z0-9+/=]+)"', html)
    assert match is not None
    assert base64.b64decode(match.group(1)) == (out / "arm.gif").read_bytes()
    assert 'style="max-width:100%' in html  # never wider than the page
    # without --animate: no animation, no GIF
    plain = tmp_path / "plain"
    assert main(["report", str(plan_log), "--format", "html", "-o", str(plain)]) == 0
    assert not (plain / "arm.gif").exists()
    assert 'id="animation"' not in (plain / "report.html").read_text()


def test_report_of_a_run_that_cannot_be_animated_says_why(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "rep"
    assert main(["report", str(SAMPLE_BAG), "--animate", "--format", "html", "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert "animation not drawn: run robot_run has no /tf" in err
    assert (out / "report.html").is_file() and not (out / "arm.gif").exists()


def test_animation_section_errors(tmp_path: Path) -> None:
    from dynarm_cli.report.animation import animation_section

    with pytest.raises(AnimationError, match="no animation to embed"):
        animation_section(tmp_path / "missing.gif")
    with pytest.raises(AnimationError, match="unknown suffix"):
        animation_section(tmp_path / "x.webm")


@pytest.mark.parametrize("width", [390, 1280])
def test_the_embedded_animation_fits_the_page_in_chromium(
    plan_log: Path, tmp_path: Path, width: int
) -> None:
    """The GIF scales to the page: its right edge within the viewport at 390 and 1280 px."""
    from tests.report_support import CHROMIUM, _chromium, _require

    _require(CHROMIUM, "chromium")
    out = tmp_path / "rep"
    assert main(["report", str(plan_log), "--animate", "--format", "html", "-o", str(out)]) == 0
    html = (out / "report.html").read_text()
    probe = (
        "<script>const r = document.querySelector('#animation img').getBoundingClientRect();"
        "document.body.setAttribute('data-probe', `${r.right},${r.width},"
        "${document.documentElement.clientWidth},${document.documentElement.scrollWidth}`);"
        "</script></body>"
    )
    page = tmp_path / "probe.html"
    page.write_text(html.replace("</body>", probe))
    proc = _chromium([f"--window-size={width},900", "--dump-dom", page.as_uri()], tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    import re

    found = re.search(r'data-probe="([0-9.]+),([0-9.]+),([0-9]+),([0-9]+)"', proc.stdout)
    assert found is not None, proc.stdout[-500:]
    right, img_width, client = (float(found.group(i)) for i in (1, 2, 3))
    assert img_width > 100 and right <= client + 0.5
