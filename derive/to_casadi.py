"""Hand SymPy's expression graph to CasADi, keeping every shared subexpression.

SymPy's ``cse`` turns the expressions into a straight-line program of
(symbol, expression) assignments; each assignment becomes one CasADi SX node that every
use refers to, so the CasADi graph is a DAG of the same shape.  Converting the
expression *trees* instead would multiply the instruction count (NOTES).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

import casadi as ca
import sympy as sp
from sympy.codegen.cfunctions import expm1, log1p

_UNARY = {
    sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.exp: ca.exp, sp.log: ca.log,
    sp.Abs: ca.fabs, sp.sign: ca.sign, sp.asin: ca.asin, sp.acos: ca.acos, sp.atan: ca.atan,
    sp.sinh: ca.sinh, sp.cosh: ca.cosh, sp.tanh: ca.tanh, sp.floor: ca.floor,
    sp.ceiling: ca.ceil, log1p: ca.log1p, expm1: ca.expm1,
}
_BINARY = {sp.atan2: ca.atan2}
_RELATIONAL = {
    sp.StrictLessThan: lambda a, b: a < b, sp.LessThan: lambda a, b: a <= b,
    sp.StrictGreaterThan: lambda a, b: a > b, sp.GreaterThan: lambda a, b: a >= b,
    sp.Equality: lambda a, b: a == b, sp.Unequality: lambda a, b: a != b,
}


def _fold(op, items):
    out = items[0]
    for item in items[1:]:
        out = op(out, item)
    return out


class Converter:
    """Converts SymPy expressions to CasADi SX, given SX values for the free symbols.

    ``definitions`` maps intermediate symbols (from ``cse`` or a model's steps) to their
    SymPy expressions; each is converted once, on first use, and then shared.
    """

    def __init__(self, inputs: Mapping[sp.Symbol, ca.SX], definitions: Mapping[sp.Symbol, sp.Expr] | None = None):
        self._memo: dict[sp.Basic, ca.SX] = dict(inputs)
        self._definitions = dict(definitions or {})

    def __call__(self, expr: sp.Basic) -> ca.SX:
        return self._convert(sp.sympify(expr))

    def _convert(self, e: sp.Basic) -> ca.SX:
        hit = self._memo.get(e)
        if hit is not None:
            return hit
        out = self._node(e)
        self._memo[e] = out
        return out

    def _node(self, e: sp.Basic) -> ca.SX:
        if isinstance(e, sp.Symbol):
            if e in self._definitions:
                return self._convert(self._definitions[e])
            raise ValueError(f"symbol {e} is neither an input nor defined")
        if e is sp.S.NaN:
            return ca.SX(math.nan)
        if e in (sp.S.Infinity, sp.S.NegativeInfinity):
            return ca.SX(math.inf if e is sp.S.Infinity else -math.inf)
        if e.is_Number or isinstance(e, sp.NumberSymbol):
            return ca.SX(float(e))
        if e is sp.true or e is sp.false:
            return ca.SX(1.0 if e is sp.true else 0.0)
        args = e.args
        if isinstance(e, sp.Add):
            return _fold(lambda a, b: a + b, [self._convert(a) for a in args])
        if isinstance(e, sp.Mul):
            return self._mul(args)
        if isinstance(e, sp.Pow):
            return self._pow(*args)
        if isinstance(e, sp.Max):
            return _fold(ca.fmax, [self._convert(a) for a in args])
        if isinstance(e, sp.Min):
            return _fold(ca.fmin, [self._convert(a) for a in args])
        if isinstance(e, sp.Piecewise):
            return self._piecewise(args)
        if isinstance(e, sp.And):
            return _fold(ca.logic_and, [self._convert(a) for a in args])
        if isinstance(e, sp.Or):
            return _fold(ca.logic_or, [self._convert(a) for a in args])
        if isinstance(e, sp.Not):
            return ca.logic_not(self._convert(args[0]))
        for kind, op in _RELATIONAL.items():
            if type(e) is kind:
                return op(self._convert(args[0]), self._convert(args[1]))
        if e.func in _UNARY:
            return _UNARY[e.func](self._convert(args[0]))
        if e.func in _BINARY:
            return _BINARY[e.func](*[self._convert(a) for a in args])
        raise NotImplementedError(f"no CasADi conversion for SymPy node {e.func.__name__}: {e}")

    def _mul(self, args: Iterable[sp.Basic]) -> ca.SX:
        # Collect negative integer powers into one division: a*b/(c*d) rather than a*b*(1/c)*(1/d).
        num: list[ca.SX] = []
        den: list[ca.SX] = []
        for a in args:
            if isinstance(a, sp.Pow) and a.exp.is_Integer and a.exp < 0:
                den.append(self._pow(a.base, -a.exp))
            elif a == -1:
                num.insert(0, ca.SX(-1.0))
            else:
                num.append(self._convert(a))
        if num and den:
            if num[0].is_constant() and float(num[0]) == -1.0 and len(num) > 1:
                return -(_fold(lambda a, b: a * b, num[1:]) / _fold(lambda a, b: a * b, den))
            return _fold(lambda a, b: a * b, num) / _fold(lambda a, b: a * b, den)
        if den:
            return 1 / _fold(lambda a, b: a * b, den)
        if num[0].is_constant() and float(num[0]) == -1.0 and len(num) > 1:
            return -_fold(lambda a, b: a * b, num[1:])
        return _fold(lambda a, b: a * b, num)

    def _root(self, base: sp.Basic, m: int) -> ca.SX:
        """base^(1/2^m) by m square roots, made once per base however many powers of it the
        expressions hold (CasADi does not merge equal nodes; sqrt is slow)."""
        if m == 0:
            return self._convert(base)
        key = ("root", base, m)
        if key not in self._memo:
            self._memo[key] = ca.sqrt(self._root(base, m - 1))
        return self._memo[key]

    def _pow(self, base: sp.Basic, exp: sp.Basic) -> ca.SX:
        if exp.is_Integer:
            n = int(exp)
            if n < 0:
                return 1 / self._pow(base, -exp)
            if n == 0:
                return ca.SX(1.0)
            b = self._convert(base)
            if n == 2:
                return b**2
            return self._pow_sx(b, n)  # repeated squaring: O(log n) multiplications, no pow() call
        if exp.is_Rational and exp.q in (2, 4, 8, 16):
            # b^(p/2^m): m shared square roots, then an integer power; no pow() call
            root = self._root(base, exp.q.bit_length() - 1)
            n = abs(int(exp.p))
            powered = root if n == 1 else self._pow_sx(root, n)
            return 1 / powered if exp.p < 0 else powered
        return self._convert(base) ** self._convert(exp)

    @staticmethod
    def _pow_sx(b, n: int):
        out, sq = None, b
        while n:
            if n & 1:
                out = sq if out is None else out * sq
            n >>= 1
            if n:
                sq = sq**2
        return out

    def _piecewise(self, pieces) -> ca.SX:
        (expr, cond), rest = pieces[0], pieces[1:]
        if cond is sp.true or not rest:
            return self._convert(expr)
        return ca.if_else(self._convert(cond), self._convert(expr), self._piecewise(rest))


def sympy_to_casadi(outputs: list[sp.Expr], inputs: Mapping[sp.Symbol, ca.SX],
                    definitions: Iterable[tuple[sp.Symbol, sp.Expr]] = ()) -> list[ca.SX]:
    """CasADi SX for each output, sharing SymPy's common subexpressions.

    ``definitions`` are (symbol, expression) steps the outputs may refer to; they take
    part in the common-subexpression search like the outputs themselves.
    """
    definitions = list(definitions)
    exprs = [rhs for _, rhs in definitions] + list(outputs)
    symbols = sp.numbered_symbols("_cse", real=True)
    replacements, reduced = sp.cse(exprs, symbols=symbols, order="none")
    table = dict(replacements)
    table.update({sym: red for (sym, _), red in zip(definitions, reduced[:len(definitions)], strict=True)})
    convert = Converter(inputs, table)
    return [convert(e) for e in reduced[len(definitions):]]
