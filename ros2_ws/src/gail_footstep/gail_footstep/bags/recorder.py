"""Crash-tolerant rosbag2 writing (core, no rclpy): raw CDR bytes in, an MCAP bag out.

rosbags' Writer keeps the open MCAP chunk (up to 1 MiB) in memory and writes metadata.yaml only on
close, so a writer killed hard would lose the tail and leave a directory rosbag2 cannot open. Two
measures bound the loss:

1. `flush()` (called every `flush_period_s` of wall time by the recorder, and on demand) closes
   the pending chunk and flushes the file to the OS, so at most one flush period of messages is
   lost on SIGKILL; the file then ends in complete chunk + message-index records.
2. A sidecar `recording.yaml` (suite, world, seed, topics and types) is written when the bag opens.
   `gail-footstep bag repair DIR` (bags/repair.py) rebuilds a readable bag from the complete
   records and that sidecar.

`flush()` uses `Writer.storage.close_chunk()`, an internal of rosbags' MCAP storage; the version is
pinned in requirements.txt and tests/test_bags.py checks the behaviour.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

SIDECAR = "recording.yaml"
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


@dataclass(frozen=True)
class RecorderConfig:
    """How a bag is written."""

    storage: str = "mcap"
    """'mcap' (the Jazzy default) or 'sqlite3'."""
    flush_period_s: float = 1.0
    """Wall seconds between chunk flushes: the most a SIGKILL can lose (mcap only)."""
    compression: str = "zstd"
    """mcap: 'zstd' compresses each chunk (MCAP chunk compression, readable by every MCAP reader and
    by rosbag2; maps of a robot-centric grid shrink several-fold), 'none' writes them as they are."""

    def __post_init__(self) -> None:
        if self.compression not in ("zstd", "none"):
            raise ValueError(f"compression: must be 'zstd' or 'none', got {self.compression!r}")
        if self.storage not in ("mcap", "sqlite3"):
            raise ValueError(f"storage: must be 'mcap' or 'sqlite3', got {self.storage!r}")
        if self.flush_period_s <= 0:
            raise ValueError(f"flush_period_s: must be > 0, got {self.flush_period_s}")


@dataclass
class BagRecorder:
    """Write raw (already CDR-serialised) messages to a new rosbag2 bag directory.

    `topics` maps topic name -> ROS 2 type name ('sensor_msgs/msg/LaserScan'); the types and their
    RIHS01 hashes come from rosbags' ROS2_JAZZY typestore. `metadata` (suite, world, seed, ...)
    goes to the sidecar and to metadata.yaml's custom_data.
    """

    path: Path
    topics: dict[str, str]
    metadata: dict = field(default_factory=dict)
    config: RecorderConfig = field(default_factory=RecorderConfig)

    def __post_init__(self) -> None:
        self.path = Path(self.path)
        if self.path.exists():
            raise FileExistsError(f"{self.path}: bag directory already exists; refusing to overwrite a recording")
        unknown = [t for t in self.topics.values() if t not in TYPESTORE.types]
        if unknown:
            raise ValueError(f"{self.path}: message types not in the ROS2_JAZZY typestore: {unknown}")
        plugin = StoragePlugin.MCAP if self.config.storage == "mcap" else StoragePlugin.SQLITE3
        self._writer = Writer(self.path, version=9, storage_plugin=plugin)
        if self.config.storage == "mcap" and self.config.compression == "zstd":
            # STORAGE mode = the storage's own compression: zstd per MCAP chunk.
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        for key, value in self.metadata.items():
            self._writer.set_custom_data(str(key), str(value))
        self._writer.open()
        self._connections = {
            topic: self._writer.add_connection(topic, msgtype, typestore=TYPESTORE)
            for topic, msgtype in self.topics.items()
        }
        self.counts = {topic: 0 for topic in self.topics}
        self._last_flush = time.monotonic()
        self._closed = False
        self._write_sidecar(complete=False)

    def _write_sidecar(self, complete: bool) -> None:
        doc = {
            "metadata": dict(self.metadata),
            "topics": dict(self.topics),
            "storage": self.config.storage,
            "complete": complete,
            "message_counts": dict(self.counts),
        }
        tmp = self.path / (SIDECAR + ".tmp")
        with open(tmp, "w") as f:
            yaml.safe_dump(doc, f, sort_keys=True)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path / SIDECAR)

    def add_topic(self, topic: str, msgtype: str) -> None:
        """Add a topic to an open bag (the recorder subscribes to topics as they appear)."""
        if topic in self._connections:
            return
        if msgtype not in TYPESTORE.types:
            raise ValueError(f"{self.path}: topic {topic}: type {msgtype!r} not in the ROS2_JAZZY typestore")
        self._connections[topic] = self._writer.add_connection(topic, msgtype, typestore=TYPESTORE)
        self.topics[topic] = msgtype
        self.counts[topic] = 0
        self._write_sidecar(complete=False)

    def write(self, topic: str, stamp_ns: int, data: bytes | memoryview) -> None:
        """Append one message; `stamp_ns` is the receive time (ns) used as the bag timestamp."""
        self._writer.write(self._connections[topic], int(stamp_ns), data)
        self.counts[topic] += 1
        if time.monotonic() - self._last_flush >= self.config.flush_period_s:
            self.flush()

    def flush(self) -> None:
        """Make everything written so far survive a SIGKILL (mcap: close the chunk, flush the file)."""
        storage = self._writer.storage
        if self.config.storage == "mcap" and storage is not None:
            if storage.chunk.bio.tell():
                storage.close_chunk()
            storage.bio.flush()
        self._last_flush = time.monotonic()

    def close(self) -> None:
        """Finish the bag: summary, footer, metadata.yaml, the sidecar marked complete."""
        if self._closed:
            return
        self._closed = True
        self._writer.close()
        self._write_sidecar(complete=True)
