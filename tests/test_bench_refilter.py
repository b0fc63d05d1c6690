"""bench/bench_refilter_step.py at smoke size: it runs the three conditions on the shipped model and re-filters
exactly the lidar's two kept ticks per tick when the lidar is 2 ticks late (and nothing otherwise)."""
import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_the_refilter_bench_runs_and_re_runs_two_steps_per_late_tick(capsys):
    spec = importlib.util.spec_from_file_location("bench_refilter_step", ROOT / "bench" / "bench_refilter_step.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--ticks", "200"]) == 0
    rows = {line.split("|")[1].strip(): line.split("|")[2:-1] for line in capsys.readouterr().out.splitlines()
            if line.startswith("| ") and "condition" not in line}
    assert set(rows) == {name for name, _, _ in mod.CONDITIONS}
    # (the first 2 ticks have no late lidar message yet)
    assert [float(rows[name][-1]) for name, _, _ in mod.CONDITIONS] == [0.0, 0.0, round(2 * 198 / 200, 2)]
    assert all(float(v) > 0 for r in rows.values() for v in r[:-1])
