"""The shaders ship inside the wheel, and an installed wheel renders away from the checkout."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_contains_shaders_and_renders(tmp_path):
    # no registry at test time: the build backend (setuptools, in the test extra) comes from
    # this environment, and neither the build nor the install looks for dependencies
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-build-isolation", "--no-deps", "--no-index",
                    "-w", str(tmp_path), str(ROOT)], check=True)
    wheel = next(tmp_path.glob("wgraster-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    shipped = {n for n in names if n.endswith(".wgsl")}
    shaders = ROOT / "wgraster" / "wgsl"
    expected = {f"wgraster/wgsl/{p.relative_to(shaders).as_posix()}" for p in shaders.rglob("*.wgsl")}
    assert expected and expected <= shipped
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-index", "--target", str(target),
                    str(wheel)], check=True)
    script = (
        "import wgraster, wgraster.shaders as s, sys;"
        f"assert wgraster.__file__.startswith({str(target)!r}), wgraster.__file__;"
        f"assert str(s.SHADER_DIR).startswith({str(target)!r}), s.SHADER_DIR;"
        "sys.exit(wgraster.cli.main(['render', '-o', 'demo.png', '--size', '64x40']))"
    )
    env = {**os.environ, "PYTHONPATH": str(target)}
    out = subprocess.run([sys.executable, "-c", "import wgraster.cli;" + script], cwd=tmp_path, env=env,
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "demo.png").stat().st_size > 1000
