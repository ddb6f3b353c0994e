"""The node registry: every node type a tree file may name, with its typed arguments or ports and its docs.

One mapping (:data:`NODE_TYPES`), never an if/elif chain. Composites and decorators take constant *arguments*
(``memory``, ``num_failures`` ...); leaves take *ports* (``py_trees.ports.PortInformation``), each either a constant
or a ``{key}`` blackboard wiring. Leaves are :class:`Leaf` subclasses registered with :func:`leaf`; being
``py_trees.ports.BehaviourWithPorts`` they are also found by py_trees' own BehaviorTree.CPP XML parser.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any, Callable

import py_trees
from py_trees.common import Status
from py_trees.ports import BehaviourWithPorts, NoDataAvailable, PortInformation

from executive.errors import ExecutiveError

log = logging.getLogger(__name__)
REQUIRED = object()


@dataclass(frozen=True)
class Arg:
    """A constant argument of a composite or decorator."""

    type: Any
    default: Any = REQUIRED
    doc: str = ""
    choices: tuple = ()


@dataclass(frozen=True)
class NodeType:
    name: str
    kind: str  # "composite" | "decorator" | "leaf"
    doc: str
    args: dict[str, Arg] = field(default_factory=dict)  # composites/decorators
    build: Callable[..., py_trees.behaviour.Behaviour] | None = None  # build(name, child|children, **args)
    cls: type | None = None  # leaves
    reads_args: tuple[str, ...] = ()  # args that name a blackboard key the node reads (Guard)

    @property
    def inputs(self) -> dict[str, PortInformation]:
        return dict(self.cls.INPUT_PORTS) if self.cls else {}

    @property
    def outputs(self) -> dict[str, PortInformation]:
        return dict(self.cls.OUTPUT_PORTS) if self.cls else {}

    @property
    def choices(self) -> dict[str, tuple]:
        return dict(getattr(self.cls, "PORT_CHOICES", {})) if self.cls else {}

    def valid_keys(self) -> list[str]:
        return sorted(self.args) if self.kind != "leaf" else sorted({**self.inputs, **self.outputs})


NODE_TYPES: dict[str, NodeType] = {}


def register(node_type: NodeType) -> NodeType:
    NODE_TYPES[node_type.name] = node_type
    return node_type


def type_name(tp: Any) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


class Leaf(BehaviourWithPorts):
    """Base of the executive's leaves.

    Lifecycle (STYLE 7): ``__init__`` only names; the loader then sets constants and wires ports; ``setup(context=)``
    takes the :class:`~executive.ports.EpisodeContext`; ``initialise`` starts work; ``update`` polls. Subclasses
    implement :meth:`step` (their update); a missing input or a domain error becomes FAILURE with the message.
    """

    PORT_CHOICES: dict[str, tuple] = {}
    NEEDS_CONTEXT = True

    def __init__(self, name: str, behaviour_class_name: str | None = None, **constants: Any):
        super().__init__(name=name, behaviour_class_name=behaviour_class_name)
        self._consts: dict[str, Any] = dict(constants)
        self.ctx = None

    def set_constant(self, port: str, value: Any) -> None:
        self._consts[port] = value

    def setup(self, **kwargs: Any) -> None:
        self.ctx = kwargs.get("context")
        if self.ctx is None and self.NEEDS_CONTEXT:
            raise ExecutiveError(f"{self.name}: setup() needs context=EpisodeContext(...)")
        self.connect()

    def connect(self) -> None:
        """Fetch collaborators from ``self.ctx`` (called by setup)."""

    def inp(self, port: str) -> Any:
        if port in self._consts:
            return self._consts[port]
        return self.get_input(port)

    def has_input(self, port: str) -> bool:
        return port in self._consts or self.blackboard_client.exists(port)

    def out(self, port: str, value: Any) -> None:
        self._set_output(port, value)

    def fail(self, message: str) -> Status:
        self.feedback_message = message
        return Status.FAILURE

    def update(self) -> Status:
        try:
            return self.step()
        except NoDataAvailable as e:
            return self.fail(f"no data: {e}")
        except Exception as e:  # a domain error becomes FAILURE with its message (STYLE 9)
            log.warning("%s failed: %s: %s", self.name, type(e).__name__, e, exc_info=log.isEnabledFor(10))
            return self.fail(f"{type(e).__name__}: {e}")

    def step(self) -> Status:
        raise NotImplementedError

    @property
    def recorder(self):
        return self.ctx.recorder if self.ctx is not None else None


def leaf(cls: type[Leaf]) -> type[Leaf]:
    """Class decorator: register a leaf under its class name."""
    register(NodeType(cls.__name__, "leaf", (cls.__doc__ or "").strip(), cls=cls))
    return cls


def port(tp: Any, doc: str, default: Any = None, required: bool = True) -> PortInformation:
    return PortInformation(data_type=tp, required=required, description=doc, default_value=default)
