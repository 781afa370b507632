"""What every section of the config shares: unknown fields refused (a typo never silently falls
back to a default), frozen, defaults validated; and the bound on a layer's width, which the
policy's and the hypernetwork's hidden layers share. Its own module so that each section's
module builds on it without importing another section."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

MAX_LAYER_WIDTH = 4096

LayerWidth = Annotated[int, Field(ge=1, le=MAX_LAYER_WIDTH)]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)
