"""All reads and writes of the database, one module per resource; the store owns the commits.

- ``runs``: create (a new run stores its config resolved), check, read, list, edit, status;
- ``costs``: a run's expected cost, timed by the speed measured on stored runs;
- ``results``: generations, elites and weight statistics;
- ``progress``: the queue's bookkeeping (state, chunks, the step past a phase, pause/resume);
- ``replays``: replays, from validation to their stored returns and video;
- ``elite_tests``: tests of any generation's elite on fresh seeds, each played as a replay;
- ``lineage``: an elite's ancestry and a generation's family tree;
- ``checkpoints``: an ES run's dense vectors (its means and Adam moments), by digest;
- ``deployment``: the head's engine identity, which worker hosts compare with their own;
- ``sweeps``: a sweep's points, runs and admission; ``sweep_costs``: its estimate and caps;
  ``sweep_scores``: its points scored;
- ``tested_scores``: runs scored at a budget by tests of their elites, the missing ones asked for.

Callers use ``crud.<function>``; what each module defines is re-exported here.
"""

from ..exceptions import NotFoundError
from .checkpoints import checkpoint_bytes, put_checkpoint, run_checkpoints
from .costs import cost_estimate, measured_speed
from .deployment import head_identity, record_head
from .elite_tests import (
    elite_tests,
    get_elite_test,
    get_elite_test_by_id,
    request_elite_test,
    run_elite_tests,
)
from .lineage import elite_lineage, generation_family
from .progress import (
    ChunkStored,
    active_progress,
    active_runs,
    advance_run,
    chunk_observation_stats,
    init_state,
    phase_progress,
    request_pause,
    resume,
    store_chunk,
    stored_chunk_count,
    stored_chunk_numbers,
    stored_chunks,
)
from .replays import (
    create_replay,
    finish_replay,
    get_replay,
    played_replays,
    queued_replays,
    rescue_replay,
    start_replay,
)
from .results import (
    by_method,
    compared_runs,
    elite_curve,
    elite_document,
    get_elite,
    list_elites,
    list_generations,
    list_weight_stats,
    without_repeats,
)
from .runs import (
    SORTABLE,
    check_limits,
    check_run,
    clone_run,
    create_runs,
    delete_run,
    get_run,
    list_runs,
    new_run,
    resolve_config,
    run_phase,
    run_status,
    set_status,
    stored_config,
    update_run,
)
from .sweep_scores import sweep_points
from .sweeps import (
    admit_waiting,
    cancel_sweep,
    check_sweep,
    create_sweep,
    get_sweep,
    group_name,
    list_sweeps,
    pause_sweep,
    resume_sweep,
    status_counts,
    sweep_runs,
    sweep_status,
)
from .tested_scores import scored_at_budget, test_episodes

__all__ = [
    "SORTABLE",
    "ChunkStored",
    "NotFoundError",
    "active_progress",
    "active_runs",
    "admit_waiting",
    "advance_run",
    "by_method",
    "cancel_sweep",
    "check_limits",
    "check_run",
    "check_sweep",
    "checkpoint_bytes",
    "chunk_observation_stats",
    "clone_run",
    "compared_runs",
    "cost_estimate",
    "create_replay",
    "create_runs",
    "create_sweep",
    "delete_run",
    "elite_curve",
    "elite_document",
    "elite_lineage",
    "elite_tests",
    "finish_replay",
    "generation_family",
    "get_elite",
    "get_elite_test",
    "get_elite_test_by_id",
    "get_replay",
    "get_run",
    "get_sweep",
    "group_name",
    "head_identity",
    "init_state",
    "list_elites",
    "list_generations",
    "list_runs",
    "list_sweeps",
    "list_weight_stats",
    "measured_speed",
    "new_run",
    "pause_sweep",
    "phase_progress",
    "played_replays",
    "put_checkpoint",
    "queued_replays",
    "record_head",
    "request_elite_test",
    "request_pause",
    "rescue_replay",
    "resolve_config",
    "resume",
    "resume_sweep",
    "run_checkpoints",
    "run_elite_tests",
    "run_phase",
    "run_status",
    "scored_at_budget",
    "set_status",
    "start_replay",
    "status_counts",
    "store_chunk",
    "stored_chunk_count",
    "stored_chunk_numbers",
    "stored_chunks",
    "stored_config",
    "sweep_points",
    "sweep_runs",
    "sweep_status",
    "test_episodes",
    "update_run",
    "without_repeats",
]
