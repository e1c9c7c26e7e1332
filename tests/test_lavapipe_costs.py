"""benchmarks/lavapipe_costs.py: every kernel compiles and runs, one table row each (the
script measures; no test asserts a time)."""

from __future__ import annotations

import pytest
from conftest import load_benchmark


def test_every_kernel_runs_and_prints_a_row(capsys):
    costs = load_benchmark("lavapipe_costs")
    assert costs.main(["--invocations", "4096"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| ") and "---" not in line]
    assert [r.split(" | ")[0][2:] for r in rows[1:]] == list(costs.KERNELS)
    for r in rows[1:]:
        ns, delta = (float(c) for c in r.strip(" |").split(" | ")[1:])
        assert ns > 0 and abs(delta - (ns - float(rows[1].split(" | ")[1]))) < 0.02


@pytest.mark.parametrize("bad", ["100", "0", str(1 << 22)])
def test_bad_invocation_counts_are_refused(bad, capsys):
    with pytest.raises(SystemExit) as exc:
        load_benchmark("lavapipe_costs").main(["--invocations", bad])
    assert exc.value.code == 2 and "multiple of 64" in capsys.readouterr().err
