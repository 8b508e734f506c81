"""The experiments command end to end on a tiny simulated dataset (``--quick``): tables, JSON, figures."""

import json
import subprocess
import sys

import numpy as np
import pytest

pytestmark = [pytest.mark.slow, pytest.mark.timeout(600)]


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("experiments")
    data = tmp / "data"
    cli = [sys.executable, "-m", "gaitstab_ros.cli"]
    subprocess.run(cli + ["simulate", "--subjects", "3", "--duration", "25", "--seed", "5", "--quiet",
                          "--out", str(data)], check=True, capture_output=True, timeout=300)
    res = subprocess.run(cli + ["experiments", "--data", str(data), "--table", "baselines", "--quick",
                                "--threads", "1", "--json", str(tmp / "r.json"), "--roc", str(tmp / "roc.png"),
                                "--reliability", str(tmp / "rel.png"), "--save-probs", str(tmp / "probs")],
                         capture_output=True, text=True, timeout=540)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return tmp, res.stdout, json.loads((tmp / "r.json").read_text())


def test_quick_baselines_table_has_every_method_and_metric(quick_run):
    tmp, out, doc = quick_run
    assert doc["quick"] is True and len(doc["subjects"]) == 3
    rows = doc["tables"]["baselines"]
    assert set(rows) == {"Rule-based", "SVM", "LSTM", "FC1+FC2+LSTM"}
    for name, row in rows.items():
        assert set(row["per_subject"]) == set(doc["subjects"])
        for key in ("precision", "recall", "f_score", "accuracy"):
            v = row["mean"][key]
            assert np.isnan(v) or 0.0 <= v <= 1.0, (name, key, v)
    for name in ("SVM", "LSTM", "FC1+FC2+LSTM"):
        assert 0.0 <= rows[name]["mean"]["auc"] <= 1.0
    assert "Table V" in out and "F-score" in out and "Bouts alarmed" in out
    for name, row in rows.items():  # bouts: the episodes merged, so never more of them
        ev = row["events"]
        assert 0 < ev["bouts"] <= ev["episodes"] and ev["bouts_alarmed"] <= ev["bouts"], (name, ev)


def test_networks_are_calibrated_on_validation_only(quick_run):
    from gaitstab_ros.lab.stability.train import MAX_LOGIT_OFFSET

    _, _, doc = quick_run
    assert doc["config"]["calibration"] == "validation"
    for name in ("LSTM", "FC1+FC2+LSTM"):
        for subject, row in doc["tables"]["baselines"][name]["per_subject"].items():
            if row["calibration"] == "validation":
                assert abs(row["logit_offset"]) <= MAX_LOGIT_OFFSET
            else:  # a fold whose validation split lacks a class keeps its network as trained, and says so
                assert row["calibration"].startswith("none") and row["logit_offset"] == 0.0


def test_networks_report_calibration_and_figures_are_written(quick_run):
    tmp, _, doc = quick_run
    for name in ("LSTM", "FC1+FC2+LSTM"):
        for subject, row in doc["tables"]["baselines"][name]["per_subject"].items():
            rel = row["reliability"]
            assert len(rel["count"]) == 10 and sum(rel["count"]) == row["frames"]
            assert 0.0 <= row["ece"] <= 1.0
    assert "reliability" not in doc["tables"]["baselines"]["SVM"]["per_subject"][doc["subjects"][0]]
    for png in ("roc.png", "rel.png"):
        assert (tmp / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_saved_probabilities_are_the_folds_scores(quick_run):
    tmp, _, doc = quick_run
    files = sorted(p.name for p in (tmp / "probs").iterdir())
    assert len(files) == 2 * len(doc["subjects"])  # the two networks, one file per test subject
    for f in files:
        z = np.load(tmp / "probs" / f)
        assert any(k.startswith("val") for k in z.files) and any(k.startswith("test") for k in z.files)
        for k in z.files:
            p = z[k]
            assert np.all(np.isnan(p) | ((p >= 0) & (p <= 1))), (f, k)


def test_train_rebuilds_a_loadable_bundle(quick_run):
    from gaitstab_ros.stability.artifact import load_bundle

    tmp, _, _ = quick_run
    out = tmp / "model"
    res = subprocess.run([sys.executable, "-m", "gaitstab_ros.cli", "train", "--data", str(tmp / "data"),
                          "--out", str(out), "--epochs", "1", "--threads", "1"],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    bundle = load_bundle(out / "stability_fc_lstm.json")
    assert bundle.window == 100 and bundle.meta["training"]["train_clips"] > 0
    assert bundle.meta["training"]["calibration"] == "validation" or \
        bundle.meta["training"]["calibration"].startswith("none")
    assert bundle.meta["trained_on"]["datasets"][0]["dataset"] == str(tmp / "data")
    assert (out / "SHA256SUMS").is_file()
