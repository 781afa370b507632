"""Replay frames to a small animated GIF (it plays in every browser, with no codec to ship)."""

from __future__ import annotations

import io

import numpy as np

MAX_WIDTH = 320  # pixels: a replay is a preview, and stays a few hundred KB
FRAME_MS = 40  # per shown frame, whatever the stride: a thinned episode plays faster


def encode_gif(frames: list[np.ndarray], frame_ms: int = FRAME_MS) -> bytes:
    """RGB frames (H, W, 3, uint8) as a looping GIF, scaled down to at most ``MAX_WIDTH``."""
    from PIL import Image

    if not frames:
        raise ValueError("frames: nothing to encode")
    images = []
    for frame in frames:
        image = Image.fromarray(np.ascontiguousarray(frame[..., :3]).astype(np.uint8))
        if image.width > MAX_WIDTH:
            image = image.resize((MAX_WIDTH, round(image.height * MAX_WIDTH / image.width)),
                                 Image.Resampling.BILINEAR)
        images.append(image.quantize(colors=64, method=Image.Quantize.MEDIANCUT))
    out = io.BytesIO()
    images[0].save(out, format="GIF", save_all=True, append_images=images[1:],
                   duration=frame_ms, loop=0, optimize=False, disposal=1)
    return out.getvalue()
