"""The one exception family of rcr-sumo.

Every error a user can cause (a bad file, a bad formula, a bad scenario) is an
``RcrError``; the CLI prints its message on one line and exits non-zero. Anything
else escaping is a bug in rcr-sumo and keeps its traceback.
"""

import math
from numbers import Integral, Real


class RcrError(Exception):
    """Base of every error rcr-sumo raises on purpose."""


class InputError(RcrError):
    """A file or argument the user gave is missing, unreadable or malformed."""


class ConversionError(RcrError):
    """Turning a town (OSM, OpenDRIVE) into a SUMO net failed."""


class MapError(RcrError):
    """A net, polygon file or semantic map cannot be read or rasterised."""


class LtlError(RcrError):
    """An LTL formula cannot be parsed or translated."""


class LtlSyntaxError(LtlError):
    """An LTL formula is not well formed; the message names the column."""


class PlanningError(RcrError):
    """Planning was asked something impossible (e.g. a start outside the map)."""


class ScenarioError(RcrError):
    """A scenario file is invalid; the message names the file and the key."""


class SimulationError(RcrError):
    """The simulator failed or could not be started."""


class RecordingError(RcrError):
    """A log cannot be written or read."""


class ConfigError(RcrError):
    """A configuration value is not allowed: names the setting, its value and what is.

    Raised by the configuration dataclasses' checks (``__post_init__``), so one mistake is
    one type of error wherever it is made; a scenario file's reader adds the file and the
    table to the message. ``owner`` is the dataclass's name, ``field`` the setting.
    """

    def __init__(self, owner: str, field: str, value: object, allowed: str):
        super().__init__(owner, field, value, allowed)  # in args: it pickles across processes
        self.owner, self.field, self.value, self.allowed = owner, field, value, allowed

    def __str__(self) -> str:
        return f"{self.owner}.{self.field} = {shown(self.value)}: must be {self.allowed}"


def shown(value: object) -> str:
    """A setting's value as the user wrote it (a tuple was a TOML list)."""
    return repr(list(value) if isinstance(value, tuple) else value)


def require(config: object, field: str, ok: bool, allowed: str) -> None:
    """Raise :class:`ConfigError` for ``config.field`` unless ``ok``."""
    if not ok:
        raise ConfigError(type(config).__name__, field, getattr(config, field), allowed)


def require_positive(config: object, *fields: str) -> None:
    for field in fields:
        value = getattr(config, field)
        require(config, field, _is_finite(value) and value > 0, "a positive number")


def require_non_negative(config: object, *fields: str) -> None:
    for field in fields:
        value = getattr(config, field)
        require(config, field, _is_finite(value) and value >= 0, "a number >= 0")


def require_finite(config: object, *fields: str) -> None:
    for field in fields:
        require(config, field, _is_finite(getattr(config, field)), "a finite number")


def require_integer(config: object, *fields: str, minimum: int = 0) -> None:
    """Counts and seeds: integers of at least ``minimum`` (numpy's and SUMO's generators
    refuse a negative seed)."""
    for field in fields:
        value = getattr(config, field)
        ok = isinstance(value, Integral) and not isinstance(value, bool) and value >= minimum
        require(config, field, ok, f"an integer >= {minimum}")


def require_one_of(config: object, field: str, choices: tuple[str, ...]) -> None:
    require(config, field, getattr(config, field) in choices, f"one of {', '.join(choices)}")


def _is_finite(value: object) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)


def require_arguments(config: object, field: str) -> None:
    """Extra command-line arguments: a tuple of non-empty strings."""
    value = getattr(config, field)
    ok = isinstance(value, tuple) and all(isinstance(a, str) and a for a in value)
    require(config, field, ok, "a list of non-empty strings")
