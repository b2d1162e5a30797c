"""docs/commands.md's reference is the parser's: a test that fails when it is stale."""

import pytest

from cli_helpers import REPO, run
from trifinger_hrl.cli import build_parser
from trifinger_hrl.cli_reference import (
    BEGIN,
    END,
    StaleReferenceError,
    _subcommands,
    reference_markdown,
    updated_page,
)

PAGE = REPO / "docs" / "commands.md"


def test_the_commands_page_holds_the_current_reference():
    text = PAGE.read_text()
    assert updated_page(text, reference_markdown()) == text, (
        "docs/commands.md is stale: run python -m trifinger_hrl.cli_reference docs/commands.md"
    )


def test_the_page_stays_short():
    assert len(PAGE.read_bytes()) <= 15_000


def test_the_reference_lists_every_command_with_its_help_and_flags():
    reference = reference_markdown()
    parser = build_parser()
    (subcommands,) = [a for a in parser._actions if hasattr(a, "choices") and a.choices]
    leaves = _subcommands(parser)
    assert {name.split()[0] for name, _, _ in leaves} == set(subcommands.choices)
    assert {"bench tick", "capacity margins", "regrasp-table build"} <= {n for n, _, _ in leaves}
    for name, help_text, sub in leaves:
        assert f"# {help_text}\ntrifinger-hrl {name} " in reference, name
        for action in sub._actions:
            for flag in action.option_strings:
                if flag.startswith("--") and flag != "--help":
                    assert flag in reference, (name, flag)
    # a flag added to the parser changes the reference
    parser._subparsers._group_actions[0].choices["demo"].add_argument("--brand-new-flag")
    assert "--brand-new-flag" in reference_markdown(parser)


def test_a_page_without_the_markers_is_refused(tmp_path):
    with pytest.raises(StaleReferenceError, match="markers"):
        updated_page("# Commands\n", "x")
    with pytest.raises(StaleReferenceError):
        updated_page(f"{END}\n{BEGIN}\n", "x")
    page = tmp_path / "commands.md"
    page.write_text(f"intro\n{BEGIN}\nSTALE-LINE\n{END}\nrest\n")
    done = run(".venv/bin/python", "-m", "trifinger_hrl.cli_reference", str(page))
    assert done.returncode == 0, done.stderr
    text = page.read_text()
    assert "STALE-LINE" not in text and text.startswith("intro\n")
    assert text.endswith(f"{END}\nrest\n")
    assert "trifinger-hrl demo" in text
