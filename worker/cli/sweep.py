"""``hne sweep``: make a sweep through a running API (``--set FIELD=a,b,c`` sweeps a field,
``--set FIELD=a`` sets it for every point; ``--check`` shows the points and the cost only).
``hne sweeps`` (worker/cli/sweeps.py) lists and controls them."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from worker.cli.common import fail, parse_value, read_mapping, set_dotted, with_client


def register(verbs) -> None:
    sweep = verbs.add_parser("sweep", help="make a sweep of runs through a running API")
    sweep.add_argument("--api", help="the API's base URL (default $HNE_API_URL)")
    sweep.add_argument("--preset")
    sweep.add_argument("--config", type=Path, help="a JSON or YAML file of config fields")
    sweep.add_argument("--set", action="append", default=[], metavar="FIELD=A[,B...]",
                       help="with several values, a swept field (--set hyper.z_dim=4,8,16); "
                       "with one, a field every point has")
    sweep.add_argument("--draw", action="append", default=[], metavar="FIELD=LOW:HIGH[:log]"
                       "[:int]", help="a random sweep's field, drawn from LOW to HIGH")
    sweep.add_argument("--samples", type=int, help="a random sweep: how many points to draw")
    sweep.add_argument("--sweep-seed", type=int, default=0, help="a random sweep's seed")
    sweep.add_argument("--seeds", type=int, default=3, help="runs per point (default 3)")
    sweep.add_argument("--max-frames", type=int, help="each run's training frames")
    sweep.add_argument("--max-generations", type=int, help="each run's generations")
    sweep.add_argument("--parallel", type=int, default=4, help="runs playing at once")
    sweep.add_argument("--max-hours", type=float, help="refuse if estimated to take longer")
    sweep.add_argument("--max-total-frames", type=int, help="refuse if its runs add up to "
                       "more training frames")
    sweep.add_argument("--name")
    sweep.add_argument("--tag", action="append", default=[])
    sweep.add_argument("--check", action="store_true", help="show the points and the cost; "
                       "make nothing")
    sweep.set_defaults(run=run)


def _draw(text: str) -> dict[str, Any]:
    field, _, spec = text.partition("=")
    low, _, rest = spec.partition(":")
    high, *flags = rest.split(":")
    if not field or not low or not high or set(flags) - {"log", "int"}:
        raise ValueError(f"--draw {text}: expected FIELD=LOW:HIGH[:log][:int]")
    return {"field": field, "low": float(low), "high": float(high),
            "scale": "log" if "log" in flags else "linear", "integer": "int" in flags}


def request(args: argparse.Namespace) -> dict[str, Any]:
    """The SweepCreate body the flags describe."""
    config: dict[str, Any] = read_mapping(args.config) if args.config else {}
    fields = []
    for item in args.set:
        key, _, value = item.partition("=")
        # A whole JSON value (a list: hyper.hidden_sizes=[16,16]) is one value, not a sweep.
        whole = parse_value(value)
        values = [whole] if isinstance(whole, list | dict) else [
            parse_value(v) for v in value.split(",")]
        if len(values) > 1:
            fields.append({"field": key, "values": values})
        else:
            set_dotted(config, key, values[0])
    fields += [_draw(item) for item in args.draw]
    body = {"name": args.name, "preset": args.preset, "config": config or None,
            "fields": fields, "mode": "random" if args.draw or args.samples else "grid",
            "samples": args.samples, "sweep_seed": args.sweep_seed, "seeds": args.seeds,
            "max_frames": args.max_frames, "max_generations": args.max_generations,
            "parallel": args.parallel, "max_hours": args.max_hours,
            "max_total_frames": args.max_total_frames, "tags": args.tag}
    return {k: v for k, v in body.items() if v is not None}


def _print_estimate(estimate: dict) -> None:
    wall = estimate["wall_s"]
    print(f"{estimate['points']} points × seeds = {estimate['runs']} runs, "
          f"{estimate['total_frames']:,} training frames; "
          + (f"about {wall / 3600:.1f} h on {estimate['workers']} worker(s)"
             if wall is not None else "wall time unknown"))
    for warning in estimate["warnings"]:
        print(f"warning: {warning}")


def run(args: argparse.Namespace) -> int:
    try:
        body = request(args)
    except ValueError as exc:
        return fail(str(exc))
    if not body["fields"]:
        return fail("nothing to sweep: give a field several values (--set FIELD=A,B) or a "
                    "range (--draw FIELD=LOW:HIGH)")

    def create(client) -> int:
        answer = client.sweep(body, check=args.check)
        for point in answer["points"]:
            print(f"point {point['index']}: "
                  + ", ".join(f"{k}={v}" for k, v in point["values"].items()))
        _print_estimate(answer["estimate"])
        if not args.check:
            print(f"sweep {answer['id']}: {answer['name']} ({answer['status']}); "
                  f"see {client.url}/#/sweeps/{answer['id']}")
        return 0

    return with_client(args.api, create)
