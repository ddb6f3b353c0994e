"""YAML loading that keeps line numbers, so every tree error can say file:line.

``load_yaml(text, path)`` returns plain ``dict``/``list``/scalars, except that mappings are :class:`LDict` and
sequences :class:`LList`, which carry ``.line`` (1-based) and per-key / per-item lines. Duplicate keys are errors.
"""

from __future__ import annotations

import yaml

from executive.errors import TreeLoadError


class LDict(dict):
    """A mapping with ``line`` and ``key_lines[key]`` (1-based)."""

    line: int = 0
    key_lines: dict

    def line_of(self, key) -> int:
        return self.key_lines.get(key, self.line)


class LList(list):
    """A sequence with ``line`` and ``item_lines[i]`` (1-based)."""

    line: int = 0
    item_lines: list

    def line_of(self, i: int) -> int:
        return self.item_lines[i] if 0 <= i < len(self.item_lines) else self.line


def _convert(node: yaml.Node, loader: yaml.SafeLoader, path: str):
    if isinstance(node, yaml.MappingNode):
        out = LDict()
        out.line, out.key_lines = node.start_mark.line + 1, {}
        for k_node, v_node in node.value:
            key = _convert(k_node, loader, path)
            if not isinstance(key, (str, int, float, bool)):
                raise TreeLoadError(path, k_node.start_mark.line + 1, "mapping keys must be scalars")
            if key in out:
                raise TreeLoadError(path, k_node.start_mark.line + 1, f"duplicate key {key!r}",
                                    f"first at line {out.key_lines[key]}")
            out[key] = _convert(v_node, loader, path)
            out.key_lines[key] = k_node.start_mark.line + 1
        return out
    if isinstance(node, yaml.SequenceNode):
        out = LList(_convert(v, loader, path) for v in node.value)
        out.line = node.start_mark.line + 1
        out.item_lines = [v.start_mark.line + 1 for v in node.value]
        return out
    return loader.construct_object(node, deep=True)


def load_yaml(text: str, path: str):
    """Parse one YAML document keeping line numbers; YAML syntax errors become :class:`TreeLoadError`."""
    loader = yaml.SafeLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            raise TreeLoadError(path, 1, "the file is empty", "expected a mapping with 'root:'")
        return _convert(node, loader, path)
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        line = mark.line + 1 if mark else None
        raise TreeLoadError(path, line, f"YAML syntax error: {e.problem or e.context}") from None
    except yaml.YAMLError as e:
        raise TreeLoadError(path, None, f"YAML error: {e}") from None
    finally:
        loader.dispose()
