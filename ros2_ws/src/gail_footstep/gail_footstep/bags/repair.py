"""`gail-footstep bag repair DIR`: make a bag whose writer died readable again (core, no rclpy).

A recorder killed hard (SIGKILL) leaves DIR/<name>.mcap without summary and footer, and no
metadata.yaml (rosbags writes it on close). The MCAP records before the kill are complete up to
the last flushed chunk (bags/recorder.py flushes every second). Repair reads the file record by
record with the independent `mcap` reader, stops at the first incomplete record, and writes every
complete message into a fresh bag with the same topics and types; the recording's sidecar
(suite, world, seed) is carried over. The damaged original is kept as DIR.damaged-<n>.
"""

from __future__ import annotations

import shutil
import struct
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from gail_footstep.bags.recorder import SIDECAR, BagRecorder, RecorderConfig


class BagRepairError(RuntimeError):
    """The directory holds nothing that can be repaired; the message names the path and why."""


@dataclass(frozen=True)
class RepairReport:
    path: Path
    repaired: bool
    """False when the bag was already complete (nothing done)."""
    messages: int
    topics: dict[str, int]
    backup: Path | None
    truncated_bytes: int
    """Bytes after the last complete record (lost)."""


def _read_complete_records(mcap_path: Path) -> tuple[dict[int, tuple[str, str]], list[tuple[int, int, bytes]], int]:
    """(channel id -> (topic, type), [(channel id, log_time_ns, data)], bytes lost at the tail)."""
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}
    messages: list[tuple[int, int, bytes]] = []
    size = mcap_path.stat().st_size
    good_end = 0
    with open(mcap_path, "rb") as f:
        reader = StreamReader(f, validate_crcs=True)
        try:
            for record in reader.records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    channels[record.id] = (record.topic, schemas.get(record.schema_id, ""))
                elif isinstance(record, Message):
                    messages.append((record.channel_id, record.log_time, bytes(record.data)))
                good_end = f.tell()
        except (McapError, EOFError, ValueError, OSError, struct.error):
            pass  # the first incomplete record: everything before it is kept
    return channels, messages, max(0, size - good_end)


def repair_bag(path: str | Path) -> RepairReport:
    path = Path(path)
    if not path.is_dir():
        raise BagRepairError(f"{path}: not a directory (expected a rosbag2 bag directory)")
    mcaps = sorted(path.glob("*.mcap"))
    if not mcaps:
        raise BagRepairError(f"{path}: no .mcap file inside; nothing to repair")
    sidecar_path = path / SIDECAR
    sidecar = yaml.safe_load(sidecar_path.read_text()) if sidecar_path.exists() else {}
    if (path / "metadata.yaml").exists():
        return RepairReport(path, False, int(sum((sidecar.get("message_counts") or {}).values())), {}, None, 0)

    channels, messages, lost = _read_complete_records(mcaps[0])
    if not channels:
        raise BagRepairError(f"{mcaps[0]}: no complete MCAP channel record; the file holds no recoverable data")
    topics = {topic: msgtype for topic, msgtype in channels.values()}
    tmp = path.with_name(path.name + ".repairing")
    if tmp.exists():
        shutil.rmtree(tmp)
    storage = (sidecar or {}).get("storage", "mcap")
    recorder = BagRecorder(tmp, topics, dict((sidecar or {}).get("metadata") or {}), RecorderConfig(storage=storage))
    for channel_id, stamp_ns, data in sorted(messages, key=lambda m: m[1]):
        recorder.write(channels[channel_id][0], stamp_ns, data)
    recorder.close()
    # Rename the bag's files to the original bag name (rosbags names them after the directory).
    for f in tmp.iterdir():
        if f.name.startswith(tmp.name):
            f.rename(tmp / (path.name + f.name[len(tmp.name):]))
    meta = (tmp / "metadata.yaml").read_text().replace(tmp.name, path.name)
    (tmp / "metadata.yaml").write_text(meta)
    n = 1
    while path.with_name(f"{path.name}.damaged-{n}").exists():
        n += 1
    backup = path.with_name(f"{path.name}.damaged-{n}")
    path.rename(backup)
    tmp.rename(path)
    return RepairReport(path, True, len(messages), dict(recorder.counts), backup, lost)
