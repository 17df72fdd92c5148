"""Eqs. 3-5, the crossover weight, and the commonsense sources."""

from __future__ import annotations

import gzip
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rcr_sumo.errors import InputError
from rcr_sumo.relaxation.commonsense import (
    PAPER_SCORES,
    NumberbatchScores,
    PaperScores,
    commonsense_from_similarities,
)
from rcr_sumo.relaxation.scores import (
    PAPER_CROSSOVER_M,
    PAPER_WEIGHT,
    Candidate,
    Scoring,
    distance_score,
    manhattan_m,
    score_arrays,
    score_candidates,
    weight_for_crossover,
)


def test_distance_score_is_eq_3():
    assert distance_score(0.0, 400.0) == 1.0
    assert distance_score(400.0, 400.0) == 0.5
    assert distance_score(800.0, 400.0) == 0.0


def test_the_paper_weight_means_30_m_on_a_390_m_map():
    crosswalk, grass = PAPER_SCORES["crosswalk"], PAPER_SCORES["grass"]
    w = weight_for_crossover(PAPER_CROSSOVER_M, 388.7, crosswalk, grass)
    assert w == pytest.approx(PAPER_WEIGHT, rel=1e-3)


@pytest.mark.parametrize("map_size_m", [150.0, 390.0, 1200.0])
def test_crossover_weight_makes_grass_win_exactly_beyond_d(map_size_m):
    source = PaperScores()
    w = weight_for_crossover(30.0, map_size_m, source.score("crosswalk"), source.score("grass"))
    goal = (0.0, 0.0)
    grass = Candidate("grass_1", "grass", (50.0, 0.0))
    near_crosswalk = Candidate("crosswalk_1", "crosswalk", (50.0 + 29.0, 0.0))
    far_crosswalk = Candidate("crosswalk_2", "crosswalk", (50.0 + 31.0, 0.0))
    best_near = score_candidates([grass, near_crosswalk], goal, map_size_m, source, w)[0]
    best_far = score_candidates([grass, far_crosswalk], goal, map_size_m, source, w)[0]
    assert best_near.candidate.label == "crosswalk"
    assert best_far.candidate.label == "grass"


def test_scoring_modes_rank_by_their_term():
    source = PaperScores()
    goal = (0.0, 0.0)
    road_near = Candidate("road_1", "road", (5.0, 0.0))
    crosswalk_far = Candidate("crosswalk_1", "crosswalk", (300.0, 0.0))
    both = [road_near, crosswalk_far]
    distance = score_candidates(both, goal, 400.0, source, PAPER_WEIGHT, Scoring.DISTANCE_ONLY)
    commonsense = score_candidates(
        both, goal, 400.0, source, PAPER_WEIGHT, Scoring.COMMONSENSE_ONLY
    )
    assert distance[0].candidate is road_near
    assert commonsense[0].candidate is crosswalk_far
    combined = score_candidates(both, goal, 400.0, source, PAPER_WEIGHT)
    best = combined[0]
    assert best.combined_score == pytest.approx(
        PAPER_WEIGHT * best.distance_score + best.commonsense_score
    )


def test_paper_scores_and_unknown_labels():
    source = PaperScores()
    assert source.score("crosswalk") == 0.59
    assert source.score("grass") == 0.44
    assert source.score("road") == 0.20
    with pytest.raises(InputError, match="no commonsense score for label 'lava'"):
        source.score("lava")
    with pytest.raises(InputError, match="in \\[0, 1\\]"):
        PaperScores({"road": 1.5})


def test_eq_4_from_similarities():
    assert commonsense_from_similarities(1.0, 0.0) == 1.0
    assert commonsense_from_similarities(0.4, 1.0) == pytest.approx(0.2)


def _vectors_file(tmp_path, rows, *, header=True, gz=False, prefix="/c/en/"):
    lines = [f"{len(rows)} {len(next(iter(rows.values())))}"] if header else []
    lines += [f"{prefix}{w} " + " ".join(f"{v:.6f}" for v in vec) for w, vec in rows.items()]
    text = "\n".join(lines) + "\n"
    path = tmp_path / ("vectors.txt.gz" if gz else "vectors.txt")
    if gz:
        with gzip.open(path, "wt") as out:
            out.write(text)
    else:
        path.write_text(text)
    return path


def _unit(angle_deg):
    a = np.radians(angle_deg)
    return [float(np.cos(a)), float(np.sin(a)), 0.0]


@pytest.mark.parametrize("gz", [False, True])
@pytest.mark.parametrize("prefix", ["/c/en/", ""])
def test_numberbatch_loader_computes_eq_4(tmp_path, gz, prefix):
    # Vectors in a plane: cosine similarity is the cosine of the angle between them.
    rows = {
        "sidewalk": _unit(0),
        "road": _unit(90),
        "crosswalk": _unit(30),
        "bike": _unit(60),
        "lane": _unit(80),
    }
    path = _vectors_file(tmp_path, rows, gz=gz, prefix=prefix)
    source = NumberbatchScores.from_file(path, ["crosswalk", "bike_lane"])
    expected = (np.cos(np.radians(30)) - np.cos(np.radians(60)) + 1) / 2
    assert source.score("crosswalk") == pytest.approx(expected)
    # A multi-word label with no vector of its own: the mean of its words' vectors.
    mean = np.mean([_unit(60), _unit(80)], axis=0)
    angle = np.degrees(np.arctan2(mean[1], mean[0]))
    expected_lane = (np.cos(np.radians(angle)) - np.cos(np.radians(90 - angle)) + 1) / 2
    assert source.score("bike_lane") == pytest.approx(expected_lane)


def test_numberbatch_skips_other_languages_and_header_is_optional(tmp_path):
    path = tmp_path / "v.txt"
    path.write_text("/c/de/road 9 9 9\n/c/en/road 0 1 0\n/c/en/sidewalk 1 0 0\n/c/en/grass 1 1 0\n")
    source = NumberbatchScores.from_file(path, ["grass"])
    assert source.score("grass") == pytest.approx(0.5)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("", "is empty"),
        ("/c/en/road 0 1\n/c/en/sidewalk 1 0 0\n", "row has 3 numbers, expected 2 like the rows"),
        ("2 3\n/c/en/road 0 1\n", "row has 2 numbers, expected 3 as the header says"),
        # a word alone (or a tab-separated row) once read as "row has 0 numbers, expected 0"
        ("/c/en/road\n/c/en/sidewalk 1 0 0\n", "bad.txt:1: row has a word and no numbers"),
        ("/c/en/road\t0\t1\n", "bad.txt:1: row has a word and no numbers"),
        ("/c/en/road 0 1 0\n/c/en/sidewalk 1 0 x\n", "not a row of numbers"),
        ("/c/en/road 0 1 0\n/c/en/grass 1 0 0\n", "no vector for 'sidewalk'"),
        ("/c/en/road 0 1 0\n/c/en/sidewalk 1 0 0\n", "no word vector for label 'grass'"),
    ],
)
def test_bad_numberbatch_files_are_clear_errors(tmp_path, content, message):
    path = tmp_path / "bad.txt"
    path.write_text(content)
    with pytest.raises(InputError, match=message):
        NumberbatchScores.from_file(path, ["grass"])


def test_missing_numberbatch_file(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        NumberbatchScores.from_file(tmp_path / "none.txt", ["grass"])


def test_crossover_needs_crosswalk_above_grass():
    with pytest.raises(InputError, match="crosswalks to score above grass"):
        weight_for_crossover(30.0, 400.0, 0.4, 0.5)
    with pytest.raises(InputError, match="positive"):
        weight_for_crossover(0.0, 400.0, 0.59, 0.44)


@given(
    st.tuples(st.floats(-500, 500), st.floats(-500, 500)),
    st.tuples(st.floats(-500, 500), st.floats(-500, 500)),
    st.floats(-180, 180),
)
@settings(max_examples=200, deadline=None)
def test_manhattan_along_turned_axes_is_the_l1_distance_in_the_turned_frame(a, b, angle_deg):
    theta = math.radians(angle_deg)

    def turned(p):  # coordinates along axes turned by theta
        return (
            p[0] * math.cos(theta) + p[1] * math.sin(theta),
            -p[0] * math.sin(theta) + p[1] * math.cos(theta),
        )

    (ua, va), (ub, vb) = turned(a), turned(b)
    assert manhattan_m(a, b, theta) == pytest.approx(abs(ua - ub) + abs(va - vb), abs=1e-6)
    # a quarter turn names the same axes
    assert manhattan_m(a, b, theta) == pytest.approx(
        manhattan_m(a, b, theta + math.pi / 2), abs=1e-6
    )
    centres = np.array([a])
    d_m = score_arrays(centres, np.array([0.5]), b, 400.0, 3.0, Scoring.COMBINED, theta)[0]
    assert d_m[0] == manhattan_m(a, b, theta)  # the vector and the scalar form agree exactly


def test_manhattan_along_a_street_of_a_turned_grid_is_its_length():
    theta = math.radians(-21.3)
    along = (100.0 * math.cos(theta), 100.0 * math.sin(theta))  # 100 m down a street
    assert manhattan_m((0.0, 0.0), along, theta) == pytest.approx(100.0)
    assert manhattan_m((0.0, 0.0), along) == pytest.approx(
        100.0 * (math.cos(theta) + abs(math.sin(theta)))
    )  # 1.29 times as far along the map's axes
    assert manhattan_m((1.0, 2.0), (4.0, -2.0)) == 7.0  # default: the map's axes, unchanged
