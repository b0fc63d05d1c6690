"""Crash-tolerant rosbag2 (MCAP) writer for raw CDR messages.

:class:`BagWriter` wraps the ``rosbags`` writer (``Writer(path, version=9,
storage_plugin=StoragePlugin.MCAP)`` with the ROS 2 Jazzy typestore) and writes the bytes it is given
as they are: no deserialisation, so a recorder can store what ``create_subscription(raw=True)``
hands it.

What stock ``rosbags`` does, and why this module adds checkpoints
-----------------------------------------------------------------
``rosbags``' MCAP storage keeps the open chunk in memory and writes it only when it passes 1 MiB;
the summary (schemas, channels, chunk indexes, statistics), the footer and ``metadata.yaml`` are
written only by ``close()``. A recorder killed with SIGKILL therefore leaves an MCAP without footer
(which neither ``rosbags`` nor ``mcap``'s seeking reader opens) and no ``metadata.yaml`` (so the
directory is not a rosbag2 bag at all).

:class:`BagWriter` instead *checkpoints*: when the open chunk reaches ``chunk_size`` bytes, or
``flush_interval_s`` after the first message went into it (see :meth:`BagWriter.maybe_flush`, which
a recorder calls from its spin loop), it

1. closes the chunk (with a CRC32 of its contents, which stock ``rosbags`` leaves at 0),
2. writes chunk + message indexes + a complete summary section + footer in one ``write()`` at the
   end of the data section, overwriting the previous checkpoint's summary, and flushes it to the OS
   (``fsync`` optional),
3. rewrites ``metadata.yaml`` atomically (temporary file + rename) with the topics and counts
   contained in the file at that point.

Between checkpoints the files on disk are a complete, valid, indexed rosbag2 bag; new messages live
only in memory. So after SIGKILL what is recoverable is exactly every message up to the last
checkpoint (at most ``flush_interval_s`` or ``chunk_size`` of data is lost), and the bag opens with
``rosbags``' ``AnyReader`` and with ``mcap.reader.make_reader`` as it is. Only a kill *during* the
checkpoint's single ``write()`` can leave a torn tail; the CRCs make that detectable and
:func:`recover_bag` copies every intact message into a fresh bag.

Layout cost: the summary is rewritten at every checkpoint; it grows by about 60 bytes + 10 bytes
per channel for every chunk, i.e. ~200 kB for an hour of 1 s checkpoints.
"""

from __future__ import annotations

import array
import contextlib
import io
import os
import re
import struct
import sys
import time
from binascii import crc32
from collections import defaultdict
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos
from rosbags.rosbag2.storage_mcap import (
    McapWriter,
    PendingChunk,
    write_record,
    write_string,
    write_uint16,
    write_uint32,
    write_uint64,
)
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore
from ruamel.yaml import YAML

__all__ = [
    "BagExistsError",
    "BagWriter",
    "TopicHandle",
    "UnknownMessageTypeError",
    "dump_offered_qos",
    "load_ament_msg_types",
    "recover_bag",
]

DEFAULT_CHUNK_SIZE = 1 << 20
"""Chunk size in bytes (uncompressed), the same as rosbag2's MCAP default."""
DEFAULT_FLUSH_INTERVAL_S = 1.0
"""Longest time a message waits in memory before it is checkpointed to disk."""


_NO_HASH = "RIHS01_" + "0" * 64


class BagExistsError(FileExistsError):
    """The output bag directory exists already (a bag is never overwritten or appended to)."""


class UnknownMessageTypeError(KeyError):
    """A message type whose definition is neither in the typestore nor under the ament index."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


def dump_offered_qos(profiles: Sequence[Qos]) -> str:
    """Serialise QoS profiles the way rosbag2 stores ``offered_qos_profiles`` (YAML list)."""
    if not profiles:
        return ""
    stream = io.StringIO()
    yaml = YAML(typ="safe")
    yaml.default_flow_style = False
    yaml.dump(dump_qos_v9(list(profiles)), stream)
    return stream.getvalue().strip()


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


class _TailBuffer(io.BytesIO):
    """In-memory stand-in for the bag file while a checkpoint's tail is assembled.

    ``tell()`` reports absolute file offsets (``base`` + buffered bytes) so the offsets written into
    chunk indexes and the footer are correct; ``close()`` does nothing (the real file stays open).
    """

    def __init__(self, base: int) -> None:
        super().__init__()
        self.base = base

    def tell(self) -> int:
        return self.base + super().tell()

    def close(self) -> None:
        """Keep the buffer readable after ``McapWriter.close`` "closes" it."""


_MESSAGE_HEADER = struct.Struct("<BQHIQQ")
"""MCAP Message record header (what rosbags' ``write_record`` + ``write_uint*`` produce, in one pack)."""


def _new_chunk() -> PendingChunk:
    """An empty open chunk whose message index per channel is ONE flat ``array('Q')`` of (log time, offset)
    pairs instead of rosbags' list of tuples: a recorder at tens of thousands of msgs/s otherwise keeps that
    many GC-tracked tuples alive per chunk, and the garbage collector's passes over them stalled its
    callback thread long enough to overflow a reliable reader's queue (bench/README.md)."""
    return PendingChunk(2**63 - 1, 0, io.BytesIO(), defaultdict(lambda: array.array("Q")))


def _little_endian(values: array.array) -> bytes:
    if sys.byteorder == "little":
        return values.tobytes()
    swapped = array.array("Q", values)
    swapped.byteswap()
    return swapped.tobytes()


class _CheckpointMcapWriter(McapWriter):
    """rosbags MCAP storage that chunks on demand and can write its summary without closing."""

    def __init__(self, path: Path, compression: Any) -> None:
        super().__init__(path, compression)
        self.chunk = _new_chunk()
        self.file: Any = self.bio
        self.data_end = self.file.tell()
        self.fsync = False
        self.opened = True

    # -- chunking -----------------------------------------------------------------------------
    @property
    def pending_bytes(self) -> int:
        """Uncompressed bytes in the open chunk."""
        return self.chunk.bio.tell()

    @property
    def pending_messages(self) -> int:
        """Messages in the open chunk (not yet on disk)."""
        return sum(len(v) for v in self.chunk.msgs.values()) // 2

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        """Append one message record to the open chunk (never closes the chunk by itself)."""
        self.message_start_time = min(timestamp, self.message_start_time)
        self.message_end_time = max(timestamp, self.message_end_time)
        self.channel_stats[connection.id] += 1
        chunk = self.chunk
        chunk.message_start_time = min(timestamp, chunk.message_start_time)
        chunk.message_end_time = max(timestamp, chunk.message_end_time)
        bio = chunk.bio
        index = chunk.msgs[connection.id]
        index.append(timestamp)
        index.append(bio.tell())
        # Message record: opcode 0x05, u64 length, then channel id u16, sequence u32, log/publish time u64
        bio.write(_MESSAGE_HEADER.pack(0x05, 22 + len(data), connection.id, 0, timestamp, timestamp))
        bio.write(data)

    def close_chunk(self) -> None:
        """Write the open chunk, its message indexes, and remember its chunk index (with CRC)."""
        chunk = self.chunk
        if not chunk.msgs:  # only schema/channel records: times are 0 by the MCAP spec
            chunk.message_start_time = 0
            chunk.message_end_time = 0
        raw = chunk.bio.getvalue()
        compressed = self.compressor(raw)
        rec = io.BytesIO()
        write_uint64(rec, chunk.message_start_time)
        write_uint64(rec, chunk.message_end_time)
        write_uint64(rec, len(raw))
        write_uint32(rec, crc32(raw))
        write_string(rec, self.compression)
        write_uint64(rec, len(compressed))
        rec.write(compressed)
        chunk_start = self.bio.tell()
        write_record(self.bio, 0x06, rec)
        chunk_end = self.bio.tell()

        offsets: list[tuple[int, int]] = []
        for cid, msgs in chunk.msgs.items():
            offsets.append((cid, self.bio.tell()))
            rec = io.BytesIO()
            write_uint16(rec, cid)
            write_uint32(rec, len(msgs) * 8)
            rec.write(_little_endian(msgs))
            write_record(self.bio, 0x07, rec)

        rec = io.BytesIO()
        write_uint64(rec, chunk.message_start_time)
        write_uint64(rec, chunk.message_end_time)
        write_uint64(rec, chunk_start)
        write_uint64(rec, chunk_end - chunk_start)
        write_uint32(rec, len(offsets) * 10)
        for cid, offset in offsets:
            write_uint16(rec, cid)
            write_uint64(rec, offset)
        write_uint64(rec, self.bio.tell() - chunk_end)
        write_string(rec, self.compression)
        write_uint64(rec, len(compressed))
        write_uint64(rec, len(raw))
        self.chunks.append(rec)
        self.chunk = _new_chunk()

    # -- checkpoints --------------------------------------------------------------------------
    def begin_checkpoint(self) -> None:
        """Redirect output into a tail buffer and move the open chunk (if it has messages) there."""
        self.bio = _TailBuffer(self.data_end)
        if self.pending_bytes:  # messages, or schema/channel records of topics added since
            self.close_chunk()
        self._tail_data_end = self.bio.tell()

    def end_checkpoint(self) -> None:
        """Write the assembled tail (chunk + summary + footer) over the old summary, in one write."""
        tail = self.bio
        assert isinstance(tail, _TailBuffer)
        self.bio = self.file
        self.file.seek(self.data_end)
        self.file.write(tail.getbuffer())
        self.file.truncate()
        self.file.flush()
        if self.fsync:
            os.fsync(self.file.fileno())
        self.data_end = self._tail_data_end
        # Records written later (the next chunk) start where the summary starts now.
        self.file.seek(self.data_end)

    def close(self, version: int, metadata: str) -> None:
        """Write summary and footer into the tail buffer, then the whole tail to disk.

        ``Writer.close`` calls this before it writes metadata.yaml, so metadata.yaml never names
        topics or messages that the MCAP file on disk does not hold yet.
        """
        super().close(version, metadata)
        self.end_checkpoint()

    def close_file(self) -> None:
        """Close the real file (after a final checkpoint)."""
        if self.opened:
            self.file.close()
            self.opened = False

    def abort(self) -> None:
        """Close the file without touching what is on disk (the last checkpoint stays valid)."""
        self.bio = self.file
        self.close_file()


class _CheckpointWriter(Writer):
    """rosbags ``Writer`` that uses :class:`_CheckpointMcapWriter` for MCAP storage."""

    STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: _CheckpointMcapWriter}

    def checkpoint(self) -> None:
        """Write chunk, summary, footer and metadata.yaml as if closing, but stay open."""
        storage = self.storage
        assert isinstance(storage, _CheckpointMcapWriter)
        storage.begin_checkpoint()
        try:
            with _libyaml_dumps():
                self.close()  # tail (chunk, summary, footer) to disk, then metadata.yaml
        finally:
            self.storage = storage

    def write_fast(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        """``Writer.write`` for a connection known to be registered here, without per-message compression
        (this writer never compresses messages): the same storage call and counters, no list search."""
        self.storage.write(connection, timestamp, data)  # type: ignore[union-attr]
        self.counts[connection.id] += 1
        if timestamp < self.min_timestamp:
            self.min_timestamp = timestamp
        if timestamp > self.max_timestamp:
            self.max_timestamp = timestamp


class _LibyamlSafeYAML:
    """What ``rosbags.rosbag2.writer`` uses of ``ruamel.yaml.YAML(typ='safe')`` (``default_flow_style`` and
    ``dump(data, stream)``), dumped by PyYAML's libyaml ``CSafeDumper`` in insertion order: the same YAML
    document, written ~10x faster. A checkpoint dumps metadata twice; with ruamel that was ~10 ms of the
    recorder's callback thread every checkpoint, long enough to overflow a reliable reader's queue at
    30,000 msgs/s (bench/README.md)."""

    def __init__(self, typ: str = "safe", **_: Any) -> None:
        self.default_flow_style: bool | None = False

    def dump(self, data: Any, stream: Any) -> None:
        import yaml

        yaml.dump(data, stream, Dumper=yaml.CSafeDumper, default_flow_style=self.default_flow_style,
                  sort_keys=False, allow_unicode=True)


def _have_libyaml() -> bool:
    try:
        import yaml
    except ImportError:
        return False
    return bool(getattr(yaml, "__with_libyaml__", False))


_HAVE_LIBYAML = _have_libyaml()


@contextlib.contextmanager
def _libyaml_dumps() -> Any:
    """Within: ``rosbags.rosbag2.writer`` dumps YAML with :class:`_LibyamlSafeYAML` (when libyaml exists)."""
    if not _HAVE_LIBYAML:
        yield
        return
    module = sys.modules[Writer.__module__]
    saved = module.YAML
    module.YAML = _LibyamlSafeYAML
    try:
        yield
    finally:
        module.YAML = saved


@dataclass
class TopicHandle:
    """A topic registered in a :class:`BagWriter`."""

    name: str
    msgtype: str
    connection: Connection
    count: int = 0
    offered_qos_profiles: list[Qos] = field(default_factory=list)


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
        self.chunk_size = chunk_size
        self.flush_interval_s = flush_interval_s
        self.fsync = fsync
        self.typestore = typestore if typestore is not None else get_typestore(Stores.ROS2_JAZZY)
        self._clock = clock
        self._writer: _CheckpointWriter | None = None
        self._topics: dict[str, TopicHandle] = {}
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
        if self._writer is not None:
            raise RuntimeError(f"bag {self.path} is already open")
        if self.path.exists():
            raise BagExistsError(
                f"output bag {str(self.path)!r} exists already; a bag is never overwritten. "
                "Choose another output path or remove the old bag first."
            )
        if not self.path.parent.is_dir():
            raise FileNotFoundError(f"parent directory of output bag does not exist: {self.path.parent}")
        writer = _CheckpointWriter(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        try:
            writer.open()
        except WriterError as err:
            raise BagExistsError(str(err)) from err
        assert isinstance(writer.storage, _CheckpointMcapWriter)
        writer.storage.fsync = self.fsync
        self._writer = writer
        self._checkpoint()  # an empty but readable bag right away
        return self

    @property
    def is_open(self) -> bool:
        """True between :meth:`open` and :meth:`close`."""
        return self._writer is not None

    def close(self) -> None:
        """Write everything still in memory, the final summary and metadata.yaml; close the file."""
        writer = self._require_open()
        try:
            self._checkpoint()
        finally:
            storage = writer.storage
            assert isinstance(storage, _CheckpointMcapWriter)
            storage.close_file()
            writer.storage = None
            self._writer = None

    def abort(self) -> None:
        """Close without writing what is in memory; the last checkpoint stays on disk."""
        if self._writer is not None:
            self._writer.abort()
            self._writer = None

    def __enter__(self) -> BagWriter:
        return self.open()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._writer is not None:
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
        writer = self._require_open()
        storage = writer.storage
        assert isinstance(storage, _CheckpointMcapWriter)
        return storage.pending_messages

    def add_topic(
        self,
        name: str,
        msgtype: str,
        offered_qos_profiles: str | Sequence[Qos] = "",
        type_hash: str | None = None,
        msgdef: str | None = None,
    ) -> TopicHandle:
        """Register a topic (one message type per topic).

        Args:
            name: Topic name, e.g. ``/joint_states``.
            msgtype: ROS 2 type name, e.g. ``sensor_msgs/msg/JointState``.
            offered_qos_profiles: The publishers' QoS, as rosbag2's ``offered_qos_profiles`` YAML
                string (see :func:`dump_offered_qos`) or as ``rosbags`` ``Qos`` tuples.
            type_hash: ``RIHS01_...`` hash seen on the graph; the typestore's hash when omitted.
            msgdef: Full ``ros2msg`` definition; generated from the typestore when omitted.

        Raises:
            ValueError: The topic is registered already with another type.
            UnknownMessageTypeError: No definition for ``msgtype`` could be found.
        """
        writer = self._require_open()
        if name in self._topics:
            existing = self._topics[name]
            if existing.msgtype != msgtype:
                raise ValueError(
                    f"topic {name} is recorded as {existing.msgtype}; cannot add it again as {msgtype}"
                )
            return existing
        qos = parse_qos(offered_qos_profiles) if isinstance(offered_qos_profiles, str) else list(
            offered_qos_profiles)
        if msgdef is None:
            if not load_ament_msg_types(self.typestore, msgtype):
                raise UnknownMessageTypeError(
                    f"message type {msgtype!r} (topic {name}) is not in the ROS 2 Jazzy typestore and no "
                    f"share/<pkg>/msg/*.msg for it was found under AMENT_PREFIX_PATH"
                )
            msgdef, _ = self.typestore.generate_msgdef(msgtype, ros_version=2)
            own_hash = self.typestore.hash_rihs01(msgtype)
            if type_hash and type_hash != own_hash:
                self.warnings.append(
                    f"{name}: graph type hash {type_hash} differs from the typestore's {own_hash} "
                    f"for {msgtype}; keeping the graph's"
                )
        if not type_hash or not re.fullmatch(r"RIHS\d\d_[0-9a-f]{64}", type_hash):
            type_hash = self.typestore.hash_rihs01(msgtype) if msgtype in self.typestore.fielddefs else ""
        # rosbags insists on a hash; an unknown one is stored as "" (like rosbag2 does).
        connection = writer.add_connection(
            name, msgtype, msgdef=msgdef, rihs01=type_hash or _NO_HASH, offered_qos_profiles=qos
        )
        if not type_hash:
            connection = connection._replace(digest="")
            writer.connections[-1] = connection
        handle = TopicHandle(name, msgtype, connection, 0, qos)
        self._topics[name] = handle
        self._dirty = True
        return handle

    def write(self, topic: str | TopicHandle, log_time_ns: int, data: bytes | memoryview) -> None:
        """Store one serialised (CDR, with encapsulation header) message as it is.

        Args:
            topic: Topic name or the handle :meth:`add_topic` returned.
            log_time_ns: Receive time in nanoseconds (rosbag2's log_time; playback follows it).
            data: Raw message bytes.

        Raises:
            KeyError: The topic was not registered.
        """
        writer = self._require_open()
        handle = topic if isinstance(topic, TopicHandle) else self._topics.get(topic)
        if handle is None:
            raise KeyError(f"topic {topic!r} was not added to bag {self.path} (call add_topic first)")
        writer.write_fast(handle.connection, log_time_ns, data)
        handle.count += 1
        self._dirty = True
        if self._first_pending_at is None:
            self._first_pending_at = self._clock()
        if writer.storage.chunk.bio.tell() >= self.chunk_size or self.flush_interval_s == 0:  # type: ignore[union-attr]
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
    def _require_open(self) -> _CheckpointWriter:
        if self._writer is None:
            raise RuntimeError(f"bag {self.path} is not open")
        return self._writer

    def _checkpoint(self) -> None:
        writer = self._require_open()
        start = time.perf_counter()
        writer.checkpoint()
        self.checkpoint_max_s = max(self.checkpoint_max_s, time.perf_counter() - start)
        self._first_pending_at = None
        self._dirty = False
        self.checkpoints += 1


def recover_bag(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> dict[str, int]:
    """Copy every intact message of a damaged bag (or bare ``.mcap`` file) into a new bag.

    Reads the MCAP records front to back with the ``mcap`` stream reader, CRC-checking chunks, and
    stops at the first torn or corrupt record (a recorder killed in the middle of a checkpoint
    write). Topics, types, definitions and QoS come from the MCAP schema/channel records, type
    hashes from ``metadata.yaml`` when it exists.

    Args:
        src: Damaged bag directory or ``.mcap`` file.
        dst: New bag directory to create.

    Returns:
        Messages recovered per topic.
    """
    from mcap.exceptions import McapError
    from mcap.records import Channel, Chunk, Message, Schema
    from mcap.stream_reader import StreamReader, breakup_chunk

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
                info = YAML(typ="safe").load(meta.read_text(encoding="utf8"))["rosbag2_bagfile_information"]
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
                        type_hash=hashes.get(channel.topic),
                        msgdef=schema.data.decode() if schema else None,
                    )
                out.write(channel.topic, record.log_time, record.data)
                recovered[channel.topic] = recovered.get(channel.topic, 0) + 1

        try:
            for record in StreamReader(stream, emit_chunks=True, validate_crcs=False).records:
                if isinstance(record, Chunk):
                    # breakup_chunk raises on a CRC mismatch: all-or-nothing per chunk.
                    for inner in list(breakup_chunk(record, validate_crc=True)):
                        handle(inner)
                else:
                    handle(record)
        except (McapError, EOFError, ValueError, KeyError, IndexError, UnicodeDecodeError, OSError):
            pass  # the torn tail: everything before it is in the new bag
    return recovered
