"""Safe expressions: values, exact derivatives, refusals."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uvm_correction.core.program.expression import (
    FUNCTIONS,
    MAX_DEPTH,
    MAX_NODES,
    MAX_TEXT_LENGTH,
    Expression,
    ExpressionError,
    compile_expression,
)

Analytic = Callable[[np.ndarray], np.ndarray]

# (text, f, f', f'', sample domain)
ANALYTIC = [
    ("0.3*sin(7*y) + 0.1", lambda y: 0.3 * np.sin(7 * y) + 0.1, lambda y: 2.1 * np.cos(7 * y),
     lambda y: -14.7 * np.sin(7 * y), (-3.0, 3.0)),
    ("y**3", lambda y: y**3, lambda y: 3 * y**2, lambda y: 6 * y, (-2.0, 2.0)),
    ("2**y", lambda y: 2.0**y, lambda y: math.log(2) * 2.0**y, lambda y: math.log(2) ** 2 * 2.0**y,
     (-2.0, 2.0)),
    ("1/(1 + y*y)", lambda y: 1 / (1 + y * y), lambda y: -2 * y / (1 + y * y) ** 2,
     lambda y: (6 * y * y - 2) / (1 + y * y) ** 3, (-3.0, 3.0)),
    ("exp(sin(y))", lambda y: np.exp(np.sin(y)), lambda y: np.cos(y) * np.exp(np.sin(y)),
     lambda y: (np.cos(y) ** 2 - np.sin(y)) * np.exp(np.sin(y)), (-3.0, 3.0)),
    ("sqrt(1 + y**2)", lambda y: np.sqrt(1 + y * y), lambda y: y / np.sqrt(1 + y * y),
     lambda y: (1 + y * y) ** -1.5, (-3.0, 3.0)),
    ("log(cosh(y))", lambda y: np.log(np.cosh(y)), lambda y: np.tanh(y), lambda y: 1 / np.cosh(y) ** 2,
     (-3.0, 3.0)),
    ("y**y", lambda y: y**y, lambda y: y**y * (np.log(y) + 1),
     lambda y: y**y * ((np.log(y) + 1) ** 2 + 1 / y), (0.2, 2.0)),
    ("-y**2 + pi*e", lambda y: -(y**2) + math.pi * math.e, lambda y: -2 * y, lambda y: -2 + 0 * y,
     (-2.0, 2.0)),
    ("atan(y)/2 - asin(y/2) + acos(y/3)", lambda y: np.arctan(y) / 2 - np.arcsin(y / 2) + np.arccos(y / 3),
     lambda y: 0.5 / (1 + y * y) - 0.5 / np.sqrt(1 - y * y / 4) - (1 / 3) / np.sqrt(1 - y * y / 9),
     lambda y: -y / (1 + y * y) ** 2 - (y / 8) / (1 - y * y / 4) ** 1.5 - (y / 27) / (1 - y * y / 9) ** 1.5,
     (-1.5, 1.5)),
    ("tan(y/2) + tanh(y) + sinh(y)",
     lambda y: np.tan(y / 2) + np.tanh(y) + np.sinh(y),
     lambda y: 0.5 / np.cos(y / 2) ** 2 + 1 / np.cosh(y) ** 2 + np.cosh(y),
     lambda y: 0.5 * np.tan(y / 2) / np.cos(y / 2) ** 2 - 2 * np.tanh(y) / np.cosh(y) ** 2 + np.sinh(y),
     (-2.0, 2.0)),
    ("abs(y - 0.5)*cos(y)", lambda y: np.abs(y - 0.5) * np.cos(y),
     lambda y: np.sign(y - 0.5) * np.cos(y) - np.abs(y - 0.5) * np.sin(y),
     lambda y: -2 * np.sign(y - 0.5) * np.sin(y) - np.abs(y - 0.5) * np.cos(y), (-2.0, 2.0)),
]  # fmt: skip


@pytest.mark.parametrize(("text", "f", "f1", "f2", "domain"), ANALYTIC, ids=[a[0] for a in ANALYTIC])
def test_values_and_derivatives_match_analytic(
    text: str, f: Analytic, f1: Analytic, f2: Analytic, domain: tuple[float, float]
) -> None:
    expression = compile_expression(text)
    y = np.linspace(*domain, 101)
    value, first, second = expression.derivatives(y)
    np.testing.assert_allclose(expression(y), f(y), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(value, f(y), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(first, f1(y), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(second, f2(y), rtol=1e-11, atol=1e-11)
    # the scalar fast path agrees with the vectorised one
    for yi in y[::10]:
        np.testing.assert_allclose(
            expression.derivatives_at(float(yi)), (f(yi), f1(yi), f2(yi)), 1e-11, 1e-11
        )
        assert expression.value_at(float(yi)) == pytest.approx(float(f(yi)), rel=1e-13, abs=1e-13)


@pytest.mark.parametrize(("text", "f", "f1", "f2", "domain"), ANALYTIC, ids=[a[0] for a in ANALYTIC])
def test_derivatives_match_central_differences(
    text: str, f: Analytic, f1: Analytic, f2: Analytic, domain: tuple[float, float]
) -> None:
    expression = compile_expression(text)
    rng = np.random.default_rng(7)
    lo, hi = domain
    y = rng.uniform(lo + 0.05, hi - 0.05, 50)
    y = y[np.abs(y - 0.5) > 0.05] if "abs" in text else y
    h = 1e-5
    value, first, second = expression.derivatives(y)
    plus, minus = expression(y + h), expression(y - h)
    np.testing.assert_allclose(first, (plus - minus) / (2 * h), rtol=1e-7, atol=1e-7)
    dplus, dminus = expression.derivatives(y + h)[1], expression.derivatives(y - h)[1]
    np.testing.assert_allclose(second, (dplus - dminus) / (2 * h), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(second, (plus - 2 * value + minus) / h**2, rtol=2e-3, atol=2e-3)


def test_powers_with_constant_exponent_are_exact_at_zero() -> None:
    for n in (1, 2, 3, 4):
        value, first, second = compile_expression(f"y**{n}").derivatives(0.0)
        assert (value, first, second) == (0.0, 1.0 if n == 1 else 0.0, 2.0 if n == 2 else 0.0)
    value, first, second = compile_expression("(2*y - 1)**2").derivatives(np.array([0.5, 1.0]))
    np.testing.assert_array_equal(first, [0.0, 4.0])
    np.testing.assert_array_equal(second, [8.0, 8.0])


def test_constant_expressions_broadcast_with_zero_derivatives() -> None:
    expression = compile_expression("1")
    assert expression.is_constant
    x = np.zeros((2, 3))
    value, first, second = expression.derivatives(x)
    assert value.shape == first.shape == second.shape == (2, 3)
    np.testing.assert_array_equal(value, 1.0)
    np.testing.assert_array_equal(first, 0.0)
    np.testing.assert_array_equal(second, 0.0)
    assert expression(5.0).shape == ()
    assert compile_expression("2*pi - sin(pi/2)")(np.arange(4)).tolist() == [2 * math.pi - 1.0] * 4
    assert not compile_expression("y - y").is_constant  # depends on y syntactically
    assert compile_expression("t", "t").variable == "t"
    assert compile_expression("t**2", "t").derivatives_at(3.0) == (9.0, 6.0, 2.0)


def test_results_have_the_input_shape() -> None:
    expression = compile_expression("sin(y)*y")
    y = np.linspace(0, 1, 12).reshape(3, 4)
    assert expression(y).shape == (3, 4)
    assert all(part.shape == (3, 4) for part in expression.derivatives(y))
    assert compile_expression("y")([1, 2]).dtype == np.float64


def test_floating_trouble_does_not_raise_and_check_finite_names_the_sample() -> None:
    expression = compile_expression("log(y)")
    with np.errstate(all="raise"):
        value = expression(np.array([-1.0, 0.0, 1.0]))
        assert np.isnan(value[0]) and value[1] == -math.inf and value[2] == 0.0
        assert math.isnan(expression.value_at(-1.0))
        assert compile_expression("exp(y)").value_at(1000.0) == math.inf
        assert compile_expression("1/y").value_at(0.0) == math.inf
        assert math.isnan(compile_expression("y**0.5").value_at(-4.0))
        assert compile_expression("9**9**9**9").value_at(0.0) == math.inf
    expression.check_finite(np.linspace(0.1, 2, 20))
    with pytest.raises(ExpressionError, match=r"not finite .* at y = -0\.5"):
        expression.check_finite([1.0, 2.0, -0.5, 3.0])
    with pytest.raises(ExpressionError, match="first derivative"):
        compile_expression("sqrt(y)").check_finite([1.0, 0.0])


REFUSED = [
    ("__import__('os')", "__import__"),
    ("y.__class__", "__class__"),
    ("().__class__", "__class__"),
    ("open", "'open'"),
    ("os", "'os'"),
    ("lambda: 1", "lambda"),
    ("[y for y in ()]", "comprehension"),
    ("y if y else 1", "conditional"),
    ('"a"', "string"),
    ("y[0]", "subscript"),
    ("sin(y, key=1)", "key"),
    ("1j", "1j"),
    ("True", "True"),
    ("None", "None"),
    ("f'{y}'", "f-string"),
    ("y < 1", "comparison"),
    ("y and 1", "boolean operator"),
    ("(y := 2)", "assignment"),
    ("sin(*y)", "*y"),
    ("y // 2", "//"),
    ("y % 2", "%"),
    ("not y", "not"),
    ("sin", "'sin'"),
    ("sin(y, y)", "2 arguments"),
    ("x + 1", "'x'"),
    ("y(2)", "'y'"),
    ("(1, 2)", "tuple"),
    ("sin(y).real", ".real"),
    ("b'a'", "bytes"),
    ("...", "Ellipsis"),
]


@pytest.mark.parametrize(("text", "token"), REFUSED, ids=[r[0] for r in REFUSED])
def test_refusals_name_the_offending_token(text: str, token: str) -> None:
    with pytest.raises(ExpressionError) as raised:
        compile_expression(text)
    message = str(raised.value)
    assert token in message
    assert "column" in message
    assert isinstance(raised.value, ValueError)


def test_refusal_reports_the_column_and_allowed_names() -> None:
    with pytest.raises(ExpressionError) as raised:
        compile_expression("1 + os")
    message = str(raised.value)
    assert "name 'os' is not allowed in '1 + os' (column 5)" in message
    assert "allowed names: y, pi, e, " + ", ".join(FUNCTIONS) in message
    with pytest.raises(ExpressionError, match=r"\(column 8\)"):
        compile_expression("sin(y, key=1)")
    with pytest.raises(ExpressionError, match=r"line 2, column 3"):
        compile_expression("(y +\n  os)")
    with pytest.raises(ExpressionError, match=r"'x' .*\(column 3\)"):
        compile_expression("  x")


def test_syntax_errors_and_empty_text_give_the_position() -> None:
    with pytest.raises(ExpressionError, match=r"syntax error in 'y \+\* 2' \(column 4\)"):
        compile_expression("y +* 2")
    with pytest.raises(ExpressionError, match=r"syntax error .*\(column \d+\)"):
        compile_expression("sin(y")
    for text in ("", "   ", "\n"):
        with pytest.raises(ExpressionError, match=r"empty expression .*column 1"):
            compile_expression(text)


def test_size_limits() -> None:
    ok = "y" + "+y" * 100
    compile_expression(ok)
    with pytest.raises(ExpressionError, match="too long"):
        compile_expression("y" + " " * MAX_TEXT_LENGTH)
    with pytest.raises(ExpressionError, match="syntax-tree nodes"):
        compile_expression("+".join(["y"] * 300))  # under the length limit, over the node limit
    assert len("+".join(["y"] * 300)) <= MAX_TEXT_LENGTH and MAX_NODES < 4 * 300
    with pytest.raises(ExpressionError, match="nesting"):
        compile_expression("-" * (MAX_DEPTH + 5) + "y")
    with pytest.raises(ExpressionError, match="too large"):
        compile_expression("1" * 400)


def test_variable_name_is_checked() -> None:
    for bad in ("pi", "sin", "_y", "1y", "for", ""):
        with pytest.raises(ExpressionError, match="variable name"):
            compile_expression("1", bad)
    with pytest.raises(ExpressionError, match="'y'"):
        compile_expression("y", "t")


def test_equality_and_repr() -> None:
    assert compile_expression("y+1") == compile_expression("y+1")
    assert compile_expression("y+1") != compile_expression("y+2")
    assert compile_expression("1") != compile_expression("1", "t")
    assert len({compile_expression("y"), compile_expression("y")}) == 1
    assert repr(compile_expression("y")) == "Expression('y', variable='y')"
    assert isinstance(compile_expression("y"), Expression)


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet="y1.+-*/() sincoexplqrtabh_ij,[]=:'\"<lambdaTrue", max_size=40))
def test_arbitrary_text_either_compiles_or_is_refused(text: str) -> None:
    try:
        expression = compile_expression(text)
    except ExpressionError:
        return
    value, first, second = expression.derivatives(np.array([0.3, 1.7]))
    assert value.shape == first.shape == second.shape == (2,)
