"""The user guide's examples run as written: its Python blocks in order in one session, and
its first scene through `ropekit check` and `ropekit run`."""

import re
from pathlib import Path

import pytest

from ropekit.cli import main
from ropekit.preview.gl import probe

GUIDE = Path(__file__).resolve().parents[2] / "docs" / "guide.md"


def test_guide_python_examples_run(tmp_path, monkeypatch):
    reason = probe()
    if reason is not None:  # one block renders a preview
        pytest.skip(f"no off-screen OpenGL on this machine: {reason}")
    blocks = re.findall(r"```python\n(.*?)```", GUIDE.read_text(), re.S)
    assert len(blocks) >= 5, "the guide has its Python examples"
    monkeypatch.chdir(tmp_path)  # they write run folders and files
    namespace: dict = {}
    for i, block in enumerate(blocks):
        exec(compile(block, f"{GUIDE}:python block {i}", "exec"), namespace)
    assert (tmp_path / "out" / "sag" / "result.npz").exists()
    assert (tmp_path / "swing.usdc").exists() and (tmp_path / "swing.mcap").exists()
    assert namespace["run"].summary["status"] == "completed"


def test_guide_first_scene_checks_and_runs(tmp_path, monkeypatch, capsys):
    scene = re.search(r"## A first scene.*?```toml\n(.*?)```", GUIDE.read_text(), re.S).group(1)
    monkeypatch.chdir(tmp_path)
    Path("rope.toml").write_text(scene)
    assert main(["check", "rope.toml"]) == 0
    assert "OK rope.toml: scene 'rope': 1 rod, 12 elements" in capsys.readouterr().out
    assert main(["run", "rope.toml", "-q"]) == 0
    for name in ("result.npz", "summary.json", "scene.json", "rope.usdc", "run.mcap"):
        assert (tmp_path / "out" / "rope" / name).exists(), name
    Path("bad.toml").write_text(scene.replace("youngs_modulus", "youngs_modulos"))
    assert main(["check", "bad.toml"]) == 2
    assert "did you mean 'youngs_modulus'?" in capsys.readouterr().err
