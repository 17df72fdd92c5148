"""The one exception family of rcr-sumo.

Every error a user can cause (a bad file, a bad formula, a bad scenario) is an
``RcrError``; the CLI prints its message on one line and exits non-zero. Anything
else escaping is a bug in rcr-sumo and keeps its traceback.
"""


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
