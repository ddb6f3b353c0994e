"""Text views of a checked tree: a unicode tree with arguments, ports and file:line; the node catalogue."""

from __future__ import annotations

from pathlib import Path

from executive.nodes import NODE_TYPES, type_name
from executive.spec import NodeSpec, TreeSpec

MARK = {"Sequence": "{-}", "Selector": "{o}", "Parallel": "/_/"}


def _short_key(key: str) -> str:
    return "{" + key.lstrip("/") + "}"


def _label(spec: NodeSpec) -> str:
    nt = NODE_TYPES[spec.type]
    mark = MARK.get(spec.type, "-^-" if nt.kind == "decorator" else "-->")
    parts = [f"{k}={v}" for k, v in spec.args.items()]
    parts += [f"{k}={v!r}" for k, v in spec.consts.items()]
    parts += [f"{k}={_short_key(v)}" for k, v in spec.wires.items()]
    head = spec.name if spec.name == spec.type else f"{spec.name} [{spec.type}]"
    sub = f"  <subtree {spec.subtree}>" if spec.subtree else ""
    args = f"  ({', '.join(parts)})" if parts else ""
    return f"{mark} {head}{args}{sub}  @{Path(spec.path).name}:{spec.line}"


def unicode_tree(tree: TreeSpec) -> str:
    lines = [f"{tree.name}  ({tree.path})"]
    if tree.params:
        lines.append("params: " + ", ".join(f"{k}={v!r}" for k, v in tree.params.items()))

    def walk(s: NodeSpec, prefix: str, last: bool, top: bool) -> None:
        conn = "" if top else ("└── " if last else "├── ")
        lines.append(prefix + conn + _label(s))
        child_prefix = prefix + ("" if top else ("    " if last else "│   "))
        for i, c in enumerate(s.children):
            walk(c, child_prefix, i == len(s.children) - 1, False)

    walk(tree.root, "", True, True)
    return "\n".join(lines)


def catalogue() -> str:
    """Every registered node type with its arguments or ports and docs (``python -m executive list``)."""
    out = []
    for kind in ("composite", "decorator", "leaf"):
        out.append(f"== {kind.replace('leaf', 'leave')}s ==")
        for name in sorted(n for n, t in NODE_TYPES.items() if t.kind == kind):
            nt = NODE_TYPES[name]
            out.append(f"{name}: {' '.join(nt.doc.split())}")
            for a, arg in nt.args.items():
                d = "" if arg.default is _required() else f" = {arg.default!r}"
                ch = f" one of {', '.join(arg.choices)}" if arg.choices else ""
                out.append(f"    arg  {a}: {type_name(arg.type)}{d}  {arg.doc}{ch}")
            for p, info in nt.inputs.items():
                d = f" = {info.default_value!r}" if info.has_default else ("" if info.required else " (optional)")
                out.append(f"    in   {p}: {type_name(info.data_type)}{d}  {info.description}")
            for p, info in nt.outputs.items():
                out.append(f"    out  {p}: {type_name(info.data_type)}  {info.description}")
    out.append("== Include ==")
    out.append("Include: a subtree from another file. keys: file, name, remap {inner: outer}, params {name: value}")
    return "\n".join(out)


def _required():
    from executive.nodes import REQUIRED

    return REQUIRED
