"""``testbed check``: validate a scenario without running it, or print the JSON Schemas.

``testbed check NAME|FILE [--set KEY=VALUE ...] [--seed N]`` validates the scenario whole (every
table, every key; docs/design.md "Settings"), builds its world (the truth, the start formation,
the camera coverage), closes it again and prints the resolved scenario as TOML.
``testbed check --schema [scenario|sweep]`` prints the JSON Schema of scenario or sweep files.
"""

from __future__ import annotations

import json

import tomli_w

from testbed.errors import UsageError
from testbed.run.rundir import provenance
from testbed.run.world import build_world
from testbed.settings.scenario import load_scenario, resolved_table
from testbed.settings.schema import scenario_schema
from testbed.studies.sweep_spec import sweep_schema

SCHEMAS = {"scenario": scenario_schema, "sweep": sweep_schema}


def _check(args) -> int:
    if args.schema is not None:
        print(json.dumps(SCHEMAS[args.schema](), indent=2))
        return 0
    if args.scenario is None:
        raise UsageError("give a scenario (a shipped name or a TOML file), or --schema")
    scn = load_scenario(args.scenario, args.set or [], args.seed)
    with build_world(scn):
        pass
    print(tomli_w.dumps(resolved_table(scn, provenance())), end="")
    return 0


def register(sub) -> None:
    p = sub.add_parser("check", help="validate a scenario without running it (or print schemas)")
    p.add_argument("scenario", nargs="?", help="a shipped scenario name or a TOML file")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a scenario field by dotted key, e.g. strategy.d_min=0.4")
    p.add_argument("--seed", type=int, help="replace the scenario's seed")
    p.add_argument("--schema", nargs="?", const="scenario", choices=sorted(SCHEMAS),
                   help="print the JSON Schema of scenario (default) or sweep files")
    p.set_defaults(func=_check)
