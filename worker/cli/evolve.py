"""``hne evolve``: a whole evolution in this process, its reports and elites in a directory
(``--resume`` goes on from its saved state; ``--dry-run`` prints the config and its cost)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from worker.cli.common import fail, format_validation, in_profile_of, read_mapping, set_dotted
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


def register(verbs) -> None:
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
    evolve.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import json

    import torch

    torch.set_num_threads(args.threads)
    from worker.evolution.algorithms import build_algorithm
    from worker.evolution.config import RunConfig
    from worker.evolution.exceptions import EvolutionError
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
    rerun = in_profile_of(config.numerics, args)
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
        raise ValueError(format_validation(exc)) from None
