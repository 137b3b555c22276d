"""Turntables: an orbit of N frames around the model, written as a video, a GIF or a PNG sequence.

From the command line (``cli/render_cmd.py``)::

    path-detail render samples/plane.obj --turntable 36 --elevation 30 -o spin.mp4
    path-detail render samples/plane.obj --turntable 24 -o spin.gif --compare relief
    path-detail render samples/plane.obj --turntable 12 -o frames/          # frames/frame_0000.png …

From Python::

    methods = MethodSet(mesh, scene, detail, (256, 256))
    info = turntable(methods, "spin.mp4", frames=36, elevation=30, compare=["relief512"])

The output kind follows ``-o``: ``.mp4`` / ``.mov`` / ``.mkv`` (PyAV, H.264, 8-bit sRGB), ``.gif``
(Pillow), anything else (no suffix, or a trailing ``/``) a folder of ``frame_NNNN.png``. With
``compare`` each frame shows the methods side by side, labelled with their names and ms/frame.
"""

from __future__ import annotations

import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from path_detail.encode.errors import InputError
from path_detail.encode.tolerances import DEFAULT_FOV, DEFAULT_LIGHT, DEFAULT_VIEW

from .camera import orbit_camera
from .compare import MethodSet, MethodSpec, figure_over, parse_method, write_srgb8
from .image import linear_to_srgb

VIDEO_SUFFIXES = (".mp4", ".mov", ".mkv")
GIF_SUFFIXES = (".gif",)


def output_kind(path: str | Path) -> str:
    """``"video"``, ``"gif"`` or ``"frames"`` (a folder) from the ``-o`` path."""
    text = str(path)
    suffix = Path(text).suffix.lower()
    if text.endswith(("/", os.sep)) or not suffix:
        return "frames"
    if suffix in VIDEO_SUFFIXES:
        return "video"
    if suffix in GIF_SUFFIXES:
        return "gif"
    raise InputError(f"-o {path}: a turntable is .mp4/.mov/.mkv, .gif, or a folder for PNG frames", location="-o")


@dataclass
class TurntableInfo:
    """What was written: ``frames``, pixel ``size`` of a frame ``(w, h)``, ``ms`` per method (medians of the
    per-frame draw times), the ``kind`` and ``path``."""

    path: str
    kind: str
    frames: int
    size: tuple[int, int]
    methods: list[str]
    ms: dict[str, float] = field(default_factory=dict)
    fps: int = 24


def _labelled_row(images: list[np.ndarray], labels: list[str]) -> np.ndarray:
    """Images ``(H, W, 3) uint8`` side by side with a one-line label strip above each."""
    h, w = images[0].shape[:2]
    strip = max(10, w // 20)
    total_w, total_h = w * len(images), h + strip
    canvas = np.full((total_h, total_w, 3), 24, dtype=np.uint8)
    for k, img in enumerate(images):
        canvas[strip:, k * w:(k + 1) * w] = img
    fig, ax = figure_over(canvas)
    dpi = fig.dpi
    for k, text in enumerate(labels):
        ax.text(k * w + 3, strip * 0.55, text, color="white", fontsize=max(4.0, strip * 0.7 * 72 / dpi),
                va="center", ha="left")
    fig.canvas.draw()
    return np.ascontiguousarray(np.asarray(fig.canvas.buffer_rgba())[:total_h, :total_w, :3])


class _Writer:
    def __init__(self, path: Path, kind: str, fps: int) -> None:
        self.path, self.kind, self.fps = path, kind, fps
        self.count = 0
        self._gif: list = []
        self._container = self._stream = None

    def add(self, rgb8: np.ndarray) -> None:
        if self.kind == "frames":
            self.path.mkdir(parents=True, exist_ok=True)
            write_srgb8(self.path / f"frame_{self.count:04d}.png", rgb8)
        elif self.kind == "gif":
            from PIL import Image

            self._gif.append(Image.fromarray(rgb8))
        else:
            import av

            h, w = rgb8.shape[:2]
            if self._container is None:
                self._container = av.open(str(self.path), mode="w", format=self.path.suffix.lstrip(".").lower()
                                          .replace("mkv", "matroska"))
                self._stream = self._container.add_stream("libx264", rate=self.fps)
                self._stream.width, self._stream.height = w + w % 2, h + h % 2
                self._stream.pix_fmt = "yuv420p"
                self._stream.options = {"crf": "18"}
            if w % 2 or h % 2:
                rgb8 = np.pad(rgb8, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")
            for packet in self._stream.encode(av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb8), format="rgb24")):
                self._container.mux(packet)
        self.count += 1

    def close(self) -> None:
        if self.kind == "gif" and self._gif:
            self._gif[0].save(self.path, save_all=True, append_images=self._gif[1:],
                              duration=max(1, round(1000 / self.fps)), loop=0, optimize=False)
        elif self.kind == "video" and self._container is not None:
            for packet in self._stream.encode():
                self._container.mux(packet)
            self._container.close()


def turntable(methods: MethodSet, output: str | Path, frames: int = 36, elevation: float = 30.0,
              distance: float = DEFAULT_VIEW[2], start_azimuth: float = 0.0, fov: float = DEFAULT_FOV,
              light: tuple[float, float] = DEFAULT_LIGHT, light_follows: bool = False,
              compare: list[MethodSpec | str] | None = None, fps: int = 24, show_progress: bool = True,
              format_path: str | Path | None = None, primary: MethodSpec | None = None) -> TurntableInfo:
    """Render an orbit of ``frames`` views at ``elevation`` (degrees) and ``distance`` (bounding radii).

    The first panel is the path shader, ``primary`` (default point sampling; ``MethodSpec("path", aa=True)``
    for ``--aa``); ``compare`` adds methods beside it (names
    as in :func:`render.compare.parse_method`). ``light_follows`` turns the light with the camera.
    ``output`` decides the kind (:func:`output_kind`); ``format_path`` writes there instead (same kind;
    for a temporary name) while the kind still follows ``output``. A rich progress bar on stderr shows
    frames and ms/frame.
    """
    if frames < 1:
        raise InputError(f"--turntable {frames}: need at least one frame", location="--turntable")
    kind = output_kind(output)
    specs = [primary or MethodSpec("path")] + [parse_method(s) if isinstance(s, str) else s for s in (compare or [])]
    mesh = methods.mesh
    size = methods.size
    dest = Path(format_path or output)
    if kind == "frames" and dest.exists() and not dest.is_dir():
        raise InputError(f"-o {output}: exists and is not a folder", location="-o")
    writer = _Writer(dest, kind, fps)
    times: dict[str, list[float]] = {s.name: [] for s in specs}
    progress = None
    task = None
    if show_progress:
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

        progress = Progress(TextColumn("turntable"), BarColumn(), MofNCompleteColumn(), TextColumn("frames"),
                            TextColumn("{task.fields[ms]}"), TimeRemainingColumn(),
                            console=Console(stderr=True), transient=True)
        progress.start()
        task = progress.add_task("turntable", total=frames, ms="")
    try:
        for i in range(frames):
            az = start_azimuth + 360.0 * i / frames
            cam = orbit_camera(mesh.centre, mesh.radius, (az, elevation, distance), fov, size)
            lt = (light[0] + az, light[1]) if light_follows else light
            images, labels = [], []
            for spec in specs:
                t0 = time.perf_counter()
                res = methods.run(spec, cam, lt, frames=0, warmup=0)  # drawn once: this frame
                ms = (time.perf_counter() - t0) * 1e3
                times[spec.name].append(ms)
                images.append(np.round(linear_to_srgb(res.color[..., :3]) * 255).astype(np.uint8))
                labels.append(f"{spec.name} · {ms:.0f} ms")
            frame = images[0] if len(specs) == 1 else _labelled_row(images, labels)
            writer.add(frame)
            if progress is not None:
                progress.update(task, advance=1,
                                ms=" · ".join(f"{s.name} {times[s.name][-1]:.0f} ms/frame" for s in specs))
    except BaseException:
        if kind == "frames" and format_path is not None:
            shutil.rmtree(dest, ignore_errors=True)
        raise
    finally:
        if progress is not None:
            progress.stop()
        writer.close()
    h, w = frame.shape[:2]
    return TurntableInfo(str(output), kind, frames, (w, h), [s.name for s in specs],
                         {k: float(np.median(v)) for k, v in times.items()}, fps)


def count_frames(path: str | Path) -> int:
    """Frames in a written turntable (video via PyAV, GIF via Pillow, folder of PNGs)."""
    kind = output_kind(path)
    path = Path(path)
    if kind == "frames":
        return len(sorted(path.glob("frame_*.png")))
    if kind == "gif":
        from PIL import Image

        with Image.open(path) as im:
            return int(getattr(im, "n_frames", 1))
    import av

    with av.open(str(path)) as c:
        return sum(1 for _ in c.decode(video=0))
