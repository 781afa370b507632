"""Every error the engine raises on purpose. Callers (CLI, API, tasks) map them to messages or
HTTP codes; the engine itself never knows about either."""

from __future__ import annotations


class EvolutionError(Exception):
    """Base class of all engine errors."""


class UnknownEnvironmentError(EvolutionError, ValueError):
    """An environment id outside the allowlist was requested."""

    def __init__(self, env_id: str, known: list[str]) -> None:
        self.env_id = env_id
        self.known = known
        super().__init__(
            f"unknown environment {env_id!r}: supported ids are {', '.join(sorted(known))}"
        )


class EnvironmentOptionError(EvolutionError, ValueError):
    """An env option that the environment does not accept, or of the wrong type."""


class GenomeFormatError(EvolutionError, ValueError):
    """A genome document that cannot be read: wrong format, version or field types."""


class IncompatibleGenomeError(EvolutionError, ValueError):
    """A genome whose mutation targets do not exist in the encoding it is decoded with."""


class AlgorithmStateError(EvolutionError, RuntimeError):
    """``tell`` was called with results that do not answer the state's pending ``ask``."""


class DeviceUnavailableError(EvolutionError, RuntimeError):
    """The configured device (e.g. CUDA) is not present on this machine."""


class NumericsUnavailableError(EvolutionError, RuntimeError):
    """The configured numerics profile (``bf16``) cannot run in this process or on this CPU."""


class EvaluationInterrupted(EvolutionError, RuntimeError):
    """The caller's ``should_stop`` said stop (a cancelled run): the chunk's work is dropped."""


class MissingCheckpointError(EvolutionError, LookupError):
    """A genome starts from a dense vector (an ES mean) that the checkpoint store lacks."""


class LineageError(EvolutionError, ValueError):
    """An elite's ancestry cannot be retraced from what is stored (its seeds do not match the
    generations' draws: another algorithm, or results that are not this run's)."""


class EngineMismatchError(EvolutionError, RuntimeError):
    """This worker's engine identity differs from the head's (worker/evolution/identity.py): it
    would store results that the head's workers do not give, so it takes no job."""
