"""The stripe texture that makes a rod's twist visible: a PNG written with numpy and zlib only.

The image is white with one dark band across u in [0.5, 0.625) (an eighth of the way round the
section). Mapped with u around the tube, the band runs along the rod as a line that winds as the
rod twists; the material's colour multiplies the image. The bytes depend on nothing but the size.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

STRIPE_BAND = (0.5, 0.625)
"""The dark band in u; u = 0 (where a primvar reader without texture coordinates lands) is white."""


def stripe_image(width: int = 64, height: int = 8, dark: float = 0.2) -> np.ndarray:
    """(height, width, 3) uint8 RGB: white, with the band of STRIPE_BAND at `dark` grey."""
    u = (np.arange(width) + 0.5) / width
    row = np.where((u >= STRIPE_BAND[0]) & (u < STRIPE_BAND[1]), round(255 * dark), 255).astype(np.uint8)
    return np.broadcast_to(row[None, :, None], (height, width, 3)).copy()


def png_bytes(image: np.ndarray, level: int = 9) -> bytes:
    """An 8-bit RGB PNG of `image` (height, width, 3) uint8, deflated at zlib `level`."""
    height, width, _ = image.shape
    rows = np.concatenate([np.zeros((height, 1), np.uint8), image.reshape(height, -1)], axis=1)
    raw = rows.tobytes()  # each row starts with filter type 0 (none)

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw, level)) + chunk(b"IEND", b"")
