"""Record an episode's frames and write them as an animated GIF.

gymnasium's ``RecordVideo`` writes MP4 through moviepy and ffmpeg, a large
binary dependency; a GIF through Pillow needs nothing beyond what rendering
already uses, plays in every browser and image viewer, and suffices for the
few hundred frames of an episode.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

VIDEO_SUFFIXES = (".gif",)


def check_video_path(path: str | Path) -> Path:
    """``path`` as a :class:`Path`, if it names a format this module writes.

    Raises:
        ValueError: For any suffix other than ``.gif``.
    """
    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise ValueError(
            f"video {str(path)!r}: allowed suffixes {VIDEO_SUFFIXES} (animated GIF "
            "through Pillow; MP4 would need ffmpeg)"
        )
    return path


class RecordFrames(gymnasium.Wrapper):
    """Keeps the ``rgb_array`` frame of every reset and step.

    Args:
        env: A gymnasium env made with ``render_mode="rgb_array"``.

    Raises:
        ValueError: If the env does not render ``rgb_array`` frames.
    """

    def __init__(self, env: gymnasium.Env) -> None:
        if env.render_mode != "rgb_array":
            raise ValueError(
                f"RecordFrames needs render_mode='rgb_array', got {env.render_mode!r}"
            )
        super().__init__(env)
        self.frames: list[np.ndarray] = []

    def reset(self, **kwargs: Any) -> tuple[Any, dict]:
        """Reset and keep the first frame."""
        out = self.env.reset(**kwargs)
        self.frames.append(self.env.render())
        return out

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict]:
        """Step and keep the frame."""
        out = self.env.step(action)
        self.frames.append(self.env.render())
        return out

    def save_gif(self, path: str | Path, fps: float) -> int:
        """Write the kept frames as an animated GIF; return the frame count.

        Args:
            path: The ``.gif`` file.
            fps: Frames per second (``1 / dt`` plays in real time).

        Raises:
            ValueError: For a path that is not a GIF, or with no frames.
        """
        from PIL import Image

        path = check_video_path(path)
        if not self.frames:
            raise ValueError("no frames recorded: reset or step the env first")
        images = [Image.fromarray(frame) for frame in self.frames]
        images[0].save(
            path,
            save_all=True,
            append_images=images[1:],
            duration=round(1000.0 / fps),
            loop=0,
        )
        return len(images)
