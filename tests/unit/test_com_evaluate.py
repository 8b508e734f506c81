"""``gaitstab evaluate com`` end to end on a short simulated bag: table, JSON, figure; clear errors."""

import json

import pytest

from gaitstab_ros.cli import main
from gaitstab_ros.sim.profiles import default_cohort
from gaitstab_ros.sim.session import simulate_session


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("com_eval")
    simulate_session(default_cohort()[0], 5.0, seed=77, path=root / "S1")
    return root


def test_evaluate_com_writes_table_json_and_figure(bags, tmp_path, capsys):
    out, fig = tmp_path / "com.json", tmp_path / "fig4.png"
    assert main(["evaluate", "com", "--bags", str(bags), "--json", str(out), "--figure", str(fig),
                 "--figure-start", "0", "--figure-seconds", "4"]) == 0
    text = capsys.readouterr().out
    assert "UKF, laser rate" in text and "raw at detections" in text and "S1" in text
    d = json.loads(out.read_text())
    s = d["sessions"][0]
    assert s["detections"] > 50 and s["estimates"] > 100
    for key in ("rmse_ukf", "rmse_hold", "rmse_ukf_det", "rmse_raw"):
        assert 0.0 < s[key] < 0.2, (key, s[key])
    # the parameters used are the shipped config's (config/com_estimator.yaml)
    from gaitstab_ros.com import config as com_config
    from gaitstab_ros.paths import config_dir

    shipped = com_config.load(config_dir() / "com_estimator.yaml")["motion_model"]
    assert d["params"]["motion_model"] == shipped and "meets_target" in d
    assert fig.stat().st_size < 300_000 and fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_evaluate_com_errors_are_one_line(bags, tmp_path, capsys):
    assert main(["evaluate", "com", "--bags", str(tmp_path / "none")]) == 2
    assert main(["evaluate", "com", "--bags", str(bags), "--set", "motion_model=bicycle"]) == 2
    assert main(["evaluate", "com", "--bags", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "no such file" in err and "motion_model" in err and "no bags" in err and "Traceback" not in err
