"""A batch C kernel per generated function, emitted from CasADi's instruction list.

CasADi writes one scalar function per state: its inputs behind a pointer array with a null
guard each, its masks as ``&&`` / ``!`` / ``?:`` chains on double-valued booleans, and no loop
over states, so no compiler can vectorise it.  This emitter walks the same instruction list
(``Function.instruction_id`` / ``_input`` / ``_output`` / ``_constant``) and writes, for each
function, ``<name>_batch(n, arg, res)``: the first input holds n rows, the others are shared.

- Every operation is the one CasADi's scalar code performs, in the same order and on the same
  operands, so every result is bit-identical to the scalar function's (a test compares them on
  states inside and outside V; only a NaN's sign, which IEEE 754 leaves to operand order, may
  differ).  Only the spelling of the masks changes: comparisons, ``&&``, ``||`` and ``!`` become
  selects between 1.0 and 0.0, and ``a ? b : 0`` a select, all on doubles (a mix of int and
  double lanes defeats GCC's vectoriser), computing the same 0.0 / 1.0 and the same values.
- What depends only on the shared inputs (geometry, goal) is computed once a block, outside its
  loops.
- States run in blocks of ``BLOCK``.  A block is a sequence of loops (phases): arithmetic the
  compiler vectorises, and the libm calls (sin, cos, tan, exp, log, pow, ...) in loops of their
  own, each placed as early as its operands allow.  Values that cross a phase live in arrays of
  one block.  A short last block is padded.
- Built with ``NAVSERVO_LIBMVEC`` defined (and linked with ``-lmvec``), sin, cos, exp, log and
  pow are declared with their glibc vector variants, and their loops vectorise too: faster, no
  longer bit-identical (``navservo bench`` measures the ulps; the README gives them).
- Built with GCC on x86-64 Linux, each block function is cloned for AVX-512, AVX2 and the baseline,
  picked when the library loads; -ffp-contract=off keeps FMA out of every clone.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

#: States a block holds: a multiple of every vector width (2, 4, 8 doubles), small enough that a
#: block's arrays stay in L1.
BLOCK = 64

# operation -> (arity, C expression over the operands {0}, {1}); every one vectorisable
_ARITH = {
    ca.OP_ASSIGN: (1, "{0}"),
    ca.OP_ADD: (2, "({0}+{1})"),
    ca.OP_SUB: (2, "({0}-{1})"),
    ca.OP_MUL: (2, "({0}*{1})"),
    ca.OP_DIV: (2, "({0}/{1})"),
    ca.OP_NEG: (1, "(-{0})"),
    ca.OP_SQ: (1, "({0}*{0})"),
    ca.OP_TWICE: (1, "(2.*{0})"),
    ca.OP_INV: (1, "(1./{0})"),
    ca.OP_SQRT: (1, "sqrt({0})"),
    ca.OP_FABS: (1, "fabs({0})"),
    ca.OP_SIGN: (1, "({0}<0 ? -1. : {0}>0 ? 1. : {0})"),
    ca.OP_LT: (2, "({0}<{1} ? 1. : 0.)"),
    ca.OP_LE: (2, "({0}<={1} ? 1. : 0.)"),
    ca.OP_EQ: (2, "({0}=={1} ? 1. : 0.)"),
    ca.OP_NE: (2, "({0}!={1} ? 1. : 0.)"),
    ca.OP_NOT: (1, "({0}==0 ? 1. : 0.)"),
    ca.OP_AND: (2, "({0}!=0 ? ({1}!=0 ? 1. : 0.) : 0.)"),
    ca.OP_OR: (2, "({0}!=0 ? 1. : ({1}!=0 ? 1. : 0.))"),
    ca.OP_IF_ELSE_ZERO: (2, "({0}!=0 ? {1} : 0.)"),
}
# operation -> (arity, libm function): scalar calls, in loops of their own unless libmvec
_CALLS = {
    ca.OP_SIN: (1, "sin"), ca.OP_COS: (1, "cos"), ca.OP_TAN: (1, "tan"), ca.OP_EXP: (1, "exp"),
    ca.OP_LOG: (1, "log"), ca.OP_POW: (2, "pow"), ca.OP_CONSTPOW: (2, "pow"), ca.OP_ATAN2: (2, "atan2"),
    ca.OP_LOG1P: (1, "log1p"), ca.OP_EXPM1: (1, "expm1"), ca.OP_FMAX: (2, "fmax"), ca.OP_FMIN: (2, "fmin"),
    ca.OP_ASIN: (1, "asin"), ca.OP_ACOS: (1, "acos"), ca.OP_ATAN: (1, "atan"),
}
#: The libm functions glibc's libmvec has vector variants of (the NAVSERVO_LIBMVEC build).
LIBMVEC = ("sin", "cos", "exp", "log", "pow")

HEADER = """\
/* Batch kernels over navservo_generated.c's functions, emitted by navservo.derive.batch from
 * CasADi's instruction lists: bit-identical to the scalar functions, vectorisable.  Do not edit. */
#include <math.h>
#include "navservo_batch.h"

#define NAV_BLOCK {block}

#ifdef NAVSERVO_LIBMVEC
/* glibc's vector variants (libmvec), declared as math-vector.h does under -ffast-math */
{libmvec}
#define NAV_CALL(f) nav_vec_##f
#else
#define NAV_CALL(f) f
#endif

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__gnu_linux__)
/* one clone per vector width, chosen at load time; none of them contracts to FMA */
#define NAV_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define NAV_CLONES
#endif
"""


class _Value:
    """One value of the instruction list in SSA form (CasADi reuses its work slots; this does not)."""

    def __init__(self, vid: int, phase: int, invariant: bool, row: int | None = None):
        self.id, self.phase, self.invariant, self.row = vid, phase, invariant, row
        self.crosses = False            # used in another phase than its own: lives in a block array

    @property
    def name(self) -> str:
        return f"c{self.id}" if self.invariant else f"v{self.id}"


@dataclass
class _Op:
    """One instruction: kind const / input / arith / call / output, its C text (a literal, a template
    or a libm name), its operands, its result (None for an output) and an output's (index, nonzero)."""

    kind: str
    text: str
    args: list[_Value]
    value: _Value | None = None
    where: tuple[int, int] = (0, 0)

    @property
    def phase(self) -> int:
        if self.value is None:                      # an output: where its value is
            return max(self.args[0].phase, 0)
        return self.value.phase

    def expression(self) -> str:
        names = [a.name for a in self.args]
        if self.kind == "call":
            return f"NAV_CALL({self.text})({', '.join(names)})"
        return self.text.format(*names)


def _literal(x: float) -> str:
    if x != x:
        return "NAN"
    if x in (float("inf"), float("-inf")):
        return "INFINITY" if x > 0 else "(-INFINITY)"
    return repr(float(x))


def _schedule(f: ca.Function) -> tuple[list[_Op], list[_Value]]:
    """f's instructions in SSA form, each value placed in a phase: even phases arithmetic, odd ones
    libm calls, every call as early as its operands allow and every arithmetic value as late as its
    first consumer allows (fewer values kept in block arrays); invariants (phase -1) hoisted."""
    slots: dict[int, _Value] = {}
    values: list[_Value] = []
    ops: list[_Op] = []

    def new(phase: int, invariant: bool, row: int | None = None) -> _Value:
        values.append(_Value(len(values), phase, invariant, row))
        return values[-1]

    for k in range(f.n_instructions()):
        op, ins, outs = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_CONST:
            ops.append(_Op("const", _literal(f.instruction_constant(k)), [], new(-1, True)))
        elif op == ca.OP_INPUT:
            arg, nz = ins
            # a field of the batched row (read where used), or a shared input (invariant)
            ops.append(_Op("input", f"a{arg}[{nz}]", [], new(-1, False, nz) if arg == 0 else new(-1, True)))
        elif op == ca.OP_OUTPUT:
            ops.append(_Op("output", "", [slots[ins[0]]], None, (outs[0], outs[1])))
            continue
        elif op in _ARITH or op in _CALLS:
            call = op in _CALLS
            arity, text = _CALLS[op] if call else _ARITH[op]
            args = [slots[s] for s in ins[:arity]]
            if all(a.invariant for a in args):
                value = new(-1, True)
            else:
                start = max(0, *(a.phase for a in args if not a.invariant))
                value = new(start if (start % 2 == 1) == call else start + 1, False)
            ops.append(_Op("call" if call else "arith", text, args, value))
        else:
            raise NotImplementedError(f"{f.name()}: CasADi operation {op} has no batch form")
        slots[outs[0]] = values[-1]
    consumers: dict[int, list[_Value]] = {}
    for o in ops:
        if o.value is not None:
            for a in o.args:
                consumers.setdefault(a.id, []).append(o.value)
    for o in reversed(ops):
        v = o.value
        if o.kind == "arith" and v is not None and not v.invariant and v.id in consumers:
            v.phase = max(v.phase, min(c.phase - c.phase % 2 for c in consumers[v.id]))
    for o in ops:
        for a in o.args:
            if not a.invariant and a.row is None and a.phase != o.phase:
                a.crosses = True
    return ops, values


def emit_function(f: ca.Function) -> tuple[str, str]:
    """(declaration, definition) of ``<name>_batch`` for the SX function f, its first input in rows."""
    name = f.name() + "_batch"
    size_in = [f.numel_in(i) for i in range(f.n_in())]
    size_out = [f.numel_out(i) for i in range(f.n_out())]
    ops, values = _schedule(f)
    params = ["const double *restrict x", *(f"const double *restrict a{i}" for i in range(1, f.n_in())),
              *(f"double *restrict r{j}" for j in range(f.n_out()))]
    lines = [f"/* {f.name()} on one block of NAV_BLOCK rows x, the shared inputs a1..., outputs r0... */",
             f"static NAV_CLONES void {name}_block({', '.join(params)})", "{"]
    for o in ops:                               # invariants: once a block, outside every loop
        if o.value is not None and o.value.invariant:
            text = o.text if o.kind in ("const", "input") else o.expression()
            lines.append(f"    const double {o.value.name} = {text};")
    # the block's rows as columns, so that every loop reads them contiguously
    lines.append(f"    double {', '.join(f'X{j}[NAV_BLOCK]' for j in range(size_in[0]))};")
    lines.append("    for (int i = 0; i < NAV_BLOCK; ++i) {")
    lines.extend(f"        X{j}[i] = x[i * {size_in[0]} + {j}];" for j in range(size_in[0]))
    lines.append("    }")
    crossing = [v for v in values if v.crosses]
    if crossing:
        lines.append("    double " + ", ".join(f"V{v.id}[NAV_BLOCK]" for v in crossing) + ";")
    for p in range(1 + max((o.phase for o in ops), default=0)):
        body: list[str] = []
        ready: set[int] = set()
        for o in ops:
            if o.kind in ("const", "input") or o.phase != p or (o.value is not None and o.value.invariant):
                continue
            for a in o.args:
                if a.invariant or a.id in ready:
                    continue
                source = f"X{a.row}[i]" if a.row is not None else f"V{a.id}[i]"
                body.append(f"        const double {a.name} = {source};")
                ready.add(a.id)
            if o.value is None:
                j, nz = o.where
                body.append(f"        r{j}[i * {size_out[j]} + {nz}] = {o.args[0].name};")
                continue
            body.append(f"        const double {o.value.name} = {o.expression()};")
            ready.add(o.value.id)
            if o.value.crosses:
                body.append(f"        V{o.value.id}[i] = {o.value.name};")
        if body:
            lines += ["    for (int i = 0; i < NAV_BLOCK; ++i) {", *body, "    }"]
    lines.append("}")
    shared = "".join(f"arg[{i}], " for i in range(1, f.n_in()))
    decl = f"int {name}(casadi_int n, const casadi_real **arg, casadi_real **res)"
    m = size_in[0]
    lines += [
        "",
        decl,
        "{",
        "    casadi_int s = 0;",
        "    for (; s + NAV_BLOCK <= n; s += NAV_BLOCK)",
        f"        {name}_block(arg[0] + s * {m}, {shared}"
        + ", ".join(f"res[{j}] + s * {size_out[j]}" for j in range(f.n_out())) + ");",
        "    if (s < n) {                 /* the last, short block: padded with copies of its first row */",
        f"        double x[NAV_BLOCK * {m}], " + ", ".join(f"r{j}[NAV_BLOCK * {size_out[j]}]"
                                                    for j in range(f.n_out())) + ";",
        f"        for (int i = 0; i < NAV_BLOCK * {m}; ++i)",
        f"            x[i] = arg[0][(s + (i / {m} < n - s ? i / {m} : 0)) * {m} + i % {m}];",
        f"        {name}_block(x, {shared}" + ", ".join(f"r{j}" for j in range(f.n_out())) + ");",
        "        for (casadi_int i = 0; i < n - s; ++i) {",
        *(f"            for (int k = 0; k < {size_out[j]}; ++k) res[{j}][(s + i) * {size_out[j]} + k] = "
          f"r{j}[i * {size_out[j]} + k];" for j in range(f.n_out())),
        "        }", "    }", "    return 0;", "}", ""]
    return decl + ";", "\n".join(lines)


def emit(functions: list[ca.Function], block: int = BLOCK) -> tuple[str, str]:
    """(navservo_batch.h, navservo_batch.c) for these functions."""
    decls, defs = [], []
    for f in functions:
        d, body = emit_function(f)
        decls.append(d)
        defs.append(body)
    libmvec = "\n".join(f"double nav_vec_{fn}(double{', double' if fn == 'pow' else ''}) __asm__(\"{fn}\") "
                        "__attribute__((const, simd(\"notinbranch\")));" for fn in LIBMVEC)
    for fn in ("tan", "atan2", "log1p", "expm1", "fmax", "fmin"):
        libmvec += f"\n#define nav_vec_{fn} {fn}"
    header = ("/* Batch kernels over navservo_generated.h's functions (navservo.derive.batch).  Do not edit. */\n"
              "#ifndef NAVSERVO_BATCH_H\n#define NAVSERVO_BATCH_H\n#include \"navservo_generated.h\"\n\n"
              "#ifdef __cplusplus\nextern \"C\" {\n#endif\n\n"
              "/* <function>_batch(n, arg, res): arg[0] and every res[j] hold n rows (none may be NULL), the\n"
              " * other inputs are shared by every row; bit-identical to calling <function> on each row. */\n"
              + "\n".join(decls) + "\n\n#ifdef __cplusplus\n}\n#endif\n\n#endif\n")
    source = HEADER.format(block=block, libmvec=libmvec) + "\n" + "\n".join(defs)
    return header, source
