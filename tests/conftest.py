"""Loaded by pytest before any test module: ``import worker`` pins torch's CPU kernels before
torch loads (see worker/numerics.py), so the suite runs with the profile workers use."""

import worker  # noqa: F401
