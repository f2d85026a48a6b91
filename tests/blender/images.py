"""Reading a rendered frame back, for the tests that compare frames pixel for pixel."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def pixels(bpy, path: Path) -> np.ndarray:
    """The image's pixels (height, width, channels; rows bottom-up, floats), read with Blender
    (the PNG bytes of the same picture may differ between runs; these do not)."""
    img = bpy.data.images.load(str(path), check_existing=False)
    try:
        w, h = img.size
        data = np.empty(w * h * img.channels, dtype=np.float32)
        img.pixels.foreach_get(data)
        return data.reshape(h, w, img.channels)
    finally:
        bpy.data.images.remove(img)
