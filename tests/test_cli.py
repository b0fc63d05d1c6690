"""Smoke runs of the real command line, every method, and the missing-view evaluation."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from f2c_core.cli import main
from f2c_core.errors import ConfigError
from f2c_core.train import load_config

BAG = str(Path(__file__).resolve().parent.parent / "bags" / "sample_bipedal")


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    d = tmp_path_factory.mktemp("data")
    assert main(["synth", "--out", str(d / "train.npz"), "--episodes", "12", "--min-len", "20", "--max-len", "30"]) == 0
    assert main(["synth", "--out", str(d / "test.npz"), "--episodes", "3", "--seed", "1"]) == 0
    return d


@pytest.mark.parametrize("preset", ["f2c", "slac", "slac_dropout", "mvtcae", "cmc", "gru", "lstm"])
def test_train_every_method(data, tmp_path, preset):
    out = tmp_path / preset
    # no lstm preset in config/train.yaml: the LSTM prior (paper appendix D, SUMO) is chosen with --set
    chosen = ["--preset", "f2c", "--set", "model.transition=lstm"] if preset == "lstm" else ["--preset", preset]
    rc = main(["train", "--data", str(data / "train.npz"), "--out", str(out), *chosen,
               "--preset", "smoke", "--no-progress", "--set", "model.hidden_dim=16"])
    assert rc == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["config"]["method"] == ("slac" if preset == "slac_dropout" else
                                     {"gru": "f2c", "lstm": "f2c"}.get(preset, preset))
    if preset in ("gru", "lstm"):
        assert m["config"]["model"]["transition"] == preset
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


def test_help_and_clear_errors(tmp_path, capsys):
    r = subprocess.run([sys.executable, "-m", "f2c_core.train", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "--preset" in r.stdout
    (tmp_path / "x.npz").touch()
    assert one_line_error(["train", "--data", str(tmp_path / "x.npz"), "--out", str(tmp_path), "--preset", "nope"],
                          capsys, main).startswith("f2c train: error: no preset 'nope' in ")
    assert "unknown training config" in one_line_error(
        ["train", "--data", str(tmp_path / "x.npz"), "--out", str(tmp_path), "--set", "lr_typo=1"], capsys, main)
    with pytest.raises(ConfigError, match="no preset"):    # the library keeps raising (a ValueError)
        load_config(presets=["nope"])


# ---------------------------------------------------------------------------------------------------------------
# Bad input: one line on stderr naming the problem, exit status 2, no traceback (f2c_core.errors)
# ---------------------------------------------------------------------------------------------------------------
def one_line_error(argv, capsys, entry=None) -> str:
    """Run the f2c command in-process on bad input -> its one stderr line (asserts exit 2 and one line)."""
    from f2c_ros.cli import main as f2c_main

    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        (entry or f2c_main)(argv)
    err = capsys.readouterr().err
    assert exc.value.code == 2, err
    assert "Traceback" not in err and err.endswith("\n") and err.count("\n") == 1, err
    return err.rstrip("\n")


@pytest.fixture(scope="module")
def bad_inputs(data, tmp_path_factory):
    """Files for every failure case, and a checkpoint trained on synthetic data (views != the bag's)."""
    from f2c_ros.bags.bag_writer import BagWriter
    from f2c_ros.scenario import load_scenario

    d = tmp_path_factory.mktemp("bad")
    (d / "not_a_bag").mkdir()
    w = BagWriter(d / "clock_only").open()                    # a bag without the scenario's topics
    w.add_topic(load_scenario().topics.clock, "rosgraph_msgs/msg/Clock")
    w.close()
    assert main(["train", "--data", str(data / "train.npz"), "--out", str(d / "synth_run"), "--preset", "smoke",
                 "--no-progress"]) == 0
    good = (d / "synth_run" / "best.pt").read_bytes()
    (d / "truncated.pt").write_bytes(good[: len(good) // 2])
    (d / "random.pt").write_bytes(np.random.default_rng(0).bytes(4096))
    (d / "random.npz").write_bytes(np.random.default_rng(1).bytes(4096))
    return d


CASES = {
    "train: --data missing": (["train", "--data", "{d}/nope", "--out", "{d}/o"],
                              "f2c train: error: --data {d}/nope: no such file or directory"),
    "train: not a bag": (["train", "--data", "{d}/not_a_bag", "--out", "{d}/o"],
                         "f2c train: error: {d}/not_a_bag: not a rosbag2 directory"),
    "train: bag without the topics": (["train", "--data", "{d}/clock_only", "--out", "{d}/o"],
                                      "f2c train: error: {d}/clock_only: no messages on the reward topic"),
    "train: corrupt .npz": (["train", "--data", "{d}/random.npz", "--out", "{d}/o"],
                            "f2c train: error: {d}/random.npz: not a readable trajectory file"),
    "evaluate: views differ": (["evaluate", "--checkpoint", "{d}/synth_run/best.pt", "--data", BAG],
                               "f2c evaluate: error: views do not match the model:"),
    "evaluate: truncated checkpoint": (["evaluate", "--checkpoint", "{d}/truncated.pt", "--data", BAG],
                                       "f2c evaluate: error: {d}/truncated.pt: not a readable checkpoint,"),
    "evaluate: random-bytes checkpoint": (["evaluate", "--checkpoint", "{d}/random.pt", "--data", BAG],
                                          "f2c evaluate: error: {d}/random.pt: not a readable checkpoint,"),
    "evaluate: checkpoint missing": (["evaluate", "--checkpoint", "{d}/nope.pt", "--data", BAG],
                                     "f2c evaluate: error: --checkpoint {d}/nope.pt: no such file or directory"),
    "evaluate: not a bag": (["evaluate", "--checkpoint", "{d}/synth_run/best.pt", "--data", "{d}/not_a_bag"],
                            "f2c evaluate: error: {d}/not_a_bag: not a rosbag2 directory"),
    "synth: --out is a directory": (["synth", "--out", "{d}"], "f2c synth: error: --out {d}: is a directory;"),
    "launch: scenario missing": (["launch", "{d}/nope.yaml"],
                                 "f2c launch: error: {d}/nope.yaml: no such scenario file"),
    "launch: unknown view": (["launch", "--drop", "wings@3"],
                             "f2c launch: error: --drop 'wings@3': unknown view 'wings';"),
    "play: bag missing": (["play", "{d}/nope"], "f2c-play: error: {d}/nope: no such file or directory"),
    "play: not a bag": (["play", "{d}/not_a_bag"], "f2c-play: error: {d}/not_a_bag: not a rosbag2 directory"),
    "record: --recover missing": (["record", "-o", "{d}/r", "--recover", "{d}/nope"],
                                  "f2c-record: error: --recover {d}/nope: no such file or directory"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_is_one_line_and_exit_2(bad_inputs, capsys, case):
    argv, expected = CASES[case]
    line = one_line_error([a.format(d=bad_inputs) for a in argv], capsys)
    assert line.startswith(expected.format(d=bad_inputs)), line


def test_bad_input_from_the_installed_command_has_no_traceback(tmp_path):
    """The real entry point (a fresh process): one line, status 2 (the in-process cases check the rest)."""
    (tmp_path / "not_a_bag").mkdir()
    r = subprocess.run([sys.executable, "-m", "f2c_ros.cli", "train", "--data", str(tmp_path / "not_a_bag"),
                        "--out", str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr == f"f2c train: error: {tmp_path / 'not_a_bag'}: not a rosbag2 directory " \
                                             "(no metadata.yaml)\n", r.stderr


def test_evaluate_reads_bags_like_train(tmp_path, capsys):
    """f2c evaluate takes the rosbag2 directories f2c train takes (the same loader,
    f2c_ros.bags.bag_dataset.load_data)."""
    from f2c_ros.cli import main as f2c_main

    assert f2c_main(["train", "--data", BAG, "--out", str(tmp_path / "run"), "--preset", "smoke", "--no-progress",
                     "--set", "model.hidden_dim=16"]) == 0
    assert f2c_main(["evaluate", "--checkpoint", str(tmp_path / "run" / "best.pt"), "--data", BAG,
                     "--out", str(tmp_path / "ev"), "--max-steps", "20", "--no-representation"]) == 0
    out = capsys.readouterr().out
    assert out.count(f"[bag] {BAG}: 1 episodes, 400 steps") == 2 and "Table 3" in out
    (entry,) = json.loads((tmp_path / "ev" / "missing_view_eval.json").read_text()).values()
    assert len(entry["fixed_subsets"]) == 2 ** 5 - 2        # the bag's five views


def test_set_values_in_exponent_notation_are_numbers():
    """YAML 1.1 reads 6e-4 (no dot) as a string; --set reads it as the number a user means."""
    from experiments.bipedal.protocol import parse_set
    from f2c_core.train import yaml_value

    assert yaml_value("6e-4") == 6e-4 and yaml_value("1.5E3") == 1500.0 and yaml_value("-2e+1") == -20.0
    assert yaml_value("3") == 3 and yaml_value("x1e3") == "x1e3" and yaml_value("[1, 2]") == [1, 2]
    assert parse_set("policy.ppo.learning_rate=6e-4") == (["policy", "ppo", "learning_rate"], 6e-4)
    assert load_config(overrides=["lr=6e-4"]).lr == 6e-4
