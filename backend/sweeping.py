"""A sweep's points: the swept fields' values as a grid, or drawn at random from one seed.

Pure (numpy only), so that a check, a create and a test expand a request alike. A grid is the
product of every field's values, the first field varying slowest (as ``itertools.product``
orders them, and as W&B's and Optuna's grid samplers list them). A random sweep draws each
point's fields in order from one PCG64 stream seeded by ``sweep_seed`` alone: the same request
gives the same points on every machine. Bergstra & Bengio (2012), "Random search for
hyper-parameter optimization", JMLR 13, is why a random sweep is offered beside the grid: with
few fields that matter, it covers each of them with more distinct values for the same runs.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from .exceptions import InvalidRequestError

DRAW_DIGITS = 6  # a random draw is stored rounded to this many significant digits


def _field_error(index: int, message: str, part: str = "field") -> InvalidRequestError:
    return InvalidRequestError(message, field=f"fields.{index}.{part}")


def _checked(fields: list[Any], mode: str, samples: int | None) -> None:
    """Each field swept once, never the seed or the environment, and given what its mode
    needs."""
    seen: set[str] = set()
    for i, f in enumerate(fields):
        if f.field in seen:
            raise _field_error(i, f"{f.field} is swept twice")
        if f.field == "seed" or f.field.startswith("seed."):
            raise _field_error(i, "the seed is not swept: give seeds (runs per point, with "
                               "seeds seed, seed+1, ...)")
        if f.field in ("env", "env.id"):
            raise _field_error(i, "the environment is not swept: a sweep ranks its points by "
                               "score, and scores of different environments do not compare; "
                               "make a sweep per environment")
        seen.add(f.field)
        bounded = f.low is not None or f.high is not None
        if mode == "grid" and not f.values:
            raise _field_error(i, "a grid sweep needs values for every field", "values")
        if mode == "grid" and bounded:
            raise _field_error(i, "low and high are for a random sweep; a grid takes values",
                               "low")
        if mode == "random" and not f.values and (f.low is None or f.high is None):
            raise _field_error(i, "a random sweep draws from values, or from low to high: "
                               "give one or the other", "values")
        if f.values and bounded:
            raise _field_error(i, "give values or low and high, not both", "values")
        if bounded and f.low is not None and f.high is not None and f.low >= f.high:
            raise _field_error(i, f"low ({f.low}) must be below high ({f.high})", "low")
        if bounded and f.low is not None and f.high is not None and not math.isfinite(
                f.high - f.low):
            raise _field_error(i, "the range from low to high is too wide to draw from", "high")
        if bounded and f.scale == "log" and (f.low or 0) <= 0:
            raise _field_error(i, "a log scale needs a positive low bound", "low")
        if f.values and len({repr(v) for v in f.values}) < len(f.values):
            raise _field_error(i, "each value is given once", "values")
    if mode == "random" and samples is None:
        raise InvalidRequestError("a random sweep needs samples (how many points to draw)",
                                  field="samples")
    if mode == "grid" and samples is not None:
        raise InvalidRequestError("samples is for a random sweep; a grid has one point per "
                                  "combination of values", field="samples")


def _draw(f: Any, rng: np.random.Generator) -> Any:
    if f.values:
        return f.values[int(rng.integers(len(f.values)))]
    if f.scale == "log":
        x = math.exp(rng.uniform(math.log(f.low), math.log(f.high)))
    else:
        x = float(rng.uniform(f.low, f.high))
    if f.integer:
        return round(x)
    return float(f"{x:.{DRAW_DIGITS}g}")


def point_count(fields: list[Any], mode: str, samples: int | None) -> int:
    """How many points the request makes, known before any is made."""
    _checked(fields, mode, samples)
    return math.prod(len(f.values) for f in fields) if mode == "grid" else int(samples or 0)


def expand(fields: list[Any], mode: str, samples: int | None, sweep_seed: int
           ) -> list[dict[str, Any]]:
    """The points, each ``{dotted field: value}`` in the fields' order; a request that cannot
    be expanded raises InvalidRequestError naming its field (``fields.1.values``). Call
    ``point_count`` first where the number must be bounded: a grid's product can be huge."""
    _checked(fields, mode, samples)
    names = [f.field for f in fields]
    if mode == "grid":
        return [dict(zip(names, combo, strict=True))
                for combo in itertools.product(*(f.values for f in fields))]
    rng = np.random.Generator(np.random.PCG64(sweep_seed))
    return [{f.field: _draw(f, rng) for f in fields} for _ in range(samples or 0)]


def point_label(values: dict[str, Any]) -> str:
    """``hyper.sigma_z=0.01 hyper.z_dim=4``: what names a point's group (no comma: the
    compare page's URL lists groups with commas)."""
    return " ".join(f"{k}={v}" for k, v in values.items())
