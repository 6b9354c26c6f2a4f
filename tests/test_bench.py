"""``python -m buv.bench env`` end to end on a tiny budget (figures are not asserted: no timed tests)."""

import subprocess
import sys

import pytest

from buv.bench import main


def test_bench_env_prints_the_table_with_ratios():
    out = subprocess.run(
        [sys.executable, "-m", "buv.bench", "env", "--sizes", "1", "8", "--compile", "--budget", "400"],
        capture_output=True, text=True, timeout=300, check=True).stdout
    lines = [line for line in out.splitlines() if line.startswith("|")]
    assert lines[0].startswith("| backend | N |")
    rows = [line.split("|")[1:-1] for line in lines[2:]]
    assert [r[0].strip() for r in rows] == ["gymnasium loop", "torchrl eager", "torchrl eager",
                                            "simulator only, eager"]
    assert [int(r[1]) for r in rows] == [1, 1, 8, 8]
    assert float(rows[0][4]) == 1.0
    assert all(float(r[3].replace(",", "")) > 0 for r in rows)


@pytest.mark.parametrize("argv", [["env", "--sizes", "0"], ["env", "--budget", "-1"], ["nope"]])
def test_bench_rejects_bad_arguments(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
