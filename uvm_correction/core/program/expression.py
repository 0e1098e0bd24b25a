"""Safe one-variable expressions from configuration, with exact derivatives.

A configuration may give a path or a speed law as text, e.g.
``"0.3*sin(7*y) + 0.1"``. :func:`compile_expression` parses such text with
:mod:`ast` (``mode="eval"``) and checks every syntax-tree node against a
whitelist; the accepted tree is rebuilt from a few private node types and
evaluated by a recursive evaluator over them. User text is never passed to
``eval``, ``exec`` or ``compile``.

Accepted language
    * numbers: ``int`` and ``float`` literals (``1``, ``0.5``, ``2e-3``);
      complex (``1j``) and boolean (``True``) literals are refused;
    * names: the one variable (``y`` unless told otherwise) and the constants
      ``pi`` and ``e``;
    * operators: binary ``+ - * / **`` and unary ``+ -`` (Python precedence:
      ``-y**2`` is ``-(y**2)``, ``**`` is right-associative);
    * calls by plain name with exactly one positional argument of
      ``sin cos tan asin acos atan sinh cosh tanh exp log sqrt abs``
      (``log`` is the natural logarithm).

    Everything else is refused with an :class:`ExpressionError` naming the
    offending token or construct and its 1-based column: attribute access,
    subscripts, keyword or starred arguments, lambdas, comprehensions,
    conditional expressions, comparisons, boolean operators, ``:=``,
    strings, f-strings, bytes, ``None``, other names (``os``, ``open``,
    ``__import__`` ...).

Limits
    Text of at most :data:`MAX_TEXT_LENGTH` characters, at most
    :data:`MAX_NODES` syntax-tree nodes (every number, name, operator,
    operator token and call counts) and nesting at most :data:`MAX_DEPTH`
    deep. Leading whitespace is ignored; the text may span lines only inside
    parentheses.

Derivatives
    :meth:`Expression.derivatives` returns ``(f, f', f'')`` computed by
    forward-mode automatic differentiation with second-order Taylor jets: each
    node propagates ``(value, first, second)`` by the exact chain, product,
    quotient and power rules, so the results are exact up to rounding.
    Sub-expressions that do not contain the variable are folded to constants
    when compiled; ``x**c`` with a constant exponent uses the power rule (so
    ``y**2`` and ``y**3`` are exact at ``y = 0`` too), a variable exponent uses
    ``a**b = exp(b log a)``. ``abs`` has derivative ``sign(u)`` and second
    derivative 0 (its kink at 0 is not represented).

Non-finite results
    Evaluation follows IEEE arithmetic and never raises for floating-point
    trouble: ``log(-1)`` is ``nan``, ``exp(1000)`` is ``inf``, ``1/0`` is
    ``inf``, ``sqrt`` has an infinite derivative at 0. What to do with a
    non-finite value is the caller's concern; :meth:`Expression.check_finite`
    raises an :class:`ExpressionError` naming the first sample where the value
    or a derivative is not finite, for checking a configuration up front.

Evaluation
    :meth:`Expression.__call__` and :meth:`Expression.derivatives` are
    vectorised over numpy arrays and return arrays of the input's shape
    (constants broadcast, with zero derivatives). :meth:`Expression.value_at`
    and :meth:`Expression.derivatives_at` are scalar fast paths on Python
    floats for step-by-step integration.
"""

from __future__ import annotations

import ast
import keyword
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

MAX_TEXT_LENGTH = 1000
"""Longest accepted expression text [characters]."""

MAX_NODES = 500
"""Most syntax-tree nodes in one expression (as counted by :func:`ast.walk`)."""

MAX_DEPTH = 200
"""Deepest accepted nesting of operators and calls."""

CONSTANTS: dict[str, float] = {"pi": math.pi, "e": math.e}
"""Named constants an expression may use."""

FUNCTIONS: tuple[str, ...] = (
    "sin",
    "cos",
    "tan",
    "asin",
    "acos",
    "atan",
    "sinh",
    "cosh",
    "tanh",
    "exp",
    "log",
    "sqrt",
    "abs",
)
"""Functions an expression may call, each with one positional argument."""


class ExpressionError(ValueError):
    """An expression text that is refused, or that is not finite where checked."""


# --------------------------------------------------------------------------------------------
# Arithmetic backends: numpy arrays (vectorised) and Python floats (scalar fast path).
# Both follow IEEE semantics without raising; the derivative rules are written once over them.
# --------------------------------------------------------------------------------------------


def _scalar_function(fast: Callable[[float], float], ieee: Callable[[Any], Any]) -> Callable[[Any], Any]:
    def function(u: Any) -> Any:
        try:
            return fast(u)
        except (ValueError, OverflowError):
            with np.errstate(all="ignore"):
                return float(ieee(np.float64(u)))

    return function


def _scalar_div(a: Any, b: Any) -> Any:
    try:
        return a / b
    except ZeroDivisionError:
        with np.errstate(all="ignore"):
            return float(np.divide(np.float64(a), np.float64(b)))


def _scalar_pow(a: Any, b: Any) -> Any:
    try:
        result = a**b
    except (OverflowError, ZeroDivisionError):
        with np.errstate(all="ignore"):
            return float(np.power(np.float64(a), np.float64(b)))
    if isinstance(result, complex):
        return math.nan
    return result


def _scalar_sign(u: Any) -> Any:
    if u > 0.0:
        return 1.0
    if u < 0.0:
        return -1.0
    return u * 0.0  # 0.0 (or -0.0) for zero, nan for nan


_NUMPY_NAMES = {"asin": "arcsin", "acos": "arccos", "atan": "arctan"}
"""numpy's names of the elementary functions whose names differ from the expression's (and math's)."""


def _ieee(name: str) -> Callable[[Any], Any]:
    """numpy's elementary function ``name``: IEEE results, no exceptions."""
    function: Callable[[Any], Any] = getattr(np, _NUMPY_NAMES.get(name, name))
    return function


def _scalar_elementary(name: str) -> Callable[[Any], Any]:
    """math's elementary function ``name`` for Python floats, numpy's where math raises."""
    return _scalar_function(getattr(math, name), _ieee(name))


class _Ops:
    """One arithmetic backend: the elementary functions, ``abs``, ``sign``, IEEE ``div`` and ``pow``."""

    def __init__(
        self,
        elementary: Callable[[str], Callable[[Any], Any]],
        absolute: Callable[[Any], Any],
        sign: Callable[[Any], Any],
        div: Callable[[Any, Any], Any],
        power: Callable[[Any, Any], Any],
    ) -> None:
        self.sin, self.cos, self.tan = elementary("sin"), elementary("cos"), elementary("tan")
        self.asin, self.acos, self.atan = elementary("asin"), elementary("acos"), elementary("atan")
        self.sinh, self.cosh, self.tanh = elementary("sinh"), elementary("cosh"), elementary("tanh")
        self.exp, self.log, self.sqrt = elementary("exp"), elementary("log"), elementary("sqrt")
        self.abs, self.sign, self.div, self.pow = absolute, sign, div, power


_ARRAY_OPS = _Ops(_ieee, np.abs, np.sign, np.divide, np.power)
"""numpy arrays (vectorised)."""
_SCALAR_OPS = _Ops(_scalar_elementary, abs, _scalar_sign, _scalar_div, _scalar_pow)
"""Python floats (the scalar fast path)."""

_Jet = tuple[Any, Any, Any]


def _function_jet(name: str, ops: _Ops, u: Any) -> _Jet:
    """``(g(u), g'(u), g''(u))`` of a whitelisted function."""
    if name == "sin":
        s, c = ops.sin(u), ops.cos(u)
        return s, c, -s
    if name == "cos":
        s, c = ops.sin(u), ops.cos(u)
        return c, -s, -c
    if name == "tan":
        t = ops.tan(u)
        sec2 = 1.0 + t * t
        return t, sec2, 2.0 * t * sec2
    if name in ("asin", "acos"):
        g1 = ops.div(1.0, ops.sqrt(1.0 - u * u))
        g2 = u * g1 * g1 * g1
        if name == "asin":
            return ops.asin(u), g1, g2
        return ops.acos(u), -g1, -g2
    if name == "atan":
        r = ops.div(1.0, 1.0 + u * u)
        return ops.atan(u), r, -2.0 * u * r * r
    if name == "sinh":
        sh, ch = ops.sinh(u), ops.cosh(u)
        return sh, ch, sh
    if name == "cosh":
        sh, ch = ops.sinh(u), ops.cosh(u)
        return ch, sh, ch
    if name == "tanh":
        t = ops.tanh(u)
        sech2 = 1.0 - t * t
        return t, sech2, -2.0 * t * sech2
    if name == "exp":
        ex = ops.exp(u)
        return ex, ex, ex
    if name == "log":
        r = ops.div(1.0, u)
        return ops.log(u), r, -r * r
    if name == "sqrt":
        s = ops.sqrt(u)
        g1 = ops.div(0.5, s)
        return s, g1, -2.0 * g1 * g1 * g1
    if name == "abs":
        return ops.abs(u), ops.sign(u), 0.0 * u
    raise AssertionError(name)  # pragma: no cover - names are validated


# --------------------------------------------------------------------------------------------
# Private node types.
# --------------------------------------------------------------------------------------------


class _Node:
    has_variable = True

    def value(self, ops: _Ops, x: Any) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError

    def jet(self, ops: _Ops, x: Any) -> _Jet:  # pragma: no cover - abstract
        raise NotImplementedError


class _Constant(_Node):
    has_variable = False

    def __init__(self, number: float) -> None:
        self.number = number

    def value(self, ops: _Ops, x: Any) -> Any:
        return self.number

    def jet(self, ops: _Ops, x: Any) -> _Jet:
        return self.number, 0.0, 0.0


class _Variable(_Node):
    def value(self, ops: _Ops, x: Any) -> Any:
        return x

    def jet(self, ops: _Ops, x: Any) -> _Jet:
        return x, 1.0, 0.0


class _Negate(_Node):
    def __init__(self, operand: _Node) -> None:
        self.operand = operand

    def value(self, ops: _Ops, x: Any) -> Any:
        return -self.operand.value(ops, x)

    def jet(self, ops: _Ops, x: Any) -> _Jet:
        f, f1, f2 = self.operand.jet(ops, x)
        return -f, -f1, -f2


class _Binary(_Node):
    def __init__(self, symbol: str, left: _Node, right: _Node) -> None:
        self.symbol, self.left, self.right = symbol, left, right

    def value(self, ops: _Ops, x: Any) -> Any:
        a, b = self.left.value(ops, x), self.right.value(ops, x)
        if self.symbol == "+":
            return a + b
        if self.symbol == "-":
            return a - b
        if self.symbol == "*":
            return a * b
        if self.symbol == "/":
            return ops.div(a, b)
        return ops.pow(a, b)

    def jet(self, ops: _Ops, x: Any) -> _Jet:
        a, a1, a2 = self.left.jet(ops, x)
        b, b1, b2 = self.right.jet(ops, x)
        if self.symbol == "+":
            return a + b, a1 + b1, a2 + b2
        if self.symbol == "-":
            return a - b, a1 - b1, a2 - b2
        if self.symbol == "*":
            return a * b, a1 * b + a * b1, a2 * b + 2.0 * a1 * b1 + a * b2
        if self.symbol == "/":
            q = ops.div(a, b)
            q1 = ops.div(a1 - q * b1, b)
            q2 = ops.div(a2 - 2.0 * q1 * b1 - q * b2, b)
            return q, q1, q2
        return self._power_jet(ops, a, a1, a2, b, b1, b2)

    def _power_jet(self, ops: _Ops, a: Any, a1: Any, a2: Any, b: Any, b1: Any, b2: Any) -> _Jet:
        f = ops.pow(a, b)
        if isinstance(self.right, _Constant):
            # Power rule g(u) = u**n; written so that integer n is exact at u = 0.
            n = self.right.number
            g1 = n * ops.pow(a, n - 1.0) if n != 0.0 else 0.0 * a
            g2 = n * (n - 1.0) * ops.pow(a, n - 2.0) if n not in (0.0, 1.0) else 0.0 * a
            return f, g1 * a1, g2 * a1 * a1 + g1 * a2
        # a**b = exp(h), h = b log a: f' = f h', f'' = f (h'' + h'^2).
        log_a = ops.log(a)
        if isinstance(self.left, _Constant):
            h1, h2 = b1 * log_a, b2 * log_a
        else:
            r1 = ops.div(a1, a)
            r2 = ops.div(a2, a) - r1 * r1
            h1 = b1 * log_a + b * r1
            h2 = b2 * log_a + 2.0 * b1 * r1 + b * r2
        return f, f * h1, f * (h2 + h1 * h1)


class _Call(_Node):
    def __init__(self, name: str, operand: _Node) -> None:
        self.name, self.operand = name, operand

    def value(self, ops: _Ops, x: Any) -> Any:
        function: Callable[[Any], Any] = getattr(ops, self.name)
        return function(self.operand.value(ops, x))

    def jet(self, ops: _Ops, x: Any) -> _Jet:
        u, u1, u2 = self.operand.jet(ops, x)
        g, g1, g2 = _function_jet(self.name, ops, u)
        return g, g1 * u1, g2 * u1 * u1 + g1 * u2


# --------------------------------------------------------------------------------------------
# Parsing and validation.
# --------------------------------------------------------------------------------------------

_BINARY_SYMBOLS: dict[type[ast.operator], str] = {
    ast.Add: "+",
    ast.Sub: "-",
    ast.Mult: "*",
    ast.Div: "/",
    ast.Pow: "**",
}

_CONSTRUCT_NAMES: dict[type[ast.AST], str] = {
    ast.Attribute: "attribute access",
    ast.Subscript: "subscript",
    ast.Lambda: "lambda",
    ast.ListComp: "list comprehension",
    ast.SetComp: "set comprehension",
    ast.DictComp: "dict comprehension",
    ast.GeneratorExp: "generator expression",
    ast.IfExp: "conditional expression",
    ast.Compare: "comparison",
    ast.BoolOp: "boolean operator",
    ast.NamedExpr: "assignment expression",
    ast.Starred: "starred argument '*'",
    ast.JoinedStr: "f-string",
    ast.List: "list",
    ast.Tuple: "tuple",
    ast.Set: "set",
    ast.Dict: "dict",
    ast.Await: "await",
    ast.Yield: "yield",
    ast.YieldFrom: "yield from",
    ast.Slice: "slice",
}


class _Parser:
    def __init__(self, text: str, variable: str) -> None:
        self.text = text
        self.variable = variable
        self.lead = len(text) - len(text.lstrip())
        self.source = text[self.lead :]
        self.lines = self.source.splitlines(keepends=True) or [""]

    # -- positions ---------------------------------------------------------------------------

    def _where(self, index: int) -> str:
        """'(column C)' or '(line L, column C)' of a character index into the original text."""
        before = self.text[:index]
        line = before.count("\n") + 1
        column = index - (before.rfind("\n") + 1) + 1
        if "\n" in self.text.rstrip("\n"):
            return f"(line {line}, column {column})"
        return f"(column {column})"

    def _index(self, lineno: int, byte_offset: int) -> int:
        """Character index into the original text of an ast (line, utf-8 byte offset)."""
        lineno = min(max(lineno, 1), len(self.lines))
        start = sum(len(line) for line in self.lines[: lineno - 1])
        line = self.lines[lineno - 1]
        column = len(line.encode("utf-8")[:byte_offset].decode("utf-8", errors="ignore"))
        return self.lead + start + column

    def _node_where(self, node: ast.AST) -> str:
        return self._where(self._index(getattr(node, "lineno", 1), getattr(node, "col_offset", 0)))

    def _segment(self, node: ast.AST) -> str:
        segment = ast.get_source_segment(self.source, node)
        return segment if segment is not None else type(node).__name__

    def _allowed_names(self) -> str:
        return ", ".join([self.variable, *CONSTANTS, *FUNCTIONS])

    def error(self, what: str, node: ast.AST, hint: str = "") -> ExpressionError:
        message = f"{what} is not allowed in {self.text!r} {self._node_where(node)}"
        return ExpressionError(message + (f"; {hint}" if hint else ""))

    # -- parsing -----------------------------------------------------------------------------

    def parse(self) -> _Node:
        if not self.source.strip():
            raise ExpressionError(f"empty expression {self.text!r} (column 1): expected e.g. '0.3*sin(7*y)'")
        try:
            tree = ast.parse(self.source, mode="eval")
        except SyntaxError as error:
            lineno = error.lineno or 1
            offset = max((error.offset or 1) - 1, 0)
            lines = self.lines
            # SyntaxError.offset counts characters (1-based) in the offending line.
            line_start = sum(len(line) for line in lines[: min(lineno, len(lines)) - 1])
            where = self._where(min(self.lead + line_start + offset, len(self.text)))
            raise ExpressionError(f"syntax error in {self.text!r} {where}: {error.msg}") from None
        except (ValueError, RecursionError, MemoryError) as error:
            raise ExpressionError(f"cannot parse {self.text!r}: {error}") from None
        count = sum(1 for _ in ast.walk(tree))
        if count > MAX_NODES:
            raise ExpressionError(
                f"expression {self.text[:60]!r}... has {count} syntax-tree nodes; at most {MAX_NODES} allowed"
            )
        return self.build(tree.body, 1)

    def build(self, node: ast.AST, depth: int) -> _Node:
        if depth > MAX_DEPTH:
            raise self.error(f"nesting deeper than {MAX_DEPTH}", node)
        if isinstance(node, ast.Constant):
            return self._constant(node)
        if isinstance(node, ast.Name):
            return self._name(node)
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return _fold(_Negate(self.build(node.operand, depth + 1)))
            if isinstance(node.op, ast.UAdd):
                return self.build(node.operand, depth + 1)
            unary = {ast.Not: "not", ast.Invert: "~"}.get(type(node.op), type(node.op).__name__)
            raise self.error(f"unary operator {unary!r}", node, "allowed unary operators: + -")
        if isinstance(node, ast.BinOp):
            binary = _BINARY_SYMBOLS.get(type(node.op))
            if binary is None:
                token = self._operator_token(node)
                raise self.error(f"operator {token!r}", node, "allowed operators: + - * / **")
            left = self.build(node.left, depth + 1)
            right = self.build(node.right, depth + 1)
            return _fold(_Binary(binary, left, right))
        if isinstance(node, ast.Call):
            return self._call(node, depth)
        if isinstance(node, ast.Attribute):
            raise self._attribute_error(node)
        if isinstance(node, ast.Subscript):
            raise self.error(f"subscript {self._segment(node)!r}", node)
        construct = _CONSTRUCT_NAMES.get(type(node), type(node).__name__)
        raise self.error(f"{construct} {self._segment(node)!r}", node)

    def _attribute_error(self, node: ast.Attribute) -> ExpressionError:
        """Refuse ``value.attr``, pointing at the dot."""
        end_line = node.end_lineno or node.lineno
        end_col = node.end_col_offset if node.end_col_offset is not None else node.col_offset
        index = self._index(end_line, end_col) - len(node.attr) - 1
        return ExpressionError(
            f"attribute access '.{node.attr}' is not allowed in {self.text!r} {self._where(max(index, 0))}"
        )

    def _operator_token(self, node: ast.BinOp) -> str:
        names = {
            ast.FloorDiv: "//",
            ast.Mod: "%",
            ast.MatMult: "@",
            ast.LShift: "<<",
            ast.RShift: ">>",
            ast.BitOr: "|",
            ast.BitXor: "^",
            ast.BitAnd: "&",
        }
        return names.get(type(node.op), type(node.op).__name__)

    def _constant(self, node: ast.Constant) -> _Node:
        value = node.value
        if type(value) is bool:
            raise self.error(f"boolean constant {value!r}", node, "use a number")
        if type(value) is complex:
            raise self.error(f"complex constant {self._segment(node)}", node, "numbers must be real")
        if type(value) is str:
            raise self.error(f"string constant {value!r}", node)
        if type(value) is bytes:
            raise self.error(f"bytes constant {value!r}", node)
        if type(value) is int:
            try:
                return _Constant(float(value))
            except OverflowError:
                raise self.error(f"integer {self._segment(node)[:20]}... (too large)", node) from None
        if type(value) is float:
            return _Constant(value)
        raise self.error(f"constant {value!r}", node)

    def _name(self, node: ast.Name) -> _Node:
        if node.id == self.variable:
            return _Variable()
        if node.id in CONSTANTS:
            return _Constant(CONSTANTS[node.id])
        if node.id in FUNCTIONS:
            raise self.error(
                f"function {node.id!r} without a call", node, f"call it with one argument, e.g. {node.id}(x)"
            )
        raise self.error(f"name {node.id!r}", node, f"allowed names: {self._allowed_names()}")

    def _call(self, node: ast.Call, depth: int) -> _Node:
        if not isinstance(node.func, ast.Name):
            if isinstance(node.func, ast.Attribute):
                raise self._attribute_error(node.func)
            raise self.error(f"call of {self._segment(node.func)!r}", node, "only functions may be called")
        name = node.func.id
        if name not in FUNCTIONS:
            raise self.error(f"function {name!r}", node, f"allowed functions: {', '.join(FUNCTIONS)}")
        if node.keywords:
            keyword_node = node.keywords[0]
            label = f"keyword argument {keyword_node.arg!r}" if keyword_node.arg else "'**' argument"
            raise self.error(f"{label} in call of {name!r}", keyword_node, "use one positional argument")
        for argument in node.args:
            if isinstance(argument, ast.Starred):
                raise self.error(f"starred argument {self._segment(argument)!r}", argument)
        if len(node.args) != 1:
            count = len(node.args)
            raise self.error(f"calling {name!r} with {count} arguments", node, "it takes exactly one")
        return _fold(_Call(name, self.build(node.args[0], depth + 1)))


def _fold(node: _Node) -> _Node:
    """Replace a node whose operands are all constant by its value."""
    names = ("operand", "left", "right")
    operands = [getattr(node, name) for name in names if hasattr(node, name)]
    if all(not operand.has_variable for operand in operands):
        return _Constant(float(node.value(_SCALAR_OPS, 0.0)))
    return node


def _check_variable(variable: str) -> None:
    if (
        not isinstance(variable, str)
        or not variable.isidentifier()
        or keyword.iskeyword(variable)
        or variable.startswith("_")
        or variable in CONSTANTS
        or variable in FUNCTIONS
    ):
        raise ExpressionError(
            f"variable name {variable!r} is not allowed: use a plain identifier other than "
            f"{', '.join([*CONSTANTS, *FUNCTIONS])} that does not start with '_'"
        )


# --------------------------------------------------------------------------------------------
# Public API.
# --------------------------------------------------------------------------------------------


class Expression:
    """A validated expression in one variable; build with :func:`compile_expression`."""

    __slots__ = ("_root", "text", "variable")

    text: str
    variable: str

    def __init__(self, text: str, variable: str, root: _Node) -> None:
        self.text = text
        self.variable = variable
        self._root = root

    def __repr__(self) -> str:
        return f"Expression({self.text!r}, variable={self.variable!r})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Expression):
            return NotImplemented
        return (self.text, self.variable) == (other.text, other.variable)

    def __hash__(self) -> int:
        return hash((self.text, self.variable))

    @property
    def is_constant(self) -> bool:
        """True when the expression does not depend on its variable."""
        return not self._root.has_variable

    def __call__(self, x: ArrayLike) -> FloatArray:
        """Values at ``x`` (any shape); an array of ``x``'s shape."""
        xa = np.asarray(x, dtype=float)
        with np.errstate(all="ignore"):
            value = self._root.value(_ARRAY_OPS, xa)
        return _shaped(value, xa.shape)

    def derivatives(self, x: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(f, df/dx, d2f/dx2)`` at ``x``, exact (forward-mode Taylor jets)."""
        xa = np.asarray(x, dtype=float)
        with np.errstate(all="ignore"):
            f, f1, f2 = self._root.jet(_ARRAY_OPS, xa)
        return _shaped(f, xa.shape), _shaped(f1, xa.shape), _shaped(f2, xa.shape)

    def value_at(self, x: float) -> float:
        """Scalar fast path of :meth:`__call__` on a Python float."""
        return float(self._root.value(_SCALAR_OPS, float(x)))

    def derivatives_at(self, x: float) -> tuple[float, float, float]:
        """Scalar fast path of :meth:`derivatives` on a Python float."""
        f, f1, f2 = self._root.jet(_SCALAR_OPS, float(x))
        return float(f), float(f1), float(f2)

    def check_finite(self, x_samples: ArrayLike) -> None:
        """Raise :class:`ExpressionError` at the first sample where f, f' or f'' is not finite."""
        xs = np.asarray(x_samples, dtype=float).ravel()
        jets = self.derivatives(xs)
        for label, values in zip(("value", "first derivative", "second derivative"), jets, strict=True):
            bad = np.flatnonzero(~np.isfinite(values))
            if bad.size:
                i = int(bad[0])
                where = f"{self.variable} = {float(xs[i])!r}"
                raise ExpressionError(
                    f"{self.text!r}: {label} is not finite ({values[i]}) at {where} "
                    f"(sample {i} of {xs.size}; {bad.size} such samples)"
                )


def _shaped(value: Any, shape: tuple[int, ...]) -> FloatArray:
    return np.array(np.broadcast_to(np.asarray(value, dtype=float), shape))


def compile_expression(text: str, variable: str = "y") -> Expression:
    """Parse and validate ``text`` as an expression in ``variable``.

    Raises :class:`ExpressionError` (a ``ValueError``) naming the offending
    token or construct and its column; see the module docstring for the
    accepted language and the limits.
    """
    _check_variable(variable)
    if not isinstance(text, str):
        raise ExpressionError(f"expression must be text, got {type(text).__name__}")
    if len(text) > MAX_TEXT_LENGTH:
        raise ExpressionError(
            f"expression is too long ({len(text)} characters; at most {MAX_TEXT_LENGTH}): {text[:40]!r}..."
        )
    root = _Parser(text, variable).parse()
    return Expression(text, variable, root)
