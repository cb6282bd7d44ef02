"""What the CLI tests check of a command: its exit code and stderr, that an error is one line
naming what it should, and which files a command left (docs/design.md "Settings")."""

from __future__ import annotations

from pathlib import Path

from testbed.cli import main


def cli(argv, capsys) -> tuple[int, str]:
    """(exit code, stderr) of ``testbed ARGV``; an argument error's SystemExit is its code."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as stop:
        code = stop.code
    return code, capsys.readouterr().err


def one_line(err: str, *words: str) -> None:
    """``err`` is one line holding every one of ``words``."""
    assert len(err.strip().splitlines()) == 1, err
    for word in words:
        assert word in err, err


def tree(root: Path) -> set[str]:
    """Every path below ``root``, relative to it, in POSIX form."""
    return {p.relative_to(root).as_posix() for p in root.rglob("*")}
