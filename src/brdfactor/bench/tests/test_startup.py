"""``bench startup``: every command timed in fresh processes, the ratios and targets in the JSON."""
import json

import pytest

from brdfactor.cli.main import COMMANDS, main


@pytest.mark.slow
def test_bench_startup_small(tmp_path, capsys):
    out = tmp_path / "startup.json"
    assert main(["bench", "startup", "--repeat", "1", "--pairs", "100", "-o", str(out)]) == 0
    res = json.loads(out.read_text())
    rows = res["results"]
    assert {f"brdfactor {name} --help" for name in COMMANDS} | {"brdfactor --help"} <= set(rows)
    assert rows["python -c pass"]["ratio_python"] == 1.0 and rows['python -c "import numpy"']["ratio_numpy"] == 1.0
    assert rows["brdfactor --help"]["target_s"] == 0.3 and all(r["best_s"]["ours"] > 0 for r in rows.values())
    assert "x numpy" in capsys.readouterr().out
