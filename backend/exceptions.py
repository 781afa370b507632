"""The backend's error types. Routes raise them; ``main.py`` turns them into HTTP answers."""

from __future__ import annotations


class BackendError(Exception):
    """Base class; ``status_code`` is what the API edge answers."""

    status_code = 400
    headers: dict[str, str] | None = None  # sent with the answer (Retry-After, say)

    def __init__(self, message: str, field: str | None = None) -> None:
        super().__init__(message)
        # The answer's shape carries the field beside the message, and clients show them
        # together ("repeats: at most 50"): a message written as "field: reason" for a log
        # or a CLI loses its prefix there, so that nobody reads "repeats: repeats: ...".
        if field and message.startswith(f"{field}: "):
            message = message[len(field) + 2:]
        self.message = message
        self.field = field


class NotFoundError(BackendError):
    status_code = 404


class InvalidTransitionError(BackendError):
    status_code = 409


class NotReadyError(BackendError):
    """The request is well formed but the runs' results do not (yet) permit it: a run with no
    stored generation has no latest elite, and runs without curves cannot be compared."""

    status_code = 409


class LimitExceededError(BackendError):
    status_code = 422


class InvalidRequestError(BackendError):
    status_code = 422


class StreamLimitError(BackendError):
    """This API process has as many live streams open as it allows (``HNE_MAX_STREAMS``)."""

    status_code = 503

    def __init__(self, message: str, retry_after_s: int) -> None:
        super().__init__(message, field="request")
        self.headers = {"Retry-After": str(retry_after_s)}


class ConfigValidationError(BackendError):
    """A preset plus overrides that does not make a valid run configuration."""

    status_code = 422

    def __init__(self, errors: list[dict]) -> None:
        self.errors = errors
        first = errors[0] if errors else {"field": "config", "message": "invalid"}
        super().__init__(first["message"], field=first["field"])
