"""A small, safe expression language for values in movement files.

    "angle / 2"   "min(height, 0.4) * 2"   "radians(30) if fast else 0.1"   "target[1] + current"

The text is parsed with Python's ``ast`` into a whitelist of nodes and evaluated by this
module over numpy arrays (one element per instance); nothing is ever passed to ``eval``.
Allowed: numbers, names (parameters and what the caller provides), + - * / // % **,
unary -/+, comparisons, ``and`` / ``or`` / ``not``, ``a if c else b``, constant subscripts
(``target[0]``) and the functions below.
"""

from __future__ import annotations

import ast
import operator

import numpy as np

FUNCTIONS = {
    "min": np.minimum, "max": np.maximum, "abs": np.abs, "sqrt": np.sqrt, "exp": np.exp, "log": np.log,
    "sin": np.sin, "cos": np.cos, "tan": np.tan, "asin": np.arcsin, "acos": np.arccos, "atan2": np.arctan2,
    "radians": np.radians, "degrees": np.degrees, "clip": np.clip, "sign": np.sign,
}
CONSTANTS = {"pi": np.pi, "inf": np.inf}
_BIN = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
        ast.FloorDiv: operator.floordiv, ast.Mod: operator.mod, ast.Pow: operator.pow}
_CMP = {ast.Lt: operator.lt, ast.LtE: operator.le, ast.Gt: operator.gt, ast.GtE: operator.ge,
        ast.Eq: operator.eq, ast.NotEq: operator.ne}


class ExprError(ValueError):
    pass


class Expr:
    """A parsed expression; ``Expr(3.0)`` is a constant. ``names`` are the free names it reads."""

    def __init__(self, source):
        self.source = source
        if isinstance(source, bool) or not isinstance(source, (int, float, str)):
            raise ExprError(f"expected a number or an expression string, got {source!r}")
        if isinstance(source, str):
            try:
                self._tree = ast.parse(source.strip(), mode="eval").body
            except SyntaxError as e:
                raise ExprError(f"'{source}': syntax error at column {e.offset}") from None
            self.names = frozenset(self._check(self._tree))
        else:
            self._tree = ast.Constant(float(source))
            self.names = frozenset()

    def _check(self, node) -> set[str]:
        """Refuse anything outside the whitelist; return the free names."""
        names = set()
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float, str)):
                raise ExprError(f"'{self.source}': constant {node.value!r} not allowed")
        elif isinstance(node, ast.Name):
            if node.id not in FUNCTIONS:
                names.add(node.id)
        elif isinstance(node, ast.BinOp) and type(node.op) in _BIN:
            names |= self._check(node.left) | self._check(node.right)
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd, ast.Not)):
            names |= self._check(node.operand)
        elif isinstance(node, ast.Compare) and all(type(o) in _CMP for o in node.ops):
            for n in [node.left, *node.comparators]:
                names |= self._check(n)
        elif isinstance(node, ast.BoolOp):
            for n in node.values:
                names |= self._check(n)
        elif isinstance(node, ast.IfExp):
            names |= self._check(node.test) | self._check(node.body) | self._check(node.orelse)
        elif isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant) \
                and isinstance(node.slice.value, int):
            names |= self._check(node.value)
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in FUNCTIONS \
                and not node.keywords:
            for a in node.args:
                names |= self._check(a)
        else:
            what = type(node).__name__
            if isinstance(node, ast.Call):
                what = f"call of '{ast.unparse(node.func)}' (functions: {', '.join(sorted(FUNCTIONS))})"
            raise ExprError(f"'{self.source}': {what} is not allowed")
        return names - set(CONSTANTS)

    def __call__(self, env: dict):
        """Evaluate over env (name -> number or numpy array)."""
        return self._eval(self._tree, env)

    def _eval(self, node, env):
        if isinstance(node, ast.Constant):
            return node.value
        if isinstance(node, ast.Name):
            if node.id in env:
                return env[node.id]
            if node.id in CONSTANTS:
                return CONSTANTS[node.id]
            raise ExprError(f"'{self.source}': unknown name '{node.id}' (known: {', '.join(sorted(env))})")
        if isinstance(node, ast.BinOp):
            return _BIN[type(node.op)](self._eval(node.left, env), self._eval(node.right, env))
        if isinstance(node, ast.UnaryOp):
            v = self._eval(node.operand, env)
            return np.logical_not(v) if isinstance(node.op, ast.Not) else (-v if isinstance(node.op, ast.USub) else v)
        if isinstance(node, ast.Compare):
            left, out = self._eval(node.left, env), True
            for op, c in zip(node.ops, node.comparators):
                right = self._eval(c, env)
                out = np.logical_and(out, _CMP[type(op)](left, right))
                left = right
            return out
        if isinstance(node, ast.BoolOp):
            vals = [self._eval(v, env) for v in node.values]
            f = np.logical_and if isinstance(node.op, ast.And) else np.logical_or
            out = vals[0]
            for v in vals[1:]:
                out = f(out, v)
            return out
        if isinstance(node, ast.IfExp):
            return np.where(self._eval(node.test, env), self._eval(node.body, env), self._eval(node.orelse, env))
        if isinstance(node, ast.Subscript):
            return np.asarray(self._eval(node.value, env))[..., node.slice.value]
        return FUNCTIONS[node.func.id](*[self._eval(a, env) for a in node.args])

    def __repr__(self):
        return repr(self.source) if isinstance(self.source, str) else f"{self.source:g}"

    def constant(self) -> float | None:
        """The value if the expression reads no names, else None."""
        return None if self.names else float(self(dict()))
