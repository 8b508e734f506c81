"""Read ROS 1 bags and ROS 2 bags (sqlite3 or mcap) through one interface.

Every failure inside rosbags (missing file, truncated chunk, unknown type, bad CDR) is re-raised as a
:class:`BagError` that names the file and, where one is involved, the topic, so a user never sees a
traceback from deep inside a library.

Types come from two places. This project's typestore (ROS 2 Jazzy + ``gaitstab_msgs``) knows the standard types;
a bag may carry definitions of its own (ROS 1 connection headers, ROS 2 mcap schemas or sqlite3
``message_definitions``), which rosbags' ``AnyReader`` parses when it opens the bag. Per bag the reader builds the
store it decodes with (:meth:`BagReader.store`):

- ROS 1: every type the project knows keeps the project's definition (payloads become the CDR today's nodes read,
  the ROS 1 Header's ``seq`` dropped); types only the bag defines (``leg_tracker/msg/Person``) are added from it.
- ROS 2: payloads are CDR written with the recorded definition, so they are decoded with it (an older
  ``gaitstab_msgs`` definition still decodes offline; :meth:`BagReader.stale_definitions` reports it against the
  project's); types the bag carries no definition for come from the project's store.

A definition that does not parse fails at open, naming the topic and type; one that refers to a type defined
nowhere fails when that topic is read.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator

from rosbags.highlevel import AnyReader
from rosbags.interfaces import MessageDefinitionFormat, Nodetype
from rosbags.rosbag1 import Reader as Reader1
from rosbags.rosbag2 import Reader as Reader2
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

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
        self._store: Typestore | None = None
        self._unresolved: dict[str, str] = {}  # msgtype -> the type its definition needs and nobody defines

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
            fault = _definition_fault(paths)
            if fault is not None:
                raise BagError(self.path, fault[1], fault[0]) from exc
            raise BagError(self.path, f"cannot open bag: {_describe(exc)}") from exc
        try:
            self._store = _decode_store(self._reader)
            self._unresolved = _unresolved_types(self._store, {c.msgtype for c in self._reader.connections})
        except Exception as exc:
            self.close()
            raise BagError(self.path, f"cannot register the bag's message types: {_describe(exc)}") from exc
        return self

    def close(self) -> None:
        self._store, self._unresolved = None, {}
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
    def store(self) -> Typestore:
        """The typestore this bag's messages are decoded with (see the module docstring)."""
        if self._store is None:
            raise BagError(self.path, "bag is not open")
        return self._store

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
        self._check_resolved(msgtype, topic)
        try:
            text, fmt = self.store.generate_msgdef(msgtype, ros_version=2)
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
        # ROS 1 payloads are converted with the Jazzy types (plus the bag's own), whose serde knows that a
        # ROS 1 Header carries an extra seq field; the result is the CDR a ROS 2 node would publish.
        store = self.store
        if ros1:
            for conn in conns:
                if conn.msgtype not in store.fielddefs:
                    raise BagError(self.path, f"unknown message type {conn.msgtype} (the bag carries no "
                                   "definition of it)", conn.topic)
        for conn in conns:
            self._check_resolved(conn.msgtype, conn.topic)
        topic = None
        try:
            for conn, timestamp, data in reader.messages(connections=conns):
                topic = conn.topic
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
        return self.store

    def _check_resolved(self, msgtype: str, topic: str) -> None:
        if msgtype in self._unresolved:
            raise BagError(self.path, f"the definition of {msgtype} uses {self._unresolved[msgtype]}, which "
                           "neither the bag nor the project's types define", topic)

    def deserialize(self, raw: RawMessage, store=None) -> Any:
        store = self._cdr_store() if store is None else store
        try:
            return store.deserialize_cdr(raw.data, raw.msgtype)
        except Exception as exc:
            raise BagError(self.path, f"cannot decode {raw.msgtype} at t={raw.timestamp} ns: {_describe(exc)}",
                           raw.topic) from exc


def _decode_store(reader: AnyReader) -> Typestore:
    """The store a bag is decoded with: the project's plus the bag's own types (see the module docstring).

    The project's cached store is returned as it is when the bag adds nothing to it (no cost per bag)."""
    ours = typestore()
    bag = reader.typestore.fielddefs
    used = {c.msgtype for c in reader.connections}
    if not reader.is2:
        extra = {name: spec for name, spec in bag.items() if name not in ours.fielddefs}
        if not extra:
            return ours
        base, add = ours.fielddefs, extra
    else:
        if not bag:  # no definitions in the bag: AnyReader fell back to our store already
            return reader.typestore
        if not _unresolved_types(reader.typestore, used):
            return reader.typestore
        base, add = bag, {name: spec for name, spec in ours.fielddefs.items() if name not in bag}
    store = get_typestore(Stores.EMPTY)
    store.register(dict(base))
    store.register(add)
    return store


def _unresolved_types(store: Typestore, msgtypes: Iterable[str]) -> dict[str, str]:
    """``{msgtype: first nested type name it needs that ``store`` lacks}`` for each of ``msgtypes`` not decodable."""
    defs = store.fielddefs
    out: dict[str, str] = {}
    for root in msgtypes:
        todo, seen = [root], set()
        while todo:
            name = todo.pop()
            if name in seen:
                continue
            seen.add(name)
            if name not in defs:
                out[root] = name
                break
            for _, desc in defs[name][1]:
                while desc[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                    desc = desc[1][0]
                if desc[0] == Nodetype.NAME:
                    todo.append(desc[1])
    return out


def _definition_fault(paths: list[Path]) -> tuple[str, str] | None:
    """(topic, message) naming the first connection whose stored definition rosbags cannot parse, or whose
    definition uses a type that neither the bag nor the project defines; None if the definitions are not at fault.

    Only called after ``AnyReader.open`` failed, to say which definition was at fault."""
    try:
        readers = [Reader2(p) for p in paths] if any(p.suffix != ".bag" for p in paths) else [Reader1(p) for p in paths]
    except Exception:
        return None
    parsed: dict = {}
    conns = []
    for reader in readers:
        try:
            reader.open()
        except Exception:
            return None
        try:
            for conn in reader.connections:
                conns.append((conn.topic, conn.msgtype))
                fmt, text = conn.msgdef.format, conn.msgdef.data
                try:
                    if fmt == MessageDefinitionFormat.MSG:
                        parsed.update(get_types_from_msg(text, conn.msgtype))
                    elif fmt == MessageDefinitionFormat.IDL:
                        sep = "=" * 80 + "\n"
                        parts = [p.split("\n", 1)[1] for p in text.split(sep)[1:]] if text.startswith(sep) else [text]
                        for idl in parts:
                            parsed.update(get_types_from_idl(idl))
                except Exception as exc:
                    lines = [ln for ln in str(exc).strip().splitlines() if ln.strip()]
                    why = (f"near {lines[-1].strip()[:60]!r} ({type(exc).__name__})" if len(lines) > 1
                           else _describe(exc))
                    return conn.topic, f"the bag's definition of {conn.msgtype} cannot be parsed: {why}"
        finally:
            reader.close()
    store = get_typestore(Stores.EMPTY)
    try:
        store.register({**typestore().fielddefs, **parsed})
    except Exception:
        return None
    for topic, msgtype in conns:
        missing = _unresolved_types(store, [msgtype])
        if missing:
            return topic, (f"the bag's definition of {msgtype} uses {missing[msgtype]}, which neither the bag "
                           "nor the project's types define")
    return None


def _describe(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def read_topic(path: Path | str, topic: str) -> list[tuple[int, Any]]:
    """All messages of one topic, decoded: ``[(timestamp_ns, msg), ...]``."""
    with BagReader(path) as bag:
        return [(raw.timestamp, msg) for raw, msg in bag.decoded([topic])]
