"""benchmarks/floor.py: runs and prints one consistent row per scene and size (the script
measures; no test asserts a time)."""

from __future__ import annotations

import pytest
from conftest import load_benchmark

from wgraster.plan import Clear, Dispatch


def test_every_row_is_printed(capsys):
    floor = load_benchmark("floor")
    assert floor.main(["--scenes", "ico2", "grid8x8", "--sizes", "64x48", "--reps", "1"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| ") and "---" not in line]
    assert rows[0].strip("| ").split(" | ") == floor.HEADER
    assert [r.split(" | ")[0][2:] for r in rows[1:]] == ["ico2", "grid8x8"]


def test_a_row_holds_the_measured_times_and_their_ratios(renderer):
    """Two setup dispatches (the 32-bit path's two phases) are timed as two prefix
    differences, not as the span between them; the row's ratios are of its own times."""
    floor = load_benchmark("floor")
    recorder = floor._Recorder(renderer)
    baseline = floor.RenderPipelineBaseline(floor.baseline_device(renderer.device.adapter))
    m = floor.measure(renderer, recorder, baseline, "grid8x8", (64, 48), 1)
    assert set(m) == {"rp", "frame", "setup", "shade", "readback"}
    assert m["rp"] > 0 and m["frame"] > 0 and m["readback"] > 0
    cells = floor.row("grid8x8", (64, 48), m)
    assert cells[:2] == ["grid8x8", "64x48"]
    assert [float(c) for c in cells[2:]] == pytest.approx(
        [m["rp"], m["frame"], m["frame"] / m["rp"], m["setup"], m["shade"], m["readback"],
         (m["shade"] + m["readback"]) / m["rp"], (m["shade"] + m["readback"] + m["setup"]) / m["rp"]],
        abs=0.006)
    spans = []
    floor._submit = lambda r, steps: spans.append(len(steps)) or 0.0
    steps = [Dispatch("setup", frozenset(), ()), Clear("vis"), Dispatch("setup", frozenset(), ()),
             Dispatch("shade", frozenset(), ()), Dispatch("shade", frozenset(), ())]
    floor._pass_ms(renderer, steps, "setup")
    assert spans == [1, 0, 3, 2]
    spans.clear()
    floor._pass_ms(renderer, steps, "shade")
    assert spans == [5, 3]


def test_bad_repetitions_are_refused(capsys):
    with pytest.raises(SystemExit) as exc:
        load_benchmark("floor").main(["--reps", "0"])
    assert exc.value.code == 2 and "--reps" in capsys.readouterr().err
