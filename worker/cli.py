"""The ``hne`` command line. Each verb imports what it needs when it runs, so ``hne --help``
stays instant and no verb pays for another's dependencies.

Longer than most modules because it holds the one parser of every verb, beside the small
function that runs each (those that talk to a running API are in ``cli_runs.py``): reading
the flags and their verb together is what a reader of a command line wants."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

from worker.evolution.registry import ALGORITHMS

# Flag name → config field (nested with dots) for `hne evolve`.
_EVOLVE_FLAGS: dict[str, tuple[str, type, str]] = {
    "algorithm": ("algorithm", str, ", ".join(f"{s.name} ({s.title})"
                                              for s in ALGORITHMS.values())),
    "encoding": ("encoding", str, "direct (DNE) or hyper (HNE, a hypernetwork)"),
    "z_dim": ("hyper.z_dim", int, "HNE: length of each chunk's embedding"),
    "hyper_chunk": ("hyper.chunk_size", int, "HNE: weights generated per embedding"),
    "z_mutation_prob": ("hyper.z_mutation_prob", float, "HNE: chance a mutation touches z"),
    "seed": ("seed", int, "the run's seed"),
    "population": ("population_size", int, "N, individuals per generation"),
    "truncation": ("truncation", int, "T, parents are drawn from the top T"),
    "sigma": ("sigma", float, "mutation power"),
    "es_sigma": ("es.sigma", float, "ES: noise std of the mirrored perturbations"),
    "es_learning_rate": ("es.learning_rate", float, "ES: Adam's step size"),
    "elite_candidates": ("elite_candidates", int, "C, candidates re-evaluated for the elite"),
    "validation_episodes": ("validation_episodes", int, "E, episodes per elite candidate"),
    "episodes": ("episodes_per_individual", int, "episodes per individual's fitness"),
    "test_episodes": ("test_episodes", int, "episodes to test the final elite on"),
    "generations": ("max_generations", int, "stop after this many generations"),
    "max_frames": ("max_frames", int, "stop once this many training frames are used"),
    "chunk_size": ("chunk_size", int, "individuals per evaluation chunk"),
    "eval_slots": ("eval_slots", int, "episodes simulated side by side"),
    "device": ("device", str, "cpu or cuda for the batched forward"),
    "max_episode_frames": ("env.max_episode_frames", int, "cut episodes after this many frames"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hne", description="HNE Lab: deep neuroevolution.")
    verbs = parser.add_subparsers(dest="verb", required=True)

    evolve = verbs.add_parser("evolve", help="run a whole evolution in this process")
    evolve.add_argument("--env", help="environment id (see `hne envs`)")
    evolve.add_argument("--preset", help="start from a named preset (see `hne presets`)")
    evolve.add_argument("--config", type=Path, help="a JSON or YAML file of config fields")
    evolve.add_argument("--sticky", action="store_true", help="Atari: sticky actions")
    for flag, (_field, kind, text) in _EVOLVE_FLAGS.items():
        evolve.add_argument(f"--{flag.replace('_', '-')}", dest=flag, type=kind, help=text)
    evolve.add_argument("--out", type=Path, help="directory for the results (required)")
    evolve.add_argument("--resume", action="store_true", help="continue the run saved in --out")
    evolve.add_argument("--dry-run", action="store_true",
                        help="print the full config and the expected cost, run nothing")
    evolve.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    evolve.add_argument("--quiet", action="store_true", help="no progress table")

    replay = verbs.add_parser("replay", help="decode an elite and run it")
    replay.add_argument("file", type=Path, help="an elite.json written by evolve or the API")
    replay.add_argument("--episodes", type=int, help="episodes to run (default: all recorded)")
    replay.add_argument("--seeds", help="comma-separated episode seeds to use")
    replay.add_argument("--base-seed", type=int, help="derive fresh episode seeds from this")

    verbs.add_parser("presets", help="list the presets")
    verbs.add_parser("envs", help="list the supported environments")

    db = verbs.add_parser("db", help="database schema")
    db.add_argument("action", choices=["upgrade"], help="upgrade: apply the migrations")

    up = verbs.add_parser("up", help="run the whole system here: embedded Redis, SQLite, the "
                          "API and one worker per core")
    up.add_argument("--port", type=int, default=8000)
    up.add_argument("--host", default="127.0.0.1")
    up.add_argument("--workers", type=int, help="default: one per core")
    up.add_argument("--bf16-workers", type=int, default=0,
                    help="also start this many `worker --numerics bf16` (a CPU with AMX)")

    work = verbs.add_parser("worker", help="run one queue worker (REDIS_URL, DATABASE_URL)")
    work.add_argument("--redis-url", help="default: $REDIS_URL")
    work.add_argument("--database-url", help="default: $DATABASE_URL or ./data/hne.db")
    work.add_argument("--name", help="a slot name (default: the host); each process adds its "
                      "pid and a random tag, so that a restart is a new incarnation")
    work.add_argument("--burst", action="store_true", help="quit when the queue is empty")
    work.add_argument("--numerics", choices=["pinned", "bf16"],
                      help="process profile: pinned (default) runs legacy and fp32 runs; bf16 "
                      "(a CPU with AMX) runs only bf16 runs, from their own queue")

    serve = verbs.add_parser("serve", help="run the REST API (migrates the database first)")
    serve.add_argument("--host", default="127.0.0.1")
    serve.add_argument("--port", type=int, default=8000)
    serve.add_argument("--workers", type=int, default=1,
                       help="API processes sharing the port; each has its own change feed "
                       "(backend/feed.py) and sees every change")

    runs = verbs.add_parser("runs", help="talk to a running API (HNE_API_URL, HNE_API_TOKEN)")
    runs.add_argument("--api", help="the API's base URL (default $HNE_API_URL or "
                      "http://127.0.0.1:8000)")
    actions = runs.add_subparsers(dest="action", required=True)
    submit = actions.add_parser("submit", help="submit a run")
    submit.add_argument("--preset")
    submit.add_argument("--config", type=Path, help="a JSON or YAML file of config fields")
    submit.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                        help="one config field, e.g. --set sigma=0.02 --set env.id=Acrobot-v1")
    submit.add_argument("--name")
    submit.add_argument("--group")
    submit.add_argument("--tag", action="append", default=[])
    submit.add_argument("--repeats", type=int, default=1)
    listing = actions.add_parser("list", help="list runs")
    listing.add_argument("--name", dest="q", help="runs whose name contains this, any case")
    for key in ("status", "env", "algorithm", "encoding", "group", "tag"):
        listing.add_argument(f"--{key}")
    listing.add_argument("--limit", type=int, default=50)
    listing.add_argument("--archived", choices=("false", "true", "any"),
                         help="archived runs: hidden (false, the default), only, or any")
    for action in ("show", "cancel", "pause", "resume", "clone"):
        actions.add_parser(action, help=f"{action} a run").add_argument("id", type=int)
    download = actions.add_parser("download", help="download an elite (for hne replay)")
    download.add_argument("id", type=int)
    download.add_argument("--generation", type=int, help="default: the latest")
    download.add_argument("--out", type=Path, help="default: run-ID-elite.json")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    try:
        return {"evolve": _evolve, "replay": _replay, "presets": _presets, "envs": _envs,
                "db": _db, "serve": _serve, "runs": _runs,
                "worker": _worker, "up": _up}[args.verb](args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # `hne runs list | head -1`: the reader stopped reading, which is no error of ours.
        # Python's recipe (docs: "Note on SIGPIPE"): point stdout at devnull so that the
        # interpreter's own flush at exit does not fail again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


def _describe_cost(config) -> str:
    """The resolved config and what a generation of it costs (``hne evolve --dry-run``)."""
    from worker.evolution.cost import estimate

    cost = estimate(config)
    g = cost.generation_frames or 1
    rows = [("evaluation", cost.evaluation), ("validation", cost.validation)]
    lines = [config.model_dump_json(indent=2), "",
             f"C = {cost.elite_candidates} elite candidates x E = {cost.validation_episodes} "
             f"validation episodes; episode lengths {cost.basis}.",
             "per generation (generation 0's episode lengths):"]
    lines += [f"  {name:<11}{phase.episodes:>8,} episodes {phase.frames:>12,} frames "
              f"({phase.frames / g:.0%})" for name, phase in rows]
    lines.append(f"  {'total':<11}{cost.evaluation.episodes + cost.validation.episodes:>8,} "
                 f"episodes {cost.generation_frames:>12,} frames")
    lines.append(f"budget: {cost.generations:,} generation(s), about {cost.total_frames:,} "
                 f"training frames, then {cost.test.episodes:,} test episode(s) "
                 f"(~{cost.test.frames:,} frames). Wall time: not known here (the API times "
                 "it from its stored runs).")
    lines += [f"warning: {w}" for w in cost.warnings]
    return "\n".join(lines)


def fail(message: str) -> int:
    print(f"hne: error: {message}", file=sys.stderr)
    return 2


def _config_from_args(args: argparse.Namespace):
    from pydantic import ValidationError

    from worker.evolution.config import RunConfig, deep_merge
    from worker.evolution.presets import defaults_for_env, get_preset

    data: dict[str, Any] = {}
    if args.preset:
        data = get_preset(args.preset).config.model_dump()
    elif args.env:
        data = defaults_for_env(args.env)
    else:
        data = get_preset("cartpole-quick").config.model_dump()
    if args.config:
        data = deep_merge(data, read_mapping(args.config))
    overrides: dict[str, Any] = {}
    if args.env and args.preset:
        overrides["env"] = {"id": args.env}
    if args.sticky:
        overrides.setdefault("env", {})["sticky_actions"] = True
    for flag, (field, _kind, _text) in _EVOLVE_FLAGS.items():
        value = getattr(args, flag)
        if value is not None:
            set_dotted(overrides, field, value)
            if field in ("hyper.z_dim", "hyper.chunk_size"):
                overrides["hyper"]["sizing"] = "explicit"  # sizes given: H is not auto-sized
    try:  # as a new run stores it: every 'unset: auto' field given its value
        return RunConfig.model_validate(deep_merge(data, overrides)).resolved()
    except ValidationError as exc:
        raise ValueError(_format_validation(exc)) from None


def _format_validation(exc) -> str:
    from worker.evolution.config import config_errors

    lines = [f"{e['field'] or 'config'}: {e['message']}" for e in config_errors(exc)]
    return "invalid config:\n  " + "\n  ".join(lines)


def read_mapping(path: Path) -> dict[str, Any]:
    text = path.read_text()
    if path.suffix in (".yaml", ".yml"):
        import yaml

        data = yaml.safe_load(text)
    else:
        data = json.loads(text)
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping of config fields")
    return data


def _evolve(args: argparse.Namespace) -> int:
    import torch

    torch.set_num_threads(args.threads)
    from worker.evolution.config import RunConfig
    from worker.evolution.exceptions import EvolutionError
    from worker.evolution.registry import build_algorithm
    from worker.run_files import RunDirectory

    if args.dry_run:
        try:
            config = _config_from_args(args)
        except (ValueError, KeyError, OSError, EvolutionError) as exc:
            return fail(str(exc).strip("'\""))
        print(_describe_cost(config))
        return 0
    if args.out is None:
        return fail("--out: the directory for the results is required")
    out = RunDirectory(args.out)
    try:
        if args.resume:
            config = RunConfig.from_stored(json.loads(out.config_path.read_text()))
            state = build_algorithm(config).load_state(json.loads(out.state_path.read_text()))
            out.drop_reports_from(state.generation)
        else:
            config = _config_from_args(args)
            state = None
            out.start(config)
    except (ValueError, KeyError, OSError, EvolutionError) as exc:
        return fail(str(exc).strip("'\""))
    rerun = _in_profile_of(config.numerics, args)
    if rerun is not None:
        return rerun
    from worker.evolution import loop
    from worker.progress import Progress

    progress = Progress(config, quiet=args.quiet)
    try:
        evaluator = None
        if state is None:  # a fresh run: generation 0 probed first, as the queue's runs are
            from worker.evolution.evaluation import Evaluator
            from worker.evolution.loop import initial_state

            evaluator = Evaluator(config)
            state, probe = initial_state(evaluator, config, out.checkpoints)
            out.save_initial_policies(probe)
            from worker.evolution.sizes import parameter_counts, size_warnings

            relu = config.encoding == "hyper" and config.hyper.form == "relu"
            for warning in (size_warnings(config.encoding, *parameter_counts(config))
                            + probe.warnings(relu)):
                print(f"warning: {warning}", file=sys.stderr)
            if probe.mutation_steps is not None:
                print(probe.mutation_steps.describe(), file=sys.stderr)
        with progress:
            for report in loop.run(config, evaluator, state=state, on_state=out.save_state,
                                   on_progress=progress.playing,
                                   checkpoints=out.checkpoints):
                out.append(report, config)
                progress.add(report)
    except EvolutionError as exc:
        return fail(str(exc))
    progress.summary(out.root)
    return 0


def _replay(args: argparse.Namespace) -> int:
    import torch

    torch.set_num_threads(1)
    from worker.evolution import seeding
    from worker.evolution.elite_file import load_elite
    from worker.evolution.evaluation import Evaluator
    from worker.evolution.exceptions import EvolutionError

    try:
        document = load_elite(args.file.read_bytes())
        genome = document.genome_object()
    except (OSError, EvolutionError) as exc:
        return fail(str(exc))
    rerun = _in_profile_of(document.config.numerics, args)
    if rerun is not None:
        return rerun
    recorded: list[float] | None = None
    if args.seeds:
        seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    elif args.base_seed is not None:
        seeds = [seeding.env_seed(args.base_seed, "replay", e) for e in range(args.episodes or 10)]
    else:
        seeds = document.validation.seeds[: args.episodes or None]
        recorded = document.validation.returns[: len(seeds)]
    if args.episodes and len(seeds) > args.episodes:
        seeds = seeds[: args.episodes]
    evaluator = Evaluator(document.config, cache_bytes=0,
                          checkpoints=document.checkpoint_store())
    try:
        result = evaluator.evaluate([genome], [seeds])
    except EvolutionError as exc:
        return fail(str(exc))
    returns = result.returns[0]
    for seed, value in zip(seeds, returns, strict=True):
        print(f"episode seed {seed}: return {value:g}")
    mean = sum(returns) / len(returns)
    print(f"mean return {mean:g} over {len(returns)} episodes ({result.frames} frames)")
    if recorded is not None:
        from worker.numerics import numerics_profile, profile_differences

        differences = profile_differences(document.numerics, numerics_profile())
        for key, (then, now) in differences.items():
            print(f"note: recorded with {key} {then}, replayed with {now}: returns may differ")
        same = recorded == returns
        print("matches the recorded validation returns" if same
              else "DIFFERS from the recorded validation returns")
        return 0 if same else 1
    return 0


def _in_profile_of(numerics: str, args: argparse.Namespace) -> int | None:
    """Run this command again in a child of the process profile that ``numerics`` needs, and
    return its exit code; None when this process has that profile. torch chose its kernels
    when it loaded, so a process cannot change profile (worker/numerics.py)."""
    import subprocess

    from worker.numerics import process_mismatch, profile_environment

    wanted = process_mismatch(numerics)
    if wanted is None:
        return None
    print(f"numerics {numerics!r}: running under the {wanted} process profile", file=sys.stderr)
    return subprocess.call([sys.executable, "-m", "worker.cli", *args.argv],
                           env=profile_environment(wanted))


def _presets(args: argparse.Namespace) -> int:
    from worker.evolution.presets import PRESETS

    for preset in PRESETS.values():
        print(f"{preset.name:22s} {preset.description} {preset.validation_split}")
    return 0


def _envs(args: argparse.Namespace) -> int:
    from worker.evolution.environments import ENVIRONMENTS

    for spec in ENVIRONMENTS.values():
        action = f"{spec.action_size} actions" if spec.discrete else f"{spec.action_size}-d box"
        print(f"{spec.id:26s} {spec.family:16s} obs {spec.observation_shape!s:14s} {action}")
    return 0


def _db(args: argparse.Namespace) -> int:
    from backend.migrate import upgrade
    from backend.settings import get_settings

    url = get_settings().resolved_database_url
    upgrade(url)
    print(f"database at {url} is up to date")
    return 0


def _up(args: argparse.Namespace) -> int:
    from worker.up import up

    return up(args.port, args.workers, args.host, bf16_workers=args.bf16_workers)


def _worker(args: argparse.Namespace) -> int:
    if args.numerics:
        from worker.numerics import use_process_profile

        use_process_profile(args.numerics)  # before torch loads: it picks kernels then
    if args.numerics == "bf16":
        from worker.evolution.exceptions import NumericsUnavailableError
        from worker.evolution.policies import require_bf16

        try:
            require_bf16()
        except NumericsUnavailableError as exc:
            return fail(f"hne worker --numerics bf16: {exc}")
    from backend.settings import get_settings
    from worker.runner import run_worker

    overrides = {k: v for k, v in (("redis_url", args.redis_url),
                                   ("database_url", args.database_url)) if v}
    settings = get_settings().model_copy(update=overrides)
    run_worker(settings, name=args.name, burst=args.burst)
    return 0


SERVE_GRACE_S = 3


def _serve(args: argparse.Namespace) -> int:
    import uvicorn

    from backend.main import create_app

    # Open event streams never end by themselves: give them a moment, not the whole stop.
    options = {"host": args.host, "port": args.port, "log_level": "info",
               "timeout_graceful_shutdown": SERVE_GRACE_S}
    if args.workers <= 1:
        uvicorn.run(create_app(), **options)
        return 0
    from backend.migrate import upgrade
    from backend.settings import get_settings

    upgrade(get_settings().resolved_database_url)  # once, not raced by every process
    os.environ["HNE_MIGRATE_ON_START"] = "false"
    uvicorn.run("backend.main:create_app", factory=True, workers=args.workers, **options)
    return 0


def set_dotted(tree: dict[str, Any], key: str, value: Any) -> None:
    """``tree`` with ``value`` at the dotted ``key`` ("env.id"), nested dicts made on the way:
    how `hne evolve`'s flags and `hne runs submit --set` name config fields."""
    *parents, leaf = key.split(".")
    for part in parents:
        tree = tree.setdefault(part, {})
    tree[leaf] = value


def _runs(args: argparse.Namespace) -> int:
    from worker.cli_runs import runs_verb

    return runs_verb(args)

if __name__ == "__main__":
    sys.exit(main())

