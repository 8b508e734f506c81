"""Read ROS 1 bags and ROS 2 bags (sqlite3 or mcap) through one interface.

Every failure inside rosbags (missing file, truncated chunk, unknown type, bad CDR) is re-raised as a
:class:`BagError` that names the file and, where one is involved, the topic, so a user never sees a
traceback from deep inside a library.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator

from rosbags.highlevel import AnyReader

from gaitstab_ros.bag.errors import BagError
from gaitstab_ros.bag.typestore import typestore


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag."""

    name: str
    msgtype: str  # ROS 2 style full name, e.g. sensor_msgs/msg/LaserScan
    count: int


@dataclass(frozen=True)
class RawMessage:
    """One message as stored: ``data`` is CDR (ROS 1 payloads are converted), ``timestamp`` in ns."""

    topic: str
    msgtype: str
    timestamp: int
    data: bytes


def _bag_paths(path: Path) -> list[Path]:
    """What AnyReader wants: a ROS 1 ``.bag`` file or a ROS 2 bag directory.

    A bare ``.mcap`` / ``.db3`` file inside a rosbag2 directory is accepted and mapped to its directory.
    """
    if not path.exists():
        raise BagError(path, "no such file or directory")
    if path.is_file() and path.suffix in {".mcap", ".db3"}:
        if (path.parent / "metadata.yaml").is_file():
            return [path.parent]
        raise BagError(path, "a ROS 2 storage file without its metadata.yaml; give the bag directory")
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        raise BagError(path, "not a ROS 2 bag directory (no metadata.yaml)")
    return [path]


class BagReader:
    """Context manager over one bag. ``messages()`` yields :class:`RawMessage` in time order."""

    def __init__(self, path: Path | str):
        self.path = Path(path)
        self._reader: AnyReader | None = None

    # -- lifecycle -------------------------------------------------------------------------------------
    def open(self) -> "BagReader":
        paths = _bag_paths(self.path)
        try:
            self._reader = AnyReader(paths, default_typestore=typestore())
            self._reader.open()
        except BagError:
            raise
        except Exception as exc:  # rosbags raises many types; all mean "cannot open"
            self._reader = None
            raise BagError(self.path, f"cannot open bag: {_describe(exc)}") from exc
        return self

    def close(self) -> None:
        if self._reader is not None:
            try:
                self._reader.close()
            finally:
                self._reader = None

    def __enter__(self) -> "BagReader":
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def reader(self) -> AnyReader:
        if self._reader is None:
            raise BagError(self.path, "bag is not open")
        return self._reader

    # -- metadata --------------------------------------------------------------------------------------
    @property
    def is_ros1(self) -> bool:
        return bool(self.reader.is2 is False)

    def topics(self) -> dict[str, TopicInfo]:
        out: dict[str, TopicInfo] = {}
        for name, info in self.reader.topics.items():
            out[name] = TopicInfo(name, info.msgtype or "", int(info.msgcount))
        return out

    @property
    def start_time(self) -> int:
        return int(self.reader.start_time)

    @property
    def end_time(self) -> int:
        return int(self.reader.end_time)

    def msgdef(self, topic: str) -> tuple[str, str]:
        """(definition text, format) of a topic's type, as stored in the bag or known to the typestore."""
        conns = [c for c in self.reader.connections if c.topic == topic]
        if not conns:
            raise BagError(self.path, "no such topic", topic)
        msgtype = conns[0].msgtype
        try:
            text, fmt = self.reader.typestore.generate_msgdef(msgtype, ros_version=2)
        except Exception as exc:
            raise BagError(self.path, f"unknown message type {msgtype}: {_describe(exc)}", topic) from exc
        return text, fmt

    def stale_definitions(self, topics: Iterable[str] | None = None) -> list[str]:
        """Topics of ``topics`` (all if None) whose ``gaitstab_msgs`` type was recorded with another definition
        than this project's ``msg_defs/`` (an older release): their raw CDR would not decode in today's nodes.
        Each entry says which topic and type. ROS 1 bags are converted through today's types: not checked."""
        if not self.reader.is2:
            return []
        wanted = None if topics is None else set(topics)
        store = typestore()
        out = []
        for conn in self.reader.connections:
            if (wanted is not None and conn.topic not in wanted) or not conn.msgtype.startswith("gaitstab_msgs/"):
                continue
            try:
                theirs = self.reader.typestore.generate_msgdef(conn.msgtype, ros_version=2)[0]
                ours = store.generate_msgdef(conn.msgtype, ros_version=2)[0]
            except Exception as exc:
                out.append(f"{conn.topic} ({conn.msgtype}: {_describe(exc)})")
                continue
            if theirs != ours:
                out.append(f"{conn.topic} ({conn.msgtype})")
        return sorted(set(out))

    # -- data ------------------------------------------------------------------------------------------
    def messages(self, topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
        """Raw CDR messages of ``topics`` (all if None) in timestamp order."""
        reader = self.reader
        wanted = None if topics is None else set(topics)
        if wanted is not None:
            missing = wanted - set(reader.topics)
            if missing:
                raise BagError(self.path, f"topics not in bag: {', '.join(sorted(missing))}")
        conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
        if not conns:
            return
        ros1 = not reader.is2
        # ROS 1 payloads are converted with the Jazzy typestore, whose serde knows that a ROS 1 Header
        # carries an extra seq field; the result is the CDR a ROS 2 node would publish.
        store = typestore()
        topic = None
        try:
            for conn, timestamp, data in reader.messages(connections=conns):
                topic = conn.topic
                if ros1 and conn.msgtype not in store.fielddefs:
                    raise BagError(self.path, f"unknown message type {conn.msgtype}", topic)
                if ros1:
                    data = store.ros1_to_cdr(data, conn.msgtype)
                yield RawMessage(conn.topic, conn.msgtype, int(timestamp), bytes(data))
        except BagError:
            raise
        except Exception as exc:
            raise BagError(self.path, f"bag is corrupt or truncated: {_describe(exc)}", topic) from exc

    def decoded(self, topics: Iterable[str] | None = None) -> Iterator[tuple[RawMessage, Any]]:
        """(raw, rosbags message object) pairs; a message that does not decode raises BagError."""
        store = self._cdr_store()
        for raw in self.messages(topics):
            yield raw, self.deserialize(raw, store)

    def _cdr_store(self):
        # ROS 2 bags carry their own definitions (AnyReader's store); ROS 1 payloads are CDR of Jazzy types.
        return self.reader.typestore if self.reader.is2 else typestore()

    def deserialize(self, raw: RawMessage, store=None) -> Any:
        store = self._cdr_store() if store is None else store
        try:
            return store.deserialize_cdr(raw.data, raw.msgtype)
        except Exception as exc:
            raise BagError(self.path, f"cannot decode {raw.msgtype} at t={raw.timestamp} ns: {_describe(exc)}",
                           raw.topic) from exc


def _describe(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def read_topic(path: Path | str, topic: str) -> list[tuple[int, Any]]:
    """All messages of one topic, decoded: ``[(timestamp_ns, msg), ...]``."""
    with BagReader(path) as bag:
        return [(raw.timestamp, msg) for raw, msg in bag.decoded([topic])]
