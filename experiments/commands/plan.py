"""`sweep plan CONFIG`: validate an experiment and print its expanded point table without running it."""

from __future__ import annotations

import argparse

from rich.markup import escape
from rich.table import Table

from ..overrides import parse_sets


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plan", help="print the expanded points of an experiment", description=__doc__)
    p.add_argument("config", help="experiment YAML file")
    p.add_argument("--profile", metavar="P", help="apply the experiment's profile P")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="PATH=VALUE",
                   help="override an experiment key (scene.<path> for a scene key); repeatable")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from ..config import load_plan
    from ..progress import fmt, make_console

    plan = load_plan(args.config, profile=args.profile, sets=parse_sets(args.sets))
    console = make_console(stderr=False)
    shape = " x ".join(f"{'+'.join(d.aliases)}({d.size})" for d in plan.dims)
    console.print(f"[bold]{plan.name}[/]{f' (profile {plan.profile})' if plan.profile else ''}: {shape} = "
                  f"{len(plan.points)} points; scene {plan.scene_file or 'inline'}; out {plan.default_out()}",
                  highlight=False)
    paths = {ax.alias: ax.path for ax in plan.experiment.sweep}
    for d in plan.dims:
        for a in d.aliases:
            console.print(escape(f"  {a}: {paths.get(a, 'objects.*.sampling.seed')} [{d.units[a]}] = "
                                 f"{', '.join(fmt(v) for v in d.values[a])}"), highlight=False)
    for w in plan.warnings:
        console.print(f"[yellow]scene warning:[/] {escape(w)}", highlight=False)
    t = Table()
    t.add_column("#", justify="right")
    for a in plan.aliases:
        t.add_column(a, justify="right")
    t.add_column("point")
    t.add_column("expect")
    for i, p in enumerate(plan.points):
        t.add_row(str(i), *[escape(fmt(p.values[a])) for a in plan.aliases], p.key, "diverge" if p.expected else "")
    console.print(t)
    return 0
