"""The demo's cached sample walk is made again when the simulator changed (a stale bag once fed the
regression expectations)."""

from gaitstab_ros.cli.demo_cmd import sample_bag
from gaitstab_ros.sim.fingerprint import simulator_fingerprint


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


def test_a_dataset_from_another_simulator_is_remade_or_flagged(tmp_path, capsys, monkeypatch):
    """Datasets carry the simulator's fingerprint; the folders the project manages are simulated again when
    it changed, other folders get a warning (their results would not follow from this code)."""
    import json

    from gaitstab_ros.cli import experiments_cmd

    made = []
    monkeypatch.setattr("gaitstab_ros.sim.dataset.default_dataset",
                        lambda path, seed=0: made.append((path, seed)) or path.mkdir(parents=True))
    stale = tmp_path / "stale"
    stale.mkdir()
    (stale / "manifest.json").write_text(json.dumps({"generator": "gaitstab simulate", "simulator_sha256": "0" * 64}))
    experiments_cmd.ensure_dataset(stale, seed=7, remake_stale=False)
    assert not made and "another version of the simulator" in capsys.readouterr().err
    experiments_cmd.ensure_dataset(stale, seed=7, remake_stale=True)
    assert made == [(stale, 7)]
    current = tmp_path / "current"
    current.mkdir()
    (current / "manifest.json").write_text(json.dumps({"simulator_sha256": simulator_fingerprint()}))
    experiments_cmd.ensure_dataset(current, remake_stale=True)
    assert made == [(stale, 7)]  # up to date: left alone
