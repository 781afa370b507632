"""Faults of the serving side: the API SIGKILLed (the workers play on without it), and, through
``hne up``, the supervisor stopped and started again with everything under it."""

from __future__ import annotations

import os
import signal
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from harness.chaos.outcome import Outcome
    from harness.chaos.systems import ChaosSystem


def kill_api(system: ChaosSystem, busy: int, outcome: Outcome) -> None:
    os.kill(system.api_pid(), signal.SIGKILL)


def restart_supervisor(system: ChaosSystem, busy: int, outcome: Outcome) -> None:
    system.restart_supervisor(outcome)


FAULTS = {"kill_api": kill_api, "restart_supervisor": restart_supervisor}
