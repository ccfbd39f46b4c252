"""The README's Python example runs as written."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def test_readme_python_example_runs(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert blocks, "the README has a Python example"
    monkeypatch.chdir(tmp_path)  # it saves a file
    namespace: dict = {}
    exec(compile(blocks[0], str(README), "exec"), namespace)
    assert (tmp_path / "cable.npz").exists()
    assert namespace["tip"].positions[0, 2] < 0  # the cable sags


def test_readme_quick_start_runs_the_demo_then_the_tests():
    block = re.search(r"## Quick start.*?```bash\n(.*?)```", README.read_text(), re.S).group(1)
    commands = [line for line in block.splitlines() if line.strip() and not line.startswith("#")]
    assert commands[0].startswith("python3 -m venv .venv") and commands[0].endswith("&& ropekit demo")
    assert commands[1].endswith("pip install -e '.[test]' && python -m pytest -q")
