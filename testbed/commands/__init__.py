"""CLI subcommands: each module has ``register(subparsers)`` that adds its
parsers and sets ``func`` (called with the parsed namespace, returns an exit code)."""

import argparse

FORCE_HELP = "replace --out if the testbed wrote it (docs/design.md, \"The run directory\")"
"""The help of every ``--force``: the rule of ``testbed.run.recorder``."""


FORMAT_HELP = ("figure formats, comma-separated: png (always written), pdf, svg (vector copies "
               "beside each PNG)")
"""The help of every ``--format`` (``testbed.figures.style.use_formats``, chosen in
``testbed.cli.main``)."""


def out_path(text: str) -> str:
    """The ``type`` of every ``--out``: a path, never an empty one (which would mean no --out)."""
    if not text:
        raise argparse.ArgumentTypeError("must not be empty: give a path, or leave --out out "
                                         "for the default")
    return text


def print_study(out, runs: int) -> int:
    """What a study command prints when it is done (docs/cameras.md "The calibration study", "The
    localization study"): its table, where its files are, and its report page, written here;
    exit code 0."""
    from pathlib import Path

    from testbed.report import write_report  # the report's libraries only when a study ends

    out = Path(out)
    print((out / "study.md").read_text())
    print(f"table {out / 'study.csv'}, plots {out / 'study.png'} ({runs} runs)")
    print(f"report: {write_report(out)}")
    return 0


def add_format_option(parser) -> None:
    """``--format`` on a command that writes figures."""
    parser.add_argument("--format", default="png", metavar="FORMATS", help=FORMAT_HELP)


def add_batch_options(parser, what: str) -> None:
    """The options of a study on the batch engine (``testbed.studies.sweep``): where its runs go
    and how a results table of ``what`` ("sweep", "comparison") is finished."""
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="an existing Dask scheduler, e.g. tcp://127.0.0.1:8786 (default: "
                             "an embedded LocalCluster)")
    parser.add_argument("--workers", type=int, metavar="N",
                        help="worker processes of the embedded cluster (default: one per CPU; "
                             "1 runs in this process)")
    parser.add_argument("--resume", action="store_true",
                        help=f"finish the {what} in --out: skip every point already in its "
                             "table (a changed spec is refused)")
    parser.add_argument("--retry-errors", action="store_true",
                        help="like --resume, and run again the points whose rows have status "
                             "error, replacing those rows")


def tally(verdicts: dict[str, int], statuses: dict[str, int]) -> str:
    """The closing count of a study's runs, leading with their verdicts in a word
    (``testbed.studies.sweep_points.counts``), held and lost first, then their statuses:
    "12 held, 3 lost, 1 diverged; statuses: 15 completed, 1 diverged" (docs/design.md "Faults
    and statuses"); "none" when no run was."""
    if not statuses:
        return "none"
    order = [w for w in ("held", "lost") if w in verdicts] + sorted(
        w for w in verdicts if w not in ("held", "lost"))
    lead = ", ".join(f"{verdicts[w]} {w}" for w in order) or "no verdict"
    return f"{lead}; statuses: " + ", ".join(f"{n} {s}" for s, n in sorted(statuses.items()))
