"""README keeps the two set-up commands, and CI runs exactly the README's test command."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _bash_blocks(text: str) -> list[str]:
    blocks, inside, current = [], False, []
    for line in text.splitlines():
        if line.strip().startswith("```"):
            if inside:
                blocks.append("\n".join(current).strip())
                current = []
            inside = not inside and line.strip() == "```bash"
            continue
        if inside:
            current.append(line)
    return blocks


def test_ci_runs_the_readme_test_command() -> None:
    readme = (ROOT / "README.md").read_text()
    blocks = _bash_blocks(readme)
    demo, tests = blocks[0], blocks[1]
    assert "python -m sim walk" in demo and demo.startswith("python3 -m venv .venv")
    assert tests.endswith("python -m pytest -q") and tests.startswith("python3 -m venv .venv")
    ci_lines = [ln for ln in (ROOT / ".ci" / "run").read_text().splitlines() if "pytest" in ln]
    assert ci_lines == [tests]


def _python_blocks(text: str) -> list[str]:
    blocks, inside, current = [], False, []
    for line in text.splitlines():
        if line.strip().startswith("```"):
            if inside:
                blocks.append("\n".join(current))
                current = []
            inside = not inside and line.strip() == "```python"
            continue
        if inside:
            current.append(line)
    return blocks


def test_readme_python_snippets_run(capsys) -> None:
    """Every ```python block of README.md runs as written (issue 13 item 15), each on its own."""
    import numpy as np

    blocks = _python_blocks((ROOT / "README.md").read_text())
    assert len(blocks) >= 2
    spaces = []
    for block in blocks:
        namespace: dict = {"__name__": "__readme__"}
        exec(compile(block, "README.md", "exec"), namespace)
        spaces.append(namespace)
    capsys.readouterr()
    # The lipm_opt snippet's comments state these values.
    lipm = next(ns for ns in spaces if "plan" in ns and "sol" in ns)
    np.testing.assert_allclose(lipm["sol"].roots, (0.9056, 8.9753), atol=1e-4)
    np.testing.assert_allclose(lipm["plan"].step_length, (0.2, -0.2), atol=1e-12)
    np.testing.assert_allclose(lipm["plan"].footholds[0], (0.25, -0.1), atol=1e-12)
    assert lipm["zmp"].shape == (1, 2) and lipm["pos"].shape == (2, 2)
    assert abs(lipm["foot"][0, 2] - 0.05) <= 1e-15
