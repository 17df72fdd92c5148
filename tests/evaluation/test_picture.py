"""The episode picture explains itself: the labels' legend and the map data's credit."""

from __future__ import annotations

import matplotlib
import matplotlib.pyplot as plt
import numpy as np

from rcr_sumo.evaluation.picture import draw_episode
from rcr_sumo.maps.semantic_map import Label, SemanticMap

matplotlib.use("Agg")


def test_the_episode_picture_has_the_label_legend_and_the_credit(tmp_path, monkeypatch):
    drawn = []
    close = plt.close
    monkeypatch.setattr(plt, "close", lambda fig: (drawn.append(fig), close(fig)))
    labels = np.full((200, 200), Label.SIDEWALK, dtype=np.uint8)  # 1 m cells from (0, 0)
    labels[40:50, :] = Label.ROAD
    labels[40:50, 30:34] = Label.CROSSWALK
    labels[180:, 180:] = Label.GRASS  # far off the episode's view: not in its legend
    semantic = SemanticMap(labels, 1.0, (0.0, 0.0))
    trace = [(31.0, 35.0), (32.0, 45.0), (33.0, 55.0)]
    output = draw_episode(
        semantic, trace, [(32.0, 45.0)], [], trace[0], trace[-1], tmp_path / "ep.png",
        title="e0: goal reached", credit="© OpenStreetMap contributors (ODbL)",
    )  # fmt: skip
    assert output.stat().st_size > 1000
    (fig,) = drawn
    legend = [text.get_text() for text in fig.axes[0].get_legend().get_texts()]
    assert legend[:3] == ["sidewalk", "crosswalk", "road"]  # the labels in view, Label order
    assert "grass" not in legend
    assert {"trajectory", "relaxed regions", "start", "goal"} <= set(legend)
    assert "© OpenStreetMap contributors (ODbL)" in [text.get_text() for text in fig.texts]
