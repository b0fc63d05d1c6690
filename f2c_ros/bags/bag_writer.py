"""Crash-tolerant rosbag2 (MCAP) writer for raw CDR messages.

:class:`BagWriter` writes a rosbag2 directory (``metadata.yaml`` + one MCAP file) and stores the bytes it is
given as they are: no deserialisation, so a recorder can store what ``create_subscription(raw=True)`` hands
it. It owns the MCAP records it writes (``_McapRecords``, after the MCAP specification,
https://mcap.dev/spec) and the rosbag2 metadata (version 9, what ROS 2 Jazzy's rosbag2 writes and reads);
``rosbags`` is used only for message definitions (the typestore: the ``ros2msg`` schema text and the
``RIHS01`` type hash). What it writes:

* MCAP profile ``ros2``; one schema per message type (encoding ``ros2msg``, or ``ros2idl`` for an IDL
  definition), one channel per topic (message encoding ``cdr``, channel metadata ``offered_qos_profiles``
  (rosbag2's YAML string) and ``topic_type_hash`` when known);
* Message records with ``log_time`` = the receive time the caller gives and ``publish_time`` = the source
  time when the caller gives one (else the receive time, as rosbag2 does when it has none);
* chunks (uncompressed, CRC32 of their contents), a message index per channel after each chunk, and a
  summary section (schemas, channels, statistics, chunk indexes, metadata index, summary offsets) + footer
  (with the summary CRC); a ``rosbag2`` metadata record (``serialized_metadata``) like rosbag2's MCAP
  storage plugin;
* ``metadata.yaml`` (rosbag2 version 9: topics with message counts, QoS as a list, type hashes, duration),
  which rosbags' ``AnyReader`` and ``ros2 bag info`` read.

Checkpoints: why a SIGKILL leaves a readable bag
-------------------------------------------------
A plain MCAP writer keeps the open chunk in memory and writes the summary and footer only when it closes; a
recorder killed with SIGKILL then leaves an MCAP without footer (which neither ``rosbags`` nor ``mcap``'s
seeking reader opens) and no ``metadata.yaml`` (so the directory is not a rosbag2 bag at all).

:class:`BagWriter` instead *checkpoints*: when the open chunk reaches ``chunk_size`` bytes, or
``flush_interval_s`` after the first message went into it (see :meth:`BagWriter.maybe_flush`, which a
recorder calls from its spin loop), it

1. closes the chunk (with a CRC32 of its contents),
2. writes chunk + message indexes + metadata record + a complete summary section + footer in one write at
   the end of the data section, overwriting the previous checkpoint's summary, and flushes it to the OS
   (``fsync`` optional),
3. rewrites ``metadata.yaml`` atomically (temporary file + rename) with the topics and counts contained in
   the file at that point.

Between checkpoints the files on disk are a complete, valid, indexed rosbag2 bag; new messages live only in
memory. So after SIGKILL what is recoverable is exactly every message up to the last checkpoint (at most
``flush_interval_s`` or ``chunk_size`` of data is lost), and the bag opens with ``rosbags``' ``AnyReader``
and with ``mcap.reader.make_reader`` as it is. Only a kill *during* the checkpoint's single write can leave a
torn tail; the CRCs make that detectable and :func:`recover_bag` copies every intact message into a fresh
bag.

Layout cost: the summary is rewritten at every checkpoint; it grows by about 60 bytes + 10 bytes per channel
for every chunk, i.e. ~200 kB for an hour of 1 s checkpoints.

Speed (bench/README.md, "Recorder"): :meth:`BagWriter.write` appends one packed record header and the data to
the open chunk and the (log time, offset) pair to a flat ``array('Q')`` per topic (no GC-tracked object per
message); metadata.yaml and the metadata record are one libyaml dump per checkpoint.
"""

from __future__ import annotations

import array
import io
import os
import re
import struct
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any
from zlib import crc32

import yaml
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

__all__ = [
    "BagExistsError",
    "BagWriter",
    "TopicHandle",
    "UnknownMessageTypeError",
    "definition_encoding",
    "dump_offered_qos",
    "load_ament_msg_types",
    "message_definition",
    "qos_profile_dicts",
    "recover_bag",
]

DEFAULT_CHUNK_SIZE = 1 << 20
"""Chunk size in bytes (uncompressed), the same as rosbag2's MCAP default."""
DEFAULT_FLUSH_INTERVAL_S = 1.0
"""Longest time a message waits in memory before it is checkpointed to disk."""

ROSBAG2_VERSION = 9
"""rosbag2 metadata version written (ROS 2 Jazzy's)."""
ROS_DISTRO = "jazzy"
"""``ros_distro`` in metadata.yaml: the distribution whose message definitions the bag uses."""
LIBRARY = "f2c_ros.bags.bag_writer"
"""The MCAP header's ``library`` field."""

_YAML_DUMPER: Any = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
"""libyaml's dumper when PyYAML has it (~10x faster than the pure-Python one; a checkpoint's YAML dump runs on
the recorder's callback thread, bench/README.md)."""
_YAML_LOADER: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class BagExistsError(FileExistsError):
    """The output bag directory exists already (a bag is never overwritten or appended to)."""


class UnknownMessageTypeError(KeyError):
    """A message type whose definition is neither in the typestore nor under the ament index."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


# --------------------------------------------------------------------------------------------
# QoS profiles (rosbag2's offered_qos_profiles)
# --------------------------------------------------------------------------------------------
_QOS_NAMES: dict[str, tuple[str, ...]] = {
    # rmw enum values -> the names rosbag2 (version 9) writes; the rmw values index these tuples.
    "history": ("system_default", "keep_last", "keep_all", "unknown"),
    "reliability": ("system_default", "reliable", "best_effort", "unknown", "best_available"),
    "durability": ("system_default", "transient_local", "volatile", "unknown", "best_available"),
    "liveliness": ("system_default", "automatic", "manual_by_node", "manual_by_topic", "unknown", "best_available"),
}
_QOS_TIMES = ("deadline", "lifespan", "liveliness_lease_duration")
_QOS_KEYS = ("history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
             "liveliness_lease_duration", "avoid_ros_namespace_conventions")


def _qos_name(kind: str, value: Any) -> str:
    """A policy value (an enum with ``.name``, its integer, or its name) as rosbag2's lower-case name."""
    names = _QOS_NAMES[kind]
    if isinstance(value, str):
        return value.lower() if value.lower() in names else "unknown"
    name = getattr(value, "name", None)
    if isinstance(name, str):
        return name.lower() if name.lower() in names else "unknown"
    try:
        index = int(value)
    except (TypeError, ValueError):
        return "unknown"
    return names[index] if 0 <= index < len(names) else "unknown"


def _qos_time(value: Any) -> dict[str, int]:
    if isinstance(value, Mapping):
        return {"sec": int(value["sec"]), "nsec": int(value["nsec"])}
    return {"sec": int(value.sec), "nsec": int(value.nsec)}


def qos_profile_dicts(profiles: str | Sequence[Any]) -> list[dict[str, Any]]:
    """Offered QoS profiles in rosbag2's version-9 form (a list of dicts, policies by lower-case name).

    Args:
        profiles: rosbag2's ``offered_qos_profiles`` YAML string (version 9 names or older integer values),
            or profile objects with the attributes of rosbag2's QoS (``history``, ``depth``, ``reliability``,
            ``durability``, ``deadline``, ``lifespan``, ``liveliness``, ``liveliness_lease_duration`` (with
            ``sec`` and ``nsec``), ``avoid_ros_namespace_conventions``; e.g. ``rosbags.interfaces.Qos``), or
            such dicts.

    Raises:
        ValueError: A YAML string that is not a list of profiles.
    """
    if isinstance(profiles, str):
        if not profiles.strip():
            return []
        try:
            loaded = yaml.load(profiles, Loader=_YAML_LOADER)
        except yaml.YAMLError as err:
            raise ValueError(f"offered_qos_profiles is not YAML: {err}") from None
        if not isinstance(loaded, list) or not all(isinstance(p, Mapping) for p in loaded):
            raise ValueError(f"offered_qos_profiles is not a list of QoS profiles: {profiles!r}")
        profiles = loaded
    out = []
    for p in profiles:
        get = p.__getitem__ if isinstance(p, Mapping) else lambda key, p=p: getattr(p, key)
        out.append({
            "history": _qos_name("history", get("history")),
            "depth": int(get("depth")),
            "reliability": _qos_name("reliability", get("reliability")),
            "durability": _qos_name("durability", get("durability")),
            "deadline": _qos_time(get("deadline")),
            "lifespan": _qos_time(get("lifespan")),
            "liveliness": _qos_name("liveliness", get("liveliness")),
            "liveliness_lease_duration": _qos_time(get("liveliness_lease_duration")),
            "avoid_ros_namespace_conventions": bool(get("avoid_ros_namespace_conventions")),
        })
    return out


def _dump_yaml(data: Any) -> str:
    return yaml.dump(data, Dumper=_YAML_DUMPER, default_flow_style=False, sort_keys=False, allow_unicode=True)


def dump_offered_qos(profiles: str | Sequence[Any]) -> str:
    """Serialise QoS profiles the way rosbag2 stores ``offered_qos_profiles`` in an MCAP channel (a YAML list;
    ``""`` for none). ``profiles`` as for :func:`qos_profile_dicts`."""
    dicts = qos_profile_dicts(profiles)
    return _dump_yaml(dicts).strip() if dicts else ""


# --------------------------------------------------------------------------------------------
# Message definitions (the only thing rosbags is used for)
# --------------------------------------------------------------------------------------------
def load_ament_msg_types(typestore: Typestore, msgtype: str, prefixes: Iterable[str] | None = None) -> bool:
    """Register ``msgtype`` (and its unknown dependencies) from ``.msg`` files of the ament index.

    Looks for ``<prefix>/share/<pkg>/msg/<Name>.msg`` under every ``AMENT_PREFIX_PATH`` entry.

    Returns:
        True when the type is (now) known to ``typestore``.
    """
    if prefixes is None:
        prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    roots = list(prefixes)

    def load(name: str, stack: frozenset[str]) -> bool:
        if name in typestore.fielddefs:
            return True
        parts = name.split("/")
        if name in stack or len(parts) != 3:
            return False
        candidates = (Path(root, "share", *parts[:2], f"{parts[2]}.msg") for root in roots)
        path = next((c for c in candidates if c.is_file()), None)
        if path is None:
            return False
        types = get_types_from_msg(path.read_text(encoding="utf8"), name)
        if not all(load(dep, stack | {name}) for dep in sorted(_unknown_dependencies(typestore, types))):
            return False
        typestore.register(types)
        return True

    return load(msgtype, frozenset())


def definition_encoding(msgdef: str) -> str:
    """``ros2idl`` for an IDL definition (rosbags' IDL header), else ``ros2msg``: the schema encoding of MCAP's
    ros2 profile and of Foxglove's WebSocket channels."""
    return "ros2idl" if msgdef.startswith("=" * 80 + "\nIDL: ") else "ros2msg"


def message_definition(typestore: Typestore, msgtype: str, where: str = "") -> tuple[str, str]:
    """``(schema encoding, full definition text)`` of ``msgtype`` with its dependencies (what a rosbag2 MCAP
    schema holds), from ``typestore`` or the ``.msg`` files under ``AMENT_PREFIX_PATH``.

    Raises:
        UnknownMessageTypeError: Neither knows the type (``where`` is added to the message).
    """
    if not load_ament_msg_types(typestore, msgtype):
        raise UnknownMessageTypeError(
            f"message type {msgtype!r}{where} is not in the ROS 2 Jazzy typestore and no "
            f"share/<pkg>/msg/*.msg for it was found under AMENT_PREFIX_PATH"
        )
    msgdef, _ = typestore.generate_msgdef(msgtype, ros_version=2)
    return definition_encoding(msgdef), msgdef


def _unknown_dependencies(typestore: Typestore, types: Mapping[str, Any]) -> set[str]:
    """Names of message types used by fields of ``types`` that the typestore does not know."""
    found: set[str] = set()

    def visit(desc: Any) -> None:
        if isinstance(desc, tuple) and len(desc) == 2:
            kind, rest = desc
            # Nodetype.NAME == 2 in rosbags: a reference to another message type.
            if getattr(kind, "name", None) == "NAME" or kind == 2:
                if isinstance(rest, str) and rest not in typestore.fielddefs and rest not in types:
                    found.add(rest)
                return
            for item in rest if isinstance(rest, tuple) else (rest,):
                visit(item)

    for _consts, fields in types.values():
        for _fname, desc in fields:
            visit(desc)
    return found


# --------------------------------------------------------------------------------------------
# MCAP records (https://mcap.dev/spec): little-endian; a record is opcode u8, content length u64, content
# --------------------------------------------------------------------------------------------
MCAP_MAGIC = b"\x89MCAP0\r\n"
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_MESSAGE_INDEX = range(1, 8)
_OP_CHUNK_INDEX, _OP_STATISTICS, _OP_METADATA, _OP_METADATA_INDEX, _OP_SUMMARY_OFFSET, _OP_DATA_END = (
    0x08, 0x0B, 0x0C, 0x0D, 0x0E, 0x0F)
_RECORD_HEAD = struct.Struct("<BQ")
_MESSAGE_HEADER = struct.Struct("<BQHIQQ")
"""Record head + Message fields before the data: opcode 0x05, length, channel id u16, sequence u32, log time u64,
publish time u64 (one pack per message)."""
_MESSAGE_FIXED = _MESSAGE_HEADER.size - _RECORD_HEAD.size  # 22 bytes of fields before the data
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_ID_OFFSET = struct.Struct("<HQ")  # one entry of a map<u16, u64>
_NO_TIME = (1 << 64) - 1  # "no message yet" for a running minimum of log times


def _record(opcode: int, content: bytes) -> bytes:
    return _RECORD_HEAD.pack(opcode, len(content)) + content


def _string(text: str) -> bytes:
    raw = text.encode("utf8")
    return _U32.pack(len(raw)) + raw


def _string_map(items: Mapping[str, str]) -> bytes:
    body = b"".join(_string(k) + _string(v) for k, v in items.items())
    return _U32.pack(len(body)) + body


def _id_map(items: Iterable[tuple[int, int]]) -> bytes:
    body = b"".join(_ID_OFFSET.pack(k, v) for k, v in items)
    return _U32.pack(len(body)) + body


def _little_endian(values: array.array) -> bytes:
    if sys.byteorder == "little":
        return values.tobytes()
    swapped = array.array("Q", values)
    swapped.byteswap()
    return swapped.tobytes()


def _header_record(profile: str, library: str) -> bytes:
    return _record(_OP_HEADER, _string(profile) + _string(library))


def _schema_record(schema_id: int, name: str, encoding: str, data: bytes) -> bytes:
    return _record(_OP_SCHEMA, struct.pack("<H", schema_id) + _string(name) + _string(encoding)
                   + _U32.pack(len(data)) + data)


def _channel_record(channel_id: int, schema_id: int, topic: str, encoding: str, metadata: Mapping[str, str]) -> bytes:
    return _record(_OP_CHANNEL, struct.pack("<HH", channel_id, schema_id) + _string(topic) + _string(encoding)
                   + _string_map(metadata))


def _summary_offset_record(opcode: int, start: int, length: int) -> bytes:
    return _record(_OP_SUMMARY_OFFSET, struct.pack("<BQQ", opcode, start, length))


# --------------------------------------------------------------------------------------------
# The writer
# --------------------------------------------------------------------------------------------
@dataclass(slots=True, eq=False)
class TopicHandle:
    """A topic registered in a :class:`BagWriter` (pass it to :meth:`BagWriter.write` instead of the name).

    Attributes:
        name: Topic name.
        msgtype: ROS 2 type name.
        channel_id: The MCAP channel id.
        type_hash: ``RIHS01_...`` type description hash, ``""`` when unknown.
        offered_qos_profiles: The publishers' QoS in rosbag2's version-9 form (:func:`qos_profile_dicts`).
        count: Messages written (including those not checkpointed yet).
        index: (log time, offset) pairs of this topic's messages in the open chunk.
    """

    name: str
    msgtype: str
    channel_id: int
    type_hash: str = ""
    offered_qos_profiles: list[dict[str, Any]] = field(default_factory=list)
    count: int = 0
    index: array.array = field(default_factory=lambda: array.array("Q"), repr=False)


class BagWriter:
    """Write raw CDR messages into a rosbag2 directory (metadata.yaml + one MCAP file).

    Use as a context manager or call :meth:`open` / :meth:`close`::

        with BagWriter("out_bag") as bag:
            bag.add_topic("/joint_states", "sensor_msgs/msg/JointState", qos_yaml)
            bag.write("/joint_states", time.time_ns(), cdr_bytes)

    Args:
        path: Bag directory to create; it must not exist.
        chunk_size: Checkpoint when the open chunk holds this many bytes.
        flush_interval_s: :meth:`maybe_flush` checkpoints when the oldest message in the open chunk
            waited this long. ``0`` checkpoints on every :meth:`write` (slow, for tests).
        fsync: Also ``fsync`` at every checkpoint (survives power loss, not only SIGKILL).
        typestore: Message definitions; the ROS 2 Jazzy store by default. Types it lacks are
            loaded from ``.msg`` files under ``AMENT_PREFIX_PATH``.
        clock: Monotonic clock in seconds, for the flush interval (injectable for tests).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S,
        fsync: bool = False,
        typestore: Typestore | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if chunk_size <= 0:
            raise ValueError(f"chunk_size must be positive, got {chunk_size}")
        if flush_interval_s < 0:
            raise ValueError(f"flush_interval_s must be >= 0, got {flush_interval_s}")
        self.path = Path(path)
        self.mcap_path = self.path / f"{self.path.name}.mcap"
        self.chunk_size = chunk_size
        self.flush_interval_s = flush_interval_s
        self.fsync = fsync
        self.typestore = typestore if typestore is not None else get_typestore(Stores.ROS2_JAZZY)
        self._clock = clock
        self._topics: dict[str, TopicHandle] = {}
        self._fd: int | None = None
        self._chunk: io.BytesIO | None = None  # records of the open chunk; None while closed
        self._chunk_lo = _NO_TIME
        self._chunk_hi = 0
        self._data_end = 0  # file offset where the next chunk goes (the last checkpoint's summary starts after it)
        self._schemas: dict[str, tuple[int, bytes]] = {}  # msgtype -> (schema id, Schema record)
        self._channel_records: list[bytes] = []
        self._chunk_indexes: list[bytes] = []  # ChunkIndex records of the chunks on disk
        self._lo = _NO_TIME  # log time range of the messages on disk
        self._hi = 0
        self._first_pending_at: float | None = None
        self._dirty = False
        self.checkpoints = 0
        self.checkpoint_max_s = 0.0
        """Longest checkpoint so far (wall seconds): the longest the caller's thread was held by the bag."""
        self.warnings: list[str] = []

    # -- life cycle ---------------------------------------------------------------------------
    def open(self) -> BagWriter:
        """Create the bag directory and its MCAP file, and write an empty, valid bag at once.

        Raises:
            BagExistsError: ``path`` exists already.
        """
        if self._chunk is not None:
            raise RuntimeError(f"bag {self.path} is already open")
        if self.path.exists():
            raise BagExistsError(
                f"output bag {str(self.path)!r} exists already; a bag is never overwritten. "
                "Choose another output path or remove the old bag first."
            )
        if not self.path.parent.is_dir():
            raise FileNotFoundError(f"parent directory of output bag does not exist: {self.path.parent}")
        try:
            self.path.mkdir(mode=0o755)
        except FileExistsError as err:
            raise BagExistsError(f"output bag {str(self.path)!r} exists already; a bag is never overwritten") from err
        fd = os.open(self.mcap_path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o644)
        start = MCAP_MAGIC + _header_record("ros2", LIBRARY)
        try:
            _pwrite_all(fd, start, 0)
        except BaseException:
            os.close(fd)
            raise
        self._fd = fd
        self._data_end = len(start)
        self._chunk = io.BytesIO()
        self._checkpoint()  # an empty but readable bag right away
        return self

    @property
    def is_open(self) -> bool:
        """True between :meth:`open` and :meth:`close`."""
        return self._chunk is not None

    def close(self) -> None:
        """Write everything still in memory, the final summary and metadata.yaml; close the file."""
        self._require_open()
        try:
            self._checkpoint()
        finally:
            self._close_file()

    def abort(self) -> None:
        """Close without writing what is in memory; the last checkpoint stays on disk."""
        if self._chunk is not None:
            self._close_file()

    def _close_file(self) -> None:
        fd, self._fd, self._chunk = self._fd, None, None
        if fd is not None:
            os.close(fd)

    def __enter__(self) -> BagWriter:
        return self.open()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._chunk is not None:
            self.close()

    # -- topics and messages ------------------------------------------------------------------
    @property
    def topics(self) -> dict[str, TopicHandle]:
        """Registered topics by name."""
        return dict(self._topics)

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic (including those not yet checkpointed)."""
        return {name: t.count for name, t in self._topics.items()}

    @property
    def pending_messages(self) -> int:
        """Messages held in memory that a SIGKILL now would lose."""
        self._require_open()
        return sum(len(t.index) for t in self._topics.values()) // 2

    def add_topic(
        self,
        name: str,
        msgtype: str,
        offered_qos_profiles: str | Sequence[Any] = "",
        type_hash: str | None = None,
        msgdef: str | None = None,
    ) -> TopicHandle:
        """Register a topic (one message type per topic).

        Args:
            name: Topic name, e.g. ``/joint_states``.
            msgtype: ROS 2 type name, e.g. ``sensor_msgs/msg/JointState``.
            offered_qos_profiles: The publishers' QoS, as rosbag2's ``offered_qos_profiles`` YAML
                string (see :func:`dump_offered_qos`) or as QoS profile objects such as ``rosbags``
                ``Qos`` tuples (see :func:`qos_profile_dicts`).
            type_hash: ``RIHS01_...`` hash seen on the graph; the typestore's hash when omitted.
            msgdef: Full ``ros2msg`` (or ``ros2idl``) definition; generated from the typestore when omitted.

        Raises:
            ValueError: The topic is registered already with another type, or the QoS string is not
                a list of profiles.
            UnknownMessageTypeError: No definition for ``msgtype`` could be found.
        """
        chunk = self._require_open()
        if name in self._topics:
            existing = self._topics[name]
            if existing.msgtype != msgtype:
                raise ValueError(
                    f"topic {name} is recorded as {existing.msgtype}; cannot add it again as {msgtype}"
                )
            return existing
        qos = qos_profile_dicts(offered_qos_profiles)
        if msgdef is None:
            _, msgdef = message_definition(self.typestore, msgtype, f" (topic {name})")
            own_hash = self.typestore.hash_rihs01(msgtype)
            if type_hash and type_hash != own_hash:
                self.warnings.append(
                    f"{name}: graph type hash {type_hash} differs from the typestore's {own_hash} "
                    f"for {msgtype}; keeping the graph's"
                )
        if not type_hash or not re.fullmatch(r"RIHS\d\d_[0-9a-f]{64}", type_hash):
            type_hash = self.typestore.hash_rihs01(msgtype) if msgtype in self.typestore.fielddefs else ""
        if msgtype not in self._schemas:
            encoding = definition_encoding(msgdef)
            schema_id = len(self._schemas) + 1
            record = _schema_record(schema_id, msgtype, encoding, msgdef.encode("utf8"))
            self._schemas[msgtype] = (schema_id, record)
            chunk.write(record)
        schema_id = self._schemas[msgtype][0]
        channel_id = len(self._topics) + 1
        metadata = {"offered_qos_profiles": _dump_yaml(qos).strip() if qos else ""}
        if type_hash:
            metadata["topic_type_hash"] = type_hash
        record = _channel_record(channel_id, schema_id, name, "cdr", metadata)
        self._channel_records.append(record)
        chunk.write(record)
        handle = TopicHandle(name, msgtype, channel_id, type_hash, qos)
        self._topics[name] = handle
        self._dirty = True
        return handle

    def write(self, topic: str | TopicHandle, log_time_ns: int, data: bytes | memoryview,
              publish_time_ns: int | None = None) -> None:
        """Store one serialised (CDR, with encapsulation header) message as it is.

        Args:
            topic: Topic name or the handle :meth:`add_topic` returned.
            log_time_ns: Receive time in nanoseconds (rosbag2's log_time; playback follows it).
            data: Raw message bytes.
            publish_time_ns: Source (publication) time in nanoseconds, the MCAP publish_time; the receive
                time when omitted (what rosbag2 stores when the middleware reports none).

        Raises:
            KeyError: The topic was not registered.
        """
        chunk = self._chunk
        if chunk is None:
            raise RuntimeError(f"bag {self.path} is not open")
        handle = topic if isinstance(topic, TopicHandle) else self._topics.get(topic)
        if handle is None:
            raise KeyError(f"topic {topic!r} was not added to bag {self.path} (call add_topic first)")
        offset = chunk.tell()
        size = len(data)
        chunk.write(_MESSAGE_HEADER.pack(_OP_MESSAGE, _MESSAGE_FIXED + size, handle.channel_id, 0, log_time_ns,
                                         log_time_ns if publish_time_ns is None else publish_time_ns))
        chunk.write(data)
        index = handle.index
        index.append(log_time_ns)
        index.append(offset)
        handle.count += 1
        if log_time_ns < self._chunk_lo:
            self._chunk_lo = log_time_ns
        if log_time_ns > self._chunk_hi:
            self._chunk_hi = log_time_ns
        if self._first_pending_at is None:
            self._first_pending_at = self._clock()
        if offset + _MESSAGE_HEADER.size + size >= self.chunk_size or self.flush_interval_s == 0:
            self._checkpoint()

    def maybe_flush(self) -> bool:
        """Checkpoint if the oldest message in memory waited ``flush_interval_s``; call it often.

        Returns:
            True when a checkpoint was written.
        """
        self._require_open()
        if self._first_pending_at is not None and (
            self._clock() - self._first_pending_at >= self.flush_interval_s
        ):
            self._checkpoint()
            return True
        if self._dirty and self._first_pending_at is None:  # a new topic without messages yet
            self._checkpoint()
            return True
        return False

    def flush(self) -> None:
        """Checkpoint now: everything written so far becomes readable from disk."""
        self._require_open()
        self._checkpoint()

    # -- internals ----------------------------------------------------------------------------
    def _require_open(self) -> io.BytesIO:
        if self._chunk is None:
            raise RuntimeError(f"bag {self.path} is not open")
        return self._chunk

    def _metadata(self, lo: int, hi: int) -> dict[str, Any]:
        """rosbag2 (version 9) metadata of the bag as the next checkpoint leaves it on disk."""
        count = sum(t.count for t in self._topics.values())
        start = lo if count else _NO_TIME >> 1  # rosbag2's "no message": time_point::max()
        duration = hi - lo if count else 0
        name = self.mcap_path.name
        return {
            "version": ROSBAG2_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.msgtype,
                        "serialization_format": "cdr",
                        "offered_qos_profiles": t.offered_qos_profiles,
                        "type_description_hash": t.type_hash,
                    },
                    "message_count": t.count,
                }
                for t in self._topics.values()
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [name],
            "files": [{"path": name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": count}],
            "custom_data": None,
            "ros_distro": ROS_DISTRO,
        }

    def _checkpoint(self) -> None:
        """Write the open chunk, its message indexes, the metadata record, a summary and the footer in one
        write over the previous summary, then metadata.yaml; the state changes only once both are written."""
        chunk = self._require_open()
        fd = self._fd
        assert fd is not None
        started = time.perf_counter()
        pos = self._data_end
        pieces: list[bytes] = []
        chunk_index: bytes | None = None
        has_messages = self._chunk_lo != _NO_TIME
        lo, hi = self._lo, self._hi
        if chunk.tell():  # messages, or schema/channel records of topics added since
            raw = chunk.getvalue()
            c_lo, c_hi = (self._chunk_lo, self._chunk_hi) if has_messages else (0, 0)  # spec: 0 without messages
            chunk_head = (_RECORD_HEAD.pack(_OP_CHUNK, 40 + len(raw))
                          + struct.pack("<QQQI", c_lo, c_hi, len(raw), crc32(raw)) + _string("") + _U64.pack(len(raw)))
            pieces += [chunk_head, raw]  # (the records are copied once, into the tail)
            chunk_length = len(chunk_head) + len(raw)
            index_at = pos + chunk_length
            offsets = []
            for t in self._topics.values():
                if t.index:
                    offsets.append((t.channel_id, index_at))
                    pairs = _little_endian(t.index)
                    record = _RECORD_HEAD.pack(_OP_MESSAGE_INDEX, 6 + len(pairs)) + struct.pack(
                        "<HI", t.channel_id, len(pairs)) + pairs
                    pieces.append(record)
                    index_at += len(record)
            chunk_index = _record(_OP_CHUNK_INDEX, struct.pack("<QQQQ", c_lo, c_hi, pos, chunk_length)
                                  + _id_map(offsets) + _U64.pack(index_at - pos - chunk_length)
                                  + _string("") + struct.pack("<QQ", len(raw), len(raw)))
            data_end = index_at
            if has_messages:
                lo, hi = min(lo, c_lo), max(hi, c_hi)
        else:
            data_end = pos
        chunk_indexes = [*self._chunk_indexes, chunk_index] if chunk_index else self._chunk_indexes

        info = self._metadata(lo, hi)
        info_yaml = _dump_yaml(info)
        meta_record = _record(_OP_METADATA,
                              _string("rosbag2") + _string_map({"serialized_metadata": info_yaml.strip()}))
        pieces.append(meta_record)
        pieces.append(_record(_OP_DATA_END, _U32.pack(0)))
        summary_start = data_end + len(meta_record) + _RECORD_HEAD.size + 4

        groups: list[tuple[int, list[bytes]]] = [
            (_OP_SCHEMA, [record for _id, record in self._schemas.values()]),
            (_OP_CHANNEL, self._channel_records),
            (_OP_STATISTICS, [self._statistics(len(chunk_indexes), lo, hi)]),
            (_OP_CHUNK_INDEX, chunk_indexes),
            (_OP_METADATA_INDEX, [_record(_OP_METADATA_INDEX, struct.pack("<QQ", data_end, len(meta_record))
                                          + _string("rosbag2"))]),
        ]
        summary: list[bytes] = []
        offsets_records: list[bytes] = []
        at = summary_start
        for opcode, records in groups:
            if records:
                length = sum(map(len, records))
                summary.extend(records)
                offsets_records.append(_summary_offset_record(opcode, at, length))
                at += length
        summary.extend(offsets_records)
        summary_bytes = b"".join(summary)
        footer_head = _RECORD_HEAD.pack(_OP_FOOTER, 20) + struct.pack("<QQ", summary_start, at)
        summary_crc = crc32(footer_head, crc32(summary_bytes))
        pieces += [summary_bytes, footer_head, _U32.pack(summary_crc), MCAP_MAGIC]

        tail = b"".join(pieces)
        _pwrite_all(fd, tail, pos)
        os.ftruncate(fd, pos + len(tail))
        if self.fsync:
            os.fsync(fd)
        _write_atomically(self.path / "metadata.yaml",
                          "rosbag2_bagfile_information:\n" + _indent(info_yaml), self.fsync)

        # Both files are written: the chunk is on disk.
        self._data_end = data_end
        self._chunk_indexes = chunk_indexes
        self._lo, self._hi = lo, hi
        if chunk.tell():
            self._chunk = io.BytesIO()
            for t in self._topics.values():
                if t.index:
                    t.index = array.array("Q")
        self._chunk_lo, self._chunk_hi = _NO_TIME, 0
        self._first_pending_at = None
        self._dirty = False
        self.checkpoints += 1
        self.checkpoint_max_s = max(self.checkpoint_max_s, time.perf_counter() - started)

    def _statistics(self, chunk_count: int, lo: int, hi: int) -> bytes:
        counts = [(t.channel_id, t.count) for t in self._topics.values()]
        total = sum(n for _cid, n in counts)
        return _record(_OP_STATISTICS, struct.pack(
            "<QHIIIIQQ", total, len(self._schemas), len(self._topics), 0, 1, chunk_count,
            lo if total else 0, hi if total else 0) + _id_map(counts))


def _indent(text: str, prefix: str = "  ") -> str:
    """Every line of a block-style YAML document indented: the same document nested one level deeper."""
    return "".join(prefix + line if line.strip() else line for line in text.splitlines(keepends=True))


def _pwrite_all(fd: int, data: bytes, offset: int) -> None:
    view = memoryview(data)
    while view:
        written = os.pwrite(fd, view, offset)
        view = view[written:]
        offset += written


def _write_atomically(path: Path, text: str, fsync: bool) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf8") as f:
        f.write(text)
        if fsync:
            f.flush()
            os.fsync(f.fileno())
    os.replace(tmp, path)


def recover_bag(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> dict[str, int]:
    """Copy every intact message of a damaged bag (or bare ``.mcap`` file) into a new bag.

    Reads the MCAP records front to back with the ``mcap`` stream reader, CRC-checking chunks (all or
    nothing per chunk), and stops at the first torn or corrupt record (a recorder killed in the middle of a
    checkpoint write). Topics, types, definitions and QoS come from the MCAP schema/channel records, type
    hashes from the channels' ``topic_type_hash`` or ``metadata.yaml`` when it exists; log and publish times
    are kept.

    Args:
        src: Damaged bag directory or ``.mcap`` file.
        dst: New bag directory to create.

    Returns:
        Messages recovered per topic.
    """
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    src = Path(src)
    mcap_path = src
    hashes: dict[str, str] = {}
    if src.is_dir():
        files = sorted(src.glob("*.mcap"))
        if not files:
            raise FileNotFoundError(f"no .mcap file in {src}")
        mcap_path = files[0]
        meta = src / "metadata.yaml"
        if meta.is_file():
            try:
                info = yaml.load(meta.read_text(encoding="utf8"), Loader=_YAML_LOADER)["rosbag2_bagfile_information"]
                for item in info.get("topics_with_message_count", []):
                    tm = item["topic_metadata"]
                    if tm.get("type_description_hash"):
                        hashes[tm["name"]] = tm["type_description_hash"]
            except Exception:  # noqa: BLE001 - a damaged metadata.yaml only costs the hashes
                pass

    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    recovered: dict[str, int] = {}
    with open(mcap_path, "rb") as stream, BagWriter(dst, flush_interval_s=3600.0) as out:

        def handle(record: Any) -> None:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                channel = channels.get(record.channel_id)
                if channel is None:
                    return
                if channel.topic not in out.topics:
                    schema = schemas.get(channel.schema_id)
                    out.add_topic(
                        channel.topic,
                        schema.name if schema else "",
                        channel.metadata.get("offered_qos_profiles", ""),
                        type_hash=channel.metadata.get("topic_type_hash") or hashes.get(channel.topic),
                        msgdef=schema.data.decode() if schema else None,
                    )
                out.write(channel.topic, record.log_time, record.data, record.publish_time)
                recovered[channel.topic] = recovered.get(channel.topic, 0) + 1

        try:
            # validate_crcs: a chunk whose CRC does not match raises before any of its records is handed out.
            for record in StreamReader(stream, validate_crcs=True).records:
                handle(record)
        except (McapError, EOFError, ValueError, KeyError, IndexError, UnicodeDecodeError, OSError,
                struct.error):
            pass  # the torn tail: everything before it is in the new bag
    return recovered
