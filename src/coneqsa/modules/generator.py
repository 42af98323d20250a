"""The Generator: starts the scenario and emits its questions at their arrival times.

It is the one module that holds the annotations (true answer, urgency): it writes them into the
``question_arrived`` log event for the evaluator, and passes the agent only the text and choices.
"""

from __future__ import annotations

from coneqsa.dataset.schema import Scenario
from coneqsa.modules.base import Module, Outbox
from coneqsa.protocol.messages import EpisodeStart, QuestionArrived, QuestionAsked, ScenarioStarted, TeamStarted

__all__ = ["Generator"]


class Generator(Module):
    name = "generator"
    subscribes = (EpisodeStart,)

    def __init__(self, scenario: Scenario, *, method: str, step_seconds: float, digest: str = "",
                 team: TeamStarted | None = None) -> None:
        """``team``: a team's start (its robots' poses and allocation), logged after the scenario's start."""
        super().__init__()
        self.scenario, self.method, self.step_seconds, self.digest = scenario, method, step_seconds, digest
        self.team = team

    def on_episode_start(self, msg: EpisodeStart) -> Outbox:
        sc = self.scenario
        out: Outbox = [ScenarioStarted(t=0.0, scenario=sc.id, method=self.method, max_steps=sc.max_steps,
                                       step_seconds=self.step_seconds, n_questions=len(sc.questions),
                                       scenario_digest=self.digest)]
        if self.team is not None:
            out.append(self.team)
        order = sorted(range(len(sc.questions)), key=lambda i: (sc.questions[i].arrival_s, i))
        for i in order:
            q = sc.questions[i]
            out.append(QuestionArrived(t=q.arrival_s, qid=q.id, text=q.text, choices=q.choices, answer=q.answer,
                                       urgency=q.urgency, category=q.category, max_steps=sc.max_steps))
            out.append(QuestionAsked(t=q.arrival_s, qid=q.id, text=q.text, choices=q.choices))
        return out
