"""The demo's cached sample walk is made again when the simulator changed (a stale bag once fed the
regression expectations)."""

from gaitstab_ros.cli.demo_cmd import sample_bag, simulator_fingerprint


def test_a_sample_walk_from_another_simulator_is_made_again(tmp_path):
    stale = tmp_path / "sample_walk"
    stale.mkdir()
    (stale / "metadata.yaml").write_text("stale: true\n")
    (stale / "simulator.sha256").write_text("0" * 64 + "\n")
    path = sample_bag(tmp_path)
    assert (path / "simulator.sha256").read_text().strip() == simulator_fingerprint()
    assert "stale" not in (path / "metadata.yaml").read_text()
    mtime = (path / "metadata.yaml").stat().st_mtime_ns
    assert sample_bag(tmp_path) == path  # the same simulator: reused, not made again
    assert (path / "metadata.yaml").stat().st_mtime_ns == mtime
