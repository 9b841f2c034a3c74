"""A fast lossless PNG encoder for camera frames: each row "sub"-filtered (every byte less the one a pixel
before it) and deflated by ISA-L (``isal``) at its fastest level.

OpenCV's encoder (libpng and zlib) takes 3 ms for a rendered 640 x 480 colour frame and 4 to 5 ms for a
16-bit depth frame on this project's machine; this one about 0.4 ms and 1.2 ms, for files a fifth larger
(``bench/flight_log.py``). Any PNG reader reads them.
"""

import struct
import zlib

import numpy as np
from isal import isal_zlib

SIGNATURE = b"\x89PNG\r\n\x1a\n"
SUB = 1


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(data, zlib.crc32(kind)))


def encode(pixels: np.ndarray, level: int = 1) -> bytes:
    """(H, W, 3) uint8 RGB, or (H, W) uint16 grey (depth), as PNG bytes."""
    if pixels.ndim == 3 and pixels.shape[2] == 3 and pixels.dtype == np.uint8:
        colour_type, depth, rows = 2, 8, pixels.reshape(pixels.shape[0], -1)
    elif pixels.ndim == 2 and pixels.dtype == np.uint16:
        colour_type, depth = 0, 16
        rows = pixels.astype(">u2").view(np.uint8).reshape(pixels.shape[0], -1)  # PNG is big-endian
    else:
        raise ValueError(f"an image of shape {pixels.shape} and type {pixels.dtype}; allowed: (H, W, 3) "
                         "uint8 or (H, W) uint16")  # fmt: skip
    height, width = pixels.shape[:2]
    step = rows.shape[1] // width  # bytes a pixel
    filtered = np.empty((height, rows.shape[1] + 1), np.uint8)
    filtered[:, 0] = SUB
    filtered[:, 1 : 1 + step] = rows[:, :step]
    np.subtract(rows[:, step:], rows[:, :-step], out=filtered[:, 1 + step :])  # modulo 256, as PNG's
    header = struct.pack(">IIBBBBB", width, height, depth, colour_type, 0, 0, 0)
    return b"".join(
        (
            SIGNATURE,
            _chunk(b"IHDR", header),
            _chunk(b"IDAT", isal_zlib.compress(filtered, level)),
            _chunk(b"IEND", b""),
        )
    )
