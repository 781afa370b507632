"""The dashboard learns the API's contracts (GET /contracts) instead of retyping them: no
list of run statuses, generation fields, algorithms or encodings is written into its
JavaScript."""

from __future__ import annotations

import re
from pathlib import Path

from backend.schemas import CURVE_FIELDS
from backend.status import RunStatus
from worker.evolution.registry import ALGORITHM_NAMES, ENCODINGS

JS = sorted((Path(__file__).parents[2] / "frontend" / "js").rglob("*.js"))
ARRAY = re.compile(r"\[([^\[\]]*)\]")
STRING = re.compile(r"""["']([a-z_]+)["']""")


def _literal_lists(text: str):
    for match in ARRAY.finditer(text):
        words = STRING.findall(match.group(1))
        if len(words) >= 2 and len(words) == len(STRING.findall(match.group(1))):
            yield words


def test_no_list_of_run_statuses_or_curve_fields_is_retyped_in_the_frontend():
    statuses, fields = set(RunStatus), set(CURVE_FIELDS)
    found = []
    for path in JS:
        for words in _literal_lists(path.read_text()):
            if set(words) <= statuses or len(set(words) & fields) >= 3:
                found.append(f"{path.name}: {words}")
    assert JS and not found, found


def test_no_list_of_algorithms_or_encodings_is_retyped_in_the_frontend():
    """The registry's algorithms reach the filters without an edit of the dashboard."""
    names = set(ALGORITHM_NAMES) | set(ENCODINGS)
    found = [f"{path.name}: {words}" for path in JS for words in _literal_lists(path.read_text())
             if len(set(words) & names) >= 2 and set(words) - {""} <= names]
    assert JS and not found, found
