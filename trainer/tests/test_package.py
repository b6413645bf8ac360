"""The package layout and entry point work."""

import argparse
import subprocess
import sys

from gesticulate_trainer.cli import build_parser


def test_cli_lists_subcommands():
    parser = build_parser()
    (subparsers,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    commands = set(subparsers.choices)
    assert commands == {"synth-corpus", "prepare", "inspect", "features", "train", "eval", "export"}
    help_text = parser.format_help()
    for command in commands:
        assert command in help_text, f"--help does not list {command}"


def test_entry_point_help_runs():
    result = subprocess.run(
        [sys.executable, "-m", "gesticulate_trainer.cli", "--help"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0
    assert "gesticulate-train" in result.stdout
