"""Export a checked tree to BehaviorTree.CPP (v4) XML, so Groot2 can draw it and py_trees 2.6 can parse it.

Includes are flattened (every key is written with its absolute blackboard path), composites keep ``memory``, and a
``TreeNodesModel`` declares every leaf's ports for Groot2. Tags are the registry names (``Selector`` becomes
``Fallback``; py_trees' parser reads both).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from executive.nodes import NODE_TYPES, type_name
from executive.spec import NodeSpec, TreeSpec

TAGS = {"Selector": "Fallback"}


def _attr(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return str(v)


def _key(k: str) -> str:
    k = k.lstrip("/")
    return "{" + k + "}"


def _element(spec: NodeSpec) -> ET.Element:
    el = ET.Element(TAGS.get(spec.type, spec.type), {"name": spec.name})
    for k, v in spec.args.items():
        if k == "key":  # Guard's key is a constructor argument: py_trees' parser refuses "{...}" there
            el.set(k, str(v))
        else:
            el.set(k, _attr(v))
    for k, v in spec.consts.items():
        el.set(k, _attr(v))
    for k, v in spec.wires.items():
        el.set(k, _key(v))
    for c in spec.children:
        el.append(_element(c))
    return el


def to_xml(tree: TreeSpec) -> str:
    root = ET.Element("root", {"BTCPP_format": "4", "main_tree_to_execute": tree.name})
    bt = ET.SubElement(root, "BehaviorTree", {"ID": tree.name})
    bt.append(_element(tree.root))
    model = ET.SubElement(root, "TreeNodesModel")
    used = sorted({s.type for s in tree.root.iterate()})
    for name in used:
        nt = NODE_TYPES[name]
        if nt.kind == "composite":
            continue
        tag = "Decorator" if nt.kind == "decorator" else ("Condition" if name.startswith(("Is", "Check", "Action", "All", "Garment")) else "Action")
        el = ET.SubElement(model, tag, {"ID": name})
        for a, arg in nt.args.items():
            ET.SubElement(el, "input_port", {"name": a, "type": type_name(arg.type)}).text = arg.doc
        for p, info in nt.inputs.items():
            ET.SubElement(el, "input_port", {"name": p, "type": type_name(info.data_type)}).text = info.description
        for p, info in nt.outputs.items():
            ET.SubElement(el, "output_port", {"name": p, "type": type_name(info.data_type)}).text = info.description
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
