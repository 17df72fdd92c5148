"""The SUMO process: libsumo started with a command line, stepped, closed; SUMO's clock.

libsumo holds one simulation per process: a second ``start`` silently replaces the first.
:data:`_OPEN_SIMULATION` guards against that; it is the one module-level mutable state, and
it must be module-level because libsumo's own state is. A segfault inside SUMO kills the
process, so episodes run in worker processes (:mod:`rcr_sumo.sim.worker`).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import libsumo

from rcr_sumo.errors import SimulationError

# The guard of "one simulation per process": the simulation that holds libsumo now, or None.
_OPEN_SIMULATION: Simulation | None = None


@contextmanager
def sumo_errors(what: str) -> Iterator[None]:
    """Turn SUMO's own errors inside the block into a :class:`SimulationError` saying what
    was being done."""
    try:
        yield
    except libsumo.TraCIException as error:
        raise SimulationError(f"{what}: {error}") from error


class Simulation:
    """The one libsumo simulation of this process, and its clocks.

    ``sumo_time_s`` is SUMO's own clock after the last :meth:`step` (traffic lights and
    route files count from its 0); ``episode_time_s`` counts from :meth:`start_clock`.
    """

    def __init__(self) -> None:
        self._open = False
        self.sumo_time_s = 0.0  # read once per step
        self._clock_start_s = 0.0

    @property
    def is_open(self) -> bool:
        return self._open

    @property
    def episode_time_s(self) -> float:
        return self.sumo_time_s - self._clock_start_s

    def start(self, command: list[str]) -> None:
        """``libsumo.start`` with ``command`` (:func:`rcr_sumo.sim.sumo.config.sumo_command`)."""
        global _OPEN_SIMULATION
        if _OPEN_SIMULATION is not None:
            raise SimulationError(
                "a SUMO simulation is already open in this process (libsumo holds one per "
                "process): close it first, or run each episode in a worker process"
            )
        with sumo_errors("SUMO did not start"):
            libsumo.start(command)
        _OPEN_SIMULATION = self
        self._open = True

    def close(self) -> None:
        global _OPEN_SIMULATION
        if not self._open:
            return
        self._open = False
        if _OPEN_SIMULATION is self:
            _OPEN_SIMULATION = None
        try:
            libsumo.close()
        except libsumo.TraCIException:
            pass  # already closed by SUMO (e.g. it reached its end time)

    def advance(self, steps: int) -> None:
        """SUMO's steps with nobody watching (the warm-up): the clock is not read."""
        for _ in range(steps):
            libsumo.simulationStep()

    def step(self) -> None:
        """One SUMO step; then its clock."""
        try:
            libsumo.simulationStep()
        except libsumo.TraCIException as error:
            raise SimulationError(
                f"SUMO step failed at t={self.episode_time_s:.1f} s: {error}"
            ) from error
        self.sumo_time_s = libsumo.simulation.getTime()

    def start_clock(self) -> None:
        """The episode's clock counts from now."""
        self._clock_start_s = self.sumo_time_s
