"""Reads a flight log, also one whose writer was killed: every record up to the last complete chunk.

Bad files raise :class:`LogError` with one line: no such file, not MCAP, or truncated before anything of
use. ``truncated`` says whether the file ended without its summary (a run killed outright)."""

import dataclasses
import io
import json
import math
import zlib
from pathlib import Path

import cv2
import numpy as np
from mcap.exceptions import McapError
from mcap.records import Attachment, Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap_protobuf.decoder import DecoderFactory

from ckm_drake.flight_log import CAMERA, COLOUR, DEPTH, FRAME, RUN
from ckm_drake.image_noise import ColourNoise

MAGIC = b"\x89MCAP0\r\n"


class LogError(ValueError):
    """A log that cannot be used; its text is one line naming the file and what is wrong."""


def restore(value):
    """JSON data back to numbers: null to NaN, 'inf' and '-inf' to infinities (``writer.plain``'s inverse)."""
    if isinstance(value, dict):
        return {k: restore(v) for k, v in value.items()}
    if isinstance(value, list):
        return [restore(v) for v in value]
    if value is None:
        return math.nan
    if value in ("inf", "-inf"):
        return math.inf if value == "inf" else -math.inf
    return value


@dataclasses.dataclass
class Record:
    log_time: int
    """[ns]"""
    data: bytes


class FlightLog:
    """A log's records, by topic; images and protobuf messages are decoded on request."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.is_file():
            raise LogError(f"{self.path}: no such file")
        raw = self.path.read_bytes()
        if not raw.startswith(MAGIC):
            raise LogError(f"{self.path}: not an MCAP file (it does not start with MCAP's magic bytes)")
        self.attachments: dict[str, bytes] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._records: dict[str, list[Record]] = {}
        self.truncated = True
        try:
            for record in StreamReader(io.BytesIO(raw), skip_magic=False).records:
                if isinstance(record, Schema):
                    self._schemas[record.id] = record
                elif isinstance(record, Channel):
                    self._channels[record.id] = record
                elif isinstance(record, Message):
                    topic = self._channels[record.channel_id].topic
                    self._records.setdefault(topic, []).append(Record(record.log_time, record.data))
                elif isinstance(record, Attachment):
                    self.attachments[record.name] = record.data
                elif isinstance(record, Metadata):
                    self.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Footer):
                    self.truncated = False
        except (McapError, EOFError, ValueError, KeyError):
            pass  # a killed writer's last chunk: what came before it stands
        if RUN not in self.metadata:
            raise LogError(f"{self.path}: truncated or not a flight log (no '{RUN}' record in it)")
        self._decoder = DecoderFactory()

    @property
    def run(self) -> dict:
        """What ran: the ``run`` metadata, its JSON values decoded."""
        out = {}
        for key, text in self.metadata[RUN].items():
            try:
                out[key] = restore(json.loads(text))
            except json.JSONDecodeError:
                out[key] = text
        return out

    @property
    def topics(self) -> set[str]:
        return set(self._records)

    def count(self, topic: str) -> int:
        return len(self._records.get(topic, ()))

    def require(self, topics, what: str) -> None:
        missing = sorted(set(topics) - self.topics)
        if missing:
            raise LogError(f"{self.path}: no {', '.join(missing)} in it; {what} needs them")

    def json(self, topic: str) -> list[dict]:
        """The topic's JSON messages, in the order written, non-finite numbers restored."""
        return [restore(json.loads(r.data)) for r in self._records.get(topic, ())]

    def messages(self, topic: str) -> list:
        """The topic's protobuf messages, decoded (Foxglove's schemas)."""
        records = self._records.get(topic, ())
        if not records:
            return []
        channel = next(c for c in self._channels.values() if c.topic == topic)
        decode = self._decoder.decoder_for(channel.message_encoding, self._schemas[channel.schema_id])
        return [decode(r.data) for r in records]

    def log_times(self, topic: str) -> list[int]:
        return [r.log_time for r in self._records.get(topic, ())]

    @property
    def colour_noise(self) -> ColourNoise | None:
        """The simulated camera's noise, where the log holds its colour before it (``camera0`` record)."""
        record = self.metadata.get(CAMERA, {})
        if record.get("colour") != "rendered":
            return None
        return ColourNoise(float(record["noise_std"]), int(record["noise_seed"]))

    def frames(self) -> list["LoggedFrame"]:
        """The camera's frames, in the order taken (each with its exact log and image times)."""
        colour = dict(zip(self.log_times(COLOUR), self.messages(COLOUR), strict=True))
        depth = dict(zip(self.log_times(DEPTH), self.messages(DEPTH), strict=True))
        noise = self.colour_noise
        lossless = self.run.get("colour_format", "png") == "png"
        out = []
        for meta in self.json(FRAME):
            if meta.get("initial"):
                continue
            ns = round(meta["t"] * 1e9)
            if meta.get("colour") and ns not in colour:
                raise LogError(f"{self.path}: the frame at t = {meta['t']:.3f} s has no {COLOUR} image")
            check = meta.get("crc32") if lossless else None
            out.append(
                LoggedFrame(
                    self.path, meta["t"], meta["image_time"], colour.get(ns), depth.get(ns), noise, check
                )
            )
        return out


@dataclasses.dataclass
class LoggedFrame:
    """One camera frame of a log: ``load()`` gives the pixels the run saw."""

    path: Path
    t: float
    """When it was logged [s]."""
    image_time: float
    """When it was taken [s]."""
    colour: object
    depth: object
    noise: ColourNoise | None
    """Added to the logged colour (a simulated camera's, logged before its noise)."""
    crc32: int | None
    """Of the RGB pixels the run saw, where the log is lossless."""

    def load(self) -> tuple[np.ndarray | None, np.ndarray | None]:
        """(RGB (H, W, 3) uint8, depth (H, W) float32 [m], 0 where none); LogError if the colour is not the
        run's (its CRC-32)."""
        rgb = decode_image(self.colour) if self.colour is not None else None
        if rgb is not None and self.noise is not None:
            rgb = self.noise.apply(rgb, self.image_time)
        if rgb is not None and self.crc32 is not None and zlib.crc32(rgb) != self.crc32:
            raise LogError(
                f"{self.path}: the frame taken at {self.image_time:.4f} s does not give the pixels the run "
                "saw (CRC-32); written by another version of the camera's noise?"
            )
        z = None
        if self.depth is not None:  # the millimetres back to metres as a D435i's z16 unit gives them
            z = decode_image(self.depth).astype(np.float32) * np.float32(1e-3)
        return rgb, z


def decode_image(message) -> np.ndarray:
    """A CompressedImage's pixels: (H, W, 3) uint8 RGB for colour, (H, W) uint16 for depth [mm]."""
    pixels = cv2.imdecode(np.frombuffer(message.data, np.uint8), cv2.IMREAD_UNCHANGED)
    if pixels is None:
        raise LogError(f"an image at {message.timestamp.seconds} s does not decode")
    return cv2.cvtColor(pixels, cv2.COLOR_BGR2RGB) if pixels.ndim == 3 else pixels
