"""What one episode came to: :class:`EpisodeOutcome`, and the id that names its log."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from rcr_sumo.maps.semantic_map import WALKABLE_CLASSES
from rcr_sumo.recording.records import Outcome


def episode_id(scenario_name: str, method: str, episode: int) -> str:
    """An episode's id, which names its log: ``downtown-reactive-0007``; a policy of the
    user's (``package.module:Class``) as ``package.module.Class`` (no colon in a file name)."""
    return f"{scenario_name}-{method.replace(':', '.')}-{episode:04d}"


@dataclass(frozen=True)
class EpisodeOutcome:
    """The result of one episode (picklable, so it crosses process boundaries)."""

    episode_id: str
    scenario: str
    map: str
    method: str
    episode: int
    seed: int
    outcome: Outcome
    reason: str  # the outcome in words, with its details ("time limit 600 s")
    time_s: float = 0.0
    steps: int = 0
    path_length_m: float = 0.0
    distance_m: dict = field(default_factory=lambda: dict.fromkeys(WALKABLE_CLASSES, 0.0))
    relaxations: int = 0
    relaxed_regions: tuple[str, ...] = ()
    collisions: int = 0
    near_misses: int = 0
    min_vehicle_distance_m: float | None = None
    constrained_classes: tuple[str, ...] = ()  # what the task forbids; () if not known
    start_xy_m: tuple[float, float] | None = None
    goal_xy_m: tuple[float, float] | None = None
    wall_s: float = 0.0  # the whole episode, setup included
    loop_wall_s: float = 0.0  # the stepping loop only: navigator + SUMO + bookkeeping
    loop_cpu_s: float = 0.0
    sumo_step_wall_s: float = 0.0  # of the loop's wall, inside SUMO's own simulation step
    log_path: str | None = None
    picture_path: str | None = None

    @property
    def success(self) -> bool:
        return self.outcome is Outcome.GOAL_REACHED

    @property
    def crashed(self) -> bool:
        """The worker died (SUMO crash, killed, time-out)."""
        return self.outcome is Outcome.CRASHED

    @property
    def violation_m(self) -> float:
        """Metres walked where the task forbids (on its constrained classes)."""
        return sum(self.distance_m.get(label, 0.0) for label in self.constrained_classes)

    def log_record(self) -> dict:
        """The result as the log's rcr_sumo.EpisodeResult message wants it."""
        record = asdict(self)
        for key in ("log_path", "picture_path", "relaxed_regions", "start_xy_m", "goal_xy_m"):
            record.pop(key)
        record["outcome"] = self.outcome.value
        record["success"] = self.success
        record["constrained_classes"] = list(self.constrained_classes)
        record["relaxed_regions"] = ",".join(self.relaxed_regions)
        return record
