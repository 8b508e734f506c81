"""The replay contract: a YAML file saying which bag topics are published into the graph, which graph
topics are recorded, and which outputs each input message must cause (matched by ``header.stamp``).

Example (``config/replay.yaml``)::

    replay:
      timeout: 2.0              # [s] of silence of the graph (no output owed to an input came) before a
                                # lockstep wait for the outputs of one input message gives up
      discovery_timeout: 30.0   # [s] wait for the graph's publishers/subscribers to appear
      inputs:
        - topic: /scan
          type: sensor_msgs/msg/LaserScan   # optional: default from DEFAULT_INPUT_TYPES (the topic contract)
          expect: {/gait_state: 1, /fall_risk: 1}
        - topic: /body_keypoints
          ack: /com_estimator/consumed      # the node says when it has taken each message (below)
      outputs:
        - {topic: /gait_state, type: gaitstab_msgs/msg/GaitState}
        - {topic: /fall_risk, type: gaitstab_msgs/msg/FallRisk, qos: reliable}

Each input message that has ``expect`` owes those outputs with its own stamp: two inputs with one stamp owe
twice as many (they are counted, not just seen). Unknown keys are errors. Topic names are absolute. An input's ``type`` is what the bag must carry on it;
without one, the README's topic contract (:data:`DEFAULT_INPUT_TYPES`) gives it for the graph's own inputs.

``ack``: a topic on which the graph acknowledges each message of this input it has consumed, with a
``std_msgs/msg/Header`` (:data:`ACK_TYPE`) carrying the message's ``header.stamp`` and, in ``frame_id``, the
input's topic (the com_estimator's ``~/consumed``). For inputs that cause no output of their own (camera
messages) but change later ones: a lockstep replay publishes the next input that drives outputs only once
every acknowledged input published before it has been acknowledged, matched by topic and stamp and counted
(a repeated stamp owes two), and leaves at most 5 messages of one topic unacknowledged; one that never comes
fails the run like a missing output. Realtime replays neither wait for nor count them. The ack topic is not
recorded, so it may be neither an input nor an output.

:func:`check_bag` is what a replay checks of its input bag before any graph starts: it opens, it is read
through once (truncated or corrupt data fail here, not mid-replay), each input topic holds as many messages as
the bag's index says, every input that drives outputs (``expect``) is there with messages, and each input
topic has the type the contract expects.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

# The graph's inputs and their types (README, "Topic contract"): the default of an input's ``type``.
DEFAULT_INPUT_TYPES: dict[str, str] = {
    "/scan": "sensor_msgs/msg/LaserScan",
    "/camera/color/image_raw": "sensor_msgs/msg/Image",
    "/camera/depth/image_raw": "sensor_msgs/msg/Image",
    "/camera/depth/camera_info": "sensor_msgs/msg/CameraInfo",
    "/body_keypoints": "gaitstab_msgs/msg/BodyKeypoints",
    "/gait_state": "gaitstab_msgs/msg/GaitState",
    "/com_state": "gaitstab_msgs/msg/CenterOfMass",
}

QOS_CHOICES = ("reliable", "sensor_data")
ACK_TYPE = "std_msgs/msg/Header"  # an acknowledgement: the consumed message's stamp, frame_id its topic


class ContractError(ValueError):
    """The contract file is malformed; the message names the file and the key."""


@dataclass(frozen=True)
class InputSpec:
    topic: str
    expect: dict[str, int] = field(default_factory=dict)  # output topic -> messages per input message
    msgtype: str | None = None  # the type the bag must carry on this topic (None: not checked)
    ack: str | None = None  # the topic the graph acknowledges each consumed message on (None: not acknowledged)


@dataclass(frozen=True)
class OutputSpec:
    topic: str
    msgtype: str
    qos: str = "reliable"


@dataclass(frozen=True)
class ReplayContract:
    inputs: tuple[InputSpec, ...]
    outputs: tuple[OutputSpec, ...]
    timeout: float = 2.0
    discovery_timeout: float = 30.0
    source: str = ""

    def input(self, topic: str) -> InputSpec | None:
        return next((i for i in self.inputs if i.topic == topic), None)

    @property
    def output_topics(self) -> list[str]:
        return [o.topic for o in self.outputs]

    @property
    def ack_topics(self) -> list[str]:
        """The acknowledgement topics, each once, in the order of the inputs."""
        return list(dict.fromkeys(i.ack for i in self.inputs if i.ack))


def _msgtype(value: object, where: str, source: str) -> str:
    if not isinstance(value, str) or value.count("/") != 2 or not all(value.split("/")):
        raise ContractError(f"{source}: {where}: 'type' must be a full type name like pkg/msg/Type, got {value!r}")
    return value


def _check_keys(where: str, mapping: dict, allowed: set[str], source: str) -> None:
    if not isinstance(mapping, dict):
        raise ContractError(f"{source}: {where} must be a mapping")
    unknown = sorted(set(mapping) - allowed)
    if unknown:
        raise ContractError(f"{source}: unknown key(s) {unknown} in {where} (allowed: {sorted(allowed)})")


def _topic(name: object, where: str, source: str) -> str:
    if not isinstance(name, str) or not name.startswith("/") or len(name) < 2 or " " in name:
        raise ContractError(f"{source}: {where}: topic must be an absolute name like /scan, got {name!r}")
    return name


def parse_contract(doc: dict, source: str = "<contract>") -> ReplayContract:
    _check_keys("the top level", doc, {"replay"}, source)
    body = doc["replay"]
    _check_keys("replay", body, {"timeout", "discovery_timeout", "inputs", "outputs"}, source)
    outputs = []
    for i, o in enumerate(body.get("outputs") or []):
        where = f"replay.outputs[{i}]"
        _check_keys(where, o, {"topic", "type", "qos"}, source)
        _msgtype(o.get("type"), where, source)
        qos = o.get("qos", "reliable")
        if qos not in QOS_CHOICES:
            raise ContractError(f"{source}: {where}: qos must be one of {QOS_CHOICES}, got {qos!r}")
        outputs.append(OutputSpec(_topic(o.get("topic"), where, source), o["type"], qos))
    out_topics = {o.topic for o in outputs}
    if len(out_topics) != len(outputs):
        raise ContractError(f"{source}: replay.outputs lists a topic twice")
    inputs = []
    for i, spec in enumerate(body.get("inputs") or []):
        where = f"replay.inputs[{i}]"
        _check_keys(where, spec, {"topic", "type", "expect", "ack"}, source)
        expect_raw = spec.get("expect") or {}
        if isinstance(expect_raw, list):
            expect_raw = {t: 1 for t in expect_raw}
        if not isinstance(expect_raw, dict):
            raise ContractError(f"{source}: {where}.expect must be a list of topics or a mapping topic: count")
        expect = {}
        for t, n in expect_raw.items():
            _topic(t, f"{where}.expect", source)
            if t not in out_topics:
                raise ContractError(f"{source}: {where}.expect: {t} is not among replay.outputs")
            if not isinstance(n, int) or isinstance(n, bool) or n < 1:
                raise ContractError(f"{source}: {where}.expect[{t}] must be a positive integer")
            expect[t] = n
        topic = _topic(spec.get("topic"), where, source)
        msgtype = _msgtype(spec["type"], where, source) if "type" in spec else DEFAULT_INPUT_TYPES.get(topic)
        if any(i.topic == topic for i in inputs):
            raise ContractError(f"{source}: replay.inputs lists {topic} twice")
        ack = _topic(spec["ack"], f"{where}.ack", source) if spec.get("ack") is not None else None
        if ack in out_topics:
            raise ContractError(f"{source}: {where}.ack: {ack} is among replay.outputs (acknowledgements are not "
                                "recorded: give them a topic of their own)")
        inputs.append(InputSpec(topic, expect, msgtype, ack))
    if not inputs:
        raise ContractError(f"{source}: replay.inputs is empty")
    in_topics = {i.topic for i in inputs}
    for i, spec in enumerate(inputs):
        if spec.ack in in_topics:
            raise ContractError(f"{source}: replay.inputs[{i}].ack: {spec.ack} is an input topic (the replay would "
                                "publish on it)")
    timeout = body.get("timeout", 2.0)
    disc = body.get("discovery_timeout", 30.0)
    for key, val in (("timeout", timeout), ("discovery_timeout", disc)):
        if not isinstance(val, (int, float)) or isinstance(val, bool) or not val > 0:
            raise ContractError(f"{source}: replay.{key} must be a positive number of seconds")
    return ReplayContract(tuple(inputs), tuple(outputs), float(timeout), float(disc), source)


def load_contract(path: Path | str) -> ReplayContract:
    from gaitstab_ros.params import YamlFileError, read_yaml

    path = Path(path)
    try:
        doc = read_yaml(path, "replay contract")
    except YamlFileError as exc:
        raise ContractError(str(exc)) from None
    return parse_contract(doc or {}, str(path))


# -- the input bag against the contract -----------------------------------------------------------------
@dataclass(frozen=True)
class BagCheck:
    """What :func:`check_bag` found: the inputs to publish (topic -> type) and their message counts."""

    path: Path
    input_types: dict[str, str]
    counts: dict[str, int]
    absent: tuple[str, ...] = ()  # contract inputs that drive no outputs and are not in the bag

    def line(self) -> str:
        text = f"checked {self.path}: " + ", ".join(f"{self.counts[t]} {t}" for t in self.input_types)
        return text + (f" (not in the bag: {', '.join(self.absent)})" if self.absent else "")


def check_bag(path: Path | str, contract: ReplayContract, *, read_through: bool = True) -> BagCheck:
    """Check a replay's input bag against ``contract`` before anything starts; raises BagError (one line).

    The bag must open, hold at least one message, hold every input that drives outputs (``expect``) with
    messages, carry each input with the contract's type, and (``read_through``) read through once with each
    input's count matching the bag's index, every input's first message decoding."""
    from gaitstab_ros.bag import BagError, BagReader

    path = Path(path)
    where = f" ({contract.source})" if contract.source else ""
    with BagReader(path) as bag:
        topics = bag.topics()
        if sum(t.count for t in topics.values()) == 0:
            raise BagError(path, "the bag is empty (no messages)")
        present = {i.topic: topics[i.topic] for i in contract.inputs if i.topic in topics and topics[i.topic].count}
        if not present:
            raise BagError(path, f"none of the replay contract's input topics{where} "
                           f"({', '.join(i.topic for i in contract.inputs)}) has messages in the bag (it has: "
                           f"{', '.join(sorted(topics)) or 'no topics'})")
        driving = [i.topic for i in contract.inputs if i.expect and i.topic not in present]
        if driving:
            raise BagError(path, f"no messages on {', '.join(driving)}: the replay contract{where} waits for the "
                           "graph's outputs to each of its messages")
        for spec in contract.inputs:
            info = present.get(spec.topic)
            if info is not None and spec.msgtype is not None and info.msgtype != spec.msgtype:
                raise BagError(path, f"topic {spec.topic}: the bag has {info.msgtype}, the replay contract{where} "
                               f"expects {spec.msgtype}")
        input_types = {t: info.msgtype for t, info in present.items()}
        stale = bag.stale_definitions(input_types)
        if stale:  # raw CDR of another definition would not decode in the nodes: say so before starting
            raise BagError(path, f"{', '.join(stale)} recorded with another definition than this gaitstab's "
                           "msg_defs/ (an older release; e.g. GaitState and CenterOfMass gained session_id): "
                           "replay the sensor topics instead, or re-record")
        counts = {t: info.count for t, info in present.items()}
        if read_through:
            seen = dict.fromkeys(input_types, 0)
            for raw in bag.messages(list(input_types)):  # a truncated or corrupt chunk raises BagError here
                if seen[raw.topic] == 0:
                    bag.deserialize(raw)
                seen[raw.topic] += 1
            short = [f"{t} has {seen[t]} of the {counts[t]} messages its index lists" for t in input_types
                     if seen[t] != counts[t]]
            if short:
                raise BagError(path, f"the bag is truncated or its index is wrong: {'; '.join(short)}")
        absent = tuple(i.topic for i in contract.inputs if i.topic not in present)
    return BagCheck(path, input_types, counts, absent)
