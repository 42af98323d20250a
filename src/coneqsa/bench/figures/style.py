"""Colours shared by the episode figures: one per question (by arrival), one per robot of a team, and the
urgency scale."""

from __future__ import annotations

from matplotlib.colors import Colormap, LinearSegmentedColormap

from coneqsa.timeline import EpisodeLog

__all__ = ["QUESTION_COLORS", "ROBOT_COLORS", "URGENCY_CMAP", "question_color", "robot_color"]

#: One colour per question (in order of arrival), strong enough to read over the pastel room fills.
#: Neither red nor green, which the timeline keeps for wrong and right answers.
QUESTION_COLORS: tuple[str, ...] = ("#1f5fbf", "#ff7f0e", "#8e44ad", "#00897b", "#8c564b", "#e377c2",
                                    "#1b2a6b", "#b8860b", "#555555", "#6b8e23")
#: Annotated urgency 0 -> 1: pale yellow (low) to dark red (high).
URGENCY_CMAP: Colormap = LinearSegmentedColormap.from_list("urgency", ["#fff1a8", "#fdae61", "#d7301f",
                                                                        "#67000d"])


#: One colour per robot of a team (its trajectory, its runs on the timeline): dark and distinct from the
#: question colours' blues and from the frontiers' green.
ROBOT_COLORS: tuple[str, ...] = ("#222222", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#a6761d", "#1b9e77",
                                 "#e6ab02")


def robot_color(robot: int) -> str:
    """The colour of a team's robot ``robot`` in every panel, cycling."""
    return ROBOT_COLORS[robot % len(ROBOT_COLORS)]


def question_color(ep: EpisodeLog, qid: str) -> str:
    """The colour of ``qid`` in every panel: its rank of arrival in ``QUESTION_COLORS``, cycling."""
    return QUESTION_COLORS[ep.position(qid) % len(QUESTION_COLORS)]
