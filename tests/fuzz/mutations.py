"""Seeded mutations of the project's input files: a tree (parsed YAML or JSON) with one node
replaced, deleted, duplicated or extended by a hostile value, or the text itself damaged."""

from __future__ import annotations

import copy
from typing import Any

from hypothesis import strategies as st

#: values that readers must refuse or take as they are: out-of-range numbers, wrong types,
#: hostile strings (a lone surrogate, a newline, a long name)
HOSTILE: list[Any] = [
    0, -1, -7, 1, 2.5, 2**31, 2**63, 10**400, 1e308, -1e308, 1e-320,
    float("nan"), float("inf"), -float("inf"),
    "two", "", "x" * 300, "a\nb", "\ud800", "ghost", None, True, False,
    [], {}, ["a", "b"], [[["a"]]], {"k": "v"}, {"min": [0, 0]},
]  # fmt: skip

#: a YAML alias bomb: nine levels of nine references, 9**9 strings once expanded
_ALIAS_BOMB = "b0: &b0 [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"b{k}: &b{k} [{', '.join([f'*b{k - 1}'] * 9)}]\n" for k in range(1, 9)
)


def _paths(tree: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every node's path (keys and indices), the root's ``()`` included."""
    found = [prefix]
    if isinstance(tree, dict):
        for key, value in tree.items():
            found += _paths(value, (*prefix, key))
    elif isinstance(tree, list):
        for i, value in enumerate(tree):
            found += _paths(value, (*prefix, i))
    return found


def _parent(tree: Any, path: tuple[Any, ...]) -> Any:
    for key in path[:-1]:
        tree = tree[key]
    return tree


@st.composite
def mutated_tree(draw: st.DrawFn, tree: Any) -> Any:
    """``tree`` with one to three of its nodes changed."""
    tree = copy.deepcopy(tree)
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(tree) if p]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent, key = _parent(tree, path), path[-1]
        op = draw(st.sampled_from(["replace", "replace", "delete", "duplicate", "add"]))
        if op == "replace":
            parent[key] = copy.deepcopy(draw(st.sampled_from(HOSTILE)))
        elif op == "delete":
            del parent[key]
        elif op == "duplicate" and isinstance(parent, list):
            parent.insert(key, copy.deepcopy(parent[key]))
        elif isinstance(parent, dict):
            parent[draw(st.sampled_from(["extra", "name", "format", "capacity"]))] = copy.deepcopy(
                draw(st.sampled_from(HOSTILE))
            )
    return tree


@st.composite
def damaged_text(draw: st.DrawFn, text: str) -> str:
    """``text`` cut short, with a character changed, a number made huge, nested very deep, a
    top-level key repeated, or an alias bomb as a name."""
    kind = draw(st.sampled_from(["cut", "flip", "huge", "deep", "repeat", "bomb", "big"]))
    if kind == "cut":
        return text[: draw(st.integers(0, len(text)))]
    if kind == "flip":
        at = draw(st.integers(0, max(0, len(text) - 1)))
        return text[:at] + draw(st.sampled_from(list(":-[]{}&*!|>'\"\t\x00#"))) + text[at + 1 :]
    if kind == "huge":
        digits = [i for i, c in enumerate(text) if c.isdigit()]
        if digits:
            at = draw(st.sampled_from(digits))
            return text[:at] + "1" + "0" * 5000 + text[at:]
        return text
    if kind == "deep":
        return text + "\nextra: " + "[" * 1000 + "]" * 1000 + "\n"
    if kind == "repeat":
        return text + "\nobjects: []\n"
    if kind == "bomb":
        return _ALIAS_BOMB + text.replace("\nname:", "\nname: *b8\nold_name:", 1)
    return text + "\n# " + "x" * 11_000_000 + "\n"  # a file over the size limit
