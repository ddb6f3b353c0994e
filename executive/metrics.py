"""Episode metrics (the paper's: smoothing actions, coverage over steps, fold success, duration, cycle time, FPH).

Every time is robot time from the world's clock. Leaves write into the episode's :class:`EpisodeMetrics`;
:func:`summarise` aggregates episodes and :func:`format_table` prints them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace

SMOOTHING_PRIMITIVES = ("fling", "pick_and_place", "drag", "fling_to_fold", "move")


@dataclass
class ActionRecord:
    primitive: str
    status: str
    reason: str
    start_s: float
    robot_time_s: float
    phase_times_s: dict
    folding: bool = False  # taken after the fold instruction was registered (a move before a fold line)
    label: str = ""  # what the tree calls this use of the primitive (RunPrimitive's 'label' port), e.g. "turn"

    @property
    def executed(self) -> bool:
        """The robot moved: anything but a plan refused before motion (unreachable/collision at 0 s)."""
        return self.status == "ok" or self.robot_time_s > 1e-6


@dataclass
class EpisodeMetrics:
    episode: int = 0
    seed: int = 0
    garment: str = ""
    tree: str = ""
    start_s: float = 0.0
    end_s: float = 0.0
    actions: list[ActionRecord] = field(default_factory=list)
    coverage: list[float] = field(default_factory=list)  # after every segmentation
    coverage_after_action: list[float] = field(default_factory=list)  # after each smoothing action
    steps: int = 0  # counted against the horizon
    sufficiently_smoothed: bool = False
    folded: bool = False  # every fold line executed successfully
    status: str = ""  # the root's final status
    failure: str = ""  # why the episode failed (the feedback of the deepest failing node)
    ticks: int = 0
    samples_saved: int = 0
    reset_s: float = 0.0  # robot time of the scene reset before the episode (part of the cycle time)
    folding: bool = False  # the fold phase has begun (set when an instruction is registered)
    _pending_coverage: bool = False
    # called once, with no arguments, when the fold phase begins (begin_folding), before anything of it moves: the
    # hand-over from smoothing to folding (the bench's --save-handover keeps the cloth's state there)
    on_fold_start: object = field(default=None, repr=False, compare=False)

    def begin_folding(self) -> None:
        """The fold phase begins (an instruction registered, or the turn before it planned): later actions belong
        to the fold; ``on_fold_start`` runs the first time."""
        if not self.folding and callable(self.on_fold_start):
            self.on_fold_start()
        self.folding = True

    def _smoothing(self, rec: ActionRecord) -> bool:
        return rec.primitive in SMOOTHING_PRIMITIVES and rec.executed and not rec.folding

    def add_action(self, rec: ActionRecord) -> None:
        if self.folding:
            rec.folding = True
        self.actions.append(rec)
        if self._smoothing(rec):
            self._pending_coverage = True

    def add_coverage(self, c: float) -> None:
        self.coverage.append(float(c))
        if self._pending_coverage:
            self.coverage_after_action.append(float(c))
            self._pending_coverage = False

    @property
    def smoothing_actions(self) -> int:
        """Executed smoothing primitives (retries included; plans refused before any motion not counted)."""
        return sum(1 for a in self.actions if self._smoothing(a))

    @property
    def refused_attempts(self) -> int:
        """Candidates the skills refused before moving (IK/collision/workspace): tried, not executed."""
        return sum(1 for a in self.actions if not a.executed)

    @property
    def grasp_failures(self) -> int:
        return sum(1 for a in self.actions if a.status == "grasp_failed")

    @property
    def duration_s(self) -> float:
        return max(0.0, self.end_s - self.start_s)

    @property
    def cycle_time_s(self) -> float:
        return self.duration_s + self.reset_s

    def to_dict(self) -> dict:
        d = asdict(replace(self, on_fold_start=None))  # the hook may hold the world: not copied, not written
        d.pop("_pending_coverage", None)
        d.pop("on_fold_start", None)
        d.update(smoothing_actions=self.smoothing_actions, duration_s=self.duration_s, cycle_time_s=self.cycle_time_s,
                 grasp_failures=self.grasp_failures, refused_attempts=self.refused_attempts)
        return d


def summarise(episodes: list[EpisodeMetrics]) -> dict:
    """Aggregates over all episodes (the paper's): cycle time = (reset + episode) robot time per episode;
    FPH = folds per hour of that time; duration = mean episode time of the folded ones."""
    n = len(episodes)
    total_s = sum(e.cycle_time_s for e in episodes)
    folds = [e for e in episodes if e.folded]
    success = sum(1 for e in episodes if e.status == "SUCCESS")
    return {
        "episodes": n,
        "success_rate": success / n if n else 0.0,
        "folds": len(folds),
        "mean_smoothing_actions": sum(e.smoothing_actions for e in episodes) / n if n else 0.0,
        "mean_duration_folded_s": sum(e.duration_s for e in folds) / len(folds) if folds else None,
        "cycle_time_s": total_s / n if n else 0.0,
        "fph": 3600.0 * len(folds) / total_s if total_s > 0 else 0.0,
        "robot_time_s": total_s,
    }


def format_table(episodes: list[EpisodeMetrics]) -> str:
    rows = ["ep  seed  status   actions  coverage after each action        smoothed folded  duration_s  cycle_s  "
            "failure",
            "--  ----  -------  -------  --------------------------------  -------- ------  ----------  -------  "
            "-------"]
    for e in episodes:
        cov = " ".join(f"{c:.2f}" for c in e.coverage_after_action) or "-"
        rows.append(f"{e.episode:<3} {e.seed:<5} {e.status:<8} {e.smoothing_actions:<8} {cov[:32]:<33} "
                    f"{'yes' if e.sufficiently_smoothed else 'no':<8} {'yes' if e.folded else 'no':<7} "
                    f"{e.duration_s:<11.1f} {e.cycle_time_s:<8.1f} {e.failure[:60]}")
    s = summarise(episodes)
    dur = "-" if s["mean_duration_folded_s"] is None else f"{s['mean_duration_folded_s']:.1f} s"
    rows.append(f"tree success {s['success_rate']:.0%}  folds {s['folds']}/{s['episodes']}  mean smoothing actions "
                f"{s['mean_smoothing_actions']:.1f}  mean duration (folded) {dur}  cycle time {s['cycle_time_s']:.1f} s  "
                f"FPH {s['fph']:.1f}  (robot time)")
    return "\n".join(rows)
