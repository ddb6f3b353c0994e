"""Composites and decorators in the registry, plus the executive's own decorators.

- ``Timeout`` measures robot time from the world's clock (``ctx.now()``); py_trees' Timeout uses wall time.
- ``Guard`` re-checks a blackboard comparison every tick (an EternalGuard expressible in files and XML).
Both are ``PortsMixin`` decorators so py_trees' XML parser can rebuild them from an exported file.
"""

from __future__ import annotations

import operator

import py_trees
import yaml
from py_trees.common import ParallelPolicy, Status
from py_trees.ports import PortsMixin

from executive.errors import ExecutiveError
from executive.nodes import Arg, NodeType, register

OPERATORS = {"==": operator.eq, "!=": operator.ne, "<": operator.lt, "<=": operator.le, ">": operator.gt,
             ">=": operator.ge}


class Timeout(PortsMixin, py_trees.decorators.Decorator):
    """FAILURE (and stop the child) once ``duration_s`` of robot time has passed since it started."""

    INPUT_PORTS: dict = {}
    OUTPUT_PORTS: dict = {}

    def __init__(self, name: str, child, duration_s: float | str = 5.0, behaviour_class_name: str | None = None):
        super().__init__(name=name, child=child, behaviour_class_name=behaviour_class_name)
        self.duration_s = float(duration_s)
        self.clock = None
        self.start_s = 0.0

    def setup(self, **kwargs) -> None:
        ctx = kwargs.get("context")
        if ctx is None:
            raise ExecutiveError(f"{self.name}: setup() needs context=EpisodeContext(...) for the world clock")
        self.clock = ctx.now

    def initialise(self) -> None:
        self.start_s = self.clock()
        self.feedback_message = ""

    def update(self) -> Status:
        elapsed = self.clock() - self.start_s
        if self.decorated.status == Status.RUNNING and elapsed > self.duration_s:
            self.feedback_message = f"timed out after {elapsed:.2f} s robot time (limit {self.duration_s:g} s)"
            self.decorated.stop(Status.INVALID)
            return Status.FAILURE
        if self.decorated.status == Status.RUNNING:
            self.feedback_message = f"{self.duration_s - elapsed:.2f} s robot time left"
        return self.decorated.status


class Guard(PortsMixin, py_trees.decorators.Decorator):
    """Tick the child while ``{key} op value`` holds; once false, stop the child and return FAILURE."""

    INPUT_PORTS: dict = {}
    OUTPUT_PORTS: dict = {}

    def __init__(self, name: str, child, key: str = "", op: str = "==", value=True,
                 behaviour_class_name: str | None = None):
        super().__init__(name=name, child=child, behaviour_class_name=behaviour_class_name)
        self.key = key.strip("{}")
        self.op = OPERATORS[op]
        self.op_text = op
        self.value = yaml.safe_load(value) if isinstance(value, str) else value
        self.bb = self.attach_blackboard_client(name=f"{name}.guard")
        self.bb.register_key(key=self.key if self.key.startswith("/") else "/" + self.key,
                             access=py_trees.common.Access.READ)
        self.abs_key = self.key if self.key.startswith("/") else "/" + self.key

    def condition(self) -> bool:
        if not self.bb.exists(self.abs_key):
            return False
        return bool(self.op(self.bb.get(self.abs_key), self.value))

    def tick(self):
        if not self.condition():
            self.feedback_message = f"guard {self.key} {self.op_text} {self.value!r} is false"
            if self.status == Status.RUNNING:
                self.stop(Status.FAILURE)
            self.status = Status.FAILURE
            yield self
            return
        yield from super().tick()

    def update(self) -> Status:
        self.feedback_message = ""
        return self.decorated.status


def _policy(name: str, synchronise: bool):
    return {"success_on_all": lambda: ParallelPolicy.SuccessOnAll(synchronise=synchronise),
            "success_on_one": ParallelPolicy.SuccessOnOne}[name]()


_D = py_trees.decorators
_MEMORY = Arg(bool, doc="True: resume at the RUNNING child; False: re-tick from the first child every tick")
_BUILTINS = [
    NodeType("Sequence", "composite", "Tick children in order; FAILURE at the first failing child.",
             {"memory": _MEMORY}, lambda name, children, memory: py_trees.composites.Sequence(name, memory, children)),
    NodeType("Selector", "composite", "Tick children in order; SUCCESS at the first succeeding child (fallback).",
             {"memory": _MEMORY}, lambda name, children, memory: py_trees.composites.Selector(name, memory, children)),
    NodeType("Parallel", "composite", "Tick all children every tick; the policy decides the result.",
             {"policy": Arg(str, doc="success_on_all | success_on_one", choices=("success_on_all", "success_on_one")),
              "synchronise": Arg(bool, True, "success_on_all: do not re-tick children that already succeeded")},
             lambda name, children, policy, synchronise: py_trees.composites.Parallel(
                 name, _policy(policy, synchronise), children)),
    NodeType("Retry", "decorator", "Re-run the child after a FAILURE, up to num_failures failures in all.",
             {"num_failures": Arg(int, doc="failures allowed before giving up")},
             lambda name, child, num_failures: _D.Retry(name, child, num_failures)),
    NodeType("Repeat", "decorator", "Re-run the child after each SUCCESS until num_success successes (-1: forever).",
             {"num_success": Arg(int, doc="successes needed")},
             lambda name, child, num_success: _D.Repeat(name, child, num_success)),
    NodeType("Inverter", "decorator", "Swap SUCCESS and FAILURE.", {}, lambda name, child: _D.Inverter(name, child)),
    NodeType("SuccessIsFailure", "decorator", "Turn SUCCESS into FAILURE (e.g. 'acted: look again').", {},
             lambda name, child: _D.SuccessIsFailure(name, child)),
    NodeType("FailureIsSuccess", "decorator", "Turn FAILURE into SUCCESS (an optional step).", {},
             lambda name, child: _D.FailureIsSuccess(name, child)),
    NodeType("Timeout", "decorator", Timeout.__doc__, {"duration_s": Arg(float, doc="robot seconds")},
             lambda name, child, duration_s: Timeout(name, child, duration_s)),
    NodeType("Guard", "decorator", Guard.__doc__,
             {"key": Arg(str, doc="{key} read every tick"),
              "op": Arg(str, "==", "comparison", tuple(OPERATORS)),
              "value": Arg(object, doc="constant compared against")},
             lambda name, child, key, op, value: Guard(name, child, key, op, value), reads_args=("key",)),
]
for _t in _BUILTINS:
    register(_t)
