"""The import rules: offboard and sitl meet only in protocol; planning is pure."""

import ast
from pathlib import Path

import pytest
from importlinter.cli import lint_imports

ROOT = Path(__file__).resolve().parents[2]


def imported_packages(folder: str) -> dict[str, set[str]]:
    """Top-level package of every import in each file under ``folder``."""
    found = {}
    for path in (ROOT / folder).rglob("*.py"):
        names = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                names.add(node.module)
        found[str(path.relative_to(ROOT))] = names
    return found


@pytest.mark.parametrize(
    ("folder", "forbidden"),
    [
        ("offboard", {"sitl"}),
        ("sitl", {"offboard"}),
        ("protocol", {"offboard", "sitl"}),
        (
            "offboard/planning",
            {"protocol", "sitl", "pymavlink", "cflib", "rerun", "socket"},
        ),
    ],
)
def test_forbidden_imports(folder, forbidden):
    """No file of ``folder`` imports a forbidden package."""
    files = imported_packages(folder)
    assert len(files) > 5, folder  # the folder's modules were found
    for path, names in files.items():
        tops = {n.split(".")[0] for n in names}
        assert not tops & forbidden, f"{path} imports {sorted(tops & forbidden)}"


def test_the_checker_sees_imports():
    """The walker finds this project's own imports (so the rule is not vacuous)."""
    planning = imported_packages("offboard/planning")
    assert any("offboard.mission.model" in names for names in planning.values())


def test_import_contracts_hold(capsys, monkeypatch):
    """import-linter's contracts in pyproject.toml (layers, independence) are kept.

    Indirect imports count too, so a helper that smuggles MAVLink into the
    planner through a third module breaks this as well.
    """
    monkeypatch.chdir(ROOT)
    code = lint_imports(config_filename=str(ROOT / "pyproject.toml"), no_cache=True)
    out = capsys.readouterr().out
    assert code == 0, out
    assert "4 kept, 0 broken" in out, out
