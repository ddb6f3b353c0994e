"""Load a YAML tree file into a checked :class:`~executive.spec.TreeSpec`, reporting every defect as file:line.

File format (docs/executive.md has the full reference)::

    tree: smooth                        # name (default: file stem)
    doc: ...
    params:                             # defaults; "$name" uses one, "${name}" interpolates it into a string
      horizon: {default: 10, doc: "H"}  # or simply  horizon: 10
    blackboard: {steps: 0}              # initial entries, written before the first tick
    root:
      type: Sequence                    # a registered node type (python -m executive list)
      name: Episode
      memory: true                      # composites/decorators: constant arguments
      children:
        - type: CaptureObservation      # leaves: ports; "{key}" wires a blackboard entry
          observation: "{observation}"
        - type: Include                 # a subtree from another file
          file: smooth.yaml
          name: Smooth                  # its unmapped keys live under /Smooth/
          remap: {observation: observation}   # inner key -> outer key
          params: {horizon: $horizon}
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from py_trees.ports_utils import is_instance_of_type

import executive.decorators  # noqa: F401  (registers composites and decorators)
import executive.leaves  # noqa: F401  (registers the leaves)
from executive.errors import TreeLoadError, TreeValidationError
from executive.nodes import NODE_TYPES, REQUIRED, type_name
from executive.spec import Access, NodeSpec, TreeSpec
from executive.yaml_lines import LDict, LList, load_yaml

TOP_KEYS = ("tree", "doc", "params", "blackboard", "root")
INCLUDE_KEYS = ("type", "file", "name", "remap", "params", "doc")
KEY_RE = re.compile(r"^\{([^{}\s]+)\}$")
PARAM_RE = re.compile(r"^\$(\w+)$")
INTERP_RE = re.compile(r"\$\{(\w+)\}")


def type_ok(value: Any, tp: Any) -> bool:
    if tp is object or tp is Any:
        return True
    if tp is float and isinstance(value, int) and not isinstance(value, bool):
        return True
    if tp in (int, float) and isinstance(value, bool):
        return False
    try:
        return is_instance_of_type(value, tp)
    except (NotImplementedError, TypeError):
        return True


def types_compatible(reader: Any, writer: Any) -> bool:
    if reader is object or writer is object or reader is writer:
        return True
    if reader is float and writer is int:
        return True
    try:
        return isinstance(reader, type) and isinstance(writer, type) and issubclass(writer, reader)
    except TypeError:
        return False


class _Scope:
    """Where a file's names resolve: its namespace, key remapping and parameter values."""

    def __init__(self, path: str, namespace: str, remap: dict[str, str], params: dict[str, Any]):
        self.path, self.namespace, self.remap, self.params = path, namespace, remap, params

    def key(self, name: str) -> str:
        if name.startswith("/"):
            return name
        if name in self.remap:
            return self.remap[name]
        return self.namespace + name


class Loader:
    def __init__(self) -> None:
        self.errors: list[TreeLoadError] = []
        self.reads: list[Access] = []
        self.writes: list[Access] = []
        self.files: list[str] = []
        self.seeds: dict[str, Any] = {}

    def err(self, path: str, line: int | None, msg: str, hint: str = "") -> None:
        self.errors.append(TreeLoadError(path, line, msg, hint))

    # ---- files --------------------------------------------------------------------------------------------------
    def read_file(self, path: Path, at: tuple[str, int] | None):
        where = at or (str(path), None)
        if not path.is_file():
            self.err(where[0], where[1], f"tree file not found: {path}")
            return None
        self.files.append(str(path))
        try:
            data = load_yaml(path.read_text(), str(path))
        except TreeLoadError as e:
            self.errors.append(e)
            return None
        if not isinstance(data, LDict):
            self.err(str(path), getattr(data, "line", 1), "a tree file must be a mapping with a 'root:' key")
            return None
        for k in data:
            if k not in TOP_KEYS:
                self.err(str(path), data.line_of(k), f"unknown top-level key {k!r}", f"valid: {', '.join(TOP_KEYS)}")
        if "root" not in data:
            self.err(str(path), data.line, "missing 'root:'", "every tree file has one root node")
            return None
        return data

    def params_of(self, data: LDict, path: str, overrides: dict[str, Any], line: int | None,
                  docs: dict[str, str]) -> dict[str, Any]:
        declared = data.get("params") or LDict()
        if not isinstance(declared, dict):
            self.err(path, data.line_of("params"), "'params' must be a mapping of name -> default")
            declared = LDict()
        values: dict[str, Any] = {}
        for name, spec in declared.items():
            if isinstance(spec, dict):
                unknown = set(spec) - {"default", "doc"}
                if unknown or "default" not in spec:
                    self.err(path, declared.line_of(name), f"param {name!r} needs 'default' (and optional 'doc')")
                    continue
                values[name], docs[name] = spec["default"], str(spec.get("doc", ""))
            else:
                values[name], docs[name] = spec, ""
        for name, value in overrides.items():
            if name not in values:
                self.err(path if line is None else line[0], None if line is None else line[1],
                         f"unknown param {name!r} for {Path(path).name}", f"valid: {', '.join(values) or 'none'}")
                continue
            default = values[name]
            if default is not None and not isinstance(value, str) and not type_ok(value, type(default)):
                self.err(line[0] if line else path, line[1] if line else None,
                         f"param {name!r} must be {type(default).__name__}, got {value!r}")
                continue
            values[name] = value
        return values

    def load(self, path: Path, overrides: dict[str, Any], scope_ns: str, remap: dict[str, str],
             stack: tuple[str, ...], at: tuple[str, int] | None) -> tuple[NodeSpec | None, LDict | None, dict]:
        real = str(path.resolve())
        if real in stack:
            chain = " -> ".join(Path(p).name for p in (*stack, real))
            self.err(at[0] if at else str(path), at[1] if at else None, f"include cycle: {chain}")
            return None, None, {}
        data = self.read_file(path, at)
        if data is None:
            return None, None, {}
        docs: dict[str, str] = {}
        params = self.params_of(data, str(path), overrides, at, docs)
        scope = _Scope(str(path), scope_ns, remap, params)
        seeds = data.get("blackboard") or {}
        if not isinstance(seeds, dict):
            self.err(str(path), data.line_of("blackboard"), "'blackboard' must be a mapping of key -> value")
            seeds = {}
        for k, v in seeds.items():
            key = scope.key(str(k).strip("{}"))
            value = self.value(v, scope, seeds.line_of(k))
            self.seeds[key] = value
            self.writes.append(Access(key, type(value), "blackboard:", str(path), seeds.line_of(k), str(k)))
        root = self.node(data["root"], scope, (*stack, real), data.line_of("root"))
        return root, data, docs

    # ---- values -------------------------------------------------------------------------------------------------
    def value(self, v: Any, scope: _Scope, line: int) -> Any:
        """Substitute parameters into a constant; a "{key}" result stays a string (the caller wires it)."""
        if isinstance(v, str):
            m = PARAM_RE.match(v)
            if m:
                if m.group(1) not in scope.params:
                    self.err(scope.path, line, f"unknown param ${m.group(1)}",
                             f"valid: {', '.join(scope.params) or 'none declared'}")
                    return None
                return scope.params[m.group(1)]

            def sub(mm):
                if mm.group(1) not in scope.params:
                    self.err(scope.path, line, f"unknown param ${{{mm.group(1)}}}",
                             f"valid: {', '.join(scope.params) or 'none declared'}")
                    return mm.group(0)
                return str(scope.params[mm.group(1)])

            return INTERP_RE.sub(sub, v)
        if isinstance(v, LList):
            return [self.value(x, scope, v.line_of(i)) for i, x in enumerate(v)]
        return v

    # ---- nodes --------------------------------------------------------------------------------------------------
    def node(self, raw: Any, scope: _Scope, stack: tuple[str, ...], line: int) -> NodeSpec | None:
        path = scope.path
        if not isinstance(raw, LDict):
            self.err(path, getattr(raw, "line", line), "a node must be a mapping with a 'type:' key")
            return None
        line = raw.line
        tname = raw.get("type")
        if tname is None:
            self.err(path, line, "node without 'type:'", "python -m executive list shows the node types")
            return None
        if tname == "Include":
            return self.include(raw, scope, stack)
        nt = NODE_TYPES.get(tname)
        if nt is None:
            valid = ", ".join(sorted([*NODE_TYPES, "Include"]))
            self.err(path, raw.line_of("type"), f"unknown node type {tname!r}", f"valid: {valid}")
            return None
        name = str(raw.get("name", tname))
        spec = NodeSpec(tname, name, path, line, doc=str(raw.get("doc", "")))
        structural = {"type", "name", "doc", "children", "child"}
        if nt.kind == "leaf":
            self.leaf_ports(nt, raw, spec, scope, structural)
        else:
            self.node_args(nt, raw, spec, scope, structural)
        if nt.kind == "composite":
            kids = raw.get("children")
            if "child" in raw:
                self.err(path, raw.line_of("child"), f"{tname} takes 'children:' (a list), not 'child:'")
            if not isinstance(kids, LList) or not kids:
                self.err(path, raw.line_of("children"), f"{tname} {name!r} needs a non-empty 'children:' list")
                kids = LList()
            for i, k in enumerate(kids):
                c = self.node(k, scope, stack, kids.line_of(i))
                if c:
                    spec.children.append(c)
        elif nt.kind == "decorator":
            if "children" in raw or "child" not in raw:
                self.err(path, line, f"decorator {tname} {name!r} needs exactly one 'child:' node")
            elif (c := self.node(raw["child"], scope, stack, raw.line_of("child"))):
                spec.children.append(c)
        else:
            for k in ("children", "child"):
                if k in raw:
                    self.err(path, raw.line_of(k), f"leaf {tname} takes no {k!r}")
        return spec

    def node_args(self, nt, raw: LDict, spec: NodeSpec, scope: _Scope, structural: set) -> None:
        path = scope.path
        for k in raw:
            if k not in structural and k not in nt.args:
                self.err(path, raw.line_of(k), f"unknown argument {k!r} for {nt.name}",
                         f"valid: {', '.join(sorted(nt.args)) or 'none'}")
        for k, arg in nt.args.items():
            if k not in raw:
                if arg.default is REQUIRED:
                    hint = "py_trees has no default: say true or false" if k == "memory" else arg.doc
                    self.err(path, raw.line, f"{nt.name} {spec.name!r} needs argument {k!r}", hint)
                else:
                    spec.args[k] = arg.default
                continue
            v = self.value(raw[k], scope, raw.line_of(k))
            if k in nt.reads_args:
                m = KEY_RE.match(str(v)) if isinstance(v, str) else None
                if not m:
                    self.err(path, raw.line_of(k), f"{nt.name} argument {k!r} must be a {{key}}, got {v!r}")
                    continue
                v = scope.key(m.group(1))
                self.reads.append(Access(v, object, spec.name, path, raw.line_of(k), k))
            elif v is not None and not type_ok(v, arg.type):
                self.err(path, raw.line_of(k), f"argument {k!r} of {nt.name} must be {type_name(arg.type)}, "
                                               f"got {v!r}")
                continue
            if arg.choices and v not in arg.choices:
                self.err(path, raw.line_of(k), f"argument {k!r} of {nt.name} is {v!r}",
                         f"valid: {', '.join(map(str, arg.choices))}")
            spec.args[k] = float(v) if arg.type is float and isinstance(v, int) else v

    def leaf_ports(self, nt, raw: LDict, spec: NodeSpec, scope: _Scope, structural: set) -> None:
        path, ins, outs = scope.path, nt.inputs, nt.outputs
        for k in raw:
            if k in structural:
                continue
            ln = raw.line_of(k)
            if k not in ins and k not in outs:
                valid = ", ".join(f"{p} ({type_name(i.data_type)})" for p, i in sorted({**ins, **outs}.items()))
                self.err(path, ln, f"unknown port {k!r} for {nt.name}", f"valid ports: {valid or 'none'}")
                continue
            v = self.value(raw[k], scope, ln)
            m = KEY_RE.match(v) if isinstance(v, str) else None
            info = ins.get(k) or outs[k]
            if m:
                key = scope.key(m.group(1))
                spec.wires[k] = key
                acc = Access(key, info.data_type, spec.name, path, ln, k)
                (self.reads if k in ins else self.writes).append(acc)
            elif k in outs:
                self.err(path, ln, f"output port {k!r} of {nt.name} must be wired to a {{key}}, got {v!r}")
            elif v is None:
                continue  # already reported (unknown param)
            elif not type_ok(v, info.data_type):
                self.err(path, ln, f"port {k!r} of {nt.name} expects {type_name(info.data_type)}, got "
                                   f"{type(v).__name__} {v!r}")
            else:
                choices = nt.choices.get(k)
                bad = [x.strip() for x in str(v).split(",") if choices and x.strip() not in choices]
                if bad:
                    self.err(path, ln, f"port {k!r} of {nt.name}: {', '.join(map(repr, bad))} not allowed",
                             f"valid: {', '.join(c for c in choices if c) }")
                spec.consts[k] = float(v) if info.data_type is float and isinstance(v, int) else v
        for p, info in ins.items():
            if info.required and not info.has_default and p not in spec.wires and p not in spec.consts:
                self.err(path, raw.line, f"{nt.name} {spec.name!r} is missing required input port {p!r} "
                                         f"({type_name(info.data_type)})", "give a constant or a {key}")

    def include(self, raw: LDict, scope: _Scope, stack: tuple[str, ...]) -> NodeSpec | None:
        path = scope.path
        for k in raw:
            if k not in INCLUDE_KEYS:
                self.err(path, raw.line_of(k), f"unknown key {k!r} for Include", f"valid: {', '.join(INCLUDE_KEYS)}")
        if "file" not in raw:
            self.err(path, raw.line, "Include needs 'file:'")
            return None
        target = (Path(path).parent / str(raw["file"]))
        name = str(raw.get("name", target.stem))
        remap_raw = raw.get("remap") or {}
        remap = {}
        for inner, outer in remap_raw.items():
            outer = str(self.value(outer, scope, remap_raw.line_of(inner))).strip("{}")
            remap[str(inner).strip("{}")] = scope.key(outer)
        overrides_raw = raw.get("params") or {}
        overrides = {k: self.value(v, scope, overrides_raw.line_of(k)) for k, v in overrides_raw.items()}
        ns = scope.namespace + name + "/"
        root, _, _ = self.load(target, overrides, ns, remap, stack, (path, raw.line_of("file")))
        if root is not None:
            root.subtree = f"{name} ({raw['file']})"
        return root


def load_tree(path: str | Path, params: dict[str, Any] | None = None) -> TreeSpec:
    """Load and check ``path``; raises :class:`TreeValidationError` listing every defect (file:line)."""
    path = Path(path)
    ld = Loader()
    root, data, docs = ld.load(path, dict(params or {}), "/", {}, (), None)
    if root is not None:
        check_blackboard(ld)
    if ld.errors or root is None or data is None:
        raise TreeValidationError(ld.errors or [TreeLoadError(str(path), None, "no tree")])
    values = ld.params_of(data, str(path), dict(params or {}), None, {})
    return TreeSpec(str(path), str(data.get("tree", path.stem)), str(data.get("doc", "")), values, docs,
                    ld.seeds, root, ld.files, ld.reads, ld.writes)


def check_blackboard(ld: Loader) -> None:
    """Every key read must be written somewhere (or seeded), with a compatible type."""
    writers: dict[str, list[Access]] = {}
    for w in ld.writes:
        writers.setdefault(w.key, []).append(w)
    for r in ld.reads:
        ws = writers.get(r.key)
        if not ws:
            near = sorted(writers, key=lambda k: (k.rsplit("/", 1)[-1] != r.key.rsplit("/", 1)[-1], k))[:6]
            ld.err(r.path, r.line, f"{r.node!r} reads blackboard key {r.key} (port {r.port!r}) but nothing writes it",
                   f"written keys include: {', '.join(near) or 'none'}")
            continue
        for w in ws:
            if not types_compatible(r.data_type, w.data_type):
                ld.err(r.path, r.line, f"port {r.port!r} of {r.node!r} expects {type_name(r.data_type)} but "
                                       f"{r.key} is written as {type_name(w.data_type)} by {w.node!r} "
                                       f"({w.path}:{w.line})")
