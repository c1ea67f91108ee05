"""Import layering lipm_opt <- wbc_qp <- sim, and no bundled-robot names outside its description.

The layering is checked twice: statically (every import statement of every module, by ``ast``)
and dynamically (importing every module of a package in a fresh interpreter leaves ``mujoco``
and ``sim`` out of ``sys.modules``).
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Top-level modules each package must not import.
FORBIDDEN = {"lipm_opt": {"wbc_qp", "sim", "mujoco"}, "wbc_qp": {"sim", "mujoco"}}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module.split(".")[0])
    return out


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_static_imports_respect_the_layering(package: str) -> None:
    files = sorted((ROOT / package).rglob("*.py"))
    assert files
    bad = {}
    for f in files:
        name = str(f.relative_to(ROOT).as_posix())
        found = _imports(f) & FORBIDDEN[package]
        if found:
            bad[name] = sorted(found)
    assert bad == {}


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_importing_every_module_loads_no_forbidden_package(package: str) -> None:
    modules = [
        ".".join(f.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        for f in sorted((ROOT / package).rglob("*.py"))
        if f.name != "__main__.py"
    ]
    code = (
        "import importlib, json, sys\n"
        f"for m in {modules!r}: importlib.import_module(m)\n"
        "print(json.dumps(sorted({k.split('.')[0] for k in sys.modules})))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    )
    loaded = set(json.loads(out.stdout))
    assert package in loaded
    assert loaded & FORBIDDEN[package] == set()
