"""Safe arithmetic expressions of claims (``expr`` of a selection in ``claims.yaml``).

Claims are data: an ``expr`` is parsed with Python's :mod:`ast` into a small whitelisted
tree and evaluated by this module over the columns of a frame. Nothing in it is ever run as
code (no ``eval``, no ``DataFrame.eval``). Allowed:

- column names (identifiers), numbers (``3``, ``0.05``, ``3.0e6``);
- ``+ - * /``, unary ``-``/``+``, parentheses;
- comparisons ``< <= > >= == !=`` (chains such as ``0 < x < 1`` included);
- the functions ``abs(x)``, ``min(x, y, ...)``, ``max(x, y, ...)``, element-wise over rows.

Everything else (attributes, subscripts, ``@``, strings, keywords, lambdas, other
functions...) is refused with :class:`ExprError`, whose message names the offending token.
Written here because no maintained library evaluates such a restricted grammar on pandas
columns without also accepting far more (``pandas.eval`` with the python engine resolves
attributes and ``@`` locals; ``numexpr`` has no ``min``/``max`` and works on arrays only).
"""

from __future__ import annotations

import ast
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import reduce

import numpy as np
from numpy.typing import NDArray

#: Longest expression text accepted (characters); also bounds the nesting depth.
MAX_LENGTH = 400
FUNCTIONS: dict[str, Callable[..., NDArray]] = {
    "abs": np.abs,
    "min": lambda *a: reduce(np.minimum, a),
    "max": lambda *a: reduce(np.maximum, a),
}
_ARITY = {"abs": (1, 1), "min": (2, 32), "max": (2, 32)}
_BINARY: dict[type, Callable[[NDArray, NDArray], NDArray]] = {
    ast.Add: np.add,
    ast.Sub: np.subtract,
    ast.Mult: np.multiply,
    ast.Div: np.divide,
}
_COMPARE: dict[type, Callable[[NDArray, NDArray], NDArray]] = {
    ast.Lt: np.less,
    ast.LtE: np.less_equal,
    ast.Gt: np.greater,
    ast.GtE: np.greater_equal,
    ast.Eq: np.equal,
    ast.NotEq: np.not_equal,
}
_SYMBOL = {
    ast.Pow: "**", ast.Mod: "%", ast.FloorDiv: "//", ast.MatMult: "@", ast.BitAnd: "&",
    ast.BitOr: "|", ast.BitXor: "^", ast.LShift: "<<", ast.RShift: ">>", ast.Invert: "~",
    ast.Not: "not", ast.And: "and", ast.Or: "or", ast.Is: "is", ast.IsNot: "is not",
    ast.In: "in", ast.NotIn: "not in",
}  # fmt: skip


class ExprError(ValueError):
    """An expression outside the whitelisted grammar; the message is one line."""


@dataclass(frozen=True)
class Expr:
    """A parsed expression: its text, its tree and the column names it reads."""

    text: str
    tree: ast.expr
    columns: tuple[str, ...]

    def evaluate(self, columns: Mapping[str, NDArray]) -> NDArray:
        """Evaluate over ``columns`` (name -> array); :class:`KeyError` names a missing one."""
        return _eval(self.tree, columns)


def _token(node: ast.AST) -> str:
    """A short text of the offending part of an expression."""
    if isinstance(node, ast.BinOp | ast.UnaryOp | ast.BoolOp):
        return _SYMBOL.get(type(node.op), type(node.op).__name__)
    if isinstance(node, ast.Compare):
        bad = next((op for op in node.ops if type(op) not in _COMPARE), node.ops[0])
        return _SYMBOL.get(type(bad), type(bad).__name__)
    if isinstance(node, ast.Attribute):
        return f".{node.attr}"
    if isinstance(node, ast.Constant):
        return repr(node.value)
    try:
        text = ast.unparse(node)
    except Exception:  # pragma: no cover - unparse handles every parsed node
        text = type(node).__name__
    return text if len(text) <= 40 else text[:37] + "..."


def _check(node: ast.AST, names: list[str]) -> None:
    """Raise ExprError at the first node outside the grammar; collect column names."""
    if isinstance(node, ast.Name):
        if node.id in FUNCTIONS:
            raise ExprError(f"{node.id!r} is a function: call it, e.g. {node.id}(x)")
        names.append(node.id)
        return
    if isinstance(node, ast.Constant):
        value = node.value
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ExprError(f"{_token(node)} is not allowed: only numbers are")
        try:
            float(value)  # evaluated as a float: an integer beyond its range is refused
        except OverflowError:
            digits = len(str(abs(value)))
            raise ExprError(
                f"a number of {digits} digits is too large (largest about 1.8e308)"
            ) from None
        return
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        _check(node.left, names)
        _check(node.right, names)
        return
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        _check(node.operand, names)
        return
    if isinstance(node, ast.Compare) and all(type(op) in _COMPARE for op in node.ops):
        for part in (node.left, *node.comparators):
            _check(part, names)
        return
    if isinstance(node, ast.Call):
        func = node.func
        if not isinstance(func, ast.Name) or func.id not in FUNCTIONS:
            raise ExprError(
                f"{_token(func)!r} is not an allowed function (allowed: {sorted(FUNCTIONS)})"
            )
        if node.keywords:
            raise ExprError(f"{func.id}(): keyword arguments are not allowed")
        lo, hi = _ARITY[func.id]
        if not lo <= len(node.args) <= hi:
            raise ExprError(f"{func.id}() takes {lo}..{hi} arguments, got {len(node.args)}")
        for arg in node.args:
            if isinstance(arg, ast.Starred):
                raise ExprError(f"{func.id}(): '*' is not allowed")
            _check(arg, names)
        return
    raise ExprError(f"{_token(node)!r} is not allowed")


def parse(text: str) -> Expr:
    """Parse and check an expression (see the module docs); :class:`ExprError` if refused."""
    if not isinstance(text, str) or not text.strip():
        raise ExprError("empty expression")
    if len(text) > MAX_LENGTH:
        raise ExprError(f"expression longer than {MAX_LENGTH} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        offset = max((exc.offset or 1) - 1, 0)
        line = (exc.text or text).strip("\n")
        match = re.compile(r"\w+|\S").search(line, offset)
        near = match.group(0) if match else "end of expression"
        raise ExprError(f"invalid syntax at {near!r}") from None
    except (RecursionError, MemoryError, ValueError):
        raise ExprError("expression nested too deeply or malformed") from None
    names: list[str] = []
    try:
        _check(tree.body, names)
    except RecursionError:
        raise ExprError("expression nested too deeply") from None
    return Expr(text=text, tree=tree.body, columns=tuple(dict.fromkeys(names)))


def _eval(node: ast.expr, columns: Mapping[str, NDArray]) -> NDArray:
    if isinstance(node, ast.Name):
        if node.id not in columns:
            raise KeyError(node.id)
        return np.asarray(columns[node.id], dtype=float)
    if isinstance(node, ast.Constant):
        assert isinstance(node.value, int | float)  # parse admits numbers only
        return np.asarray(float(node.value))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if isinstance(node, ast.BinOp):
            return _BINARY[type(node.op)](_eval(node.left, columns), _eval(node.right, columns))
        if isinstance(node, ast.UnaryOp):
            value = _eval(node.operand, columns)
            return -value if isinstance(node.op, ast.USub) else value
        if isinstance(node, ast.Compare):
            left = _eval(node.left, columns)
            result: NDArray | None = None
            for op, right_node in zip(node.ops, node.comparators, strict=True):
                right = _eval(right_node, columns)
                part = _COMPARE[type(op)](left, right)
                result = part if result is None else result & part
                left = right
            return np.asarray(result)
        if isinstance(node, ast.Call):
            assert isinstance(node.func, ast.Name)
            return FUNCTIONS[node.func.id](*(_eval(a, columns) for a in node.args))
    raise ExprError(f"{_token(node)!r} is not allowed")  # pragma: no cover - parse refuses it
