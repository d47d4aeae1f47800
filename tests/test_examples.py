"""The scripts of docs/examples run as shown (the README links them).

They run in this process (``runpy``, as ``python script.py`` would run them, without a
new interpreter and its imports); tests/test_import_side_effects.py checks separately
that importing mdo changes no global state.
"""

import re
import runpy
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "docs" / "examples"

#: What each script must print (regular expressions).
EXPECTED = {
    "modes.py": [r"elastic mode 1: +10\.27\d Hz", r"elastic mode 6: +83\.8\d\d Hz"],
    "flutter.py": [r"q_flutter = 105\.28 lbf/in\^2", r"bending-torsion"],
    "optimize.py": [r"status: converged", r"weight 896\.\d+ lbf, verified q_flutter 8 "],
    "tradeoff.py": [r"budget 900 lbf: converged", r"budget 1000 lbf: converged"],
}


def test_every_example_is_checked() -> None:
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_example_runs(name: str, tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    runpy.run_path(str(EXAMPLES / name), run_name="__main__")
    out = capsys.readouterr().out
    for pattern in EXPECTED[name]:
        assert re.search(pattern, out), (pattern, out)


def test_readme_python_example_runs(monkeypatch, capsys) -> None:
    """The README's 'From Python' block, run from the repository root as shown."""
    readme = (EXAMPLES.parents[1] / "README.md").read_text(encoding="utf-8")
    block = readme.split("## From Python", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(EXAMPLES.parents[1])
    exec(compile(block, "README.md", "exec"), {"__name__": "__main__"})
    lines = capsys.readouterr().out.splitlines()
    assert lines[1].startswith("105.28") and "bending-torsion" in lines[1]
    assert lines[2].startswith("converged 896.9")
