"""The package layout and entry point work."""

import subprocess
import sys

from gesticulate_trainer.cli import build_parser


def test_cli_lists_subcommands():
    help_text = build_parser().format_help()
    assert "features" in help_text


def test_entry_point_help_runs():
    result = subprocess.run(
        [sys.executable, "-m", "gesticulate_trainer.cli", "--help"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0
    assert "gesticulate-train" in result.stdout
