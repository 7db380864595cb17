"""The arm in motion: an MP4 or GIF of a recorded run (links, rotors, thrust arrows, target).

:func:`~dynarm_cli.report.arm_motion.arm_motion` samples the run at the animation's frames
(``fps`` frames per second of video, ``speed`` seconds of run per second of video);
:func:`write_animation` draws them with matplotlib, blitting the moving artists over a
background drawn once, and writes the frames with imageio-ffmpeg (MP4, H.264) or Pillow (GIF)
to a temporary file renamed into place; :func:`animation_section` embeds the file in the HTML
report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dynarm_cli.log.atomic import atomic_write
from dynarm_cli.report.arm_motion import (
    THRUST_SCALE,
    AnimationError,
    ArmMotion,
    arm_motion,
    check_playback,
    choose_view,
    frame_times,
)
from dynarm_cli.report.html_page import HtmlSection

__all__ = [
    "SUFFIXES",
    "THRUST_SCALE",
    "VIEWS",
    "AnimationError",
    "AnimationResult",
    "ArmMotion",
    "animation_section",
    "arm_motion",
    "choose_view",
    "frame_times",
    "write_animation",
]

#: ``--view`` choices.
VIEWS: tuple[str, ...] = ("auto", "xz", "yz", "xy", "3d")
#: Output suffixes and their formats.
SUFFIXES: dict[str, str] = {".mp4": "mp4", ".gif": "gif"}
_AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class AnimationResult:
    """What :func:`write_animation` wrote."""

    path: Path
    frames: int
    fps: float
    view: str
    seconds: float  # wall time of the drawing and encoding [s]


def _limits(motion: ArmMotion) -> tuple[np.ndarray, np.ndarray]:
    pts = np.concatenate(
        [
            motion.segments.reshape(-1, 3),
            (motion.rotor_pos + motion.thrust_vec).reshape(-1, 3),
            motion.target_path.reshape(-1, 3),
        ]
    )
    pts = pts[np.isfinite(pts).all(axis=1)]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    center, half = (lo + hi) / 2.0, max(float((hi - lo).max()) / 2.0, 0.05) * 1.08
    return center - half, center + half


def _nan_joined(segments: np.ndarray) -> np.ndarray:
    """``(S, 2, 3)`` segments as one polyline with NaN breaks: ``(3 S, 3)``."""
    out = np.full((segments.shape[0], 3, 3), np.nan)
    out[:, :2] = segments
    return out.reshape(-1, 3)


class _Scene:
    """The figure, its static background and the artists that move (set_data / blitting)."""

    def __init__(self, motion: ArmMotion, view: str, dpi: float) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.motion, self.view = motion, view
        fig = Figure(figsize=(6.4, 4.8), dpi=dpi, layout="constrained")
        self.canvas = FigureCanvasAgg(fig)
        self.fig = fig
        lo, hi = _limits(motion)
        title = f"{motion.name} ({motion.label})"
        if view == "3d":
            ax: Any = fig.add_subplot(projection="3d")
            ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), zlim=(lo[2], hi[2]))
            ax.set_box_aspect((1, 1, 1))
            ax.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]")
            self.dims: tuple[int, ...] = (0, 1, 2)
        else:
            ax = fig.add_subplot()
            a, b = _AXES[view[0]], _AXES[view[1]]
            ax.set(xlim=(lo[a], hi[a]), ylim=(lo[b], hi[b]), aspect="equal")
            ax.set(xlabel=f"{view[0]} [m]", ylabel=f"{view[1]} [m]")
            ax.grid(True, alpha=0.3)
            self.dims = (a, b)
        ax.set_title(title, fontsize=10)
        self.ax = ax
        if motion.target_path.size:
            ax.plot(*self._xy(motion.target_path), "--", color="0.55", lw=1.0, label="target path")
        self.trace = self._line("-", color="tab:green", lw=1.2, label="end effector")
        self.links = self._line("-o", color="tab:blue", lw=3.0, ms=4, label="links")
        self.rotors = self._line("o", color="tab:orange", ms=6, label="rotors")
        self.arrows = [
            self._line("-", color="tab:red", lw=2.0) for _ in range(motion.rotor_pos.shape[1])
        ]
        self.heads = self._line("^" if view != "3d" else "o", color="tab:red", ms=4)
        self.target = self._line("x", color="k", ms=7, mew=1.5, label="target")
        self.clock = (
            ax.text2D(0.02, 0.95, "", transform=ax.transAxes)
            if view == "3d"
            else ax.text(0.02, 0.95, "", transform=ax.transAxes)
        )
        ax.plot([], [], "-", color="tab:red", lw=2.0, label=f"thrust ({motion.thrust_scale:g} m/N)")
        ax.legend(loc="lower right", fontsize=7, framealpha=0.8)
        self.moving: list[Any] = [
            self.trace,
            self.links,
            self.rotors,
            *self.arrows,
            self.heads,
            self.target,
            self.clock,
        ]
        for artist in self.moving:
            artist.set_animated(True)
        self.canvas.draw()  # the background: axes, grid, target path, legend
        self.background = self.canvas.copy_from_bbox(fig.bbox)

    def _xy(self, pts: np.ndarray) -> list[np.ndarray]:
        pts = np.asarray(pts).reshape(-1, 3)
        return [pts[:, d] for d in self.dims]

    def _line(self, fmt: str, **kw: Any) -> Any:
        empty = [np.zeros(0)] * len(self.dims)
        (line,) = self.ax.plot(*empty, fmt, **kw)
        return line

    def _set(self, line: Any, pts: np.ndarray) -> None:
        xy = self._xy(pts)
        if self.view == "3d":
            line.set_data_3d(*xy)
        else:
            line.set_data(*xy)

    def frame(self, k: int) -> np.ndarray:
        """Draw frame ``k`` over the background; its ``(H, W, 4)`` RGBA pixels."""
        m = self.motion
        canvas = self.canvas
        canvas.restore_region(self.background)
        self._set(self.trace, m.ee_trace[: m.trace_end[k]])
        self._set(self.links, _nan_joined(m.segments[k]))
        self._set(self.rotors, m.rotor_pos[k])
        tips = m.rotor_pos[k] + m.thrust_vec[k]
        for arrow, start, tip in zip(self.arrows, m.rotor_pos[k], tips, strict=True):
            self._set(arrow, np.stack((start, tip)))
        self._set(self.heads, tips)
        self._set(self.target, m.target[k : k + 1])
        self.clock.set_text(f"t = {m.t[k]:.2f} s")
        for artist in self.moving:
            self.ax.draw_artist(artist)
        return np.asarray(canvas.buffer_rgba())


def _output_format(path: Path) -> str:
    fmt = SUFFIXES.get(path.suffix.lower())
    if fmt is None:
        raise AnimationError(
            f"-o {path}: unknown suffix {path.suffix or '(none)'!r} "
            f"(allowed: {', '.join(SUFFIXES)})"
        )
    return fmt


def write_animation(
    motion: ArmMotion,
    path: Path,
    *,
    fps: float = 20.0,
    view: str = "auto",
    dpi: float = 100.0,
) -> AnimationResult:
    """Draw ``motion`` into ``path`` (``.mp4``: H.264 by imageio-ffmpeg; ``.gif``: Pillow).

    Args:
        motion: the frames (:func:`arm_motion`, made with the same ``fps``).
        path: output file; written to a temporary file and renamed into place.
        fps: frames per second of the video.
        view: ``auto`` (:func:`choose_view`), ``xz``, ``yz``, ``xy`` or ``3d``.
        dpi: resolution (the frame is 6.4 × 4.8 in).

    Raises:
        AnimationError: unknown suffix, view, or a dpi outside 20 ... 400.
        OutputPathError, OutputWriteError: the output cannot be written.
    """
    import time

    path = Path(path)
    fmt = _output_format(path)
    if view not in VIEWS:
        raise AnimationError(f"--view {view}: allowed {', '.join(VIEWS)}")
    if not (math.isfinite(dpi) and 20.0 <= dpi <= 400.0):
        raise AnimationError(f"--dpi {dpi:g}: allowed 20 ... 400")
    check_playback(fps, 1.0)
    start = time.perf_counter()
    chosen = choose_view(motion) if view == "auto" else view
    scene = _Scene(motion, chosen, dpi)
    with atomic_write(path) as tmp:
        if fmt == "gif":
            _write_gif(scene, tmp, fps)
        else:
            _write_mp4(scene, tmp, fps)
    return AnimationResult(path, motion.n_frames, fps, chosen, time.perf_counter() - start)


def _write_gif(scene: _Scene, tmp: Path, fps: float) -> None:
    from PIL import Image

    frames = [
        Image.fromarray(scene.frame(k)[..., :3]).quantize(
            colors=128, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE
        )
        for k in range(scene.motion.n_frames)
    ]
    frames[0].save(
        tmp,
        format="GIF",
        save_all=True,
        append_images=frames[1:],
        duration=round(1000.0 / fps),
        loop=0,
    )


def _write_mp4(scene: _Scene, tmp: Path, fps: float) -> None:
    import imageio_ffmpeg

    first = scene.frame(0)
    h, w = first.shape[:2]
    writer = imageio_ffmpeg.write_frames(
        str(tmp),
        (w, h),
        pix_fmt_in="rgba",
        fps=fps,
        codec="libx264",
        quality=7,
        macro_block_size=16,
        output_params=["-f", "mp4"],
        ffmpeg_log_level="error",
    )
    writer.send(None)
    try:
        writer.send(np.ascontiguousarray(first))
        for k in range(1, scene.motion.n_frames):
            writer.send(np.ascontiguousarray(scene.frame(k)))
    finally:
        writer.close()


def animation_section(path: Path) -> HtmlSection:
    """The HTML report's section embedding the GIF or MP4 at ``path`` (base64, self-contained).

    Raises:
        AnimationError: ``path`` is not a ``.gif`` / ``.mp4`` file, or it does not exist.
    """
    import base64
    import html

    path = Path(path)
    fmt = _output_format(path)
    if not path.is_file():
        raise AnimationError(f"{path}: no animation to embed (file not found)")
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    alt = "the arm in motion: links, rotors, thrust arrows scaled by the thrust, target path"
    style = 'style="max-width:100%;height:auto;display:block"'
    if fmt == "gif":
        media = f'<img src="data:image/gif;base64,{data}" alt="{html.escape(alt)}" {style}>'
    else:
        media = (
            f"<video controls loop muted playsinline {style} "
            f'src="data:video/mp4;base64,{data}" aria-label="{html.escape(alt)}"></video>'
        )
    body = (
        f"<figure>{media}<figcaption>{html.escape(path.name)}: the first run's arm from its /tf "
        "(or forward kinematics), thrust arrows λ·scale long, the end-effector target path "
        "dashed (dynarm animate).</figcaption></figure>"
    )
    return HtmlSection(key="animation", title="The arm in motion", html=body)
