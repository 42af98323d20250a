"""The timeline panel: one row per question with its arrival, waits (who got the steps, and why),
exploration runs coloured by annotated urgency (a team's: one lane per robot, outlined in the robot's
colour and labelled with it), preemptions and the answer."""

from __future__ import annotations

from matplotlib.axes import Axes
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from coneqsa.bench.figures.style import URGENCY_CMAP, question_color, robot_color
from coneqsa.protocol import Enqueued, Selected
from coneqsa.timeline import EpisodeLog, QuestionTimeline, Wait

__all__ = ["draw_timeline", "timeline_legend"]


def draw_timeline(ax: Axes, ep: EpisodeLog, *, now: float | None = None) -> Rectangle | None:
    """One row per question: arrival, waits (hatched, with who got the steps), exploration runs coloured
    by annotated urgency, preemptions, and the answer (✓/✗, direct). With ``now``, a veil hides the future
    and is returned so that an animation can move it."""
    norm = Normalize(0.0, 1.0)
    span = max(ep.end_t, ep.step_seconds)
    for row, q in enumerate(ep.questions):
        _timeline_row(ax, ep, q, row, norm, span)
    n = len(ep.questions)
    ax.set_ylim(n - 0.35, -0.85)
    ax.set_xlim(-0.02 * span, span * 1.25)
    ax.set_yticks(range(n))
    ax.set_yticklabels([f"{q.label}\n{q.category}\nu={q.urgency:.2f}" for q in ep.questions], fontsize=7)
    for tick, q in zip(ax.get_yticklabels(), ep.questions, strict=True):
        tick.set_color(question_color(ep, q.qid))
        tick.set_fontweight("bold")
    ax.set_xlabel("time (s)", fontsize=8)
    ax.tick_params(axis="x", labelsize=7)
    ax.grid(axis="x", color="#e6e6e6", linewidth=0.6, zorder=0)
    ax.set_axisbelow(True)
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)
    veil = None
    if now is not None:
        veil = Rectangle((now, -1.0), span * 2, n + 1.0, facecolor="white", alpha=0.8, edgecolor="none",
                         zorder=20)
        ax.add_patch(veil)
    return veil


def _timeline_row(ax: Axes, ep: EpisodeLog, q: QuestionTimeline, row: int, norm: Normalize, span: float) -> None:
    y, color = row, question_color(ep, q.qid)
    text = q.text if len(q.text) <= 70 else q.text[:67] + "..."
    ax.text(0.0, y - 0.36, f"{text}  (truth {q.truth})", fontsize=6, color="#555555", va="bottom", ha="left",
            style="italic", zorder=5)
    ax.plot([q.t_arrived], [y - 0.22], marker="v", color="black", markersize=5, zorder=6)
    for w in q.waits:
        ax.add_patch(Rectangle((w.t0, y - 0.13), w.t1 - w.t0, 0.26, facecolor="#f2f2f2", edgecolor="#9a9a9a",
                               hatch="////", linewidth=0.5, zorder=3))
        label = _wait_label(ep, q, w)
        if label:
            wide = (w.t1 - w.t0) > 0.16 * span
            ax.text((w.t0 + w.t1) / 2 if wide else w.t0, y + 0.2, label, fontsize=6.3,
                    color="#a00000" if w.after_preemption_by else "#333333", ha="center" if wide else "left",
                    va="top", zorder=7)
    if ep.team:
        _robot_runs(ax, ep, q, y, norm, span)
    for a, b in () if ep.team else q.runs:
        ax.add_patch(Rectangle((a, y - 0.2), b - a, 0.4, facecolor=URGENCY_CMAP(norm(q.urgency)), edgecolor=color,
                               linewidth=1.4, zorder=4))
    for t, _ in q.preemptions:
        ax.plot([t, t], [y - 0.3, y + 0.3], color="#c00000", linewidth=2.6, solid_capstyle="butt", zorder=8)
    if q.t_answer is not None:
        _answer_mark(ax, q, y, color)


def _robot_runs(ax: Axes, ep: EpisodeLog, q: QuestionTimeline, y: float, norm: Normalize, span: float) -> None:
    """A team's runs for ``q``: one lane per robot inside the row, outlined in the robot's colour, ``r<k>`` at
    the start of each run wide enough to hold it."""
    lane = 0.4 / ep.robots
    for r, a, b in q.robot_runs:
        top = y - 0.2 + r * lane
        ax.add_patch(Rectangle((a, top), b - a, lane, facecolor=URGENCY_CMAP(norm(q.urgency)),
                               edgecolor=robot_color(r), linewidth=1.4, zorder=4))
        if b - a > 0.03 * span:
            ax.text(a + 0.004 * span, top + lane / 2, f"r{r}", fontsize=5.5, color=robot_color(r), va="center",
                    ha="left", fontweight="bold", zorder=5)


def _wait_label(ep: EpisodeLog, q: QuestionTimeline, w: Wait) -> str:
    """"waits for q1, q4" and, on a second line, why: a dependency, FIFO order or the priorities."""
    if w.t1 - w.t0 < 1e-9:
        return ""
    if not w.served:
        return "in the pool (no step taken)"
    who = ", ".join(ep.label(s) for s in w.served)
    why = _wait_reason(ep, q, w)
    head = f"preempted by {ep.label(w.after_preemption_by)}, " if w.after_preemption_by else ""
    return f"{head}waits for {who}" + (f"\n{why}" if why else "")


def _wait_reason(ep: EpisodeLog, q: QuestionTimeline, w: Wait) -> str:
    if q.pending and q.depends_on and w.t0 <= q.t_arrived + 1e-9:
        return f"needs {', '.join(ep.label(d) for d in q.depends_on)}'s answer first"
    if ep.scheduling == "fifo":
        return "FIFO order"
    rival = w.served[0]
    snap = next((e for e in reversed(ep.events) if isinstance(e, Selected) and e.qid == rival
                 and e.t <= w.t1 + 1e-9), None)
    if snap is None or rival not in snap.priorities:
        return ""
    theirs = snap.priorities[rival]
    mine = snap.priorities.get(q.qid)
    if mine is None:
        mine = next((e.priority for e in reversed(ep.events) if isinstance(e, Enqueued) and e.qid == q.qid
                     and e.t <= w.t0 + 1e-9), None)
    if mine is None:
        return ""
    if mine < theirs:
        return f"lower priority ({mine:.2f} < {ep.label(rival)}'s {theirs:.2f})"
    return f"priority {mine:.2f} ≥ {ep.label(rival)}'s {theirs:.2f}, under the preemption margin"


def _answer_mark(ax: Axes, q: QuestionTimeline, y: float, color: str) -> None:
    ok = q.correct
    mark_color = "#1a9641" if ok else "#c00000"
    if q.direct:
        ax.plot([q.t_answer], [y], marker="*", markersize=14, color=mark_color, markeredgecolor="black",
                markeredgewidth=0.6, zorder=9)
    else:
        ax.plot([q.t_answer], [y], marker="o" if ok else "X", markersize=8, color=mark_color,
                markeredgecolor="black", markeredgewidth=0.6, zorder=9)
    verdict = f"✓ {q.answer}" if ok else f"✗ {q.answer} (true {q.truth})"
    extra = " direct" if q.direct else ("\nbudget spent" if q.budget_spent else "")
    ax.annotate(f"{verdict}{extra}", (q.t_answer, y), xytext=(8, 0), textcoords="offset points", fontsize=7,
                va="center", color=mark_color, fontweight="bold", zorder=9)


def timeline_legend(ax: Axes, fig: Figure, ep: EpisodeLog | None = None) -> None:
    robots = [Patch(facecolor="white", edgecolor=robot_color(r), linewidth=1.4, label=f"robot {r}")
              for r in range(ep.robots)] if ep is not None and ep.team else []
    handles = [*robots,
        Line2D([], [], marker="v", linestyle="none", color="black", label="arrives"),
        Patch(facecolor="#f2f2f2", edgecolor="#9a9a9a", hatch="////", label="waits in the pool"),
        Patch(facecolor=URGENCY_CMAP(0.5), edgecolor="#444444", label="explored for (fill: urgency)"),
        Line2D([], [], marker="|", linestyle="none", color="#c00000", markersize=10, markeredgewidth=2.6,
               label="preempted"),
        Line2D([], [], marker="o", linestyle="none", color="#1a9641", markeredgecolor="black", label="right"),
        Line2D([], [], marker="X", linestyle="none", color="#c00000", markeredgecolor="black", label="wrong"),
        Line2D([], [], marker="*", linestyle="none", color="#1a9641", markeredgecolor="black", markersize=10,
               label="direct answer"),
    ]
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.075), ncol=7 if not robots else 6,
              fontsize=6.5,
              frameon=False, columnspacing=0.9, handletextpad=0.3)
    from matplotlib.cm import ScalarMappable

    bar = fig.colorbar(ScalarMappable(Normalize(0, 1), URGENCY_CMAP), ax=ax, fraction=0.02, pad=0.01, shrink=0.5)
    bar.set_label("annotated urgency", fontsize=7)
    bar.ax.tick_params(labelsize=6)
