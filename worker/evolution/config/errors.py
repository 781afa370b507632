"""How a config's validation errors are reported: pydantic's errors as ``{field, message,
type}`` entries, which the form shows beside its fields and the API and the CLI list. It reads
the errors, not the models, so it stands apart from every section."""

from __future__ import annotations

import re

from pydantic import ValidationError

_NAMED = re.compile(r"^([a-z_][a-z0-9_]*(?:\.[a-z0-9_]+)*): (.+)$", re.S)


def config_errors(exc: ValidationError) -> list[dict[str, str]]:
    """A config's validation errors, each at the field it is about: ``{field, message,
    type}`` with dotted paths from the config's root. A cross-field check (a model validator,
    which pydantic reports at the model) names its field at the start of its message
    ("truncation: must not exceed population_size"): that field is the error's place."""
    found = []
    for error in exc.errors():
        path = [str(p) for p in error["loc"]]
        message = error["msg"]
        if error["type"] == "value_error":
            message = message.removeprefix("Value error, ")  # pydantic's, not ours
        if error.get("input", ...) is None and error["type"].endswith("_type"):
            # A null where a value must be: a field left empty (the form sends null so that
            # an empty field is refused, not filled with the preset's value).
            message = f"a value is required here ({message[0].lower()}{message[1:]})"
        named = _NAMED.match(message) if error["type"] == "value_error" else None
        if named:
            named_path = named.group(1).split(".")
            if path[-len(named_path):] != named_path:  # else it names the field it is at
                path = [*path, *named_path]
            message = named.group(2)
        found.append({"field": ".".join(path), "message": entry_message(path, message),
                      "type": error["type"]})
    return found


def entry_message(path: list[str], message: str) -> str:
    """A list entry's error says which entry: a form shows it beside the whole list's field
    ("hidden_sizes"), and "64, 0" has two numbers."""
    if len(path) >= 2 and path[-1].isdigit():
        return f"entry {int(path[-1]) + 1} of {path[-2]}: {message}"
    return message
