"""The notebooks run top to bottom, headless, in a fresh ``python3`` kernel (nbclient).

Each notebook asserts its own numbers against independent references (quadrature, ``solve_ivp``,
finite differences, a second QP solver, the walk's JSON), so a run that completes means those checks
held. The kernel is the interpreter running the tests: a kernel spec named ``python3`` that launches
``sys.executable`` is put first on ``JUPYTER_PATH``, so a ``python3`` spec of another installation
cannot take over. The working directory of every notebook is a fresh temporary directory.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOK_DIR = Path(__file__).resolve().parent.parent / "notebooks"
NOTEBOOKS = (
    "step_length_replanning.ipynb",
    "step_period.ipynb",
    "sweeps.ipynb",
    "walking.ipynb",
)
CELL_TIMEOUT = 300  # [s] per cell; the notebooks take seconds to a minute each
_PROBE = "import sys\nprint(sys.executable)"


def _read(name: str) -> nbformat.NotebookNode:
    return nbformat.read(NOTEBOOK_DIR / name, as_version=4)


@pytest.fixture
def kernel_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Put a ``python3`` spec launching this interpreter first on JUPYTER_PATH; return a work dir."""
    spec_dir = tmp_path / "jupyter" / "kernels" / "python3"
    spec_dir.mkdir(parents=True)
    spec = {
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "Python 3 (ipykernel)",
        "language": "python",
    }
    (spec_dir / "kernel.json").write_text(json.dumps(spec))
    monkeypatch.setenv("JUPYTER_PATH", str(tmp_path / "jupyter"))
    work = tmp_path / "work"
    work.mkdir()
    return work


def test_notebook_set_is_complete() -> None:
    """Every notebook in notebooks/ is executed by this module, and each one listed exists."""
    on_disk = sorted(p.name for p in NOTEBOOK_DIR.glob("*.ipynb"))
    assert on_disk == sorted(NOTEBOOKS)


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_committed_without_outputs(name: str) -> None:
    nb = _read(name)
    nbformat.validate(nb)
    assert nb.metadata["kernelspec"]["name"] == "python3"
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code, "a notebook without code"
    for cell in code:
        assert cell.outputs == [], f"cell {cell.get('id')} of {name} has outputs"
        assert cell.execution_count is None, f"cell {cell.get('id')} of {name} has an execution count"


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_executes(name: str, kernel_env: Path) -> None:
    nb = _read(name)
    nb.cells.append(nbformat.v4.new_code_cell(_PROBE))
    client = NotebookClient(
        nb,
        timeout=CELL_TIMEOUT,
        kernel_name="python3",
        resources={"metadata": {"path": str(kernel_env)}},
    )
    client.execute()  # raises CellExecutionError on the first failing cell (assertions included)
    errors = [
        o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"
    ]
    assert errors == []
    probe = nb.cells[-1].outputs
    assert probe and probe[0].output_type == "stream"
    assert Path(probe[0].text.strip()).resolve() == Path(sys.executable).resolve()
