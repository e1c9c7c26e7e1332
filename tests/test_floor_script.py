"""benchmarks/floor.py: runs and prints one consistent row per scene and size (the script
measures; no test asserts a time)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parent.parent / "benchmarks" / "floor.py"


def load():
    spec = importlib.util.spec_from_file_location("floor", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_row_is_printed_and_adds_up(capsys):
    floor = load()
    assert floor.main(["--scenes", "ico2", "grid8x8", "--sizes", "64x48", "--reps", "1"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| ") and "---" not in line]
    assert rows[0].strip("| ").split(" | ") == floor.HEADER
    assert [r.split(" | ")[0][2:] for r in rows[1:]] == ["ico2", "grid8x8"]
    for r in rows[1:]:
        c = r.strip(" |").split(" | ")
        rp, wg, ratio, setup, shade, read, floor_ratio, with_setup = map(float, c[2:])
        assert rp > 0 and wg > 0 and read > 0 and abs(ratio - wg / rp) < 0.02
        assert abs(floor_ratio - (shade + read) / rp) < 0.02
        assert abs(with_setup - (shade + read + setup) / rp) < 0.02


def test_bad_repetitions_are_refused(capsys):
    with pytest.raises(SystemExit) as exc:
        load().main(["--reps", "0"])
    assert exc.value.code == 2 and "--reps" in capsys.readouterr().err
