"""Safe arithmetic expressions in the coordinates x, y, z (m), for scene fields such as `velocity_field`.

An expression is parsed with Python's `ast` and only a whitelist is accepted: numbers, the variables
x, y, z (y and z only where the scene has them), the constants pi and e, the operators + - * / ** and
unary minus, and calls of the functions in FUNCTIONS with positional arguments. Anything else (names,
attributes, subscripts, keywords, comparisons, lambdas, strings) is rejected when the scene is loaded, so
nothing is ever handed to `eval`. Evaluation walks the same tree with numpy over arrays of positions.
"""

from __future__ import annotations

import ast
import operator
from collections.abc import Callable, Mapping

import numpy as np

VARIABLES = ("x", "y", "z")
CONSTANTS = {"pi": np.pi, "e": np.e}
FUNCTIONS: dict[str, tuple[Callable, int]] = {  # name -> (numpy function, number of arguments)
    "sin": (np.sin, 1), "cos": (np.cos, 1), "tan": (np.tan, 1), "exp": (np.exp, 1), "log": (np.log, 1),
    "sqrt": (np.sqrt, 1), "abs": (np.abs, 1), "tanh": (np.tanh, 1), "sinh": (np.sinh, 1), "cosh": (np.cosh, 1),
    "arcsin": (np.arcsin, 1), "arccos": (np.arccos, 1), "arctan": (np.arctan, 1), "arctan2": (np.arctan2, 2),
    "minimum": (np.minimum, 2), "maximum": (np.maximum, 2),
}
BINARY = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
          ast.Pow: operator.pow}
UNARY = {ast.USub: operator.neg, ast.UAdd: operator.pos}
MAX_LENGTH = 500


class Expression:
    """A checked expression; call it with {variable: array} to get an array of the same shape."""

    def __init__(self, text: str, dim: int = 3):
        if not isinstance(text, str) or not text.strip():
            raise ValueError("must be a non-empty expression such as '0.01 * sin(pi * x / 1.5)'")
        if len(text) > MAX_LENGTH:
            raise ValueError(f"expression longer than {MAX_LENGTH} characters")
        try:
            tree = ast.parse(text.strip(), mode="eval")
        except SyntaxError as e:
            raise ValueError(f"not a valid expression: {text!r} ({e.msg})") from None
        self.text, self.variables = text, VARIABLES[:dim]
        _check(tree.body, self.variables)
        self._tree = tree.body

    def __call__(self, values: Mapping[str, np.ndarray]) -> np.ndarray:
        shape = np.shape(next(iter(values.values())))
        with np.errstate(all="ignore"):  # non-finite results are reported by the caller, with the key
            out = _eval(self._tree, values)
        return np.broadcast_to(np.asarray(out, float), shape).copy()


def _check(node: ast.AST, variables: tuple[str, ...]) -> None:
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, int | float):
            raise ValueError(f"only numbers are allowed as constants, got {node.value!r}")
    elif isinstance(node, ast.Name):
        if node.id not in variables and node.id not in CONSTANTS:
            allowed = ", ".join([*variables, *CONSTANTS])
            raise ValueError(f"unknown name {node.id!r}; an expression may use {allowed}")
    elif isinstance(node, ast.BinOp) and type(node.op) in BINARY:
        _check(node.left, variables)
        _check(node.right, variables)
    elif isinstance(node, ast.UnaryOp) and type(node.op) in UNARY:
        _check(node.operand, variables)
    elif isinstance(node, ast.Call):
        name = node.func.id if isinstance(node.func, ast.Name) else None
        if name not in FUNCTIONS:
            raise ValueError(f"unknown function {ast.unparse(node.func)!r}; allowed: {', '.join(FUNCTIONS)}")
        if node.keywords or len(node.args) != FUNCTIONS[name][1]:
            raise ValueError(f"{name}() takes {FUNCTIONS[name][1]} positional argument(s)")
        for a in node.args:
            _check(a, variables)
    else:
        raise ValueError(f"{ast.unparse(node)!r} is not allowed: use numbers, {', '.join(variables)}, "
                         "pi, e, + - * / ** and functions such as sin()")


def _eval(node: ast.AST, values: Mapping[str, np.ndarray]):
    if isinstance(node, ast.Constant):
        return np.float64(node.value)  # numpy scalars: overflow gives inf, not an exception
    if isinstance(node, ast.Name):
        return values[node.id] if node.id in values else CONSTANTS[node.id]
    if isinstance(node, ast.BinOp):
        return BINARY[type(node.op)](_eval(node.left, values), _eval(node.right, values))
    if isinstance(node, ast.UnaryOp):
        return UNARY[type(node.op)](_eval(node.operand, values))
    fn = FUNCTIONS[node.func.id][0]
    return fn(*(_eval(a, values) for a in node.args))
