import io

import numpy as np
from PIL import Image

from worker.video import MAX_WIDTH, encode_gif


def test_frames_become_a_looping_gif_scaled_to_the_preview_width():
    frames = [np.full((400, 600, 3), i * 20, dtype=np.uint8) for i in range(7)]
    data = encode_gif(frames)
    assert data[:6] == b"GIF89a"
    image = Image.open(io.BytesIO(data))
    assert image.n_frames == 7 and image.width == MAX_WIDTH and image.height == 213
