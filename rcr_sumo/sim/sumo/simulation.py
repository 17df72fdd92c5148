"""The SUMO process: started with a command line, stepped, closed; SUMO's clock; and which of
SUMO's two Python APIs talks to it.

Both APIs have the same functions (``person.moveToXY``, ``vehicle.getLaneID``...), the same
constants and a ``TraCIException``:

- libsumo runs SUMO inside this process (fast; every episode uses it by default);
- traci talks over a socket to a separate SUMO program: that is how an episode runs in
  sumo-gui (:mod:`.gui`), the same commands in the same order.

A :class:`Simulation` is built with one of them, and every part of the bridge calls the
module it hands out (``simulation.api``): the choice is made once, when the world is built,
never by switching a global.

libsumo holds one simulation per process: a second ``start`` silently replaces the first.
:data:`_OPEN_SIMULATION` guards against that (for traci as well, so that both behave the
same); it is the one module-level mutable state, and it must be module-level because
libsumo's own state is. A segfault inside SUMO kills the process, so episodes run in worker
processes (:mod:`rcr_sumo.sim.worker`).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from types import ModuleType

import libsumo
import traci

from rcr_sumo.errors import SimulationError
from rcr_sumo.sim.sumo.gui import GuiSettings, SumoGui

# What SUMO raises when it refuses a command, through either API; and what traci raises when
# the connection is gone (sumo-gui's window closed, the program ended).
SUMO_ERRORS = (libsumo.TraCIException, traci.TraCIException)
CONNECTION_LOST = traci.FatalTraCIError

# The guard of "one simulation per process": the simulation that holds SUMO now, or None.
_OPEN_SIMULATION: Simulation | None = None


@contextmanager
def sumo_errors(what: str) -> Iterator[None]:
    """Turn SUMO's own errors inside the block into a :class:`SimulationError` saying what
    was being done."""
    try:
        yield
    except SUMO_ERRORS as error:
        raise SimulationError(f"{what}: {error}") from error
    except CONNECTION_LOST as error:
        raise SimulationError(f"{what}: the connection to sumo-gui was lost ({error})") from error


class Simulation:
    """The one SUMO simulation of this process, and its clocks.

    ``gui`` None: libsumo, in this process; otherwise sumo-gui with those settings, driven
    through traci. ``sumo_time_s`` is SUMO's own clock after the last :meth:`step` (traffic
    lights and route files count from its 0); ``episode_time_s`` counts from
    :meth:`start_clock`.
    """

    def __init__(self, gui: GuiSettings | None = None) -> None:
        self._gui = None if gui is None else SumoGui(gui)
        self.api: ModuleType = libsumo if gui is None else traci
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
        """Start SUMO with ``command`` (:func:`rcr_sumo.sim.sumo.config.sumo_command`); with
        a GUI, its first argument (the ``sumo`` binary) becomes ``sumo-gui``."""
        global _OPEN_SIMULATION
        if _OPEN_SIMULATION is not None:
            raise SimulationError(
                "a SUMO simulation is already open in this process (libsumo holds one per "
                "process): close it first, or run each episode in a worker process"
            )
        if self._gui is not None:
            self._gui.start(command)
        else:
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
        if self._gui is not None:
            self._gui.close()
            return
        try:
            libsumo.close()
        except libsumo.TraCIException:
            pass  # already closed by SUMO (e.g. it reached its end time)

    def advance(self, steps: int) -> None:
        """SUMO's steps with nobody watching (the warm-up): the clock is not read."""
        with sumo_errors("SUMO's warm-up failed"):
            for _ in range(steps):
                self.api.simulationStep()

    def step(self) -> None:
        """One SUMO step; then its clock."""
        try:
            self.api.simulationStep()
        except (*SUMO_ERRORS, CONNECTION_LOST) as error:
            lost = " (the connection to sumo-gui was lost)" if self._gui is not None else ""
            raise SimulationError(
                f"SUMO step failed at t={self.episode_time_s:.1f} s{lost}: {error}"
            ) from error
        self.sumo_time_s = self.api.simulation.getTime()

    def start_clock(self) -> None:
        """The episode's clock counts from now."""
        self._clock_start_s = self.sumo_time_s
