"""The replay contract's ``ack`` key (issue 16, item 2): which inputs the graph acknowledges, on which topic,
parsed and checked with one-line errors naming the file and the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from gaitstab_ros.replay.contract import ACK_TYPE, ContractError, load_contract, parse_contract

ROOT = Path(__file__).resolve().parents[2]
OUTPUTS = [{"topic": "/gait_state", "type": "gaitstab_msgs/msg/GaitState"}]
SCAN = {"topic": "/scan", "expect": {"/gait_state": 1}}


def _parse(*inputs: dict, outputs=OUTPUTS):
    return parse_contract({"replay": {"inputs": [*inputs], "outputs": outputs}}, "c.yaml")


def test_ack_is_optional_and_kept_per_input():
    c = _parse({"topic": "/camera/depth/image_raw", "ack": "/com_estimator/consumed"},
               {"topic": "/body_keypoints", "ack": "/com_estimator/consumed"},
               {"topic": "/camera/depth/camera_info", "ack": None}, SCAN)
    assert c.input("/camera/depth/image_raw").ack == "/com_estimator/consumed"
    assert c.input("/camera/depth/camera_info").ack is None and c.input("/scan").ack is None
    assert c.ack_topics == ["/com_estimator/consumed"]  # each once
    assert ACK_TYPE == "std_msgs/msg/Header"


def test_the_shipped_contract_acknowledges_every_camera_input():
    c = load_contract(ROOT / "config" / "replay.yaml")
    camera = [i for i in c.inputs if not i.expect]
    assert camera and all(i.ack == "/com_estimator/consumed" for i in camera)
    assert all(i.ack is None for i in c.inputs if i.expect)  # the scan's outputs are its acknowledgement
    assert c.ack_topics == ["/com_estimator/consumed"]


@pytest.mark.parametrize("ack, message", [
    ("com_estimator/consumed", r"c\.yaml: replay\.inputs\[0\]\.ack: topic must be an absolute name"),
    ("", r"replay\.inputs\[0\]\.ack: topic must be an absolute name"),
    (["/a"], r"replay\.inputs\[0\]\.ack: topic must be an absolute name"),
    ("/gait_state", r"replay\.inputs\[0\]\.ack: /gait_state is among replay\.outputs \(acknowledgements are not "
                    r"recorded"),
    ("/scan", r"replay\.inputs\[0\]\.ack: /scan is an input topic"),
    ("/camera/depth/image_raw", r"replay\.inputs\[0\]\.ack: /camera/depth/image_raw is an input topic"),
])
def test_bad_ack_topics_are_one_line_errors(ack, message):
    with pytest.raises(ContractError, match=message) as exc:
        _parse({"topic": "/camera/depth/image_raw", "ack": ack}, SCAN)
    assert "\n" not in str(exc.value)


def test_unknown_keys_still_fail_and_name_ack_as_allowed():
    with pytest.raises(ContractError, match=r"unknown key\(s\) \['acks'\] in replay\.inputs\[0\] \(allowed: "
                                            r"\['ack', 'expect', 'topic', 'type'\]\)"):
        _parse({"topic": "/body_keypoints", "acks": "/com_estimator/consumed"}, SCAN)


def test_ack_from_a_file(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("replay:\n  inputs:\n    - {topic: /body_keypoints, ack: /n/consumed}\n"
                    "    - {topic: /scan, expect: [/gait_state]}\n"
                    "  outputs:\n    - {topic: /gait_state, type: gaitstab_msgs/msg/GaitState}\n")
    c = load_contract(path)
    assert c.input("/body_keypoints").ack == "/n/consumed" and c.source == str(path)
