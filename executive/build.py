"""Instantiate py_trees behaviours from a checked :class:`~executive.spec.TreeSpec` (fresh objects per episode)."""

from __future__ import annotations

import py_trees

from executive.nodes import NODE_TYPES
from executive.spec import NodeSpec, TreeSpec


def build_node(spec: NodeSpec) -> py_trees.behaviour.Behaviour:
    nt = NODE_TYPES[spec.type]
    if nt.kind == "leaf":
        node = nt.cls(name=spec.name)
        for port, value in spec.consts.items():
            node.set_constant(port, value)
        node.setup_ports(port_remappings=dict(spec.wires), subtree_namespace="/")
    elif nt.kind == "decorator":
        node = nt.build(spec.name, build_node(spec.children[0]), **spec.args)
    else:
        node = nt.build(spec.name, [build_node(c) for c in spec.children], **spec.args)
    node.spec = spec  # file:line for displays and recordings
    return node


def build_tree(tree: TreeSpec) -> py_trees.behaviour.Behaviour:
    """A fresh root; also writes the file's ``blackboard:`` seeds."""
    root = build_node(tree.root)
    for key, value in tree.seeds.items():
        py_trees.blackboard.Blackboard.set(key, value)
    return root
