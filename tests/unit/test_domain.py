"""Each graph a gaitstab tool starts gets a DDS domain no other gaitstab run on the host holds."""

import subprocess
import sys

from gaitstab_ros.launch.domain import claim_domain


def test_given_domain_is_kept():
    env = {"ROS_DOMAIN_ID": "42"}
    assert claim_domain(env) == (42, False) and env["ROS_DOMAIN_ID"] == "42"


def test_two_runs_never_share_a_domain():
    a, b = {}, {}
    da, _ = claim_domain(a)
    db, _ = claim_domain(b)
    assert da != db and a["ROS_DOMAIN_ID"] == str(da)
    # another process sees both held, and gets a third one
    code = "from gaitstab_ros.launch.domain import claim_domain; print(claim_domain({})[0])"
    other = int(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
    assert other not in (da, db)
