"""Commonsense scores of constrained labels (paper Eq. 4), behind one small interface.

``S_c(label) = (w_sidewalk - w_road + 1) / 2`` where ``w_sidewalk`` and ``w_road`` are the
cosine similarities of the label's word vector to those of "sidewalk" and "road" in
ConceptNet Numberbatch. Two sources:

- :class:`PaperScores`: the values the paper published (crosswalk 0.59, grass 0.44,
  road 0.20); the default, since Numberbatch cannot be downloaded on every machine;
- :class:`NumberbatchScores`: Eq. 4 computed from a Numberbatch text file a user brings
  (word2vec text format, plain or gzipped, ``/c/en/word`` keys or bare words).
"""

from __future__ import annotations

import gzip
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from rcr_sumo.errors import InputError

PAPER_SCORES = {"crosswalk": 0.59, "grass": 0.44, "road": 0.20}

SIDEWALK_WORD = "sidewalk"
ROAD_WORD = "road"


class CommonsenseSource(Protocol):
    """Gives the commonsense score S_c in [0, 1] of a constrained label."""

    name: str

    def score(self, label: str) -> float: ...

    def knows(self, label: str) -> bool: ...


@dataclass(frozen=True)
class PaperScores:
    """The commonsense scores published in the paper (or a user's own table)."""

    scores: Mapping[str, float] = field(default_factory=lambda: dict(PAPER_SCORES))
    name: str = "paper"

    def __post_init__(self) -> None:
        for label, value in self.scores.items():
            if not 0.0 <= float(value) <= 1.0:
                raise InputError(f"commonsense score of {label!r} must be in [0, 1], got {value}")

    def knows(self, label: str) -> bool:
        return label in self.scores

    def score(self, label: str) -> float:
        if label not in self.scores:
            known = ", ".join(sorted(self.scores))
            raise InputError(f"no commonsense score for label {label!r} (known: {known})")
        return float(self.scores[label])


def commonsense_from_similarities(w_sidewalk: float, w_road: float) -> float:
    """Eq. 4: ``(w_sidewalk - w_road + 1) / 2``, clipped to [0, 1]."""
    return float(np.clip((w_sidewalk - w_road + 1.0) / 2.0, 0.0, 1.0))


@dataclass(frozen=True)
class NumberbatchScores:
    """Eq. 4 from word vectors: similarities of each label to "sidewalk" and "road"."""

    vectors: Mapping[str, np.ndarray]
    source: str = "numberbatch"
    name: str = "numberbatch"

    @classmethod
    def from_file(cls, path: str | Path, labels: Iterable[str]) -> NumberbatchScores:
        """Read only the vectors the labels need from a Numberbatch file.

        A multi-word label (``bike_lane``) uses the phrase's own vector when the file has
        one, else the mean of its words' vectors. Every label must be covered: a label with
        no vector is an error here, at load time, not in the middle of an episode.
        """
        labels = list(labels)
        wanted = {SIDEWALK_WORD, ROAD_WORD}
        for label in labels:
            wanted.add(label)
            wanted.update(label.split("_"))
        vectors = read_word_vectors(path, wanted)
        for word in (SIDEWALK_WORD, ROAD_WORD):
            if word not in vectors:
                raise InputError(f"{path}: no vector for {word!r}, which Eq. 4 compares against")
        scores = cls(vectors, source=str(path))
        for label in labels:
            scores.vector(label)  # raises for a label the file does not cover
        return scores

    def vector(self, label: str) -> np.ndarray:
        if label in self.vectors:
            return self.vectors[label]
        words = label.split("_")
        if len(words) > 1 and all(word in self.vectors for word in words):
            return np.mean([self.vectors[word] for word in words], axis=0)
        raise InputError(f"{self.source}: no word vector for label {label!r}")

    def knows(self, label: str) -> bool:
        try:
            self.vector(label)
        except InputError:
            return False
        return True

    def similarity(self, word_a: str, word_b: str) -> float:
        a, b = self.vector(word_a), self.vector(word_b)
        norms = np.linalg.norm(a) * np.linalg.norm(b)
        return float(a @ b / norms) if norms > 0 else 0.0

    def score(self, label: str) -> float:
        return commonsense_from_similarities(
            self.similarity(label, SIDEWALK_WORD), self.similarity(label, ROAD_WORD)
        )


def read_word_vectors(path: str | Path, wanted: set[str]) -> dict[str, np.ndarray]:
    """Vectors of ``wanted`` words from a word2vec text file (optionally gzipped).

    Accepts an optional ``COUNT DIM`` header line, ``/c/en/word`` or bare-word keys (other
    languages' ``/c/xx/`` keys are skipped). Rows of differing lengths are an error.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"commonsense file {path} does not exist")
    opener = gzip.open if path.suffix == ".gz" else open
    vectors: dict[str, np.ndarray] = {}
    dimension = None
    rows = 0
    try:
        with opener(path, "rt", encoding="utf-8") as lines:
            for number, line in enumerate(lines, start=1):
                parts = line.rstrip("\n").split(" ")
                if number == 1 and len(parts) == 2 and all(p.isdigit() for p in parts):
                    dimension = int(parts[1])  # word2vec header: count, dimension
                    continue
                if not line.strip():
                    continue
                rows += 1
                length = len(parts) - 1
                if length == 0:
                    raise InputError(
                        f"{path}:{number}: row has a word and no numbers "
                        "(expected 'word x1 x2 ...', space-separated)"
                    )
                if dimension is None:
                    dimension = length
                if length != dimension:
                    source = "like the rows before" if rows > 1 else "as the header says"
                    raise InputError(
                        f"{path}:{number}: row has {length} numbers, expected {dimension} {source}"
                    )
                word = _bare_word(parts[0])
                if word is not None and word in wanted and word not in vectors:
                    vectors[word] = _parse_vector(parts[1:], path, number)
    except (OSError, UnicodeDecodeError, EOFError) as error:
        raise InputError(f"cannot read commonsense file {path}: {error}") from None
    if rows == 0:
        raise InputError(f"commonsense file {path} is empty")
    return vectors


def _bare_word(key: str) -> str | None:
    if key.startswith("/c/"):
        parts = key.split("/")
        if len(parts) < 4 or parts[2] != "en":
            return None
        return parts[3]
    return key


def _parse_vector(numbers: list[str], path: Path, line_number: int) -> np.ndarray:
    try:
        return np.array([float(n) for n in numbers])
    except ValueError:
        raise InputError(f"{path}:{line_number}: not a row of numbers") from None
