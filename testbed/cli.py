"""The ``testbed`` console script (also ``python -m testbed``).

At its top this module imports only the standard library and ``testbed.os_signals``: ``main``
installs the signal handling before it imports the commands, so that a Ctrl-C while they are
still importing is one line and exit 130 like a later one (``testbed.os_signals``).
"""

from __future__ import annotations

import argparse
import importlib
import re
import signal
import sys

from testbed.os_signals import Interrupted, interruptible

COMMAND_MODULES = ("check", "run", "groundtruth", "sweep", "compare", "cameras", "calibrate",
                   "report", "assets", "ros2")
"""Modules of ``testbed.commands`` whose ``register`` adds subcommands, in help order."""


class DefaultsFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Every option's help ends with its default, as argparse writes it, unless the help says
    its default itself ("(default ..." in it) or there is none to show (None, False)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if re.search(r"\(default\b", text) or action.default in (None, False,
                                                                argparse.SUPPRESS):
            return text
        return super()._get_help_string(action)


VERBOSE_HELP = ("more diagnostics on stderr: -v the testbed's debug messages, -vv also every "
                "library's (testbed.logs); before or after the command")


class OneLineParser(argparse.ArgumentParser):
    """Argument errors as one line on stderr and exit code 2, like every other CLI error;
    defaults shown by ``DefaultsFormatter``; ``-v`` taken before or after the command."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", DefaultsFormatter)
        super().__init__(*args, **kwargs)
        # after the command: SUPPRESS, so a command's parser never resets the count given
        # before it
        self.add_argument("-v", "--verbose", action="count", default=argparse.SUPPRESS,
                          help=VERBOSE_HELP)

    def error(self, message: str):
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    from testbed import __version__

    parser = OneLineParser(
        prog="testbed",
        description="Robot teams tracking coherent structures in flows (Hsieh et al., ICRA 2012).",
    )
    parser.add_argument("--version", action="version", version=f"lcs-testbed {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    for name in COMMAND_MODULES:
        importlib.import_module(f"testbed.commands.{name}").register(sub)
    return parser


def _use_formats(text: str) -> None:
    """Choose the figure formats of ``--format`` (matplotlib only when asked for)."""
    from testbed.errors import UsageError
    from testbed.figures.style import use_formats

    try:
        use_formats(text)
    except ValueError as err:
        raise UsageError(str(err)) from None


def _reported_errors() -> tuple[type[Exception], ...]:
    """The errors a command reports as one line and exit 2, imported only once ``main``'s
    signal handling is in place (module docstring): the testbed's bad input (``InputError``,
    docs/design.md "Errors"), a tracker plug-in that does not load (``robots/`` cannot import
    the testbed, so its ``PluginError`` is caught here by name) and OSError (a full disk)."""
    from robots.trackers import PluginError
    from testbed.errors import InputError

    return InputError, PluginError, OSError


def configure_logs(verbosity: int) -> None:
    """``testbed.logs.configure``, imported once ``main``'s signal handling is in place."""
    from testbed.logs import configure

    configure(verbosity)


def main(argv: list[str] | None = None) -> int:
    """Run one command. Bad input or an operating-system error (a full disk): one line and
    exit 2. SIGINT or SIGTERM, from the first import of a command on: one line and exit 130
    or 143. Either way every output in progress removed its temporary files first
    (``testbed.run.recorder``, ``testbed.os_signals``)."""
    command = "testbed"
    with interruptible():
        try:
            reported = _reported_errors()
            try:
                parser = build_parser()
                args = parser.parse_args(argv)
                configure_logs(getattr(args, "verbose", 0))
                if not getattr(args, "func", None):
                    parser.print_help()
                    return 2
                command = f"testbed {args.command}"
                from testbed.run.recorder import record_command  # what every output records

                record_command(sys.argv[1:] if argv is None else argv)
                if getattr(args, "format", "png") != "png":
                    _use_formats(args.format)
                return int(args.func(args) or 0)
            except reported as err:
                print(f"{command}: error: {err}", file=sys.stderr)
                return 2
        except KeyboardInterrupt as err:
            stop = err if isinstance(err, Interrupted) else Interrupted(signal.SIGINT)
            print(f"{command}: interrupted ({stop.signum.name})", file=sys.stderr)
            return stop.exit_code


if __name__ == "__main__":
    sys.exit(main())
