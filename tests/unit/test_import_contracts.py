"""The import contracts of pyproject.toml bite (docs/architecture.md): on a copy of the
product, ``lint-imports`` keeps every contract, and one ``import sitl`` added to a guidance
module breaks the contract that keeps the guidance free of the simulator."""

import ast
import shutil
import subprocess
import sys
from pathlib import Path

from helpers import REPO_ROOT

PACKAGES = ("contract", "guidance", "aircraft", "sitl")
GUIDANCE_CONTRACT = "The guidance runs without the simulator: no sitl, aircraft, JSBSim or Rerun"


def product_copy(tmp_path: Path) -> Path:
    """The product's packages and pyproject.toml, copied to ``tmp_path``."""
    for name in PACKAGES:
        shutil.copytree(REPO_ROOT / name, tmp_path / name, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(REPO_ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    return tmp_path


def lint_imports(root: Path) -> subprocess.CompletedProcess:
    """``lint-imports`` run on the copy at ``root`` (its packages first on the path)."""
    command = [str(Path(sys.executable).with_name("lint-imports")), "--no-cache", "--config", "pyproject.toml"]
    return subprocess.run(command, cwd=root, env={"PYTHONPATH": str(root), "PATH": ""}, capture_output=True,
                          text=True, timeout=300, check=False)


def test_the_product_keeps_every_import_contract(tmp_path):
    result = lint_imports(product_copy(tmp_path))
    assert result.returncode == 0, result.stdout[-3000:]
    assert "0 broken" in result.stdout


def test_a_guidance_module_that_imports_sitl_breaks_the_lint(tmp_path):
    root = product_copy(tmp_path)
    law = root / "guidance" / "law" / "se2.py"
    law.write_text(law.read_text() + "\nimport sitl  # the violation\n")
    result = lint_imports(root)
    assert result.returncode == 1
    assert f"{GUIDANCE_CONTRACT} BROKEN" in " ".join(result.stdout.split())
    assert "guidance.law.se2 -> sitl" in result.stdout


#: The packages the project loads with importlib when first needed, each in one module
#: (docs/architecture.md, "Imports"); the command line's table loads the project's own
#: command modules through a variable.
LOADED_BY = {
    "rerun": "sitl/viewer/sdk.py",
    "ray": "sitl/campaign/ray_cluster.py",
    "pymavlink": "guidance/guide/links.py",  # its mavutil, for links other than UDP
}


def importlib_loads(path: Path) -> list[str]:
    """The top-level package of every ``importlib.import_module("...")`` with a literal name."""
    return [str(node.args[0].value).split(".")[0] for node in ast.walk(ast.parse(path.read_text()))
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
            and node.func.attr == "import_module" and node.args and isinstance(node.args[0], ast.Constant)]


def test_slow_packages_are_loaded_by_name_in_one_module_each():
    found: dict[str, set[str]] = {}
    for package in PACKAGES:
        for path in sorted((REPO_ROOT / package).rglob("*.py")):
            for loaded in importlib_loads(path):
                found.setdefault(loaded, set()).add(str(path.relative_to(REPO_ROOT)))
    assert {name: found.get(name) for name in LOADED_BY} == {name: {where} for name, where in LOADED_BY.items()}
    assert set(found) <= set(LOADED_BY)  # nothing else is loaded by name: the CLI table goes through a variable
