"""Request and response bodies. The run configuration is the engine's ``RunConfig``: it is never
defined twice. Longer than most modules because every body of the API is here, so that a
client's author reads the whole contract in one place."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import AliasChoices, BaseModel, ConfigDict, Field, StrictBool, computed_field

from backend.comparison import DEFAULT_TEST, Test
from worker.evolution.config import RunConfig
from worker.evolution.cost import CostEstimate
from worker.evolution.presets import PRESETS
from worker.evolution.reports import InitialPolicies
from worker.evolution.sizes import ChunkSpace, chunk_space, size_warnings

MAX_ID = 2**31 - 1  # ids, seeds and generation indices are 32-bit integers in every database
NAME_MAX = 200
TAG_MAX = 64
TAGS_MAX = 32


class _Body(BaseModel):
    model_config = ConfigDict(extra="forbid")


class RunCreate(_Body):
    name: str | None = Field(None, max_length=NAME_MAX, description="Shown in the run list.")
    group: str | None = Field(None, max_length=NAME_MAX,
                              description="Experiment name shared by runs compared together.")
    tags: list[str] = Field(default_factory=list, max_length=TAGS_MAX,
                            description="Free labels to filter by.")
    notes: str = Field("", max_length=10_000, description="Free text.")
    preset: str | None = Field(None, description="Start from this preset (GET /presets).",
                               json_schema_extra={"anyOf": [{"enum": list(PRESETS)},
                                                            {"type": "null"}]})
    config: dict[str, Any] | None = Field(
        None, description="A full run config, or overrides on the preset (see GET "
        "/schema/config).")
    repeats: int = Field(1, ge=1, description="Create this many runs with seeds seed, seed+1, "
                         "... sharing one group.")


RunSortKey = Literal["id", "created_at", "name", "best_score", "frames_total", "status", "env"]


class RunUpdate(_Body):
    name: str | None = Field(None, max_length=NAME_MAX)
    tags: list[str] | None = Field(None, max_length=TAGS_MAX)
    notes: str | None = Field(None, max_length=10_000)
    group: str | None = Field(None, max_length=NAME_MAX)
    # Strict: 0 or "yes" is no answer to "archive it?" (pydantic's lax mode would take them).
    archived: StrictBool | None = Field(None, description="Archive the run (the runs list then "
                                  "shows it only when asked) or bring it back; its results "
                                  "stay.")


class RunPublic(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    name: str
    status: str
    algorithm: str
    encoding: str
    env_id: str
    seed: int
    group: str | None = Field(validation_alias=AliasChoices("group_name", "group"))
    tags: list[str]
    notes: str
    error: str | None
    created_at: datetime
    updated_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    generations_done: int
    frames_total: int
    best_score: float | None
    last_score: float | None
    test_score: float | None
    test_returns: list[float] | None = Field(
        None, description="Every return of the final elite's test episodes, in test-seed order "
        "(fresh seeds, the training env's no-op starts and sticky actions); null before the "
        "test, and for runs tested by a version that kept only the mean.")
    frames_test: int | None = Field(
        None, description="Frames the final test played (not counted in frames_total).")
    genome_size: int
    policy_params: int
    pause_requested: bool = False
    archived: bool = Field(False, description="Out of the runs list's default view; never "
                           "deleted.")
    repeat_of: int | None = Field(
        None, description="The run this one repeats, the same config and seed (a clone): its "
        "results are that run's again, and compare counts them once.")
    sweep_id: int | None = Field(None, description="The sweep that made this run (null: made "
                                 "by hand).")
    sweep_point: int | None = Field(None, description="Its point's index in that sweep.")
    # As stored: a run whose config no longer validates (the engine changed) still shows.
    config: dict[str, Any] = Field(description="The run's full configuration (RunConfig).")
    initial_policies: InitialPolicies | None = Field(
        None, description="What generation 0's policies do with their inputs, probed when "
        "the run starts (null until then, and for runs started before probing existed).")

    @computed_field(description="Policy parameters per genome parameter: how much the "
                    "encoding compresses (1 for the direct encoding).")
    @property
    def compression(self) -> float:
        return self.policy_params / self.genome_size if self.genome_size else 0.0

    @computed_field(description="How much of the training budget is spent, 0 to 1: the "
                    "larger of generations ÷ max_generations and frames ÷ max_frames (the run "
                    "ends at the first reached); 1 once completed.")
    @property
    def budget_done(self) -> float:
        if self.status == "completed":
            return 1.0
        spent = [self.generations_done / max(1, int(self.config.get("max_generations") or 1))]
        if self.config.get("max_frames"):
            spent.append(self.frames_total / int(self.config["max_frames"]))
        return min(1.0, max(spent))

    @computed_field(description="HNE: the space each generated chunk lies in (its dimension "
                    "and, for the linear form, the rank bound) beside the compression; null "
                    "for the direct encoding.")
    @property
    def chunk_space(self) -> ChunkSpace | None:
        if self.encoding != "hyper":
            return None
        try:
            return chunk_space(RunConfig.from_stored(self.config))
        except (ValueError, LookupError):  # a config this engine no longer reads
            return None

    @computed_field(description="What the researcher should know about this config before "
                    "trusting its results (each names the field).")
    @property
    def warnings(self) -> list[str]:
        found = size_warnings(self.encoding, self.genome_size, self.policy_params)
        if self.initial_policies is not None:
            relu = self.encoding == "hyper" and self.config.get("hyper", {}).get("form") == "relu"
            found += self.initial_policies.warnings(relu)
        return found


class RunCheckPublic(BaseModel):
    """What ``POST /runs`` would create from the same body, checked but not stored."""

    config: RunConfig = Field(description="The full config the run(s) would get.")
    runs: int = Field(description="How many runs (seeds seed, seed+1, ...).")
    genome_size: int
    policy_params: int
    compression: float = Field(description="Policy parameters per genome parameter.")
    chunk_space: ChunkSpace | None = Field(
        None, description="HNE: the space each generated chunk lies in; null for DNE.")
    estimate: CostEstimate = Field(description="Expected episodes, frames and wall time per "
                                   "generation and for the budget.")
    warnings: list[str] = Field(description="What to know before starting (each names the "
                                "field).")


class ChunkPlayingPublic(BaseModel):
    """A chunk a worker is playing now, as it last said (about once a second)."""

    chunk: int
    worker: str
    episodes_done: int
    episodes: int
    frames: int
    frames_per_s: float


class RunProgressPublic(BaseModel):
    """How far the phase playing now is (evaluate, validate or test): its stored chunks (the
    database) and the chunks being played (what their workers last said). ``episodes_done``
    counts stored chunks' episodes and those finished inside chunks still playing;
    ``frames_per_s`` is the playing chunks' together. Null or empty while nothing plays."""

    generation: int | None
    phase: str | None
    chunks: int | None
    chunks_stored: int
    episodes: int | None
    episodes_done: int
    frames: int
    frames_per_s: float
    playing: list[ChunkPlayingPublic]
    phase_eta_s: float | None = Field(
        None, description="About how many seconds the phase has left: its episodes still to "
        "play at the frames per episode and the frames/s seen so far; null before an episode "
        "of it has ended.")
    run_eta_s: float | None = Field(
        None, description="About how many seconds until the training budget ends "
        "(max_generations, or max_frames first; the final test not counted), at the pace of "
        "the latest generations (in generation 0, of this phase); null while unknown.")


class RunLogLine(BaseModel):
    """One line of a run's log (worker/run_log.py)."""

    at: float = Field(description="When, in seconds since the epoch (the worker's clock).")
    worker: str
    level: Literal["info", "warning", "error"]
    text: str


class RunCreated(RunPublic):
    siblings: list[int] = Field(description="Ids of all runs created by this request.")
    estimate: CostEstimate = Field(description="Expected episodes, frames and wall time per "
                                   "generation and for the budget (each run).")


class RunList(BaseModel):
    items: list[RunPublic]
    total: int
    limit: int
    offset: int


class PresetPublic(BaseModel):
    name: str
    description: str
    validation_split: str = Field(description="How a generation's frames divide between "
                                  "training and elite validation (from the cost estimate).")
    config: RunConfig


class EnvironmentPublic(BaseModel):
    id: str
    family: str
    observation_shape: list[int]
    discrete: bool
    action_size: int
    action_low: float
    action_high: float
    max_episode_steps: int
    default_episode_frames: int | None = Field(
        description="The episode cap a new run gets when it sets none (null: the time limit).")
    frame_skip: int
    options: dict[str, str]
    description: str


class GenerationPublic(BaseModel):
    index: int
    frames_total: int
    frames_generation: int
    frames_evaluation: int
    frames_validation: int
    fitness_max: float
    fitness_mean: float
    fitness_median: float
    fitness_std: float
    summary: dict[str, float]
    elite_validation_mean: float
    elite_validation_std: float
    layer_scales: dict[str, float]
    algorithm_stats: dict[str, float] | None = Field(
        None, description="The algorithm's own update statistics (OpenAI-ES: grad_norm, "
        "update_ratio ‖Δθ‖/‖θ‖, mean_norm); null for the Deep GA and random search.")
    evaluation_wall_s: float
    validation_wall_s: float
    decode_wall_s: float
    created_at: datetime
    fitness: list[float] | None = None


GENERATION_FIELDS = tuple(GenerationPublic.model_fields)
# What the dashboard's curves read of each generation: the run stream sends these, and the
# page asks the REST API for the same (it learns the list from /contracts).
CURVE_FIELDS = ("index", "frames_total", "frames_evaluation", "frames_validation",
                "fitness_max", "fitness_mean", "fitness_median", "elite_validation_mean",
                "elite_validation_std", "evaluation_wall_s", "validation_wall_s",
                "decode_wall_s", "summary", "layer_scales", "algorithm_stats", "created_at")
assert set(CURVE_FIELDS) <= set(GENERATION_FIELDS)


class GenerationList(BaseModel):
    items: list[dict[str, Any]]
    total: int
    downsampled: bool


class ElitePublic(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    generation: int
    validation_mean: float
    validation_std: float
    genome_length: int


class WeightStatPublic(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    generation: int
    kind: str
    name: str
    stats: dict[str, Any]


class CompareRequest(_Body):
    runs: list[Annotated[int, Field(ge=1, le=MAX_ID)]] = Field(
        default_factory=list, max_length=500,
                            description="Run ids; each run is its own group unless 'groups' "
                            "is used.")
    groups: list[str] = Field(default_factory=list, max_length=50,
                              description="Group names: all runs of each group.")
    points: int = Field(200, ge=2, le=2000, description="Points of the common frames grid.")
    test: Test = Field(DEFAULT_TEST, description="Significance test.")
    by: Literal["group", "method"] = Field(
        "group", description="'group': by run group (or each run alone); 'method': the same "
        "runs regrouped by algorithm x encoding (GA-DNE, GA-HNE, ES-DNE, ES-HNE, RS).")
    at_frames: int | None = Field(
        None, ge=1, le=10**15, description="Score every run at this many training frames: "
        "its last generation within 5% above it (backend/scoring.py). Default: the fewest "
        "frames any compared run of the environment used, so that the runs of each "
        "environment are compared on one budget (several environments: each its own).")
    test_episodes: int | None = Field(
        None, ge=1, le=10_000, description="Episodes each run's elite is tested on at its "
        "scored generation (fresh seeds; the tests missing are played first, and the verdict "
        "waits for them). Default: the most test episodes any compared run's config asks for, "
        "else 30. At most the server's replay limit.")
    margin: float | None = Field(
        None, gt=0, le=1e12, description="Equivalence margin: each pair gets a TOST of "
        "|mean a − mean b| < margin (Holm-adjusted over the pairs), so parity can be claimed "
        "or refused. In score points, or percent of the reference group's mean (margin_unit).")
    margin_unit: Literal["points", "percent"] = Field(
        "points", description="'points': the margin is in score points; 'percent': a "
        "percentage of |mean| of the group named by 'reference'.")
    reference: str | None = Field(
        None, max_length=NAME_MAX, description="The group a percent margin is taken of (one of "
        "the compared groups' names, as the response's 'groups' lists them).")
    plan_effect: float | None = Field(
        None, gt=0, le=1e12, description="A difference in score points: each pair says how many "
        "seeds per group a t-test would need to detect it at 80% power (alpha 0.05), given the "
        "pair's measured spread.")

    # At least one run id or group: the document says so, so a client knows before sending.
    model_config = ConfigDict(extra="forbid", json_schema_extra={"anyOf": [
        {"required": ["runs"], "properties": {"runs": {"minItems": 1}}},
        {"required": ["groups"], "properties": {"groups": {"minItems": 1}}}]})


class StreamsPublic(BaseModel):
    """This API process's live streams and the change feed they follow (backend/feed.py)."""

    open: int = Field(description="Live streams (Server-Sent Events) open now.")
    max: int = Field(description="How many it keeps open at once (HNE_MAX_STREAMS).")
    seq: int = Field(description="The last change sequence value the feed has read.")
    sources: list[str] = Field(description="Where it hears of other processes' changes "
                               "(redis, postgres), besides reading the sequence every second.")
    listening: list[str] = Field(description="Those of its sources connected now.")


class AlgorithmPublic(BaseModel):
    name: str = Field(description="What a config's algorithm field stores.")
    title: str = Field(description="What the dashboard calls it.")
    label: str = Field(description="Its short name in method labels (GA-DNE, ES-HNE).")
    description: str
    section: str | None = Field(description="Its own config section (ES: 'es'), if any.")
    unused: list[str] = Field(description="Config fields (dotted, under config) it ignores.")


class ContractsPublic(BaseModel):
    """What the dashboard would otherwise retype by hand: it reads these once, so a status or
    a field added here reaches it without a second edit."""

    statuses: list[str] = Field(description="Every run status.")
    finished: list[str] = Field(description="Statuses a run never leaves.")
    active: list[str] = Field(description="Statuses of runs with work on the queue.")
    transitions: dict[str, list[str]] = Field(
        description="For each status, the statuses a run may move to (pause: paused, resume: "
        "queued, cancel: cancelled).")
    replay_statuses: list[str] = Field(description="Every replay status.")
    replay_finished: list[str] = Field(description="Statuses a replay never leaves.")
    sort_keys: list[str] = Field(description="What GET /runs sorts by (its sort parameter).")
    sort_fields: dict[str, str] = Field(description="For each sort key, the run field (of "
                                        "RunPublic) it orders by: what a live list compares "
                                        "to know a row may have moved.")
    curve_fields: list[str] = Field(description="The generation fields the run stream sends.")
    generation_fields: list[str] = Field(description="Every generation field (its fields "
                                         "parameter).")
    algorithms: list[AlgorithmPublic] = Field(
        description="The algorithms a run can use, as the engine's registry lists them.")
    encodings: list[str] = Field(description="The genome encodings a run can use.")


class HealthPublic(BaseModel):
    status: str
    database: str
    version: str
    streams: StreamsPublic | None = None


class ReplayCreate(_Body):
    elite: dict[str, Any] | None = Field(
        None, description="An elite document (as downloaded from /runs/{id}/elites/...).")
    run_id: int | None = Field(None, ge=1, le=MAX_ID,
                               description="Or: replay this run's elite...")
    generation: int | None = Field(None, ge=0, le=MAX_ID,
                                   description="...of this generation (default: the latest).")
    episodes: int | None = Field(None, ge=1, description="Episodes to run (default: the "
                                 "recorded validation episodes).")
    seeds: list[Annotated[int, Field(ge=0, le=MAX_ID)]] | None = Field(
        None, min_length=1, max_length=10_000,
        description="Episode seeds to use instead of the recorded.")

    # Exactly one of an uploaded elite and a run: the document says so too.
    model_config = ConfigDict(extra="forbid", json_schema_extra={"oneOf": [
        {"required": ["elite"], "properties": {"elite": {"type": "object"}},
         "not": {"required": ["run_id"], "properties": {"run_id": {"type": "integer"}}}},
        {"required": ["run_id"], "properties": {"run_id": {"type": "integer"}},
         "not": {"required": ["elite"], "properties": {"elite": {"type": "object"}}}}]})


class ReplayPublic(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    run_id: int | None
    generation: int | None = Field(None, description="The generation whose elite is replayed "
                                   "(as its document says; null for one that says none).")
    status: str
    seeds: list[int]
    returns: list[float] | None
    recorded_returns: list[float] | None
    matches_recorded: bool | None
    mean_return: float | None
    frames: int | None
    error: str | None
    video_url: str | None = Field(None, description="The first episode as an animated GIF.")
    video_frames: int | None = None
    created_at: datetime
    finished_at: datetime | None


class EliteTestCreate(_Body):
    generation: int | None = Field(None, ge=0, le=MAX_ID, description="The generation whose "
                                   "elite is tested (default: the latest stored).")
    episodes: int = Field(30, ge=1, le=10_000, description="Test episodes, on seeds derived "
                          "from the run's seed and the generation that none of the training "
                          "or validation episodes up to it used. At most the server's replay "
                          "limit.")


class EliteTestPublic(BaseModel):
    """A test of one generation's elite: played once per (run, generation, episodes)."""

    id: int
    run_id: int
    generation: int
    episodes: int
    status: str = Field(description="queued, running, completed or failed (its replay's).")
    mean: float | None = Field(description="The mean return over the test's episodes.")
    returns: list[float] | None
    seeds: list[int]
    frames: int | None
    error: str | None
    replay_id: int = Field(description="The replay that plays it (/replays/{id}).")
    validation_mean: float | None = Field(description="The elite's validation mean at that "
                                          "generation (biased upwards: it chose the elite).")
    created_at: datetime
    finished_at: datetime | None


SweepValue = StrictBool | int | Annotated[float, Field(allow_inf_nan=False)] | str


class SweepField(_Body):
    """One swept config field: its values (a grid's axis, or a random sweep's choices), or for
    a random sweep the range it is drawn from."""

    field: str = Field(min_length=1, max_length=NAME_MAX, description="A config field by its "
                       "dotted name, as `hne runs submit --set` names it (hyper.sigma_z).")
    values: list[SweepValue] | None = Field(
        None, min_length=1, max_length=100, description="The values to try (a grid's axis), "
        "or a random sweep's choices.")
    low: float | None = Field(None, allow_inf_nan=False,
                              description="A random sweep draws from low to high.")
    high: float | None = Field(None, allow_inf_nan=False,
                               description="A random sweep draws from low to high.")
    scale: Literal["linear", "log"] = Field(
        "linear", description="log: drawn uniformly in log(value) (a positive low), as step "
        "sizes are.")
    integer: bool = Field(False, description="Round each draw to an integer (z_dim).")


class SweepCreate(_Body):
    name: str | None = Field(None, max_length=NAME_MAX, description="Shown in the sweeps list "
                             "and at the head of its groups' names.")
    preset: str | None = Field(None, description="Start from this preset (GET /presets).",
                               json_schema_extra={"anyOf": [{"enum": list(PRESETS)},
                                                            {"type": "null"}]})
    config: dict[str, Any] | None = Field(
        None, description="A full run config, or overrides on the preset: every point's base.")
    fields: list[SweepField] = Field(min_length=1, max_length=8,
                                     description="The swept fields.")
    mode: Literal["grid", "random"] = Field(
        "grid", description="grid: every combination of the fields' values; random: samples "
        "points drawn from sweep_seed.")
    samples: int | None = Field(None, ge=1, le=1000, description="A random sweep's points.")
    sweep_seed: int = Field(0, ge=0, le=MAX_ID, description="A random sweep's draws derive "
                            "from it alone.")
    seeds: int = Field(3, ge=1, le=100, description="Runs per point, with seeds seed, "
                       "seed+1, ...: a point's interval needs two or more.")
    max_frames: int | None = Field(None, ge=1, description="Each run's training budget in "
                                   "frames (config.max_frames), the same for every point.")
    max_generations: int | None = Field(None, ge=1, description="Each run's generations "
                                        "(config.max_generations).")
    parallel: int = Field(4, ge=1, le=64, description="The sweep's runs playing at once; the "
                          "rest wait their turn, so other runs keep their share of the "
                          "workers.")
    max_hours: float | None = Field(None, gt=0, description="Refuse the sweep if its estimated "
                                    "wall time (this installation's measured speed) is longer.")
    max_total_frames: int | None = Field(None, ge=1, description="Refuse the sweep if its runs' "
                                         "training frames add up to more.")
    tags: list[str] = Field(default_factory=list, max_length=TAGS_MAX,
                            description="Given to every run of the sweep.")
    notes: str = Field("", max_length=10_000, description="Free text.")


class SweepEstimate(BaseModel):
    points: int
    runs: int = Field(description="Points × seeds.")
    total_frames: int = Field(description="Every run's training frames, summed (tests "
                              "excluded).")
    test_frames: int = Field(description="Every run's final test, summed.")
    run_frames_max: int = Field(description="The largest run's training frames.")
    frames_per_second: float | None = Field(None, description="Measured frames/s per worker "
                                            "on this installation (the base config's env).")
    workers: int = Field(description="Workers the wall time assumes.")
    sharing_runs: int = Field(description="Other runs queued or running now: the sweep's "
                              "share of the workers is parallel ÷ (parallel + these).")
    wall_s: float | None = Field(None, description="Expected wall time of the whole sweep; "
                                 "null while the speed is unknown.")
    warnings: list[str] = Field(default_factory=list)


class SweepPointSpec(BaseModel):
    index: int
    values: dict[str, SweepValue] = Field(description="The swept fields' values at this point.")
    group: str = Field(description="The group its runs share (compare takes it).")


class SweepCheckPublic(BaseModel):
    points: list[SweepPointSpec]
    estimate: SweepEstimate


class SweepRunPublic(BaseModel):
    id: int
    seed: int
    status: str
    frames_total: int
    generations_done: int
    score: float | None = Field(description="The score it brings to its point (see "
                                "SweepPublic.scoring); null until it has completed.")


class SweepPointPublic(SweepPointSpec):
    runs: list[SweepRunPublic]
    n: int = Field(description="Runs scored (completed).")
    mean: float | None
    std: float | None
    ci_low: float | None = Field(description="The t-interval of the mean (two runs or more).")
    ci_high: float | None


class SweepBest(BaseModel):
    index: int
    mean: float
    ci_low: float | None
    ci_high: float | None
    note: str = Field(description="What the choice of the best of many points means for its "
                      "interval.")


class LeftOut(BaseModel):
    run: int
    reason: str = Field(description="Why its test has no score (it failed, or cannot be "
                        "played here).")


class SweepScoring(BaseModel):
    score: Literal["test"] | None = Field(
        description="What each run is scored by: the mean of a test of its elite at the "
        "budget, on fresh seeds (backend/scoring.py); null before any run completed.")
    at_frames: int | None
    test_episodes: int | None = Field(description="Episodes of each run's test.")
    pending: list[int] = Field(description="Completed runs whose test has not landed yet "
                               "(no best point until none is).")
    left_out: list[LeftOut] = Field(description="Completed runs whose test has no score.")
    note: str | None
    ci_level: float
    ci_method_text: str


class SweepSummary(BaseModel):
    id: int
    name: str
    status: Literal["running", "paused", "completed", "cancelled"]
    fields: list[str]
    mode: str
    seeds: int
    parallel: int
    runs: dict[str, int] = Field(description="Its runs by status.")
    created_at: datetime
    cancelled_at: datetime | None


class SweepPublic(SweepSummary):
    spec: dict[str, Any] = Field(description="The request as given (SweepCreate).")
    estimate: SweepEstimate = Field(description="The estimate it started with.")
    points: list[SweepPointPublic]
    scoring: SweepScoring
    best: SweepBest | None = Field(description="The point of the highest mean among those "
                                   "with two scored runs or more.")


class SweepList(BaseModel):
    items: list[SweepSummary]
    total: int


class MutationPublic(BaseModel):
    seed: int
    seed_text: str = Field(description="The seed in decimal: seeds have 63 bits and a "
                           "JavaScript number only 53, so a browser shows this one.")
    sigma: float
    target: str = Field(description="What it touched: the direct encoding's 'theta', or HNE's "
                        "'H' or 'z'.")


class AncestorPublic(BaseModel):
    generation: int
    index: int = Field(description="Its index in that generation's population.")
    rank: int = Field(description="By training fitness in its generation, 0 = the best.")
    fitness: float = Field(description="Its training fitness.")
    made_by: Literal["init", "mutation", "elite"] = Field(
        description="init: drawn fresh in generation 0; mutation: a child made in this "
        "generation; elite: the previous generation's elite, carried unchanged.")
    mutation: MutationPublic | None = Field(description="The mutation that made it.")
    position: int | None = Field(description="That mutation's place in the elite's seed list "
                                 "(0 = the first).")
    parent_rank: int | None = Field(description="Its parent's rank among the previous "
                                    "generation's top T.")
    elite: bool | None = Field(description="Whether it was its generation's elite; null "
                               "where that generation's selection was not stored.")
    validation_mean: float | None = Field(description="Its validation score, where it was "
                                          "a candidate and that was stored.")


class LineagePublic(BaseModel):
    run_id: int
    generation: int = Field(description="The elite's generation.")
    genome: dict[str, Any] = Field(description="The elite's seed list.")
    mutations: int
    steps: list[AncestorPublic] = Field(description="Its ancestor in every generation, oldest "
                                        "first; each mutation met is checked against the "
                                        "seed list.")
    selection_stored: bool = Field(description="False for a run stored before each "
                                   "generation's selection was kept (see note).")
    note: str | None


class FamilyParent(BaseModel):
    index: int
    rank: int
    fitness: float
    children: int


class FamilyChild(BaseModel):
    index: int
    parent: int = Field(description="Its parent's index in the previous generation.")
    fitness: float


class FamilyLine(BaseModel):
    parent: int = Field(description="The elite's ancestor in the previous generation.")
    child: int = Field(description="Its ancestor in this generation.")


class FamilyPublic(BaseModel):
    run_id: int
    generation: int
    parents: list[FamilyParent] = Field(description="The previous generation's top T.")
    children: list[FamilyChild] = Field(description="Every child of this generation (1..N-1).")
    carried: dict[str, float | int] = Field(description="Individual 0: the previous elite.")
    elite_generation: int
    line: FamilyLine = Field(description="The line of the elite of elite_generation.")


class ErrorItem(BaseModel):
    field: str = Field(description="Where the problem is: a body or query field ('config.sigma'"
                       "), 'body', 'path', 'Authorization' or 'request'.")
    message: str = Field(description="What is wrong, in words.")
    type: str = Field(description="A machine-readable kind, e.g. 'greater_than' or "
                      "'NotFoundError'.")


class ErrorPublic(BaseModel):
    """Every 4xx answer of the API has this one shape."""

    detail: list[ErrorItem]
