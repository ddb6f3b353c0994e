"""The checked, resolved form of a tree file: what the loader produces and ``show``/``export-xml``/run consume."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass
class NodeSpec:
    type: str
    name: str
    path: str
    line: int
    args: dict[str, Any] = field(default_factory=dict)  # composites / decorators: constant arguments
    consts: dict[str, Any] = field(default_factory=dict)  # leaves: constant input ports
    wires: dict[str, str] = field(default_factory=dict)  # leaves: port -> absolute blackboard key
    children: list["NodeSpec"] = field(default_factory=list)
    subtree: str | None = None  # set on the root of an included file: "name (file)"
    doc: str = ""

    def iterate(self):
        yield self
        for c in self.children:
            yield from c.iterate()


@dataclass
class Access:
    key: str  # absolute blackboard key
    data_type: Any
    node: str
    path: str
    line: int
    port: str


@dataclass
class TreeSpec:
    path: str
    name: str
    doc: str
    params: dict[str, Any]
    param_docs: dict[str, str]
    seeds: dict[str, Any]  # absolute key -> initial value written before the first tick
    root: NodeSpec
    files: list[str] = field(default_factory=list)  # every file read (the tree and its includes)
    reads: list[Access] = field(default_factory=list)
    writes: list[Access] = field(default_factory=list)
