"""Smoke runs of the real command line, every method, and the missing-view evaluation."""
import json
import subprocess
import sys

import pytest

from f2c_core.cli import main


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    d = tmp_path_factory.mktemp("data")
    assert main(["synth", "--out", str(d / "train.npz"), "--episodes", "12", "--min-len", "20", "--max-len", "30"]) == 0
    assert main(["synth", "--out", str(d / "test.npz"), "--episodes", "3", "--seed", "1"]) == 0
    return d


@pytest.mark.parametrize("preset", ["f2c", "slac", "slac_dropout", "mvtcae", "cmc", "gru"])
def test_train_every_method(data, tmp_path, preset):
    out = tmp_path / preset
    rc = main(["train", "--data", str(data / "train.npz"), "--out", str(out), "--preset", preset,
               "--preset", "smoke", "--no-progress", "--set", "model.hidden_dim=16"])
    assert rc == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["config"]["method"] == ("slac" if preset == "slac_dropout" else
                                     {"gru": "f2c"}.get(preset, preset))
    assert (out / "best.pt").exists()


def test_evaluate_prints_table_and_writes_plot(data, tmp_path, capsys):
    main(["train", "--data", str(data / "train.npz"), "--out", str(tmp_path / "f"), "--preset", "smoke",
          "--no-progress"])
    main(["evaluate", "--checkpoint", str(tmp_path / "f" / "best.pt"), "--data", str(data / "test.npz"),
          "--out", str(tmp_path / "ev"), "--max-steps", "30"])
    text = capsys.readouterr().out
    assert "Table 3" in text and "3 missing" in text and "k=3" in text
    res = json.loads((tmp_path / "ev" / "missing_view_eval.json").read_text())
    (entry,) = res.values()
    assert len(entry["fixed_subsets"]) == 2 ** 4 - 2
    assert (tmp_path / "ev" / "missing_view_eval.png").stat().st_size > 1000


def test_help_and_clear_errors(tmp_path):
    r = subprocess.run([sys.executable, "-m", "f2c_core.train", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "--preset" in r.stdout
    with pytest.raises(ValueError, match="no preset"):
        main(["train", "--data", "x.npz", "--out", str(tmp_path), "--preset", "nope"])
    with pytest.raises(ValueError, match="unknown training config"):
        main(["train", "--data", "x.npz", "--out", str(tmp_path), "--set", "lr_typo=1"])
