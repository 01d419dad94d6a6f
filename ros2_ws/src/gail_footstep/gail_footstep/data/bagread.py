"""Read the topics training needs from a bag into arrays (core: rosbags + numpy, no rclpy).

Accepted inputs: a rosbag2 directory (metadata.yaml + .mcap or .db3 files, as `ros2 bag record`
and our demo_recorder write them) and a bare .mcap file (for example one written by another MCAP
tool). Messages are deserialised with rosbags' ROS2_JAZZY typestore. Every problem is raised as
a `BagError` whose text starts with the offending file and says what is wrong; the cases named by
issue 5 (missing topic, wrong message type, truncated or corrupt bag, ROS 1 bag, not a bag, empty
directory) each have their own wording.

Times are the messages' header stamps (sim time, seconds), not the bag's receive times: the
recorder's receive clock is wall time, the stamps are what the simulator meant.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from sim_bridge import topics as T
from sim_bridge.robot.model import JOINT_NAMES, LEG_NAMES

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
MCAP_MAGIC = b"\x89MCAP0\r\n"
ROS1_MAGIC = b"#ROSBAG V2.0"
SQLITE_MAGIC = b"SQLite format 3\x00"
SIDECAR = "recording.yaml"  # bags/recorder.py writes it; read here without importing the writer

T_JOINTS = T.JOINT_STATES.name
T_ODOM = T.ODOM.name
T_MAP = T.ELEVATION_MAP.name
T_CONTACT = tuple(t.name for t in T.CONTACT_FORCES)
T_STATUS = T.GAIT_STATUS.name  # optional: the swing controller's JSON (gail_footstep.gait.status)
T_TEACH = T.TEACH_EVENTS.name  # optional: teach_node's events (a person's "undo last set")
TYPES = {name: T.type_of(name) for name in (T_STATUS, T_TEACH, T_JOINTS, T_ODOM, T_MAP, *T_CONTACT)}
# Topics each dataset mode needs (an absent one is an error naming it).
REQUIRED = {
    "footstep": (T_JOINTS, T_ODOM, T_MAP, *T_CONTACT),
    "joint": (T_JOINTS, T_MAP),
}
_FLOAT32 = 7  # sensor_msgs/PointField.FLOAT32


class BagError(ValueError):
    """A bag that cannot be used; str() is '<file>: <problem>'."""

    def __init__(self, path: str | Path, problem: str):
        super().__init__(f"{path}: {problem}")
        self.path = str(path)
        self.problem = problem


@dataclass
class BagStreams:
    """The arrays of one bag. Times t_* are header stamps [s], ascending; leg order LF RF LH RH."""

    path: str
    t_joints: np.ndarray  # (J,)
    q_joints: np.ndarray  # (J, 12) JOINT_NAMES order [rad]
    t_odom: np.ndarray  # (O,)
    p_odom_base: np.ndarray  # (O, 3) [m]
    q_odom_base: np.ndarray  # (O, 4) xyzw
    t_contact: list[np.ndarray]  # 4 x (C_leg,)
    f_contact: list[np.ndarray]  # 4 x (C_leg,) normal force force.z [N]
    t_map: np.ndarray  # (M,)
    map_elevation: np.ndarray  # (M, H, W) float32 z [m], NaN = unknown
    map_variance: np.ndarray  # (M, H, W) float32 [m^2], NaN = unknown
    map_centre_xy: np.ndarray  # (M, 2) [m] odom
    counts: dict[str, int] = field(default_factory=dict)
    metadata: dict = field(default_factory=dict)
    t_set_complete: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """(S,) the controller's set_complete events (/gait_status, JSON "t") [s]; empty without the topic."""
    t_survey_done: float | None = None
    """The start-up survey's end (/gait_status survey_done event) [s]: the first plan follows it."""
    undone_sets: tuple[int, ...] = ()
    """The controller's set indices a person took back on the teaching page (/teach_events)."""
    t_undone: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """The set_complete times [s] of those of undone_sets that completed in the bag."""

    @property
    def messages(self) -> int:
        return int(sum(self.counts.values()))


def classify(path: str | Path) -> str:
    """'rosbag2' (a bag directory) or 'mcap' / 'db3' (a bare storage file); BagError otherwise."""
    path = Path(path)
    if not path.exists():
        raise BagError(path, "does not exist")
    if path.is_dir():
        entries = [p for p in path.iterdir() if not p.name.startswith(".")]
        if not entries:
            raise BagError(path, "empty directory (no metadata.yaml, no .mcap or .db3 file): not a bag")
        if (path / "metadata.yaml").is_file():
            return "rosbag2"
        if any(p.suffix == ".mcap" for p in entries):
            raise BagError(
                path,
                "no metadata.yaml next to the .mcap file: the recorder did not close the bag "
                f"(killed?); run `gail-footstep bag repair {path}`",
            )
        if any(p.suffix == ".bag" for p in entries):
            raise BagError(path, "holds a ROS 1 .bag file; convert it with `rosbags-convert` first")
        raise BagError(path, "not a rosbag2 directory (no metadata.yaml, no .mcap or .db3 file)")
    with open(path, "rb") as f:
        head = f.read(16)
    if head.startswith(ROS1_MAGIC):
        raise BagError(path, "a ROS 1 bag (#ROSBAG V2.0); convert it with `rosbags-convert` to rosbag2 first")
    if head.startswith(MCAP_MAGIC):
        if path.suffix != ".mcap":
            raise BagError(path, "an MCAP file without the .mcap suffix; rename it to *.mcap")
        return "mcap"
    if head.startswith(SQLITE_MAGIC) and path.suffix == ".db3":
        return "db3"
    raise BagError(path, f"not a bag (starts with {head[:8]!r}; expected an MCAP file, a .db3 or a rosbag2 directory)")


MAX_CHUNK_UNCOMPRESSED = 1 << 31
"""Largest uncompressed chunk an MCAP file may declare [bytes]: the recorder's chunks are a few MB."""


def check_mcap_records(path: Path) -> None:
    """Walk an MCAP file's top-level records (opcode u8, length u64, body) and raise BagError when
    one claims more bytes than the file has left, or a chunk declares an uncompressed size over
    MAX_CHUNK_UNCOMPRESSED: a reader trusting such a length would try to allocate it (a message
    record claiming 2^62 bytes fails as MemoryError; a claim below the free memory would be allocated).
    Reads 17 bytes per record, so it costs little and its memory is bounded. Messages inside
    compressed chunks are bounded by their chunk's declared size."""
    size = path.stat().st_size
    with open(path, "rb") as f:
        off = len(MCAP_MAGIC)
        f.seek(off)
        while off + 9 <= size:
            head = f.read(9)
            op, length = head[0], int.from_bytes(head[1:9], "little")
            if length > size - off - 9:
                raise BagError(path, f"record 0x{op:02x} at byte {off} claims {length} bytes, the file has "
                               f"{size - off - 9} left: truncated or corrupt")
            if op == 0x06 and length >= 24:  # chunk: start u64, end u64, uncompressed size u64, ...
                usize = int.from_bytes(f.read(24)[16:24], "little")
                if usize > MAX_CHUNK_UNCOMPRESSED:
                    raise BagError(path, f"chunk at byte {off} declares {usize} uncompressed bytes "
                                   f"(> {MAX_CHUNK_UNCOMPRESSED}): corrupt")
            if op == 0x02:  # the footer: the magic follows
                return
            off += 9 + length
            f.seek(off)


def read_metadata(path: Path) -> dict:
    """suite/world/seed: the recorder's sidecar, else metadata.yaml's custom_data, else {}."""
    path = Path(path)
    if path.is_dir() and (path / SIDECAR).is_file():
        try:
            return dict((yaml.safe_load((path / SIDECAR).read_text()) or {}).get("metadata") or {})
        except yaml.YAMLError:
            return {}
    if path.is_dir() and (path / "metadata.yaml").is_file():
        try:
            info = (yaml.safe_load((path / "metadata.yaml").read_text()) or {}).get("rosbag2_bagfile_information", {})
        except yaml.YAMLError:
            return {}
        return dict(info.get("custom_data") or {})
    return {}


def decode_cloud(msg) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Organised PointCloud2 (fields x y z variance float32) -> (z (H,W), variance (H,W), centre (2,)).

    Row r runs along x, column c along y (elevation_map's layout). The centre is the midpoint of the
    cells' x and y extents (NaN where no x/y is finite).
    """
    names = {f.name: f for f in msg.fields}
    for need in ("x", "y", "z", "variance"):
        if need not in names:
            raise ValueError(f"field {need!r} missing (fields: {sorted(names)})")
        if names[need].datatype != _FLOAT32:
            raise ValueError(f"field {need!r} is not FLOAT32")
    h, w = int(msg.height), int(msg.width)
    if h * w == 0 or len(msg.data) < h * msg.row_step or msg.row_step < w * msg.point_step:
        raise ValueError(f"{h}x{w} cloud with {len(msg.data)} data bytes (row_step {msg.row_step})")
    endian = ">" if msg.is_bigendian else "<"
    dtype = np.dtype(
        {
            "names": ["x", "y", "z", "variance"],
            "formats": [endian + "f4"] * 4,
            "offsets": [names[n].offset for n in ("x", "y", "z", "variance")],
            "itemsize": int(msg.point_step),
        }
    )
    buf = np.asarray(msg.data, dtype=np.uint8)[: h * msg.row_step].reshape(h, msg.row_step)[:, : w * msg.point_step]
    pts = np.ascontiguousarray(buf).view(dtype).reshape(h, w)
    x, y = pts["x"], pts["y"]
    with np.errstate(all="ignore"):
        centre = np.array(
            [0.5 * (np.nanmin(x) + np.nanmax(x)), 0.5 * (np.nanmin(y) + np.nanmax(y))]
            if np.isfinite(x).any() and np.isfinite(y).any()
            else [np.nan, np.nan]
        )
    return pts["z"].astype(np.float32), pts["variance"].astype(np.float32), centre


def _status_events(path: Path, data: str, index: int, t_sets: dict[int, float], t_survey: list[float]) -> None:
    """Collect the set_complete and survey_done events of one /gait_status JSON text."""
    try:
        body = json.loads(data)
        events = body["events"]
        for ev in events:
            if ev.get("event") == "set_complete":
                t_sets.setdefault(int(ev["set"]), float(ev["t"]))
            elif ev.get("event") == "survey_done":
                t_survey.append(float(ev["t"]))
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise BagError(
            path,
            f"{T_STATUS}: message {index} is not the controller's status JSON "
            f"(a set_complete/survey_done event needs 'set' and 't'): {type(exc).__name__}: {exc}",
        ) from None


def _undone_sets(path: Path, data: str, index: int) -> list[int]:
    """The set indices of one /teach_events JSON text's undo_set event ([] for other events)."""
    try:
        body = json.loads(data)
        return [int(body["set"])] if body.get("event") == "undo_set" else []
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise BagError(path, f"{T_TEACH}: message {index} is not teach_node's event JSON (an undo_set event "
                             f"needs 'set'): {type(exc).__name__}: {exc}") from None


def _stamp_s(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def _sorted(t: list[float], *arrays):
    t = np.asarray(t, dtype=float)
    order = np.argsort(t, kind="stable")
    return (t[order], *[np.asarray(a)[order] for a in arrays])


def read_bag(path: str | Path, mode: str = "footstep") -> BagStreams:
    """All messages of the topics REQUIRED[mode] (plus /odom and contacts when present) as arrays."""
    path = Path(path)
    kind = classify(path)
    required = REQUIRED[mode]
    wanted = set(TYPES) if mode == "footstep" else set(required)
    joint_index = {name: i for i, name in enumerate(JOINT_NAMES)}
    t_j, q_j, t_o, p_o, q_o = [], [], [], [], []
    t_c = [[] for _ in LEG_NAMES]
    f_c = [[] for _ in LEG_NAMES]
    t_m, z_m, v_m, c_m = [], [], [], []
    t_sets: dict[int, float] = {}  # set index -> its set_complete time (a status may be repeated)
    t_survey: list[float] = []
    undone: set[int] = set()
    counts: dict[str, int] = {}
    for mcap_file in [path] if kind == "mcap" else sorted(path.glob("*.mcap")) if path.is_dir() else []:
        check_mcap_records(mcap_file)
    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:  # rosbags raises several types for damaged files
        raise BagError(path, f"cannot open ({kind}): truncated or corrupt bag? {type(exc).__name__}: {exc}") from None
    try:
        topics = {c.topic: c.msgtype for c in reader.connections}
        for topic in required:
            if topic not in topics:
                raise BagError(path, f"missing topic {topic} [{TYPES[topic]}] (bag has: {sorted(topics)})")
        for topic, msgtype in topics.items():
            if topic in wanted and msgtype != TYPES[topic]:
                raise BagError(path, f"topic {topic} has type {msgtype}, expected {TYPES[topic]}")
        conns = [c for c in reader.connections if c.topic in wanted]
        contact_leg = {t: i for i, t in enumerate(T_CONTACT)}
        n = 0
        try:
            for conn, _t_bag, raw in reader.messages(connections=conns):
                n += 1
                topic = conn.topic
                try:
                    msg = TYPESTORE.deserialize_cdr(raw, conn.msgtype)
                except Exception as exc:
                    raise BagError(
                        path,
                        f"topic {topic}: message {counts.get(topic, 0)} does not deserialise as {conn.msgtype}: {exc}",
                    ) from None
                counts[topic] = counts.get(topic, 0) + 1
                if topic in contact_leg:
                    leg = contact_leg[topic]
                    t_c[leg].append(_stamp_s(msg))
                    f_c[leg].append(msg.wrench.force.z)
                elif topic == T_JOINTS:
                    try:
                        idx = [joint_index[name] for name in msg.name]
                    except KeyError as exc:
                        raise BagError(path, f"{T_JOINTS}: unknown joint name {exc} (expected {JOINT_NAMES})") from None
                    if sorted(idx) != list(range(12)) or len(msg.position) != 12:
                        raise BagError(
                            path,
                            f"{T_JOINTS}: message {counts[topic] - 1} has {len(msg.name)} names / "
                            f"{len(msg.position)} positions, expected the 12 joints",
                        )
                    q = np.empty(12)
                    q[idx] = msg.position
                    t_j.append(_stamp_s(msg))
                    q_j.append(q)
                elif topic == T_ODOM:
                    pose = msg.pose.pose
                    t_o.append(_stamp_s(msg))
                    p_o.append((pose.position.x, pose.position.y, pose.position.z))
                    q_o.append((pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w))
                elif topic == T_MAP:
                    try:
                        z, var, centre = decode_cloud(msg)
                    except ValueError as exc:
                        raise BagError(
                            path, f"{T_MAP}: message {counts[topic] - 1}: not an organised x/y/z/variance cloud: {exc}"
                        ) from None
                    if z_m and z.shape != z_m[0].shape:
                        raise BagError(path, f"{T_MAP}: map shape changed from {z_m[0].shape} to {z.shape}")
                    t_m.append(_stamp_s(msg))
                    z_m.append(z)
                    v_m.append(var)
                    c_m.append(centre)
                elif topic == T_STATUS:
                    _status_events(path, msg.data, counts[topic] - 1, t_sets, t_survey)
                elif topic == T_TEACH:
                    undone.update(_undone_sets(path, msg.data, counts[topic] - 1))
        except BagError:
            raise
        except Exception as exc:
            raise BagError(
                path, f"truncated or corrupt bag: reading failed after {n} messages: {type(exc).__name__}: {exc}"
            ) from None
    finally:
        reader.close()
    for topic in required:
        if not counts.get(topic):
            raise BagError(path, f"topic {topic} has no messages")
    t_j, q_j = _sorted(t_j, np.reshape(q_j, (-1, 12)))
    t_o, p_o, q_o = _sorted(t_o, np.reshape(p_o, (-1, 3)), np.reshape(q_o, (-1, 4)))
    t_m, z_m, v_m, c_m = _sorted(
        t_m, np.asarray(z_m, np.float32), np.asarray(v_m, np.float32), np.reshape(c_m, (-1, 2))
    )
    legs = [_sorted(t, f) for t, f in zip(t_c, f_c)]
    return BagStreams(
        path=str(path),
        t_joints=t_j,
        q_joints=q_j,
        t_odom=t_o,
        p_odom_base=p_o,
        q_odom_base=q_o,
        t_contact=[t for t, _ in legs],
        f_contact=[np.asarray(f, float) for _, f in legs],
        t_map=t_m,
        map_elevation=z_m,
        map_variance=v_m,
        map_centre_xy=c_m,
        counts=counts,
        metadata=read_metadata(path),
        t_set_complete=np.sort(np.fromiter(t_sets.values(), float, len(t_sets))),
        t_survey_done=min(t_survey) if t_survey else None,
        undone_sets=tuple(sorted(undone)),
        t_undone=np.array(sorted(t_sets[j] for j in undone if j in t_sets), dtype=float),
    )
