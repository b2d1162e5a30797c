"""Every error class of the package derives from ``TrifingerHrlError``, the one the
command line catches (read from the source, so a new class cannot be forgotten)."""

import ast
from pathlib import Path

from cli_helpers import assert_bad_input, cli
from trifinger_hrl.errors import TrifingerHrlError

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "trifinger_hrl"


def _error_classes() -> dict[str, list[str]]:
    """``class …Error`` of every module → the names of its bases."""
    found = {}
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef) and node.name.endswith("Error"):
                found[node.name] = [b.id for b in node.bases if isinstance(b, ast.Name)]
    return found


def test_every_error_class_derives_from_the_package_base():
    classes = _error_classes()
    assert len(classes) >= 15

    def derives(name: str) -> bool:
        bases = classes[name]
        return "TrifingerHrlError" in bases or any(b in classes and derives(b) for b in bases)

    assert [n for n in classes if n != "TrifingerHrlError" and not derives(n)] == []


def test_the_base_keeps_the_builtin_error_it_refines():
    from trifinger_hrl.experiments.sweep_records import DamagedRecordError
    from trifinger_hrl.platform.factory import PlatformUnavailableError
    from trifinger_hrl.task import InvalidTrajectoryError

    assert issubclass(InvalidTrajectoryError, TrifingerHrlError)
    assert issubclass(InvalidTrajectoryError, ValueError)
    assert issubclass(PlatformUnavailableError, RuntimeError)
    assert issubclass(DamagedRecordError, TrifingerHrlError)


def test_the_cli_reports_a_package_error_in_one_line(tmp_path):
    missing = tmp_path / "none.json"
    assert_bad_input(cli("arena-map", str(missing)), "none.json")
    assert_bad_input(cli("compare", "--base", str(missing), "--new", str(missing)), "none.json")
