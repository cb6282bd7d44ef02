"""``testbed assets``: write the shipped asset files from the parameters they are made of, or
check them (``--check``); assets/README.md says what each file is."""

from __future__ import annotations

import tempfile
from pathlib import Path

__all__ = ["write_assets", "differences"]

README = "README.md"


def write_assets(directory: str | Path) -> list[Path]:
    """Write every file that assets/ ships into ``directory``: the URDF of the ``MSRV1`` defaults
    and the marker quad and textures the PyBullet renderer loads."""
    from testbed.arena.assets import write_shipped_urdf
    from testbed.cameras.bullet import write_shipped_markers

    return write_shipped_urdf(directory) + write_shipped_markers(directory)


def differences(directory: Path) -> list[str]:
    """One line for each file of ``directory`` that ``write_assets`` would not leave as it is:
    missing, different, or not written by it (the hand-written README aside)."""
    with tempfile.TemporaryDirectory(prefix="lcs-assets-") as tmp:
        expected = {path.name: path.read_bytes() for path in write_assets(tmp)}
    present = ({path.name for path in directory.iterdir() if path.is_file()} - {README}
               if directory.is_dir() else set())
    lines = [f"{name}: missing" for name in sorted(expected.keys() - present)]
    lines += [f"{name}: differs from what the parameters give" for name in sorted(expected)
              if name in present and (directory / name).read_bytes() != expected[name]]
    lines += [f"{name}: not written by 'testbed assets'"
              for name in sorted(present - set(expected))]
    return lines


def _assets(args) -> int:
    from testbed.arena.assets import shipped_assets

    directory = Path(args.dir) if args.dir else shipped_assets()
    if args.check:
        lines = differences(directory)
        for line in lines:
            print(f"{directory / line}")
        if lines:
            print(f"testbed assets: {len(lines)} file(s) of {directory} out of date; "
                  "run 'testbed assets' to write them")
            return 1
        print(f"{directory}: every shipped file matches its parameters")
        return 0
    directory.mkdir(parents=True, exist_ok=True)
    written = write_assets(directory)
    print(f"{directory}: wrote {len(written)} files")
    for line in differences(directory):
        print(f"{directory / line}; remove it by hand if nothing needs it")
    return 0


def register(sub) -> None:
    p = sub.add_parser("assets", help="write the shipped URDF, marker quad and textures "
                       "from their parameters (--check: only compare)")
    p.add_argument("--check", action="store_true",
                   help="exit 1 if a shipped file differs from what its parameters give")
    p.add_argument("--dir", help="folder to write or check (default: the shipped assets/)")
    p.set_defaults(func=_assets)
